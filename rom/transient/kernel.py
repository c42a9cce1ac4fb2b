"""Compiled transient core: the loads on the modes (the nonlinear part of the right-hand side).

The state's time derivative splits into the linear modal oscillators (``qdot`` and
``-2 zeta omega qdot - omega^2 q`` for every reed and retainer mode) and the rest:
the modal forces of contact, squeeze film and gas, and the rates of the rig and the
film states. :func:`rhs` computes the rest only; the integrator
(:mod:`rom.transient.expint`) integrates the oscillators exactly, so its step is not
bound to the highest kept mode. Why numba: the loop runs ~1e4 steps of small dense
algebra, where interpreter overhead would dominate by two orders.

Everything here is a pure function of arrays; :mod:`rom.transient.assembly` packs
them, :mod:`rom.transient.layout` names their slots.
"""

from __future__ import annotations

import numpy as np

from rom.flow.bore_inertia import load_dp
from rom.flow.flux import flux_signed
from rom.jit import kernel_njit
from rom.sources.codes import SourceCode
from rom.structure.area import flow_area_m2
from rom.transient import layout as ly
from rom.transient.kernel_contact import contact_loads
from rom.transient.lookup import bilinear_weights, blend, grid_cell, table_excess
from rom.transient.rig_kernel import chamber_flux_scale, rig_rates, rig_states
from rom.transient.stop_codes import FAIL_DIVERGED

# The formulas shared with the Python side, compiled for the kernel's scalars: one
# definition each (rom.structure.area, rom.transient.lookup, the state's blocks in
# rom.transient.layout; the rig in rom.transient.rig_kernel; the contact laws in
# rom.transient.kernel_contact), so both sides compute the same.
flow_area_m2_jit = kernel_njit(flow_area_m2)
load_dp_jit = kernel_njit(load_dp)
grid_cell_jit = kernel_njit(grid_cell)
bilinear_weights_jit = kernel_njit(bilinear_weights)
blend_jit = kernel_njit(blend)
table_excess_jit = kernel_njit(table_excess)
rig_start_jit = kernel_njit(ly.rig_start)
film_start_jit = kernel_njit(ly.film_start)
state_size_jit = kernel_njit(ly.state_size)
energy_start_jit = kernel_njit(ly.energy_start)


@kernel_njit
def _interp1(x, xp, fp):
    n = xp.shape[0]
    if x <= xp[0]:
        return fp[0]
    if x >= xp[n - 1]:
        return fp[n - 1]
    i = np.searchsorted(xp, x) - 1
    w = (x - xp[i]) / (xp[i + 1] - xp[i])
    return fp[i] * (1.0 - w) + fp[i + 1] * w


@kernel_njit
def _mdot_lift_slope(lift, ix, wx, idp, wdp, lift_grid, c_tab, par):
    """d(c a_flow)/d lift [m] in the table cell: the valve's mass-flow slope per unit
    flux. ``c`` is bilinear in the cell (its slope constant there, 0 where the lift is
    outside the grid and the coefficient held); ``a_flow = pi d x`` up to the bore area."""
    d_bore, a_bore = par[ly.P_DBORE], par[ly.P_ABORE]
    a = flow_area_m2_jit(lift, d_bore, a_bore)
    c = blend_jit(c_tab, ix, idp, (1.0 - wx) * (1.0 - wdp), wx * (1.0 - wdp),
                  (1.0 - wx) * wdp, wx * wdp)
    dc = 0.0
    if lift_grid[0] < lift < lift_grid[lift_grid.shape[0] - 1]:
        dc = ((c_tab[ix + 1, idp] - c_tab[ix, idp]) * (1.0 - wdp)
              + (c_tab[ix + 1, idp + 1] - c_tab[ix, idp + 1]) * wdp) \
            / (lift_grid[ix + 1] - lift_grid[ix])
    da = np.pi * d_bore if 0.0 < lift and np.pi * d_bore * lift < a_bore else 0.0
    return a * dc + c * da


