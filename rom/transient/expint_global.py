"""One step of the exponential integrator's stages, and the propagated global error estimate.

:func:`advance` is the method's step (:mod:`rom.transient.expint`, which describes the
method): from a state and its loads at ``c = 0`` through the stages to the
fourth-order solution and the embedded error estimate.

:func:`propagate_error` carries a global error estimate along the run (``par[ly.P_GLOBERR]
> 0``, :func:`rom.transient.simulate.run_assembled`'s ``global_error``). Why: the
summed local lift estimates (``ly.S_ERRLIFT``) are a global error estimate only where
the dynamics does not amplify errors. At a lift-off through a squeeze film it does: in
the 60 bar opening of discharge-60bar the reed creeps 0.5 -> 10 um against the seat
film (6.0-7.0 ms) and a lift error made there is found 18-20 times larger at 7.5 ms
(the release time shifts; tight reference run perturbed at 6.2, 6.5 and 6.8 ms), and
the errors of the film forces and modal velocities, which the lift estimate does not
count, are propagated into the lift as well (their propagated share was 2.3e-8 m
against 5.3e-10 m of summed lift estimates; the run differed from the tight one by
1.95e-8 m with the embedded estimate alone, 8.9e-9 m with today's, against 3.6e-9 m of
summed lift estimates). The global error e obeys ``e_{n+1} = Phi_n e_n + d_n`` (Phi_n: the step's
map linearised about the solution, d_n: the step's local error). Here Phi_n e is the
step itself from ``y + eps e`` (the same step size, weights, contact memory, film rates
and contact basis) less the step from y, over eps, with ``eps e`` one tolerance unit
(weighted RMS 1: far above round-off, far below where the step's nonlinearity would
show); d_n is ``y_{n+1} - Y_4``, the fourth-order solution less the stage at ``c = 1``
(a second-order solution of the same step). That local estimate rather than the
embedded one: during the creep the embedded estimate's film components are 4-6 times
below the true local error (it compares two solutions that share the stages' error),
while ``y_{n+1} - Y_4`` lies above it (3 times in the weighted norm at the run's 10 us
step, 6.5 ms), and propagated over 6.0-6.9 ms it gives 1.1e-7 m, of the true errors'
sign, where the true local errors give 1.78e-8 m and the embedded estimates -4.0e-9 m.
It costs a second step per step (about twice the integration); off by default.
"""

from __future__ import annotations

import math

from rom.jit import kernel_njit
from rom.transient import layout as ly
from rom.transient.expint_basis import project, solution_basis, stage_basis, to_coords
from rom.transient.expint_loads import loads, loads_basis
from rom.transient.expint_steps import (
    solution_film,
    solution_modes,
    solution_rest,
    stage,
    stage_film,
)


