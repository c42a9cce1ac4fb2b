"""The modal damping's dissipation over a step of the exponential integrator, exact for
the modes the step rings over.

Why: the dissipation ``D = int 2 zeta omega qdot^2 dt`` is one of the kernel's energy
quadratures (:mod:`rom.transient.layout`, ``E_DAMP``), integrated from its stage values
by the method's three-node rule (Simpson's at c = 0, 1/2, 1). That holds while a mode
moves little within a step; but the integrator solves the modes exactly at any ``omega
h`` (:mod:`rom.transient.expint`), and a mode ringing over steps of ``omega h >> 1`` has
``qdot^2`` oscillating several times between the nodes: the rule then misses up to the
ringing's own energy (stress suite: residual 1.6e-2 of the peak at zeta = 0.98 on steps
of 0.9 ms; 0.27 for one mode at zeta = 0.2 and ``omega h`` = 11).

Within a step (per mode, outside the contact basis) the integrator's solution is the exact
solution of ``q'' + 2 zeta omega q' + omega^2 q = f(t)`` with ``f`` its own quadratic
through the loads at c = 0, 1/2, 1 (:func:`rom.transient.expint_steps.dense` is that
solution at every theta). For it ``dE/dt = f qdot - 2 zeta omega qdot^2`` with ``E = (qdot^2 +
omega^2 q^2) / 2`` exactly, so its dissipation from the step's start to ``T = theta h`` is

    D = W - [E],   W = int_0^T f qdot dt = [f q] - int_0^T f' q dt,

and the two moments of q that the last term needs follow from the equation of motion
itself, integrated once and once against t (``F0 = int f``, ``F1 = int t f``):

    omega^2 int q dt   = F0 - [qdot] - 2 zeta omega [q]
    omega^2 int t q dt = F1 - T qdot(T) + [q] - 2 zeta omega (T q(T) - int q dt).

Everything is then in closed form from the states at both ends and the load's three
values: the dissipation of the computed trajectory, at any ``omega h``, to round-off
(relative ``eps / (2 zeta omega h)`` of D per step, from the difference ``W - [E]``).
It is used where the rule is not accurate (``omega h > OMEGA_H_EXACT``): the rule's
error is ``(omega h)^4 / 180`` of the power (Simpson's ``h^5 / 2880`` times the fourth
derivative of a ``qdot^2`` that oscillates at ``2 omega``; measured on one mode at zeta
= 0.2: residual 3.8e-3 at ``omega h`` = 0.9). Below the threshold that is at most 2.2e-5
and the rule stays independent of the state's own energy, a test of the integrator's
modes by the balance; above it the balance still tests the loads (the work ``W`` of the
integrator's loads against each force law's own energy accounting). Steps in the
contact basis (:mod:`rom.transient.contact_basis`, a touching contact's tangent in the
linear part) couple the modes, so this per-mode identity does not hold there: they keep
the rule.
"""

from __future__ import annotations

from rom.jit import kernel_njit

OMEGA_H_EXACT = 0.25
"""Modes with ``omega h`` above this get their dissipation from the identity (module
docstring); below it the three-node rule errs by at most 0.25^4 / 180 = 2.2e-5 of the
power."""


@kernel_njit
def damping_correction(h, theta, y0, y5, y4, y_theta, nst, iq, iv, om, ze, osc):
    """The exact dissipation less the three-node rule's, summed over the modes with
    ``omega h > OMEGA_H_EXACT``, from an accepted step's start to ``t + theta h`` [J per
    unit modal mass, as the ``E_DAMP`` state].

    Parameters
    ----------
    h : float
        The step [s].
    theta : float
        The fraction of the step, 0 ... 1.
    y0, y5, y4 : numpy.ndarray
        The states at the step's start, its stage at c = 1/2 and its stage at c = 1
        (the rule's nodes: its powers were evaluated there).
    y_theta : numpy.ndarray
        The solution at ``theta`` (the step's result at 1; the dense output inside it).
    nst : numpy.ndarray
        (5, n) the step's stage loads (:mod:`rom.transient.expint`; rows 0, 3, 4 at c =
        0, 1, 1/2).
    iq, iv, om, ze, osc : numpy.ndarray
        Per mode: the slots of q and qdot, omega, zeta, whether it is integrated as an
        oscillator (:func:`rom.transient.expint_loads.mode_tables`).
    """
    t_end = theta * h
    corr = 0.0
    for m in range(om.shape[0]):
        if not osc[m] or om[m] * h <= OMEGA_H_EXACT:
            continue
        i, j = iq[m], iv[m]
        w2 = om[m] * om[m]
        c = 2.0 * ze[m] * om[m]
        f1, f4, f5 = nst[0, j], nst[3, j], nst[4, j]
        a = 4.0 * f5 - 3.0 * f1 - f4  # f(theta) = f1 + a theta + b theta^2
        b = 2.0 * f1 - 4.0 * f5 + 2.0 * f4
        q0, v0, qt, vt = y0[i], y0[j], y_theta[i], y_theta[j]
        dq = qt - q0
        f0_int = t_end * (f1 + theta * (0.5 * a + theta * b / 3.0))
        f1_int = t_end * t_end * (0.5 * f1 + theta * (a / 3.0 + 0.25 * theta * b))
        q_int = (f0_int - (vt - v0) - c * dq) / w2
        tq_int = (f1_int - t_end * vt + dq - c * (t_end * qt - q_int)) / w2
        ft = f1 + theta * (a + theta * b)
        work = ft * qt - f1 * q0 - (a / h) * q_int - (2.0 * b / (h * h)) * tq_int
        d_e = 0.5 * ((vt * vt + w2 * qt * qt) - (v0 * v0 + w2 * q0 * q0))
        # the rule's share of this mode: the dense formula of the quadrature states
        # (rom.transient.expint_steps.dense) on its powers at the three nodes
        p1, p5, p4 = c * v0 * v0, c * y5[j] * y5[j], c * y4[j] * y4[j]
        pa = 4.0 * p5 - 3.0 * p1 - p4
        pb = 2.0 * p1 - 4.0 * p5 + 2.0 * p4
        rule = t_end * (p1 + theta * (0.5 * pa + theta * pb / 3.0))
        corr += (work - d_e) - rule
    return corr