@kernel_njit
def rhs(t, y, par, st, fl, gs, src, vin, dy, aux):
    """Nonlinear part of the time derivative at (t, y), and the auxiliary outputs.

    State layout: ``[q (nr), qdot (nr), r (nt), rdot (nt), m_line, m_chamber, m_out,
    U_line, U_chamber, F_seat_film (nc), F_retainer_film (nc), energies (5)]`` (the rig's
    gas masses and internal energies, zero rates without a rig; the strips' film forces;
    the energy balance's quadratures, whose rates are the powers; slots in
    :mod:`rom.transient.layout`); ``vin`` is the contact memory
    (:mod:`rom.transient.kernel_contact`), read only.

    ``dy`` receives the derivative without the modes' linear part: 0 in the slots of
    ``q`` and ``r``, the modal forces (contact, squeeze film, gas; per unit modal mass)
    in those of ``qdot`` and ``rdot``, the full rates of the rig, film and energy states
    after them; ``aux`` gets the stored energies (``ly.A_EMODAL``, ``A_ECONT``,
    ``A_EFILM``). The full derivative is that plus ``(qdot, -2 zeta omega qdot - omega^2 q)``
    per mode (:func:`rom.transient.expint.full_rate`). Nothing is allocated here: the
    modal forces are summed in ``dy`` itself.
    """
    phi_b, phi_tip, psi_b = st[5], st[6], st[8]
    lift_grid, dp_grid, gm, cd_tab, alpha_tab, force_tab = fl[0], fl[1], fl[2], fl[3], fl[4], fl[5]
    log_p, pr_grid, g_noz, g_pub = gs[0], gs[1], gs[2], gs[3]
    t_src, p_src = src[0], src[1]
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    p1 = par[ly.P_P1]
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
        lift += phi_b[j] * y[j]
    ret_b = 0.0
    for j in range(nt):
        ret_b += psi_b[j] * y[2 * nr + j]
    # the modal forces are summed in place, in the rate slots of dy (views, no copy)
    for j in range(2 * nr + 2 * nt):
        dy[j] = 0.0
    fq = dy[nr:2 * nr]
    fr = dy[2 * nr + nt:2 * nr + 2 * nt]
    f_seat_tot, f_ret_tot, pen_seat, pen_ret, n_seat, n_ret, e_cont, e_film = contact_loads(
        y, par, st, vin, fq, fr, dy)

    # --- quasi-steady fluid load and mass flow from the tables ------------
    adp = abs(dp)
    ix, wx = grid_cell_jit(lift, lift_grid)
    idp, wdp = grid_cell_jit(adp, dp_grid)
    # Outside the grid the coefficients are held at the edge: record by how much
    # (rom.transient.lookup.table_excess says what counts).
    lift_below, lift_above, dp_above = table_excess_jit(lift, adp, lift_grid, dp_grid)
    mform = par[ly.P_MFORM]
    c_tab = cd_tab if mform == 0.0 else alpha_tab
    g_tab = g_noz if mform == 0.0 else g_pub
    a_flow = flow_area_m2_jit(lift, par[ly.P_DBORE], par[ly.P_ABORE])
    # the chamber's gas leaves in its own state; ambient gas (at the reference
    # temperature) comes back on backflow
    ts = chamber_flux_scale(y, ib, par, gs, p0) if (dp > 0.0 and kind == SourceCode.RIG) \
        else 1.0
    dp_load = dp
    p_up = p0  # the valve's upstream pressure: the chamber's, or the bore exit's
    if par[ly.P_LINERT] > 0.0 and kind == SourceCode.RIG and dp != 0.0:
        # the bore's gas column (rom.flow.bore_inertia): the reed and the valve see the
        # chamber's pressure minus the column's inertial pressure
        lift_rate = 0.0
        for j in range(nr):
            lift_rate += phi_b[j] * y[nr + j]
        slope = _mdot_lift_slope(lift, ix, wx, idp, wdp, lift_grid, c_tab, par) \
            * flux_signed(log_p, pr_grid, g_tab, p0, p1) * ts
        dp_load = load_dp_jit(dp, par[ly.P_LINERT], slope, lift_rate)
        p_up = p1 + dp_load
        idp, wdp = grid_cell_jit(abs(dp_load), dp_grid)
    w00, w10, w01, w11 = bilinear_weights_jit(wx, wdp)
    p_gas = 0.0  # the gas's power on the reed, its modal loads times the modal rates
    for j in range(nr):
        f_gas = dp_load * blend_jit(gm[:, :, j], ix, idp, w00, w10, w01, w11)
        fq[j] += f_gas
        p_gas += f_gas * y[nr + j]
    f_fluid = dp_load * blend_jit(force_tab, ix, idp, w00, w10, w01, w11)
    mdot = 0.0
    if a_flow > 0.0 and dp_load != 0.0:
        c = blend_jit(c_tab, ix, idp, w00, w10, w01, w11)
        mdot = c * a_flow * flux_signed(log_p, pr_grid, g_tab, p_up, p1) * ts

    # --- equations of motion ----------------------------------------------
    # --- the rates of the rig (the modal forces are in dy already) ------------
    if kind == SourceCode.RIG:
        rig_rates(t, y, ib, par, gs, p_line, t_line, p0, t_ch, mdot, dy)
    else:
        for m in (ly.Y_MLINE, ly.Y_MCH, ly.Y_ULINE, ly.Y_UCH):
            dy[ib + m] = 0.0
    dy[ib + ly.Y_MOUT] = mdot

    # --- the energy balance: powers into the quadratures, stored energies out --
    # mass-normalised modes: E = (qdot^2 + omega^2 q^2) / 2, damping 2 zeta omega qdot^2
    omega_r, zeta_r, omega_t, zeta_t = st[0], st[1], st[2], st[3]
    e_modal = 0.0
    p_damp = 0.0
    if par[ly.P_NOENERGY] == 0.0:
        for j in range(nr):
            v = y[nr + j]
            e_modal += 0.5 * (v * v + (omega_r[j] * y[j]) ** 2)
            p_damp += 2.0 * zeta_r[j] * omega_r[j] * v * v
        for j in range(nt):
            v = y[2 * nr + nt + j]
            e_modal += 0.5 * (v * v + (omega_t[j] * y[2 * nr + j]) ** 2)
            p_damp += 2.0 * zeta_t[j] * omega_t[j] * v * v
    ie = energy_start_jit(nr, nt, int(par[ly.P_NC]))
    dy[ie + ly.E_GAS] = p_gas
    dy[ie + ly.E_DAMP] = p_damp
    aux[ly.A_EMODAL] = e_modal
    aux[ly.A_ECONT] = e_cont
    aux[ly.A_EFILM] = e_film

    tip = 0.0
    for j in range(nr):
        tip += phi_tip[j] * y[j]
    aux[ly.A_LIFT] = lift
    aux[ly.A_TIP] = tip
    aux[ly.A_RETB] = ret_b
    aux[ly.A_P0] = p0
    aux[ly.A_DP] = dp
    aux[ly.A_DPLOAD] = dp_load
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


@kernel_njit
def count_extrapolation(aux, stats):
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


@kernel_njit
def structure_fits(st, nr, nt, nc):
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


@kernel_njit
def accepted_checks(aux, stats, lift_bound_m):
    """The counters of an accepted step from the outputs ``aux`` at its end point; True
    when its lift is beyond the bound (a diverged run: ``S_FAIL`` set)."""
    if not abs(aux[ly.A_LIFT]) <= lift_bound_m:  # NaN fails the test too
        stats[ly.S_FAIL] = FAIL_DIVERGED
        stats[ly.S_HFAIL] = aux[ly.A_LIFT]
        return True
    if aux[ly.A_PENSEAT] > stats[ly.S_MAXPEN_SEAT]:
        stats[ly.S_MAXPEN_SEAT] = aux[ly.A_PENSEAT]
    if aux[ly.A_PENRET] > stats[ly.S_MAXPEN_RET]:
        stats[ly.S_MAXPEN_RET] = aux[ly.A_PENRET]
    count_extrapolation(aux, stats)
    if aux[ly.A_RIGOUT] > stats[ly.S_RIGOUT]:
        stats[ly.S_RIGOUT] = aux[ly.A_RIGOUT]
    return False
