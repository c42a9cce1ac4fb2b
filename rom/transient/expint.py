"""Exponential Runge-Kutta integrator of the transient core: modes exactly, loads explicitly.

Why: after modal truncation the linear oscillators ``q'' + 2 zeta omega q' + omega^2 q
= f`` are the stiffest part (the highest kept reed mode at ~1e6 rad/s); an explicit
method's step sits at their stability limit (``omega_max h ~ 2``) whatever the
tolerance. Here every underdamped mode is written as one complex coordinate
``z = q' - conj(lambda) q`` with ``lambda = -zeta omega + i omega sqrt(1 - zeta^2)``,
which obeys ``z' = lambda z + f`` exactly (``lambda + conj(lambda) = -2 zeta omega``,
``lambda conj(lambda) = omega^2``), and the variation-of-constants formula is
integrated with the loads f (contact, squeeze film, gas; :func:`rom.transient.kernel.rhs`)
as the only approximated part. The step then follows the loads' dynamics (impacts,
forcing), not the modes': it is exact for free oscillations at any ``omega h``.

Method: the five-stage exponential Runge-Kutta method of Hochbruck & Ostermann (2005,
SIAM J. Numer. Anal. 43, eq. 5.19; Acta Numerica 2010, eq. 2.36), of stiff order 4
(order 4 uniformly in ``omega h``), nodes ``c = 0, 1/2, 1/2, 1, 1/2``. Its output
weights are the exponential quadrature of the quadratic through the loads at ``c = 0,
1/2 (stage 5), 1``; the same quadratic integrated to ``theta h`` is the dense output
(:func:`rom.transient.expint_steps.dense`), exact at ``theta = 1``. Error estimate:
against the exponential trapezoidal rule on the same stages (weights ``phi1 - phi2`` at
c = 0 and ``phi2`` at c = 1, second order), the difference ``h (2 phi2 - 4 phi3) (2 f5 -
f1 - f4)``: an O(h^3) estimate (step control with exponent 1/3, PI-controlled, and local
extrapolation). It is pessimistic for smooth loads, but it sees a load that bends within
the step (a contact beginning or ending) wherever it happens; the estimate from the
third-order weights ``(b1, 2 phi2 - 4 phi3, 2 phi2 - 4 phi3, b4, 0)`` compares the
midpoint stages only and let an undamped elastic-contact run gain 4 % energy at rtol
1e-10 (1e-9 with this one). Both solutions share the stages, and so their errors:
where the films couple the modes stiffly (a reed creeping off the seat against its film,
discharge-60bar 6.0-7.0 ms) the film forces' true local error at the run's 10 us step was
4-6 times this estimate. So the estimate is the larger (in the weighted norm; per step, in
the bore lift) of it and ``y_{n+1} - Y_4``, the solution less the stage at c = 1 (also a
second-order solution, which does not share stage 4's error: there 3 times above the true
error; :func:`rom.transient.expint_global.advance`): discharge-60bar 10653 -> 11889
steps, its 60 bar opening's lift error against the reference's tolerances 1.95e-8 ->
8.9e-9 m. A contact that opens and closes between two stages is kept from being jumped
over by :mod:`rom.transient.contact_step`.

Components without an oscillator (the rig's gas states, and any mode with ``omega sqrt(1
- zeta^2) = 0``, whose linear part is then added to its loads) are integrated by the
same formulas at ``lambda = 0`` (classical fourth-order Runge-Kutta). The squeeze-film
forces, ``F' = (c v / h^3 - F) / tau(h)``, have the real lambda ``-1 / tau`` frozen at the
step's start (:func:`rom.transient.kernel_contact.film_relaxation_rates`), the rest of
their rate in their loads (default scene: 59053 -> 37846 steps).

While a contact point touches, the linear part is the whole mechanical block with the
contact's tangent stiffness and damping, diagonalised (:mod:`rom.transient.contact_basis`;
stages in :mod:`rom.transient.expint_basis`): a resting contact then no longer bounds the
step (default scene: 37846 -> 11760 steps, 22472 -> 3882 of them resting on the retainer).

Subnormal floats: a decayed mode's coordinates are flushed to zero once they are
below ``FLUSH_REL`` times their absolute tolerance (arithmetic on subnormal floats is
~100 times slower, and a long run's damped high modes reach them).
"""

