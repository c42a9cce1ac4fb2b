"""The test rig's line and chamber inside the compiled kernel: gas states and their rates.

Split from :mod:`rom.transient.kernel` so that each file holds one idea; the
formulas themselves are :mod:`rom.sources.rig` (shared with the 1D model) and
:mod:`rom.flow.volume_gas`. State slots after the structure's (``ib``): ``m_line,
m_chamber, m_out, U_line, U_chamber`` (``ly.Y_*``, :mod:`rom.transient.layout`).
"""

from __future__ import annotations

from rom.flow.flux import density_from_pressure, flux_signed
from rom.flow.volume_gas import volume_state
from rom.jit import kernel_njit
from rom.sources.rig import energy_rates, flux_scale, solenoid_opening
from rom.transient import layout as ly

solenoid_opening_jit = kernel_njit(solenoid_opening)
energy_rates_jit = kernel_njit(energy_rates)
flux_scale_jit = kernel_njit(flux_scale)


@kernel_njit
def chamber_flux_scale(y, ib, par, gs, p0):
    """:func:`rom.sources.rig.flux_scale` of the chamber's gas (the reed valve's upstream)."""
    return flux_scale_jit(y[ib + ly.Y_MCH] / par[ly.P_VCH],
                          density_from_pressure(gs[4], gs[5], p0))


@kernel_njit
def rig_states(y, ib, par, gs):
    """``p_line, T_line, p0, T_chamber, outside`` from the rig's masses and energies.

    ``outside`` > 0: a state beyond the equation-of-state table, or a volume without
    gas (the run fails).
    """
    vg_lr, vg_t, vg_u, vg_lp = gs[6], gs[7], gs[8], gs[9]
    m_l, m_c = y[ib + ly.Y_MLINE], y[ib + ly.Y_MCH]
    if not (m_l > 0.0 and m_c > 0.0):  # an emptied volume (or NaN): no gas state
        return 0.0, 0.0, 0.0, 0.0, 1.0
    p_line, t_line, out_l = volume_state(vg_lr, vg_t, vg_u, vg_lp, m_l / par[ly.P_VLINE],
                                         y[ib + ly.Y_ULINE] / m_l)
    p0, t_ch, out_c = volume_state(vg_lr, vg_t, vg_u, vg_lp, m_c / par[ly.P_VCH],
                                   y[ib + ly.Y_UCH] / m_c)
    return p_line, t_line, p0, t_ch, out_l + out_c


@kernel_njit
def rig_rates(t, y, ib, par, gs, p_line, t_line, p0, t_ch, mdot, dy):
    """Write the rates of ``m_line, m_chamber, U_line, U_chamber`` into ``dy``.

    The decompression valve and the solenoid are orifices (real-gas nozzle flux at
    the reference temperature, scaled to the upstream side's density,
    :func:`rom.sources.rig.flux_scale`); the walls are at the reference
    temperature (``gas.temperature_k``).
    """
    log_p, pr_grid, g_noz, rho_grid, p_of_rho = gs[0], gs[1], gs[2], gs[4], gs[5]
    t_ref = par[ly.P_TREF]
    p_test = par[ly.P_PTEST]
    m_l, m_c = y[ib + ly.Y_MLINE], y[ib + ly.Y_MCH]
    rho_line = m_l / par[ly.P_VLINE]
    rho_ch = m_c / par[ly.P_VCH]
    # the supply is at the reference temperature: its flux needs no scaling
    m_dec = par[ly.P_ADEC] * flux_signed(log_p, pr_grid, g_noz, p_test, p_line)
    if p_line > p_test:
        m_dec *= flux_scale_jit(rho_line, density_from_pressure(rho_grid, p_of_rho, p_line))
    m_sol = (par[ly.P_ASOL]
             * solenoid_opening_jit(t, par[ly.P_TOPEN], par[ly.P_TDUR], par[ly.P_TRAMP])
             * flux_signed(log_p, pr_grid, g_noz, p_line, p0))
    if p_line >= p0:
        m_sol *= flux_scale_jit(rho_line, density_from_pressure(rho_grid, p_of_rho, p_line))
    else:
        m_sol *= flux_scale_jit(rho_ch, density_from_pressure(rho_grid, p_of_rho, p0))
    h_line = (y[ib + ly.Y_ULINE] + p_line * par[ly.P_VLINE]) / m_l
    h_ch = (y[ib + ly.Y_UCH] + p0 * par[ly.P_VCH]) / m_c
    dml, dul, dmc, duc = energy_rates_jit(
        m_dec, m_sol, mdot, par[ly.P_HSUP], h_line, h_ch, par[ly.P_HAMB],
        par[ly.P_UALINE] * (t_ref - t_line), par[ly.P_UACH] * (t_ref - t_ch))
    dy[ib + ly.Y_MLINE] = dml
    dy[ib + ly.Y_MCH] = dmc
    dy[ib + ly.Y_ULINE] = dul
    dy[ib + ly.Y_UCH] = duc