@kernel_njit
def advance(t, h, y, nz, nst, fz, zb, z0, ytmp, y4, ynew, aux, par_s, energy, lift_dp,
            par, st, fl, gs, src, vin, lam, iq, iv, om, ze, osc, no_osc, rest, rest_b,
            n_core, n_e0, lam_f, kc, cc, vq, vv, wv, dz, cf, cfb, cff, atol, rtol, phi_b):
    """One step of size h from y: the stages 2-5, the fourth-order solution into ``ynew``
    and the stage at ``c = 1`` into ``y4``.

    The loads at y are in ``nst[0]`` (and, in the contact basis, ``nz > 0``, projected in
    ``fz[0]``, with y's coordinates in ``zb``); the weights ``cf``/``cfb`` and ``cff`` are
    those of h. ``energy``: the stages whose powers a weight uses compute them (the
    energy quadratures); without it no stage does (the same floats for every other
    state). The lift and dp at ``c = 1, 1/2`` go to ``lift_dp[1:]`` (the gas work).

    Returns
    -------
    err, errlift
        The error estimate (:mod:`rom.transient.expint`): the larger of the sums of
        squared weighted errors (not yet divided by the number of states) of the
        embedded trapezoidal estimate and of ``ynew - y4``, and the larger of their bore
        lifts (>= 0).
    """
    nm = lam.shape[0]
    nr = int(par[ly.P_NR])
    for m in range(nm):
        if osc[m]:
            z0[m] = complex(y[iv[m]] - lam[m].real * y[iq[m]], lam[m].imag * y[iq[m]])
    for s in range(2, 6):
        if nz > 0:
            stage_basis(s, h, y, zb, fz, cfb, nz, iq, iv, vq, vv, dz, ytmp)
            stage(s, h, y, z0, nst, cf, lam, iq, iv, no_osc, rest_b, ytmp)
        else:
            stage(s, h, y, z0, nst, cf, lam, iq, iv, osc, rest, ytmp)
        stage_film(s, h, y, n_core, nst, cff, ytmp)
        if s == 4:
            for i in range(ytmp.shape[0]):
                y4[i] = ytmp[i]
        tc = t + (1.0 if s == 4 else 0.5) * h
        par_s[ly.P_NOENERGY] = (1.0 if s < 4 else 0.0) if energy else 1.0
        if nz > 0:
            loads_basis(tc, ytmp, par_s, st, fl, gs, src, vin, nst[s - 1], aux, iq, iv,
                        n_core, lam_f, kc, cc)
            project(nst[s - 1], iv, wv, nz, fz[s - 1])
        else:
            loads(tc, ytmp, par_s, st, fl, gs, src, vin, nst[s - 1], aux, nm, iq, iv, om, ze,
                  osc, n_core, lam_f)
        if s >= 4:
            lift_dp[s - 3, 0], lift_dp[s - 3, 1] = aux[ly.A_LIFT], aux[ly.A_DPLOAD]
    if nz > 0:
        err, errlift = solution_basis(h, y, zb, fz, cfb, nz, iq, iv, vq, vv, dz, ynew, atol,
                                      rtol, nr, phi_b)
        e2, l2 = solution_rest(h, y, nst, rest_b, n_e0, nr, phi_b, atol, rtol, ynew)
    else:
        err, errlift = solution_modes(h, y, z0, nst, cf, lam, iq, iv, osc, nr, phi_b, atol,
                                      rtol, ynew)
        e2, l2 = solution_rest(h, y, nst, rest, n_e0, nr, phi_b, atol, rtol, ynew)
    err += e2 + solution_film(h, y, n_core, nst, cff, atol, rtol, ynew)
    e4 = 0.0
    l4 = 0.0
    for i in range(n_e0):
        d = ynew[i] - y4[i]
        sc = atol[i] + rtol * max(abs(y[i]), abs(ynew[i]))
        e4 += (d / sc) ** 2
        if i < nr:
            l4 += phi_b[i] * d
    errlift += l2
    if e4 > err:
        err = e4
    return err, max(abs(errlift), abs(l4))


@kernel_njit
def propagate_error(t, h, y, ynew, y4, e, ys, nz, nst, fz, zb, z0, ytmp, y4s, ynews, aux,
                    par_s, lift_dp, par, st, fl, gs, src, vin, lam, iq, iv, om, ze, osc,
                    no_osc, rest, rest_b, n_core, n_e0, lam_f, kc, cc, wq, wv, vq, vv, dz,
                    cf, cfb, cff, atol, rtol, phi_b):
    """``e <- Phi e + (ynew - y4)`` over the accepted step y -> ynew (module docstring);
    the arrays from ``ys`` to ``ynews`` and ``par_s``, ``lift_dp`` are work arrays of the
    shapes :func:`advance` takes.

    Returns
    -------
    float
        The bore lift's global error estimate after the step [m] (signed).
    """
    s2 = 0.0
    for i in range(n_e0):
        sc = atol[i] + rtol * max(abs(y[i]), abs(ynew[i]))
        s2 += (e[i] / sc) ** 2
    if s2 > 0.0:
        eps = 1.0 / math.sqrt(s2 / n_core)
        for i in range(y.shape[0]):
            ys[i] = y[i] + eps * e[i] if i < n_e0 else y[i]
        par_s[ly.P_NOENERGY] = 1.0
        nm = lam.shape[0]
        if nz > 0:
            loads_basis(t, ys, par_s, st, fl, gs, src, vin, nst[0], aux, iq, iv, n_core,
                        lam_f, kc, cc)
            project(nst[0], iv, wv, nz, fz[0])
            to_coords(ys, iq, iv, wq, wv, nz, zb)
        else:
            loads(t, ys, par_s, st, fl, gs, src, vin, nst[0], aux, nm, iq, iv, om, ze, osc,
                  n_core, lam_f)
        advance(t, h, ys, nz, nst, fz, zb, z0, ytmp, y4s, ynews, aux, par_s, False, lift_dp,
                par, st, fl, gs, src, vin, lam, iq, iv, om, ze, osc, no_osc, rest, rest_b,
                n_core, n_e0, lam_f, kc, cc, vq, vv, wv, dz, cf, cfb, cff, atol, rtol, phi_b)
        for i in range(n_e0):
            e[i] = (ynews[i] - ynew[i]) / eps
    lift = 0.0
    for i in range(n_e0):
        e[i] += ynew[i] - y4[i]
    for j in range(int(par[ly.P_NR])):
        lift += phi_b[j] * e[j]
    return lift