from __future__ import annotations

import math

import numpy as np

from rom.jit import njit
from rom.transient import layout as ly
from rom.transient.contact_basis import (
    MODES_MAX,
    basis_arrays,
    build_basis,
    contact_tangents,
    gradient_norms,
    needs_rebuild,
)
from rom.transient.contact_step import contact_step_limit, contact_step_limit_basis
from rom.transient.damping_energy import damping_correction
from rom.transient.energy_kernel import gas_stage_loads, gas_work_by_parts
from rom.transient.expint_basis import dense_basis, project, to_coords
from rom.transient.expint_global import advance, propagate_error
from rom.transient.expint_loads import (
    full_rate,
    full_rate_basis,
    loads,
    loads_basis,
    mode_tables,
)
from rom.transient.expint_steps import (
    coefficients,
    coefficients_basis,
    coefficients_real,
    dense,
    dense_film,
)
from rom.transient.kernel import (
    accepted_checks,
    film_start_jit,
    rhs,
    state_size_jit,
    structure_fits,
)
from rom.transient.kernel_contact import (
    film_relaxation_rates,
    init_contact_memory,
    update_contact_memory,
)
from rom.transient.stop_codes import FAIL_BUDGET, FAIL_GAVE_UP, FAIL_NONFINITE

H_FLOOR_S = 1e-14
"""A rejected step shrinking below this gives up the run (``S_FAIL``)."""

FLUSH_REL = 1e-150
"""A modal coordinate below this times its absolute tolerance is set to zero."""

_EXPO = -1.0 / 3.0
_PI_1, _PI_2 = -0.7 / 3.0, 0.4 / 3.0

