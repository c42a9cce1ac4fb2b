"""Compiled exponential integrator: every modal oscillator exact, the loads by RK4.

Why: with all finite-element modes kept (the full-order reference) the highest
mode is tens of MHz, and the explicit Dormand-Prince kernel
(:mod:`rom.transient.kernel`) must keep ``omega_max h`` below its stability bound
(~3.3): about 1e-8 s steps, 252 s of wall time for 30 ms of the default scene (3.2e6
steps). Each mode is a linear damped oscillator ``q'' + 2 zeta omega q' + omega^2 q
= f`` (``f``: the fluid, contact and squeeze-film loads), so the linear part can be
integrated exactly and only ``f`` approximated. An integrating-factor (Lawson) form
of DP5 was tried first and is no better (505694 steps for those 30 ms): in the
rotating frame a smooth load oscillates at ``omega_j``, so its quadrature still
needs ``omega_j h`` of order one. Exponential time differencing does not: the
Cox-Matthews ETDRK4 scheme integrates the oscillators exactly against a load that
is a polynomial over the step, so a high mode's quasi-static response costs
nothing. Error control is by step doubling (one step of h against two of h/2, the
difference over 2^4 - 1 estimating the error of the pair, which is kept), in the
explicit kernel's weighted RMS norm.

Each underdamped mode (``zeta < 1``) is carried in one complex coordinate
``a = (q' - conj(lam) q) / (2 i omega_d)``, ``lam = -zeta omega + i omega_d``, with
``a' = lam a + f / (2 i omega_d)``, ``q = 2 Re a``, ``q' = 2 Re(lam a)``. Each film force
is linear in itself, ``F' = -F / tau(h) + c v / (h^3 tau)``: ``-1/tau`` at the step's
start is its linear part (as stiff as 1/omega_max with every mode), the rest is in N.
The rig's gas states (no linear part) get the scheme's ``z = 0`` limit, RK4. Every
law is the explicit kernel's: its right-hand side (:func:`rom.transient.kernel.rhs`)
and contact memory are called, not copied. Steps end on the output times, so the
samples are states, not interpolants.
"""

from __future__ import annotations

import math

import numpy as np

from rom.jit import njit
from rom.transient import layout as ly
from rom.transient.kernel import H_FLOOR_S, film_start_jit, rhs, state_size_jit
from rom.transient.kernel_contact import (
    film_relaxation_rates,
    init_contact_memory,
    update_contact_memory,
)

#: below this |z| the phi functions are summed as series (no cancellation)
_Z_SERIES = 0.5


@njit(cache=True)
def phi123(z):
    """``phi_1, phi_2, phi_3`` of a complex ``z`` (``phi_k(0) = 1/k!``), free of cancellation."""
    if abs(z) < _Z_SERIES:
        p1 = 0j
        p2 = 0j
        p3 = 0j
        term = 1.0 + 0j  # z^n / n!
        for n in range(0, 20):
            # phi_k = sum z^n / (n + k)!: accumulate z^n/(n+k)! from z^n/n!
            d1 = term / (n + 1)
            d2 = d1 / (n + 2)
            d3 = d2 / (n + 3)
            p1 += d1
            p2 += d2
            p3 += d3
            term = term * z / (n + 1)
        return p1, p2, p3
    ez = np.exp(z)
    p1 = (ez - 1.0) / z
    p2 = (p1 - 1.0) / z
    p3 = (p2 - 0.5) / z
    return p1, p2, p3


@njit(cache=True)
def etd_coefficients(lam, h, co, j0):
    """ETDRK4 coefficients of entries ``j0:`` of ``lam`` for step h into ``co`` (rows:
    e^{z/2}, h/2 phi_1(z/2), e^z, h f1, h f2, h f3 with z = lam h)."""
    for j in range(j0, lam.shape[0]):
        z = lam[j] * h
        p1h, _, _ = phi123(0.5 * z)
        p1, p2, p3 = phi123(z)
        co[0, j] = np.exp(0.5 * z)
        co[1, j] = 0.5 * h * p1h
        co[2, j] = np.exp(z)
        co[3, j] = h * (p1 - 3.0 * p2 + 4.0 * p3)
        co[4, j] = h * (p2 - 2.0 * p3)
        co[5, j] = h * (-p2 + 4.0 * p3)


