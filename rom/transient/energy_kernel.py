"""The gas's work on the reed over one step of the exponential integrator, by parts.

Why not the plain quadrature of the power ``P = sum_j g_j qdot_j`` (g_j the gas's modal
load) like the other energy states (:mod:`rom.transient.layout`, ``E_*``): the
integrator's step spans many periods of the high modes (``omega h`` up to ~20 at the
largest step), and their small oscillation about the quasi-static shape, phase-locked
to the step sequence, makes the three-node quadrature of ``g_j qdot_j`` biased by ``g_j
V_j h`` per step: with the reed pressed onto the retainer by 7 bar the 120 bar surge's
balance drifted by 4 % of the gas work (residual 4.0e-3 of the peak stored energy, 4.6e-5
with the largest step cut tenfold). By parts,

    int g_j qdot_j dt = [g_j q_j] - int g_j' q_j dt,

the boundary term is exact and the rest carries the load's slow rate g_j' instead of
the fast qdot_j: its quadrature error is ``g_j' h A_j`` (A the oscillation's amplitude),
``(g'/g) / omega`` of the other. The load over the step is the integrator's own
quadratic through the stages at c = 0, 1/2, 1 (:mod:`rom.transient.expint`), so
``g_j' h = a + 2 b theta``; in the rest, q_j is the quadratic through the step's start,
its midpoint stage (c = 1/2) and its end, integrated exactly (to the step's end that
is Simpson's rule on ``(a + 2 b theta) q_j``). To a sample at ``theta`` inside the
step the same formula runs to theta, with the boundary term at the dense output's q_j.
"""

from __future__ import annotations

from rom.jit import kernel_njit
from rom.transient.kernel import bilinear_weights_jit, blend_jit, grid_cell_jit


@kernel_njit
def gas_stage_loads(nr, fl, lift_dp, g):
    """The gas's modal loads ``g[k, j]`` at the stages of c = 0, 1, 1/2 (k = 0, 1, 2).

    ``lift_dp`` (3, 2): bore lift [m] and dp [Pa] at those stages; the same lookup as
    :func:`rom.transient.kernel.rhs` (the same floats).
    """
    lift_grid, dp_grid, gm = fl[0], fl[1], fl[2]
    for k in range(3):
        ix, wx = grid_cell_jit(lift_dp[k, 0], lift_grid)
        idp, wdp = grid_cell_jit(abs(lift_dp[k, 1]), dp_grid)
        w00, w10, w01, w11 = bilinear_weights_jit(wx, wdp)
        for j in range(nr):
            g[k, j] = lift_dp[k, 1] * blend_jit(gm[:, :, j], ix, idp, w00, w10, w01, w11)


@kernel_njit
def gas_work_by_parts(nr, g, y0, y5, y1, theta, y_theta):
    """The gas's work on the reed from an accepted step's start to ``t + theta h`` [J].

    Parameters
    ----------
    nr : int
        Reed modes (``q_j`` in slots 0 ... nr - 1 of the states).
    g : numpy.ndarray
        (3, nr): :func:`gas_stage_loads` of the step.
    y0, y5, y1 : numpy.ndarray
        The states at the step's start, its midpoint stage and its end.
    theta : float
        The fraction of the step, 0 ... 1.
    y_theta : numpy.ndarray
        The state at ``theta`` (``y1`` at 1; the dense output inside the step).
    """
    th = theta
    w = 0.0
    for j in range(nr):
        g1, g4, g5 = g[0, j], g[1, j], g[2, j]
        a = 4.0 * g5 - 3.0 * g1 - g4  # g(theta) = g1 + a theta + b theta^2
        b = 2.0 * g1 - 4.0 * g5 + 2.0 * g4
        q0 = y0[j]
        al = 4.0 * y5[j] - 3.0 * q0 - y1[j]  # q(theta) = q0 + al theta + be theta^2
        be = 2.0 * q0 - 4.0 * y5[j] + 2.0 * y1[j]
        # int_0^theta (a + 2 b s) q(s) ds
        rest = th * (a * q0 + th * (0.5 * (a * al + 2.0 * b * q0)
                                    + th * ((a * be + 2.0 * b * al) / 3.0 + th * 0.5 * b * be)))
        w += (g1 + th * (a + th * b)) * y_theta[j] - g1 * q0 - rest
    return w