@njit(cache=True, nogil=True)  # holds no GIL: a thread works meanwhile (simulate's alongside)
def integrate(y0, t0, t1, dt_out, rtol, atol, h_max, fixed_step,
              par, st, fl, gs, src, max_steps=0, lift_bound_m=math.inf):
    """Integrate from t0 to t1 and sample every ``dt_out``.

    ``fixed_step > 0`` disables error control (used by the convergence-order
    test); otherwise steps adapt so that the embedded error, weighted by
    ``atol + rtol*|y|``, has a root sum of squares below ``sqrt(n_core)``, n_core the
    number of states before the film forces (the RMS over those when the films err
    nothing).

    ``max_steps > 0`` stops the run after that many steps (accepted and rejected), and
    an accepted step whose bore lift is not within ``+-lift_bound_m`` stops it too
    (a diverged solution); the caller derives both (:mod:`rom.transient.simulate`).

    Returns
    -------
    t_out, y_out, aux_out, stats
        Samples, and the counters in the ``S_*`` slots. ``ly.S_ERRLIFT`` is the
        sum over steps of the embedded local-error estimate of the bore-axis
        lift: an estimate of the global error in lift (m). ``ly.S_TEND`` is the
        time reached; when the run stopped early, ``ly.S_FAIL`` says why (the
        ``FAIL_*`` codes of this module), ``ly.S_HFAIL`` holds the figure named there,
        and the samples after ``S_TEND`` are zeros (not a solution).
    """
    ny = y0.shape[0]
    nr = int(par[ly.P_NR])
    # numba does not check bounds: a state of another layout would be written past its end
    nt = int(par[ly.P_NT])
    nc = int(par[ly.P_NC])
    if ny != state_size_jit(nr, nt, nc) or atol.shape[0] != ny:
        raise ValueError("integrate: y0 and atol must have 2 nr + 2 nt + 5 + 2 nc + 5 "
                         "entries (modes, their rates, m_line, m_chamber, m_out, U_line, "
                         "U_chamber, the seat and retainer film forces, the energy "
                         "quadratures; rom.transient.layout)")
    if not structure_fits(st, nr, nt, nc):
        raise ValueError("integrate: the structure arrays do not have nr reed modes, nt "
                         "retainer modes and nc contact points (par's P_NR, P_NT, P_NC)")
    # The error is the RMS over the mechanical and rig states; the film forces after
    # them add their weighted errors without diluting the others' (the norm the
    # tolerances had before the films were states).
    n_core = film_start_jit(nr, nt)
    # the energy quadratures (after the films) are integrated but not error-controlled:
    # nothing depends on them, so the step sequence is that of the run without them
    n_e0 = n_core + 2 * nc
    phi_b = st[5]
    lam, iq, iv, om, ze, osc = mode_tables(par, st)
    nm = lam.shape[0]
    in_osc = np.zeros(ny, dtype=np.bool_)
    for m in range(nm):
        if osc[m]:
            in_osc[iq[m]] = True
            in_osc[iv[m]] = True
    # the film forces relax at -1/tau (down to tau_min, 1e-7 s and less): that rate,
    # frozen at each step's start, is their linear part, integrated exactly like the
    # modes' (real lambda); the rest of their rate is in their loads
    for i in range(n_core, n_e0):
        in_osc[i] = True
    lam_f = np.zeros(n_e0 - n_core)
    cff = np.zeros((n_e0 - n_core, 14))
    rest = np.flatnonzero(~in_osc)
    # the contact basis (nz > 0 while in use) holds every mechanical state; rest_b: the others
    rest_b = rest[rest >= 2 * nm]
    no_osc = np.zeros(nm, dtype=np.bool_)
    nz = 0
    # kt0, ct0: the tangents in the linear part (zeros: the modes alone)
    kt, ct, kt0, ct0 = (np.zeros((2, nc)), np.zeros((2, nc)), np.zeros((2, nc)),
                        np.zeros((2, nc)))
    gsq = gradient_norms(par, st)
    lamz, wq, wv, vq, vv, cmap, kc, cc, cfb, fz, zb, dz, excb = basis_arrays(nm, nc)
    # whole intervals by rom.scene.intervals' rule; the last sample at t1 (one past it by
    # round-off lies where no step reaches and would stay zeros)
    r_out = (t1 - t0) / dt_out
    n_whole = np.round(r_out)
    if n_whole >= 1.0 and abs(r_out - n_whole) <= 1e-9 * max(1.0, r_out):
        n_out = int(n_whole) + 1
    else:
        n_out = int(np.floor(r_out)) + 1
    t_out = t0 + dt_out * np.arange(n_out)
    t_out[n_out - 1] = min(t_out[n_out - 1], t1)
    y_out = np.zeros((n_out, ny))
    aux_out = np.zeros((n_out, ly.N_AUX))
    seat_max = np.zeros(n_out)  # contact points since the previous sample
    ret_max = np.zeros(n_out)
    stats = np.zeros(ly.N_STATS)
    stats[ly.S_HMIN] = 1e300
    nst = np.zeros((5, ny))  # the loads at the five stages
    cf = np.zeros((nm, 14), dtype=np.complex128)
    z0 = np.zeros(nm, dtype=np.complex128)
    exc = np.zeros(nm)
    # the deflection tolerance run.atol_lift_m that mode 1's atol stands for
    # (rom.transient.assembly: atol_q[0] = atol_lift / max |phi_1| at points and bore)
    pen_tol = atol[0] * max(np.abs(st[4][:, 0]).max(), abs(phi_b[0])) if nr > 0 else 0.0
    aux = np.zeros(ly.N_AUX)
    aux_s = np.zeros(ly.N_AUX)
    dtmp = np.zeros(ny)
    ytmp = np.zeros(ny)
    ynew = np.zeros(ny)
    y4 = np.zeros(ny)  # the stage at c = 1
    # the propagated global error estimate (rom.transient.expint_global), when asked for
    glob_on = par[ly.P_GLOBERR] > 0.0
    e_glob, ys, y4s, ynews, ytmps = (np.zeros(ny), np.zeros(ny), np.zeros(ny), np.zeros(ny),
                                     np.zeros(ny))
    nsts, fzs, zbs, z0s = np.zeros_like(nst), np.zeros_like(fz), np.zeros_like(zb), z0.copy()
    par_g, lift_dp_g, aux_g = par.copy(), np.zeros((3, 2)), np.zeros(ly.N_AUX)
    k0 = np.zeros(ny)  # full derivative at the step's start (the contact memory's)
    lift_dp = np.zeros((3, 2))  # lift and dp at the stages of c = 0, 1, 1/2 (the gas work)
    # the stages 2 and 3 have no weight in the solution or the dense output of the
    # components without an oscillator (R_B*): their energy terms are skipped
    par_s = par.copy()
    g_st = np.zeros((3, nr))  # the gas's modal loads there
    i_gas = n_e0 + ly.E_GAS
    i_damp = n_e0 + ly.E_DAMP
    y = y0.copy()
    t = t0
    vin = np.zeros((2, int(par[ly.P_NC])))
    kin = np.zeros((4, int(par[ly.P_NC])))  # the contact points at the last accepted state
    init_contact_memory(y, par, st, vin, kin)
    film_relaxation_rates(y, par, st, lam_f)
    h = fixed_step if fixed_step > 0 else min(h_max, 1e-6)
    h_cf = -1.0
    h_cfb = -1.0
    err_prev = 1.0
    i_out = 1
    in_seat = False
    in_ret = False
    kt0_set, use_basis = False, nm <= MODES_MAX  # kt0, ct0 set: of the basis or a refusal
    while True:  # the loop's first pass is the start; then once per accepted step
        # the contact basis: (re)built where the contact the loads hold against the linear
        # part would bound the next step h (contact_basis.needs_rebuild); without a contact
        # the modes alone (per mode: no dense algebra); after a refused build kt0 holds
        # the tangents tried, tried again once the contact has moved as far from there
        touching = use_basis and contact_tangents(y, par, st, vin, kt, ct)
        rebuild = touching and needs_rebuild(h, kt, ct, kt0, ct0, gsq)
        if rebuild or (kt0_set and not touching):
            nz = (build_basis(par, st, kt, ct, lamz, wq, wv, vq, vv, cmap, kc, cc) if rebuild
                  else 0)
            stats[ly.S_NRELIN] += 1 if nz > 0 else 0
            stats[ly.S_NBASIS_FAIL] += 1 if (rebuild and nz == 0) else 0
            for i in range(nc):
                for side in range(2):
                    kt0[side, i] = kt[side, i] if rebuild else 0.0
                    ct0[side, i] = ct[side, i] if rebuild else 0.0
            kt0_set = rebuild
            h_cfb = -1.0
        if nz > 0:
            loads_basis(t, y, par, st, fl, gs, src, vin, nst[0], aux, iq, iv, n_core, lam_f, kc,
                        cc)
            project(nst[0], iv, wv, nz, fz[0])
        else:
            loads(t, y, par, st, fl, gs, src, vin, nst[0], aux, nm, iq, iv, om, ze, osc,
                  n_core, lam_f)
        lift_dp[0, 0], lift_dp[0, 1] = aux[ly.A_LIFT], aux[ly.A_DPLOAD]
        stats[ly.S_NRHS] += 1
        stats[ly.S_ESTORED_MAX] = max(stats[ly.S_ESTORED_MAX],
                                      aux[ly.A_EMODAL] + aux[ly.A_ECONT] + aux[ly.A_EFILM])
        if t == t0:
            y_out[0] = y
            aux_out[0] = aux
            in_seat = aux[ly.A_NSEAT] > 0
            in_ret = aux[ly.A_NRET] > 0
        else:
            if accepted_checks(aux, stats, lift_bound_m):
                break
            now_seat = aux[ly.A_NSEAT] > 0
            now_ret = aux[ly.A_NRET] > 0
            if now_seat and not in_seat:
                stats[ly.S_IMP_SEAT] += 1
            if now_ret and not in_ret:
                stats[ly.S_IMP_RET] += 1
            in_seat = now_seat
            in_ret = now_ret
            if i_out < n_out:  # the step ends before sample i_out: count it there
                seat_max[i_out] = max(seat_max[i_out], aux[ly.A_NSEAT])
                ret_max[i_out] = max(ret_max[i_out], aux[ly.A_NRET])
        if not (t < t1 - 1e-15 * abs(t1) and i_out < n_out + 1):
            break
        accepted = False
        while not accepted:
            if max_steps > 0 and stats[ly.S_NACC] + stats[ly.S_NREJ] >= max_steps:
                stats[ly.S_FAIL] = FAIL_BUDGET
                stats[ly.S_HFAIL] = stats[ly.S_NACC] + stats[ly.S_NREJ]
                break
            h_step = h
            if nz > 0:
                to_coords(y, iq, iv, wq, wv, nz, zb)
                if fixed_step <= 0:
                    h_step = contact_step_limit_basis(h, y, zb, fz[0], lamz, nz, cmap, par, st,
                                                      excb, pen_tol)
            elif fixed_step <= 0:
                h_step = contact_step_limit(h, y, nst[0], par, st, lam, iq, iv, osc, exc,
                                            pen_tol)
            if t + h_step > t1:
                h_step = t1 - t
            if nz > 0 and h_step != h_cfb:
                coefficients_basis(h_step, lamz, nz, cfb)
                h_cfb = h_step
            if nz == 0 and h_step != h_cf:
                coefficients(h_step, lam, osc, cf)
                h_cf = h_step
            coefficients_real(h_step, lam_f, cff)  # lam_f moves with every accepted step
            err, errlift = advance(t, h_step, y, nz, nst, fz, zb, z0, ytmp, y4, ynew, aux, par_s,
                                   True, lift_dp, par, st, fl, gs, src, vin, lam, iq, iv, om,
                                   ze, osc, no_osc, rest, rest_b, n_core, n_e0, lam_f, kc, cc,
                                   vq, vv, wv, dz, cf, cfb, cff, atol, rtol, phi_b)
            stats[ly.S_NRHS] += 4
            err = np.sqrt(err / n_core)
            if fixed_step > 0 or err <= 1.0:
                accepted = True
            else:
                stats[ly.S_NREJ] += 1
                # a NaN estimate (non-finite loads) shrinks the step by the largest factor
                h = h_step * (max(0.2, 0.9 * err ** _EXPO) if np.isfinite(err) else 0.2)
                if h < H_FLOOR_S:
                    stats[ly.S_FAIL] = FAIL_GAVE_UP if np.isfinite(err) else FAIL_NONFINITE
                    stats[ly.S_HFAIL] = h
                    break
        if not accepted:
            break
        # the gas work by parts (rom.transient.energy_kernel; ytmp: the stage at c = 1/2)
        gas_stage_loads(nr, fl, lift_dp, g_st)
        ynew[i_gas] = y[i_gas] + gas_work_by_parts(nr, g_st, y, ytmp, ynew, 1.0, ynew)
        if nz == 0:  # the modes rung over the step: their dissipation exactly
            ynew[i_damp] += damping_correction(h_step, 1.0, y, ytmp, y4, ynew, nst, iq, iv,
                                               om, ze, osc)
        # dense output at every sample inside the accepted step; its outputs with
        # the contact memory the step used (one evaluation of the loads each)
        while i_out < n_out and t_out[i_out] <= t + h_step + 1e-15:
            theta = min((t_out[i_out] - t) / h_step, 1.0)
            if nz > 0:
                dense_basis(theta, h_step, y, zb, fz, lamz, nz, iq, iv, vq, vv, dz, y_out[i_out])
                dense(theta, h_step, y, z0, nst, lam, iq, iv, no_osc, rest_b, y_out[i_out])
            else:
                dense(theta, h_step, y, z0, nst, lam, iq, iv, osc, rest, y_out[i_out])
                y_out[i_out, i_damp] += damping_correction(h_step, theta, y, ytmp, y4,
                                                           y_out[i_out], nst, iq, iv, om, ze,
                                                           osc)
            dense_film(theta, h_step, y, n_core, nst, lam_f, y_out[i_out])
            y_out[i_out, i_gas] = y[i_gas] + gas_work_by_parts(nr, g_st, y, ytmp, ynew,
                                                               theta, y_out[i_out])
            rhs(t_out[i_out], y_out[i_out], par, st, fl, gs, src, vin, dtmp, aux_s)
            aux_out[i_out] = aux_s
            stats[ly.S_NRHS] += 1
            i_out += 1
        if nz > 0:
            full_rate_basis(y, nst[0], iq, iv, om, ze, n_core, lam_f, kc, cc, k0)
            stats[ly.S_NBASIS] += 1
        else:
            full_rate(y, nst[0], nm, iq, iv, om, ze, osc, n_core, lam_f, k0)
        if glob_on:
            g = propagate_error(t, h_step, y, ynew, y4, e_glob, ys, nz, nsts, fzs, zbs, z0s,
                                ytmps, y4s, ynews, aux_g, par_g, lift_dp_g, par, st, fl, gs, src,
                                vin, lam, iq, iv, om, ze, osc, no_osc, rest, rest_b, n_core, n_e0,
                                lam_f, kc, cc, wq, wv, vq, vv, dz, cf, cfb, cff, atol, rtol, phi_b)
            stats[ly.S_ERRGLOB] = max(stats[ly.S_ERRGLOB], abs(g))
            stats[ly.S_NRHS] += 5
        for i in range(ny):
            yi = ynew[i]
            if abs(yi) < FLUSH_REL * atol[i]:
                yi = 0.0
            y[i] = yi
        t += h_step
        stats[ly.S_NACC] += 1
        stats[ly.S_ERRLIFT] += abs(errlift)
        if h_step < stats[ly.S_HMIN]:
            stats[ly.S_HMIN] = h_step
        if fixed_step <= 0:
            # PI control (Gustafsson 1991; Hairer & Wanner IV.2): the previous error damps
            # the step's oscillation where stability, not accuracy, sets it
            e_pi = max(err, 1e-4)
            fac = min(5.0, max(0.2, 0.9 * e_pi ** _PI_1 * err_prev ** _PI_2))
            err_prev = e_pi
            # a growth below 20 % keeps the step (and its weights, ~2 nm complex
            # exponentials): it changes the next error by less than 2.1x (h^4)
            if fac < 1.0 or fac > 1.2:
                h = min(h_step * fac, h_max)
            elif h > h_max:
                h = h_max
        # The contact memory moves only here, at an accepted step; the loads at the
        # new point (the next step's first stage) are evaluated with it (loop's top).
        update_contact_memory(kin, k0, y, h_step, par, st, vin)
        film_relaxation_rates(y, par, st, lam_f)
    stats[ly.S_TEND] = t
    for i in range(n_out):
        aux_out[i, ly.A_NSEAT_MAX] = max(seat_max[i], aux_out[i, ly.A_NSEAT])
        aux_out[i, ly.A_NRET_MAX] = max(ret_max[i], aux_out[i, ly.A_NRET])
    return t_out, y_out, aux_out, stats