@njit(cache=True)
def nonlinear_part(y, dy, par, st, lam, nvec):
    """``N = f(y) - L y``: the modal loads in the velocity slots, the rig's rates as they
    are, each film force's rate less ``lam F`` (its frozen relaxation, ``lam[nr + nt:]``)."""
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    omega_r, zeta_r, omega_t, zeta_t = st[0], st[1], st[2], st[3]
    for m in range(dy.shape[0]):
        nvec[m] = dy[m]
    iff = film_start_jit(nr, nt)
    for k in range(lam.shape[0] - nr - nt):
        nvec[iff + k] = dy[iff + k] - lam[nr + nt + k].real * y[iff + k]
    for j in range(nr):
        nvec[j] = 0.0
        nvec[nr + j] = (dy[nr + j] + 2.0 * zeta_r[j] * omega_r[j] * y[nr + j]
                        + omega_r[j] ** 2 * y[j])
    b = 2 * nr
    for j in range(nt):
        nvec[b + j] = 0.0
        nvec[b + nt + j] = (dy[b + nt + j] + 2.0 * zeta_t[j] * omega_t[j] * y[b + nt + j]
                            + omega_t[j] ** 2 * y[b + j])


@njit(cache=True)
def _record_step(aux, stats, h, in_seat, in_ret):
    """The explicit kernel's per-accepted-step counters; returns the new contact flags."""
    stats[ly.S_NACC] += 1
    if h < stats[ly.S_HMIN]:
        stats[ly.S_HMIN] = h
    if aux[ly.A_PENSEAT] > stats[ly.S_MAXPEN_SEAT]:
        stats[ly.S_MAXPEN_SEAT] = aux[ly.A_PENSEAT]
    if aux[ly.A_PENRET] > stats[ly.S_MAXPEN_RET]:
        stats[ly.S_MAXPEN_RET] = aux[ly.A_PENRET]
    now_seat = aux[ly.A_NSEAT] > 0
    now_ret = aux[ly.A_NRET] > 0
    if now_seat and not in_seat:
        stats[ly.S_IMP_SEAT] += 1
    if now_ret and not in_ret:
        stats[ly.S_IMP_RET] += 1
    outside = False
    for a, n, mx in ((ly.A_LIFT_BELOW, ly.S_LIFT_BELOW_STEPS, ly.S_LIFT_BELOW_MAX),
                     (ly.A_LIFT_ABOVE, ly.S_LIFT_ABOVE_STEPS, ly.S_LIFT_ABOVE_MAX),
                     (ly.A_DP_ABOVE, ly.S_DP_ABOVE_STEPS, ly.S_DP_ABOVE_MAX)):
        if aux[a] > 0.0:
            outside = True
            stats[n] += 1
            if aux[a] > stats[mx]:
                stats[mx] = aux[a]
    if outside:
        stats[ly.S_OOR] += 1
    if aux[ly.A_RIGOUT] > stats[ly.S_RIGOUT]:
        stats[ly.S_RIGOUT] = aux[ly.A_RIGOUT]
    return now_seat, now_ret



@njit(cache=True)
def _to_complex(y, lam, wd, base_q, base_v, n, a, off):
    for j in range(n):
        q = y[base_q + j]
        v = y[base_v + j]
        a[off + j] = (v - lam[off + j].conjugate() * q) / (2j * wd[off + j])


@njit(cache=True)
def _to_real(a, lam, base_q, base_v, n, y, off):
    for j in range(n):
        y[base_q + j] = 2.0 * a[off + j].real
        y[base_v + j] = 2.0 * (lam[off + j] * a[off + j]).real


