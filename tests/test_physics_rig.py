"""Mass conservation of the test rig's gas volumes over a surge.

Independent statement (continuity of the two isothermal volumes):
    m_line(t) + m_chamber(t) - m_line(0) - m_chamber(0)
        = int_0^t mdot_supply dt - int_0^t mdot_reed dt,
with mdot_supply the flow through the decompression valve from the bottle (at
the constant test pressure) into the line. The solenoid flow line -> chamber is
internal and cancels.

What the Result holds: ``line_pressure_pa``, ``p0_pa`` (chamber pressure) and
``mass_kg`` (= int mdot_reed dt, a kernel state). It does *not* hold the line
and chamber masses (kernel states ``y[ib]``, ``y[ib+1]``), the supply
(decompression-valve) mass flow, or the solenoid mass flow. So the test runs the
kernel directly (``kernel.integrate`` on the assembled scene) for the masses, and
rebuilds the supply flow from the sampled line pressure with the same flux table
(``A_dec * flux(p_test, p_line)``); a second test does the same from the Result
alone, with the stored gas masses rebuilt through the equation of state.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate

from rom import load_scene, simulate
from rom.flow.flux import flux_signed
from rom.transient import kernel as kn
from rom.transient import layout as ly
from rom.transient.assembly import assemble

DURATION = 0.03  # s: the opening, line emptying into the chamber, chamber into the reed


@pytest.fixture(scope="module")
def rig_run():
    sc = load_scene(None, {"run.duration_s": DURATION})
    asm = assemble(sc)
    r = sc.run
    t, y, aux, stats = kn.integrate(asm.y0, 0.0, r.duration_s, r.output_interval_s, r.rtol,
                                    asm.atol, r.max_step_s, 0.0, asm.par, asm.st, asm.fl,
                                    asm.gs, asm.src)
    assert not stats[ly.S_FAIL]
    return sc, asm, t, y, aux, stats


def _supply(asm, p_line: np.ndarray) -> np.ndarray:
    log_p, pr, g_noz = asm.gs[0], asm.gs[1], asm.gs[2]
    p_test = asm.par[ly.P_PTEST]
    return np.array([asm.par[ly.P_ADEC] * flux_signed(log_p, pr, g_noz, p_test, float(p))
                     for p in p_line])


def _balance_tolerance(t, mdec, rtol, throughput):
    """Quadrature error of the supply integral on the samples, and the rtol target.

    A Runge-Kutta step advances the sum of the three mass states by h sum_i b_i
    mdot_supply(stage_i) exactly (linear invariants are kept to round-off), so the
    discrete balance differs from the trapezoid integral on the output samples only
    by the two quadratures (and the cubic dense output, of the same order). The
    trapezoid error is estimated by Richardson, (T_h - T_2h) / 3; 4 |T_h - T_2h|
    is a 12x margin on it.
    """
    s1 = scipy.integrate.cumulative_trapezoid(mdec, t, initial=0.0)[::2]
    s2 = scipy.integrate.cumulative_trapezoid(mdec[::2], t[::2], initial=0.0)
    quad = 4.0 * np.abs(s1 - s2).max()
    roundoff = 1e3 * np.finfo(float).eps * throughput
    return quad + roundoff, rtol * throughput


def test_line_plus_chamber_mass_balance_in_kernel_states(rig_run) -> None:
    sc, asm, t, y, aux, stats = rig_run
    ib = 2 * asm.structure.n_reed_modes + 2 * asm.structure.n_retainer_modes  # rig masses
    m_line, m_ch, m_out = y[:, ib], y[:, ib + 1], y[:, ib + 2]
    mdec = _supply(asm, aux[:, ly.A_PLINE])
    supplied = scipy.integrate.cumulative_trapezoid(mdec, t, initial=0.0)
    stored = (m_line - m_line[0]) + (m_ch - m_ch[0])
    residual = stored - (supplied - m_out)
    throughput = float(m_ch.max() - m_ch[0] + m_out[-1])
    # The surge really moved gas: line emptied by ~0.48 g, chamber +0.27 g, reed 0.21 g.
    assert m_out[-1] > 1e-4 and m_line[-1] < m_line[0] - 1e-4
    tol_quad, tol_rtol = _balance_tolerance(t, mdec, sc.run.rtol, throughput)
    # Measured max |residual| 1.9e-12 kg (throughput 5e-4 kg); quadrature tolerance
    # ~1e-11; the integrator's accuracy target rtol * throughput = 5e-9 kg.
    assert np.abs(residual).max() <= tol_quad, (np.abs(residual).max(), tol_quad)
    assert np.abs(residual).max() <= tol_rtol
    # The reed outflow state is the integral of the sampled reed mass flow (same
    # quadrature argument; measured 6e-13 kg).
    m_int = scipy.integrate.cumulative_trapezoid(aux[:, ly.A_MDOT], t, initial=0.0)
    tol_out, _ = _balance_tolerance(t, aux[:, ly.A_MDOT], sc.run.rtol, throughput)
    assert np.abs(m_out - m_int).max() <= tol_out


def test_mass_balance_from_result_series(rig_run) -> None:
    """The same balance from the Result alone: stored masses from the pressures
    through the equation of state (rho(p) V), supply rebuilt from line_pressure_pa."""
    sc, asm, t, y, aux, _ = rig_run
    res = simulate(sc)
    np.testing.assert_array_equal(res.t_s, t)
    src = sc.source
    gas = asm.gas
    rho = np.vectorize(lambda p: float(gas.density(p)))
    m_line = rho(res.line_pressure_pa) * src.line_volume_m3
    m_ch = rho(res.p0_pa) * src.chamber_volume_m3
    # The kernel's pressure is the linear interpolation p(rho) of the table the
    # density comes from, so the round trip rho(p(rho)) returns the state (measured
    # 3e-16 relative); 1e-9 allows a table inversion accurate to solver tolerance.
    ib = 2 * asm.structure.n_reed_modes + 2 * asm.structure.n_retainer_modes  # rig masses
    np.testing.assert_allclose(m_line, y[:, ib], rtol=1e-9)
    np.testing.assert_allclose(m_ch, y[:, ib + 1], rtol=1e-9)
    mdec = _supply(asm, res.line_pressure_pa)
    supplied = scipy.integrate.cumulative_trapezoid(mdec, res.t_s, initial=0.0)
    residual = (m_line - m_line[0]) + (m_ch - m_ch[0]) - (supplied - res.mass_kg)
    throughput = float(m_ch.max() - m_ch[0] + res.mass_kg[-1])
    tol_quad, _ = _balance_tolerance(res.t_s, mdec, sc.run.rtol, throughput)
    tol_eos = 1e-9 * (m_line[0] + m_ch.max())
    assert np.abs(residual).max() <= tol_quad + tol_eos
