"""Mass and energy conservation of the test rig's gas volumes, and its thermodynamics.

Independent statements:

* continuity of line + chamber (open systems):
  ``m_line + m_chamber - (m_line + m_chamber)(0) = int mdot_supply dt - int mdot_reed dt``;
* the first law (adiabatic, no work): ``U_line + U_chamber - (...)(0) = int mdot_supply
  h_supply dt - int mdot_reed h_chamber dt``: the solenoid's flow carries the line's
  enthalpy from one volume into the other and cancels;
* the gas left in a volume that only empties expands isentropically (a uniform-state
  open system with outflow only: ``d(m u) = h dm`` gives ``du = (p / rho^2) drho``, so
  ``s`` stays at its initial value), checked against CoolProp's isentrope;
* the equation-of-state table converges to CoolProp at second order in its spacing;
* the flux scaling to the upstream density (:func:`rom.sources.rig.flux_scale`) is
  within its documented 2.5 % of CoolProp's isentropic nozzle at the rig's states.

The Result does not hold the masses and energies, so the tests run the kernel
directly (``expint.integrate`` on the assembled scene).
"""

from __future__ import annotations

import math

import CoolProp
import numpy as np
import pytest
import scipy.integrate

from rom import load_scene
from rom.flow.fluid import make_state
from rom.flow.flux import flux_signed
from rom.flow.gas_tables import build_gas_tables
from rom.flow.nozzle_rows import nozzle_flux_row
from rom.flow.volume_gas import build_volume_gas, volume_state
from rom.sources.rig import flux_scale
from rom.transient import expint as kn
from rom.transient import layout as ly
from rom.transient.assembly import assemble

DURATION = 0.03  # s: the opening, line emptying into the chamber, chamber into the reed


def _integrate(sc):
    asm = assemble(sc)
    r = sc.run
    t, y, aux, stats = kn.integrate(asm.y0, 0.0, r.duration_s, r.output_interval_s, r.rtol,
                                    asm.atol, r.max_step_s, 0.0, asm.par, asm.st, asm.fl,
                                    asm.gs, asm.src)
    assert not stats[ly.S_FAIL]
    assert stats[ly.S_RIGOUT] == 0.0
    return asm, t, y, aux


@pytest.fixture(scope="module")
def rig_run():
    sc = load_scene(None, {"run.duration_s": DURATION})
    return (sc, *_integrate(sc))


def _supply(asm, p_line: np.ndarray) -> np.ndarray:
    log_p, pr, g_noz = asm.gs[0], asm.gs[1], asm.gs[2]
    p_test = asm.par[ly.P_PTEST]
    return np.array([asm.par[ly.P_ADEC] * flux_signed(log_p, pr, g_noz, p_test, float(p))
                     for p in p_line])


def _quadrature_tolerance(t, rate, throughput):
    """Quadrature error of the integral of ``rate`` on the samples.

    A Runge-Kutta step advances the sum of the states by ``h sum_i b_i rate(stage_i)``
    exactly (linear invariants are kept to round-off), so the discrete balance differs
    from the trapezoid integral on the output samples only by the quadratures (and the
    cubic dense output, of the same order). The trapezoid error is estimated by
    Richardson, (T_h - T_2h) / 3; 4 |T_h - T_2h| is a 12x margin on it.
    """
    s1 = scipy.integrate.cumulative_trapezoid(rate, t, initial=0.0)[::2]
    s2 = scipy.integrate.cumulative_trapezoid(rate[::2], t[::2], initial=0.0)
    return 4.0 * np.abs(s1 - s2).max() + 1e3 * np.finfo(float).eps * throughput


def test_line_plus_chamber_mass_balance(rig_run) -> None:
    sc, asm, t, y, aux = rig_run
    ib = ly.rig_start(asm.structure.n_reed_modes, asm.structure.n_retainer_modes)
    m_line, m_ch, m_out = y[:, ib + ly.Y_MLINE], y[:, ib + ly.Y_MCH], y[:, ib + ly.Y_MOUT]
    mdec = _supply(asm, aux[:, ly.A_PLINE])
    supplied = scipy.integrate.cumulative_trapezoid(mdec, t, initial=0.0)
    residual = (m_line - m_line[0]) + (m_ch - m_ch[0]) - (supplied - m_out)
    throughput = float(m_ch.max() - m_ch[0] + m_out[-1])
    assert m_out[-1] > 1e-4 and m_line[-1] < m_line[0] - 1e-4  # the surge moved gas
    assert np.abs(residual).max() <= _quadrature_tolerance(t, mdec, throughput)
    assert np.abs(residual).max() <= sc.run.rtol * throughput
    # the reed outflow state is the integral of the sampled reed mass flow
    m_int = scipy.integrate.cumulative_trapezoid(aux[:, ly.A_MDOT], t, initial=0.0)
    assert np.abs(m_out - m_int).max() <= _quadrature_tolerance(t, aux[:, ly.A_MDOT],
                                                                 throughput)