@njit(cache=True)
def _split(y, nvec, par, lam, wd, a, g, rig, rig_n):
    """Real state and its N into the linear part's coordinates (complex modes, then the
    film forces as they are) and forcings, and the rig part."""
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    _to_complex(y, lam, wd, 0, nr, nr, a, 0)
    _to_complex(y, lam, wd, 2 * nr, 2 * nr + nt, nt, a, nr)
    for j in range(nr):
        g[j] = nvec[nr + j] / (2j * wd[j])
    for j in range(nt):
        g[nr + j] = nvec[2 * nr + nt + j] / (2j * wd[nr + j])
    ib = 2 * nr + 2 * nt
    for m in range(rig.shape[0]):
        rig[m] = y[ib + m]
        rig_n[m] = nvec[ib + m]
    nm = nr + nt
    iff = ib + rig.shape[0]
    for k in range(lam.shape[0] - nm):
        a[nm + k] = y[iff + k]
        g[nm + k] = nvec[iff + k]


@njit(cache=True)
def _join(a, rig, par, lam, y):
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    _to_real(a, lam, 0, nr, nr, y, 0)
    _to_real(a, lam, 2 * nr, 2 * nr + nt, nt, y, nr)
    ib = 2 * nr + 2 * nt
    for m in range(rig.shape[0]):
        y[ib + m] = rig[m]
    nm = nr + nt
    iff = ib + rig.shape[0]
    for k in range(lam.shape[0] - nm):
        y[iff + k] = a[nm + k].real


@njit(cache=True)
def _evaluate(t, a, rig, par, st, fl, gs, src, vin, lam, wd, y, dy, aux, nvec, g, rig_n):
    """N at the complex state: real state y, full derivative dy, aux, and the forcings g."""
    _join(a, rig, par, lam, y)
    rhs(t, y, par, st, fl, gs, src, vin, dy, aux)
    nonlinear_part(y, dy, par, st, lam, nvec)
    tmp_a = np.empty_like(a)
    tmp_r = np.empty_like(rig)
    _split(y, nvec, par, lam, wd, tmp_a, g, tmp_r, rig_n)


@njit(cache=True)
def etd4_step(t, y, dy, nvec, h, co, par, st, fl, gs, src, vin, lam, wd, y_out, aux):
    """One ETDRK4 step of size h from (t, y) whose N is ``nvec``: the state into ``y_out``.

    Returns the number of right-hand-side evaluations (3); ``aux`` and ``dy`` are left
    at the step's third stage, not at its end.
    """
    nm = lam.shape[0]
    nrig = ly.N_RIG
    a = np.empty(nm, dtype=np.complex128)
    g0 = np.empty(nm, dtype=np.complex128)
    rig = np.empty(nrig)
    r0 = np.empty(nrig)
    _split(y, nvec, par, lam, wd, a, g0, rig, r0)
    ny = y.shape[0]
    yt = np.empty(ny)
    nv = np.empty(ny)
    sa = np.empty(nm, dtype=np.complex128)
    ga = np.empty(nm, dtype=np.complex128)
    gb = np.empty(nm, dtype=np.complex128)
    gc = np.empty(nm, dtype=np.complex128)
    ra = np.empty(nrig)
    rb = np.empty(nrig)
    rc = np.empty(nrig)
    rs = np.empty(nrig)
    st_c = np.empty(nm, dtype=np.complex128)
    for j in range(nm):
        sa[j] = co[0, j] * a[j] + co[1, j] * g0[j]
    for m in range(nrig):
        rs[m] = rig[m] + 0.5 * h * r0[m]
    _evaluate(t + 0.5 * h, sa, rs, par, st, fl, gs, src, vin, lam, wd, yt, dy, aux, nv, ga, ra)
    sb = np.empty(nm, dtype=np.complex128)
    rsb = np.empty(nrig)
    for j in range(nm):
        sb[j] = co[0, j] * a[j] + co[1, j] * ga[j]
    for m in range(nrig):
        rsb[m] = rig[m] + 0.5 * h * ra[m]
    _evaluate(t + 0.5 * h, sb, rsb, par, st, fl, gs, src, vin, lam, wd, yt, dy, aux, nv, gb, rb)
    rsc = np.empty(nrig)
    for j in range(nm):
        st_c[j] = co[0, j] * sa[j] + co[1, j] * (2.0 * gb[j] - g0[j])
    for m in range(nrig):
        rsc[m] = rs[m] + 0.5 * h * (2.0 * rb[m] - r0[m])
    _evaluate(t + h, st_c, rsc, par, st, fl, gs, src, vin, lam, wd, yt, dy, aux, nv, gc, rc)
    an = np.empty(nm, dtype=np.complex128)
    for j in range(nm):
        an[j] = (co[2, j] * a[j] + co[3, j] * g0[j] + 2.0 * co[4, j] * (ga[j] + gb[j])
                 + co[5, j] * gc[j])
    rn = np.empty(nrig)
    for m in range(nrig):
        rn[m] = rig[m] + h * (r0[m] + 2.0 * (ra[m] + rb[m]) + rc[m]) / 6.0
    _join(an, rn, par, lam, y_out)
    return 3


