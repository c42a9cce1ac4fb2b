"""Compiled transient core: right-hand side and an adaptive Dormand-Prince 5(4) integrator.

Why this integrator: after modal truncation the stiffest parts are the contact
penalty (tens of kHz while in contact) and the highest kept mode; an explicit
embedded RK pair with error control takes large steps in flight and small ones
through impacts, never factorises a Jacobian, and its embedded estimate is the
error the integrator reports. Why numba: the loop runs ~1e4-1e5 steps of small
dense algebra, where interpreter overhead would dominate by two orders.

Everything here is a pure function of arrays; :mod:`rom.transient.assembly` packs
them, :mod:`rom.transient.layout` names their slots.
"""

from __future__ import annotations

import numpy as np

from rom.flow.flux import flux_signed
from rom.jit import njit
from rom.sources.codes import SourceCode
from rom.structure.area import flow_area_m2
from rom.transient import layout as ly
from rom.transient.kernel_contact import contact_loads, init_contact_memory, update_contact_memory
from rom.transient.lookup import bilinear_weights, blend, grid_cell, table_excess
from rom.transient.rig_kernel import chamber_flux_scale, rig_rates, rig_states

# The formulas shared with the Python side, compiled for the kernel's scalars: one
# definition each (rom.structure.area, rom.transient.lookup, the state's blocks in
# rom.transient.layout; the rig in rom.transient.rig_kernel; the contact laws in
# rom.transient.kernel_contact), so both sides compute the same.
flow_area_m2_jit = njit(cache=True)(flow_area_m2)
grid_cell_jit = njit(cache=True)(grid_cell)
bilinear_weights_jit = njit(cache=True)(bilinear_weights)
blend_jit = njit(cache=True)(blend)
table_excess_jit = njit(cache=True)(table_excess)
rig_start_jit = njit(cache=True)(ly.rig_start)
film_start_jit = njit(cache=True)(ly.film_start)
state_size_jit = njit(cache=True)(ly.state_size)


@njit(cache=True)
def _interp1(x, xp, fp):
    n = xp.shape[0]
    if x <= xp[0]:
        return fp[0]
    if x >= xp[n - 1]:
        return fp[n - 1]
    i = np.searchsorted(xp, x) - 1
    w = (x - xp[i]) / (xp[i + 1] - xp[i])
    return fp[i] * (1.0 - w) + fp[i + 1] * w