def test_line_plus_chamber_energy_balance(rig_run) -> None:
    """First law of the two volumes: only the supply's and the reed's enthalpy flows count."""
    sc, asm, t, y, aux = rig_run
    ib = ly.rig_start(asm.structure.n_reed_modes, asm.structure.n_retainer_modes)
    m_ch, u_line, u_ch = y[:, ib + ly.Y_MCH], y[:, ib + ly.Y_ULINE], y[:, ib + ly.Y_UCH]
    h_ch = (u_ch + aux[:, ly.A_P0] * sc.source.chamber_volume_m3) / m_ch
    inflow = _supply(asm, aux[:, ly.A_PLINE]) * asm.par[ly.P_HSUP]
    # the chamber's gas leaves through the reed; ambient gas comes back on backflow
    # (here only round-off: the mass flow is > -1e-14 kg/s throughout)
    mdot = aux[:, ly.A_MDOT]
    outflow = mdot * np.where(mdot > 0.0, h_ch, asm.par[ly.P_HAMB])
    net = scipy.integrate.cumulative_trapezoid(inflow - outflow, t, initial=0.0)
    residual = (u_line - u_line[0]) + (u_ch - u_ch[0]) - net
    # the energy that moved: what left through the reed (CoolProp's u is ~2e5 J/kg here)
    throughput = float(np.abs(scipy.integrate.trapezoid(outflow, t)))
    assert throughput > 10.0  # J: the surge carried energy
    tol = (_quadrature_tolerance(t, inflow, throughput)
           + _quadrature_tolerance(t, outflow, throughput))
    assert np.abs(residual).max() <= tol, (np.abs(residual).max(), tol)
    # the chamber really was not isothermal: filling heats it, the cold line gas cools it
    assert np.ptp(aux[:, ly.A_TCH]) > 20.0


def test_emptying_line_follows_the_isentrope() -> None:
    """With (almost) no supply the line's gas expands isentropically: T_line(p_line) is
    CoolProp's isentrope from the test pressure at the gas temperature."""
    # a small line (8 cm^3) so that it empties far within the run
    sc = load_scene(None, {"run.duration_s": DURATION, "source.decompression_area_m2": 1e-15,
                           "source.line_volume_m3": 8e-6})
    asm, t, y, aux = _integrate(sc)
    p_line, t_line = aux[:, ly.A_PLINE], aux[:, ly.A_TLINE]
    assert p_line[-1] < 0.7 * p_line[0]  # it really expanded
    st = make_state(sc.gas.fluid)
    st.update(CoolProp.PT_INPUTS, float(p_line[0]), sc.gas.temperature_k)
    s0 = st.smass()
    vg = build_volume_gas(*_volume_gas_args(asm))
    worst = 0.0
    table_err = 0.0
    for p, tl in zip(p_line[::50], t_line[::50], strict=True):
        st.update(CoolProp.PSmass_INPUTS, float(p), s0)
        worst = max(worst, abs(tl - st.T()))
        # the table's own error at this state (independent: CoolProp's (rho, u) -> T)
        _, t_tab, _ = volume_state(*vg.arrays(), st.rhomass(), st.umass())
        table_err = max(table_err, abs(t_tab - st.T()))
    # tolerance: the equation-of-state table's error on this path plus the integrator's
    # relative accuracy (rtol) on a temperature of ~300 K, times 10 for the accumulated
    # error of the energy integral over the run's ~1e4 steps
    tol = table_err + 10.0 * sc.run.rtol * sc.gas.temperature_k
    assert worst <= tol, (worst, table_err, tol)


def _volume_gas_args(asm):
    lr, tg = asm.gs[6], asm.gs[7]
    return (asm.scene.gas.fluid, math.exp(lr[0]), math.exp(lr[-1]), float(tg[0]),
            float(tg[-1]), lr.size, tg.size)


def test_volume_table_converges_at_second_order() -> None:
    """Random single-phase states: the error falls ~4x per halved spacing."""
    st = make_state("Nitrogen")
    rng = np.random.default_rng(1)
    states = []
    while len(states) < 300:
        rho = math.exp(rng.uniform(math.log(0.5), math.log(150.0)))
        t = rng.uniform(150.0, 450.0)
        st.update(CoolProp.DmassT_INPUTS, rho, t)
        states.append((rho, t, st.umass(), st.p()))
    errs = []
    for n in (40, 80, 160):
        vg = build_volume_gas("Nitrogen", 0.3, 250.0, 70.0, 470.0, n, n + 1)
        e = [abs(volume_state(*vg.arrays(), r, u)[1] - t) for r, t, u, _ in states]
        errs.append(float(np.mean(e)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # second-order interpolation: order 2 (1.7 allows the pre-asymptotic coarse grid)
    assert orders.min() > 1.7, (errs, orders)


STATES = [(120e5, 293.15), (120e5, 250.0), (80e5, 200.0), (50e5, 150.0), (20e5, 150.0),
          (10e5, 150.0), (5e5, 160.0), (3e5, 200.0), (3e5, 400.0)]


@pytest.mark.parametrize(("p_pa", "t_k"), STATES)
def test_flux_scaling_within_documented_bound(p_pa: float, t_k: float) -> None:
    gas = build_gas_tables("Nitrogen", 293.15, 5e4, 2e7)
    st = make_state("Nitrogen")
    st.update(CoolProp.PT_INPUTS, p_pa, t_k)
    rho = st.rhomass()
    pr = np.linspace(0.0, 1.0, 201)
    exact, _ = nozzle_flux_row(st, p_pa, t_k, pr)
    for r in (0.1, 0.5, 0.9):
        scaled = float(gas.flux(p_pa, r * p_pa)) * flux_scale(rho, float(gas.density(p_pa)))
        assert scaled / np.interp(r, pr, exact) == pytest.approx(1.0, abs=0.025)