@njit(cache=True)
def integrate(y0, t0, t1, dt_out, rtol, atol, h_max, fixed_step,
              par, st, fl, gs, src):
    """Integrate from t0 to t1, sampling every ``dt_out``: the explicit kernel's contract.

    The same arguments and returns as :func:`rom.transient.kernel.integrate` (its
    ``S_*`` counters, ``S_FAIL`` when the step fell below :data:`H_FLOOR_S`); every
    damping ratio must be < 1 (the caller checks). ``S_ERRLIFT`` sums the step-doubling
    estimate of the bore lift's local error.
    """
    ny = y0.shape[0]
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    # numba does not check bounds: a state of another layout would be read past its end
    if ny != state_size_jit(nr, nt, int(par[ly.P_NC])) or atol.shape[0] != ny:
        raise ValueError("integrate: y0 and atol must have 2 nr + 2 nt + 5 + 2 nc entries "
                         "(modes, their rates, the rig's five, the seat and retainer film "
                         "forces; rom.transient.layout)")
    # the explicit kernel's norm: RMS over the mechanical and rig states, the film forces
    # adding their weighted errors without diluting the others'
    n_core = film_start_jit(nr, nt)
    nm = nr + nt
    # the linear part: the modes' complex eigenvalues, then each film force's -1/tau
    # frozen at the step's start (its variation within the step is in N: the scheme
    # keeps its order, and a film far stiffer than the step, tau ~ 1/omega_max, costs
    # nothing)
    nf = 2 * int(par[ly.P_NC])
    lam = np.zeros(nm + nf, dtype=np.complex128)
    lam_f = np.zeros(nf)
    wd = np.empty(nm)
    for j in range(nm):
        om = st[0][j] if j < nr else st[2][j - nr]
        ze = st[1][j] if j < nr else st[3][j - nr]
        wd[j] = om * math.sqrt(1.0 - ze * ze)
        lam[j] = complex(-ze * om, wd[j])
    phi_b = st[5]
    n_out = int(np.floor((t1 - t0) / dt_out + 1e-9)) + 1
    t_out = t0 + dt_out * np.arange(n_out)
    y_out = np.zeros((n_out, ny))
    aux_out = np.zeros((n_out, ly.N_AUX))
    seat_max = np.zeros(n_out)
    ret_max = np.zeros(n_out)
    stats = np.zeros(ly.N_STATS)
    stats[ly.S_HMIN] = 1e300
    aux = np.zeros(ly.N_AUX)
    dy = np.zeros(ny)
    dy0 = np.zeros(ny)
    n0 = np.zeros(ny)
    nmid = np.zeros(ny)
    y_full = np.zeros(ny)
    y_half = np.zeros(ny)
    y_two = np.zeros(ny)
    co_h = np.zeros((6, nm + nf), dtype=np.complex128)
    co_hh = np.zeros((6, nm + nf), dtype=np.complex128)
    h_co = -1.0
    y = y0.copy()
    t = t0
    vin = np.zeros((2, int(par[ly.P_NC])))
    kin = np.zeros((4, int(par[ly.P_NC])))  # the contact points at the last accepted state
    init_contact_memory(y, par, st, vin, kin)
    rhs(t, y, par, st, fl, gs, src, vin, dy0, aux)
    stats[ly.S_NRHS] += 1
    y_out[0] = y
    aux_out[0] = aux
    i_out = 1
    h_prop = fixed_step if fixed_step > 0 else min(h_max, 1e-6)
    in_seat = aux[ly.A_NSEAT] > 0
    in_ret = aux[ly.A_NRET] > 0
    while t < t1 - 1e-15 * abs(t1) and i_out < n_out:
        h = min(h_prop, t_out[i_out] - t)  # end on the next output time
        to_sample = h >= t_out[i_out] - t - 1e-15 * abs(t1)
        if h != h_co:
            etd_coefficients(lam[:nm], h, co_h[:, :nm], 0)
            etd_coefficients(lam[:nm], 0.5 * h, co_hh[:, :nm], 0)
            h_co = h
        # the films' relaxation at this step's start: all three sub-steps of the
        # doubling use it, so that their difference estimates the scheme's error alone
        film_relaxation_rates(y, par, st, lam_f)
        for k in range(nf):
            lam[nm + k] = lam_f[k]
        etd_coefficients(lam, h, co_h, nm)
        etd_coefficients(lam, 0.5 * h, co_hh, nm)
        nonlinear_part(y, dy0, par, st, lam, n0)
        nrhs = etd4_step(t, y, dy, n0, h, co_h, par, st, fl, gs, src, vin, lam, wd,
                         y_full, aux)
        nrhs += etd4_step(t, y, dy, n0, 0.5 * h, co_hh, par, st, fl, gs, src, vin, lam,
                          wd, y_half, aux)
        rhs(t + 0.5 * h, y_half, par, st, fl, gs, src, vin, dy, aux)
        nonlinear_part(y_half, dy, par, st, lam, nmid)
        nrhs += 1 + etd4_step(t + 0.5 * h, y_half, dy, nmid, 0.5 * h, co_hh, par, st, fl,
                              gs, src, vin, lam, wd, y_two, aux)
        stats[ly.S_NRHS] += nrhs
        err = 0.0
        errlift = 0.0
        for m in range(ny):
            e = (y_two[m] - y_full[m]) / 15.0
            sc = atol[m] + rtol * max(abs(y[m]), abs(y_two[m]))
            err += (e / sc) ** 2
            if m < nr:
                errlift += phi_b[m] * e
        err = math.sqrt(err / n_core)
        if fixed_step > 0 or err <= 1.0:
            rhs(t + h, y_two, par, st, fl, gs, src, vin, dy, aux)
            stats[ly.S_NRHS] += 1
            if update_contact_memory(kin, dy0, y_two, h, par, st, vin):
                rhs(t + h, y_two, par, st, fl, gs, src, vin, dy, aux)
                stats[ly.S_NRHS] += 1
            t = t_out[i_out] if to_sample else t + h
            for m in range(ny):
                y[m] = y_two[m]
                dy0[m] = dy[m]
            stats[ly.S_ERRLIFT] += abs(errlift)
            in_seat, in_ret = _record_step(aux, stats, h, in_seat, in_ret)
            seat_max[i_out] = max(seat_max[i_out], aux[ly.A_NSEAT])
            ret_max[i_out] = max(ret_max[i_out], aux[ly.A_NRET])
            if to_sample:
                y_out[i_out] = y
                aux_out[i_out] = aux
                i_out += 1
            if fixed_step <= 0:
                fac = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** -0.2))
                # a step shortened to land on a sample does not shrink the next one
                h_prop = min(max(h * fac, h_prop if to_sample else 0.0), h_max)
        else:
            stats[ly.S_NREJ] += 1
            h_prop = h * max(0.2, 0.9 * err ** -0.2)
            if h_prop < H_FLOOR_S:
                stats[ly.S_FAIL] = 1
                stats[ly.S_HFAIL] = h_prop
                break
    stats[ly.S_TEND] = t
    for i in range(n_out):
        aux_out[i, ly.A_NSEAT_MAX] = max(seat_max[i], aux_out[i, ly.A_NSEAT])
        aux_out[i, ly.A_NRET_MAX] = max(ret_max[i], aux_out[i, ly.A_NRET])
    return t_out, y_out, aux_out, stats