@njit(cache=True)
def rhs(t, y, par, st, fl, gs, src, vin, dy, aux):
    """Time derivative of the state and the auxiliary outputs at (t, y).

    State layout: ``[q (nr), qdot (nr), r (nt), rdot (nt), m_line, m_chamber, m_out,
    U_line, U_chamber, F_seat_film (nc), F_retainer_film (nc)]`` (the rig's gas masses
    and internal energies, zero rates without a rig; the strips' film forces; slots in
    :mod:`rom.transient.layout`); ``vin`` is the contact memory
    (:mod:`rom.transient.kernel_contact`), read only.
    """
    omega_r, zeta_r, omega_t, zeta_t, phi_b, phi_tip, psi_b = (
        st[0], st[1], st[2], st[3], st[5], st[6], st[8])
    lift_grid, dp_grid, gm, cd_tab, alpha_tab, force_tab = fl[0], fl[1], fl[2], fl[3], fl[4], fl[5]
    log_p, pr_grid, g_noz, g_pub = gs[0], gs[1], gs[2], gs[3]
    t_src, p_src = src[0], src[1]
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    p1 = par[ly.P_P1]
    q = y[0:nr]
    qd = y[nr:2 * nr]
    r = y[2 * nr:2 * nr + nt]
    rd = y[2 * nr + nt:2 * nr + 2 * nt]
    ib = rig_start_jit(nr, nt)

    # --- pressure source -------------------------------------------------
    kind = int(par[ly.P_SRC])
    p_line = 0.0
    t_ref = par[ly.P_TREF]
    t_line = t_ref
    t_ch = t_ref
    rig_out = 0.0
    if kind == SourceCode.RIG:
        p_line, t_line, p0, t_ch, rig_out = rig_states(y, ib, par, gs)
    elif kind == SourceCode.TABLE:
        p0 = _interp1(t, t_src, p_src)
    else:
        p0 = p1
    dp = p0 - p1

    # --- kinematics, contact and squeeze film at the contact points -------
    lift = 0.0
    for j in range(nr):
        lift += phi_b[j] * q[j]
    ret_b = 0.0
    for j in range(nt):
        ret_b += psi_b[j] * r[j]
    fq = np.zeros(nr)
    fr = np.zeros(nt)
    f_seat_tot, f_ret_tot, pen_seat, pen_ret, n_seat, n_ret = contact_loads(
        y, par, st, vin, fq, fr, dy)

    # --- quasi-steady fluid load and mass flow from the tables ------------
    adp = abs(dp)
    ix, wx = grid_cell_jit(lift, lift_grid)
    idp, wdp = grid_cell_jit(adp, dp_grid)
    # Outside the grid the coefficients are held at the edge: record by how much
    # (rom.transient.lookup.table_excess says what counts).
    lift_below, lift_above, dp_above = table_excess_jit(lift, adp, lift_grid, dp_grid)
    w00, w10, w01, w11 = bilinear_weights_jit(wx, wdp)
    for j in range(nr):
        fq[j] += dp * blend_jit(gm[:, :, j], ix, idp, w00, w10, w01, w11)
    f_fluid = dp * blend_jit(force_tab, ix, idp, w00, w10, w01, w11)
    a_flow = flow_area_m2_jit(lift, par[ly.P_DBORE], par[ly.P_ABORE])
    mdot = 0.0
    if a_flow > 0.0 and dp != 0.0:
        # the chamber's gas leaves in its own state; ambient gas (at the reference
        # temperature) comes back on backflow
        ts = chamber_flux_scale(y, ib, par, gs, p0) if (dp > 0.0 and kind == SourceCode.RIG) \
            else 1.0
        if par[ly.P_MFORM] == 0.0:
            c = blend_jit(cd_tab, ix, idp, w00, w10, w01, w11)
            mdot = c * a_flow * flux_signed(log_p, pr_grid, g_noz, p0, p1) * ts
        else:
            c = blend_jit(alpha_tab, ix, idp, w00, w10, w01, w11)
            mdot = c * a_flow * flux_signed(log_p, pr_grid, g_pub, p0, p1) * ts

    # --- equations of motion ----------------------------------------------
    for j in range(nr):
        dy[j] = qd[j]
        dy[nr + j] = fq[j] - 2.0 * zeta_r[j] * omega_r[j] * qd[j] - omega_r[j] ** 2 * q[j]
    for j in range(nt):
        dy[2 * nr + j] = rd[j]
        dy[2 * nr + nt + j] = (fr[j] - 2.0 * zeta_t[j] * omega_t[j] * rd[j]
                               - omega_t[j] ** 2 * r[j])
    if kind == SourceCode.RIG:
        rig_rates(t, y, ib, par, gs, p_line, t_line, p0, t_ch, mdot, dy)
    else:
        for m in (ly.Y_MLINE, ly.Y_MCH, ly.Y_ULINE, ly.Y_UCH):
            dy[ib + m] = 0.0
    dy[ib + ly.Y_MOUT] = mdot

    tip = 0.0
    for j in range(nr):
        tip += phi_tip[j] * q[j]
    aux[ly.A_LIFT] = lift
    aux[ly.A_TIP] = tip
    aux[ly.A_RETB] = ret_b
    aux[ly.A_P0] = p0
    aux[ly.A_DP] = dp
    aux[ly.A_MDOT] = mdot
    aux[ly.A_FSEAT] = f_seat_tot
    aux[ly.A_FRET] = f_ret_tot
    aux[ly.A_PENSEAT] = pen_seat
    aux[ly.A_PENRET] = pen_ret
    aux[ly.A_NRET] = n_ret
    aux[ly.A_PLINE] = p_line
    aux[ly.A_FFLUID] = f_fluid
    aux[ly.A_NSEAT] = n_seat
    aux[ly.A_LIFT_BELOW] = lift_below
    aux[ly.A_LIFT_ABOVE] = lift_above
    aux[ly.A_DP_ABOVE] = dp_above
    aux[ly.A_TLINE] = t_line
    aux[ly.A_TCH] = t_ch
    aux[ly.A_RIGOUT] = rig_out


@njit(cache=True)
def _count_extrapolation(aux, stats):
    """Add an accepted step's table extrapolation (``aux`` at its end) to ``stats``."""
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


@njit(cache=True)
def _structure_fits(st, nr, nt, nc):
    """Whether every structure array of ``st`` has nr reed modes, nt retainer modes and
    nc contact points (the assembly's tuple, :func:`rom.transient.assembly.assemble`)."""
    if st[0].shape[0] != nr or st[1].shape[0] != nr or st[5].shape[0] != nr:
        return False
    if st[6].shape[0] != nr or st[2].shape[0] != nt or st[3].shape[0] != nt:
        return False
    if st[8].shape[0] != nt:
        return False
    if st[4].shape[0] != nc or st[4].shape[1] != nr:
        return False
    if st[7].shape[0] != nc or st[7].shape[1] != nt:
        return False
    # one per contact point: k_seat, k_ret, gap0, c_seat, c_ret, a_seat, a_ret and the
    # film areas (a tuple of mixed ranks is indexed by constants only)
    return (st[9].shape[0] == nc and st[10].shape[0] == nc and st[11].shape[0] == nc
            and st[12].shape[0] == nc and st[13].shape[0] == nc and st[14].shape[0] == nc
            and st[15].shape[0] == nc and st[16].shape[0] == nc and st[17].shape[0] == nc)


# Dormand-Prince 5(4) tableau.
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_A = np.array([
    [0, 0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0],
    [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
])
_B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0])
_E = np.array([71 / 57600, 0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])
#: the tableau for the other integrator built on it (rom.transient.kernel_exponential)
DP_C, DP_A, DP_B, DP_E = _C, _A, _B, _E

H_FLOOR_S = 1e-14
"""A rejected step shrinking below this gives up the run (``S_FAIL``)."""


@njit(cache=True)
def integrate(y0, t0, t1, dt_out, rtol, atol, h_max, fixed_step,
              par, st, fl, gs, src):
    """Integrate from t0 to t1 and sample every ``dt_out``.

    ``fixed_step > 0`` disables error control (used by the convergence-order
    test); otherwise steps adapt so that the embedded error, weighted by
    ``atol + rtol*|y|``, has a root sum of squares below ``sqrt(n_core)``, n_core the
    number of states before the film forces (the RMS over those when the films err
    nothing).

    Returns
    -------
    t_out, y_out, aux_out, stats
        Samples, and the counters in the ``S_*`` slots. ``ly.S_ERRLIFT`` is the
        sum over steps of the embedded local-error estimate of the bore-axis
        lift: an estimate of the global error in lift (m). ``ly.S_TEND`` is the
        time reached; when the step size fell below :data:`H_FLOOR_S`,
        ``ly.S_FAIL`` is 1, ``ly.S_HFAIL`` that step, and the samples after
        ``S_TEND`` are zeros (not a solution).
    """
    ny = y0.shape[0]
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    nc = int(par[ly.P_NC])
    # numba does not check bounds: a state or a structure array of another layout
    # would be read or written past its end
    if ny != state_size_jit(nr, nt, nc) or atol.shape[0] != ny:
        raise ValueError("integrate: y0 and atol must have 2 nr + 2 nt + 5 + 2 nc entries "
                         "(modes, their rates, m_line, m_chamber, m_out, U_line, U_chamber, "
                         "the seat and retainer film forces; rom.transient.layout)")
    if not _structure_fits(st, nr, nt, nc):
        raise ValueError("integrate: the structure arrays do not have nr reed modes, nt "
                         "retainer modes and nc contact points (par's P_NR, P_NT, P_NC)")
    # The error is the RMS over the mechanical and rig states; the film forces after
    # them add their weighted errors without diluting the others' (the norm the
    # tolerances had before the films were states).
    n_core = film_start_jit(nr, nt)
    phi_b = st[5]
    n_out = int(np.floor((t1 - t0) / dt_out + 1e-9)) + 1
    t_out = t0 + dt_out * np.arange(n_out)
    y_out = np.zeros((n_out, ny))
    aux_out = np.zeros((n_out, ly.N_AUX))
    seat_max = np.zeros(n_out)  # contact points since the previous sample
    ret_max = np.zeros(n_out)
    stats = np.zeros(ly.N_STATS)
    stats[ly.S_HMIN] = 1e300
    k = np.zeros((7, ny))
    aux = np.zeros(ly.N_AUX)
    aux_s = np.zeros(ly.N_AUX)
    dtmp = np.zeros(ny)
    ytmp = np.zeros(ny)
    y = y0.copy()
    k_prev = np.zeros(ny)
    t = t0
    vin = np.zeros((2, int(par[ly.P_NC])))
    kin = np.zeros((4, int(par[ly.P_NC])))  # the contact points at the last accepted state
    init_contact_memory(y, par, st, vin, kin)
    rhs(t, y, par, st, fl, gs, src, vin, k[0], aux)
    stats[ly.S_NRHS] += 1
    y_out[0] = y
    aux_out[0] = aux
    i_out = 1
    h = fixed_step if fixed_step > 0 else min(h_max, 1e-6)
    in_seat = aux[ly.A_NSEAT] > 0
    in_ret = aux[ly.A_NRET] > 0
    ynew = np.zeros(ny)
    while t < t1 - 1e-15 * abs(t1) and i_out < n_out + 1:
        if t + h > t1:
            h = t1 - t
        for s in range(1, 7):
            for m in range(ny):
                acc = 0.0
                for jj in range(s):
                    acc += _A[s, jj] * k[jj, m]
                ytmp[m] = y[m] + h * acc
            rhs(t + _C[s] * h, ytmp, par, st, fl, gs, src, vin, k[s], aux)
        stats[ly.S_NRHS] += 6
        for m in range(ny):
            ynew[m] = ytmp[m]  # stage 7 point is the 5th-order solution (FSAL)
        err = 0.0
        errlift = 0.0
        for m in range(ny):
            e = 0.0
            for s in range(7):
                e += _E[s] * k[s, m]
            e *= h
            sc = atol[m] + rtol * max(abs(y[m]), abs(ynew[m]))
            err += (e / sc) ** 2
            if m < nr:
                errlift += phi_b[m] * e
        err = np.sqrt(err / n_core)
        if fixed_step > 0 or err <= 1.0:
            # Hermite sampling of every output time inside the accepted step; its
            # outputs with the contact memory the step used (one RHS evaluation each).
            while i_out < n_out and t_out[i_out] <= t + h + 1e-15:
                th = (t_out[i_out] - t) / h
                h00 = 2 * th**3 - 3 * th**2 + 1
                h10 = th**3 - 2 * th**2 + th
                h01 = -2 * th**3 + 3 * th**2
                h11 = th**3 - th**2
                for m in range(ny):
                    y_out[i_out, m] = (h00 * y[m] + h10 * h * k[0, m] + h01 * ynew[m]
                                       + h11 * h * k[6, m])
                rhs(t_out[i_out], y_out[i_out], par, st, fl, gs, src, vin, dtmp, aux_s)
                aux_out[i_out] = aux_s
                stats[ly.S_NRHS] += 1
                i_out += 1
            t += h
            for m in range(ny):
                k_prev[m] = k[0, m]
                y[m] = ynew[m]
                k[0, m] = k[6, m]
            # The contact memory moves only here, at an accepted step; where a
            # contact began within the step the RHS at its end changes with it.
            if update_contact_memory(kin, k_prev, y, h, par, st, vin):
                rhs(t, y, par, st, fl, gs, src, vin, k[0], aux)
                stats[ly.S_NRHS] += 1
            stats[ly.S_NACC] += 1
            stats[ly.S_ERRLIFT] += abs(errlift)
            if h < stats[ly.S_HMIN]:
                stats[ly.S_HMIN] = h
            # aux now holds the outputs at the accepted end point (last stage).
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
            in_seat = now_seat
            in_ret = now_ret
            if i_out < n_out:  # the step ends before sample i_out: count it there
                seat_max[i_out] = max(seat_max[i_out], aux[ly.A_NSEAT])
                ret_max[i_out] = max(ret_max[i_out], aux[ly.A_NRET])
            _count_extrapolation(aux, stats)
            if aux[ly.A_RIGOUT] > stats[ly.S_RIGOUT]:
                stats[ly.S_RIGOUT] = aux[ly.A_RIGOUT]
            if fixed_step <= 0:
                fac = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** -0.2))
                h = min(h * fac, h_max)
        else:
            stats[ly.S_NREJ] += 1
            h = h * max(0.2, 0.9 * err ** -0.2)
            if h < H_FLOOR_S:
                stats[ly.S_FAIL] = 1
                stats[ly.S_HFAIL] = h
                break
    stats[ly.S_TEND] = t
    for i in range(n_out):
        aux_out[i, ly.A_NSEAT_MAX] = max(seat_max[i], aux_out[i, ly.A_NSEAT])
        aux_out[i, ly.A_NRET_MAX] = max(ret_max[i], aux_out[i, ly.A_NRET])
    return t_out, y_out, aux_out, stats
