"""Physics tests for the gas tables and mass-flux laws (rom.flow.gas_tables, .flux).

Every tolerance states why it is what it is: either a physical model difference
(real vs ideal gas), an interpolation error of the tables, or round-off.
"""

from __future__ import annotations

import math
import re

import CoolProp
import numba
import numpy as np
import pytest
from fluids.flow_meter import nozzle_expansibility

from rom.flow import flux, gas_tables, ideal_gas

T0 = 293.15
P_MIN = 0.2e5
P_MAX = 12e5


@pytest.fixture(scope="module")
def tables() -> gas_tables.GasTables:
    return gas_tables.build_gas_tables("Nitrogen", T0, P_MIN, P_MAX)


@pytest.fixture(scope="module")
def n2() -> CoolProp.AbstractState:
    return CoolProp.AbstractState("HEOS", "Nitrogen")


def _direct_nozzle_flux(state: CoolProp.AbstractState, p0: float, p1: float) -> float:
    """Unchoked isentropic real-gas flux straight from CoolProp (no table)."""
    state.update(CoolProp.PT_INPUTS, p0, T0)
    s0, h0 = state.smass(), state.hmass()
    state.update(CoolProp.PSmass_INPUTS, p1, s0)
    return state.rhomass() * math.sqrt(2.0 * (h0 - state.hmass()))


# ---------------------------------------------------------------------------
# nozzle form vs. ideal-gas theory
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(("p0", "p1"), [(2e5, 1e5), (8e5, 1e5)], ids=["subcritical", "choked"])
def test_nozzle_matches_ideal_gas(tables: gas_tables.GasTables, n2: CoolProp.AbstractState,
                                  p0: float, p1: float) -> None:
    # Precondition that justifies the 0.5 % tolerance: nitrogen is near-ideal here.
    n2.update(CoolProp.PT_INPUTS, p0, T0)
    assert abs(n2.compressibility_factor() - 1.0) < 3e-3

    R = n2.gas_constant() / n2.molar_mass()
    # kappa at the mean state of the expansion (the ideal-gas formula assumes one
    # constant kappa; real cp/cv varies by ~1 % between 1 and 8 bar).
    n2.update(CoolProp.PT_INPUTS, 0.5 * (p0 + p1), T0)
    kappa = n2.cpmass() / n2.cvmass()
    g_ideal = ideal_gas.isentropic_ideal_gas_flux(p0, p1, T0, R, kappa)
    g_table = tables.flux(p0, p1)
    # 0.5 %: real-gas effects (|Z-1| < 0.3 %, kappa variation) dominate; the table
    # interpolation error at pr <= 0.5 is < 1e-4 (see test_table_interpolation_error).
    # Measured: 1.8e-4 (subcritical), 1.2e-3 (choked).
    assert g_table == pytest.approx(g_ideal, rel=5e-3)


def test_choked_flux_independent_of_back_pressure(tables: gas_tables.GasTables) -> None:
    p0 = 8e5
    g01 = tables.flux(p0, 0.1 * p0)
    g03 = tables.flux(p0, 0.3 * p0)
    # Below the critical ratio the tabulated nodes are the same number, so the only
    # difference is round-off in the bilinear weights.
    assert g01 == pytest.approx(g03, rel=1e-9)
    assert np.all((tables.pr_crit > 0.52) & (tables.pr_crit < 0.54))
    # Flux is maximal at (and constant below) the critical ratio: slightly above it
    # the flux must already be lower.
    i = int(np.searchsorted(tables.pr_grid, tables.pr_crit.max())) + 1
    assert tables.flux(p0, tables.pr_grid[i] * p0) < g01


def test_table_interpolation_error(tables: gas_tables.GasTables,
                                   n2: CoolProp.AbstractState) -> None:
    # Mid-cell points (worst case for bilinear interpolation) against CoolProp
    # directly. Away from pr = 1, G is smooth and ~linear in p0 per log step, so
    # the error is O(h^2): measured max ~1.5e-3 at pr = 0.9775, < 1e-4 at pr < 0.9.
    lp, pg = tables.log_p_grid, tables.pr_grid
    worst = 0.0
    for i in (3, 40, 77, 110):
        p0 = math.exp(0.5 * (lp[i] + lp[i + 1]))
        for j in range(110, 196, 5):  # pr from 0.5525 to 0.9775, all unchoked
            pr = 0.5 * (pg[j] + pg[j + 1])
            rel = tables.flux(p0, pr * p0) / _direct_nozzle_flux(n2, p0, pr * p0) - 1.0
            worst = max(worst, abs(rel))
    assert worst < 2e-3


# ---------------------------------------------------------------------------
# signed flux: antisymmetry, zero, continuity, range handling
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("form", ["nozzle", "published"])
def test_flux_antisymmetric_and_zero(tables: gas_tables.GasTables, form: str) -> None:
    rng = np.random.default_rng(0)
    pa = rng.uniform(P_MIN, P_MAX, 200)
    pb = rng.uniform(P_MIN, P_MAX, 200)
    f_ab = tables.flux(pa, pb, form=form)
    f_ba = tables.flux(pb, pa, form=form)
    # Exactly antisymmetric: both directions evaluate the same interpolation.
    np.testing.assert_array_equal(f_ab, -f_ba)
    assert np.all(np.sign(f_ab) == np.sign(pa - pb))
    np.testing.assert_array_equal(tables.flux(pa, pa, form=form), 0.0)


@pytest.mark.parametrize("p_a", [0.5e5, 3e5, 10e5])
def test_flux_continuous_across_equal_pressure(tables: gas_tables.GasTables, p_a: float) -> None:
    # Reference scale: the flux at the smallest tabulated dp (pr = 1 - 1/(npr-1)).
    g_ref = tables.flux(p_a, tables.pr_grid[-2] * p_a)
    delta = 1e-10
    jump = tables.flux(p_a, p_a * (1 - delta)) - tables.flux(p_a, p_a * (1 + delta))
    # G(pr=1) = 0 exactly and the last cell is linear, so the flux is ~
    # 2 * delta * (npr-1) * g_ref ~ 4e-8 g_ref: well inside 1e-6.
    assert 0.0 < jump < 1e-6 * g_ref
    # ...and shrinks proportionally with dp (no finite step hiding at dp -> 0).
    small = tables.flux(p_a, p_a * (1 - 1e-12))
    assert 0.0 < small < 1e-7 * g_ref


def test_out_of_range_is_clamped_and_flagged(tables: gas_tables.GasTables) -> None:
    assert tables.in_range(5e5, 1e5)
    assert not tables.in_range(P_MAX * 2, 1e5)
    assert not tables.in_range(P_MIN / 2, P_MIN / 4)
    assert flux.flux_in_range(tables.log_p_grid, tables.p_max_pa, 0.0)
    assert not flux.flux_in_range(tables.log_p_grid, -1.0, -2.0)
    # Beyond the grid the edge row is scaled by p_up/p_edge (exact for an ideal
    # gas); continuous at the edge and no exception.
    g_edge = tables.flux(P_MAX, 0.5 * P_MAX)
    assert tables.flux(P_MAX * (1 + 1e-12), 0.5 * P_MAX * (1 + 1e-12)) == pytest.approx(
        g_edge, rel=1e-9)
    assert tables.flux(2 * P_MAX, P_MAX) == pytest.approx(2 * g_edge, rel=1e-12)
    assert tables.flux(P_MIN / 4, P_MIN / 8) == pytest.approx(
        tables.flux(P_MIN, P_MIN / 2) / 4, rel=1e-12)
    # Non-physical pressures do not raise either.
    assert tables.flux(1e5, -5.0) == tables.flux(1e5, 0.0)
    assert tables.flux(-1.0, -2.0) == 0.0


# ---------------------------------------------------------------------------
# published (ISO 5167 expansibility) form
# ---------------------------------------------------------------------------


def test_published_form_on_grid_node(tables: gas_tables.GasTables,
                                     n2: CoolProp.AbstractState) -> None:
    # Grid node => bilinear interpolation returns the node value up to round-off in
    # log/exp (~1e-15), hence 1e-6 is a comfortable bound. pr = 0.8 is inside the
    # formula's validated range (pr >= 0.75) and subcritical.
    i, j = 57, 160
    p0 = math.exp(tables.log_p_grid[i])
    pr = tables.pr_grid[j]
    assert pr == pytest.approx(0.8, abs=1e-12)
    n2.update(CoolProp.PT_INPUTS, p0, T0)
    rho0, k = n2.rhomass(), n2.cpmass() / n2.cvmass()
    eps = nozzle_expansibility(D=1.0, Do=0.0, P1=p0, P2=pr * p0, k=k, beta=0.0)
    expected = eps * math.sqrt(2.0 * (p0 - pr * p0) * rho0)
    assert tables.flux(p0, pr * p0, form="published") == pytest.approx(expected, rel=1e-6)


def test_published_form_off_grid(tables: gas_tables.GasTables, n2: CoolProp.AbstractState) -> None:
    p0, p1 = 3e5, 2.5e5
    n2.update(CoolProp.PT_INPUTS, p0, T0)
    rho0, k = n2.rhomass(), n2.cpmass() / n2.cvmass()
    eps = nozzle_expansibility(D=1.0, Do=0.0, P1=p0, P2=p1, k=k, beta=0.0)
    expected = eps * math.sqrt(2.0 * (p0 - p1) * rho0)
    # Off-grid: interpolation error of a sqrt(1 - pr)-shaped function at pr = 0.83
    # is ~h^2/8 * |f''/f| ~ 3e-5 plus ~1e-4 from log-p; 1e-3 is safe.
    assert tables.flux(p0, p1, form="published") == pytest.approx(expected, rel=1e-3)


def test_published_form_does_not_choke(tables: gas_tables.GasTables) -> None:
    p0 = 8e5
    # Nozzle form is flat below pr_crit, the published form keeps growing with dp.
    assert tables.flux(p0, 0.1 * p0, form="published") > tables.flux(p0, 0.3 * p0,
                                                                     form="published")
    # Close to pr = 1 both forms agree (eps -> 1 and the nozzle flux -> sqrt(2 dp rho)).
    g_noz = tables.flux(p0, tables.pr_grid[-2] * p0)
    g_pub = tables.flux(p0, tables.pr_grid[-2] * p0, form="published")
    assert g_pub == pytest.approx(g_noz, rel=1e-3)


# ---------------------------------------------------------------------------
# isothermal equation of state
# ---------------------------------------------------------------------------


def test_density_pressure_round_trip_and_coolprop(tables: gas_tables.GasTables,
                                                  n2: CoolProp.AbstractState) -> None:
    p = np.geomspace(0.6 * P_MIN, 1.15 * P_MAX, 57)
    rho = tables.density(p)
    # Same piecewise-linear segments both ways: exact inverse up to round-off.
    np.testing.assert_allclose(tables.pressure(rho), p, rtol=1e-6)
    # Against CoolProp: p(rho) for N2 at 293 K is almost linear (Z ~ 1 - 3e-4 per
    # bar), so linear interpolation on 400 nodes is accurate to << 1e-4.
    for pk, rk in zip(p, rho, strict=True):
        n2.update(CoolProp.PT_INPUTS, pk, T0)
        assert rk == pytest.approx(n2.rhomass(), rel=1e-4)
        n2.update(CoolProp.DmassT_INPUTS, rk, T0)
        assert tables.pressure(rk) == pytest.approx(n2.p(), rel=1e-4)
    # Upstream density row is consistent with the EOS table.
    np.testing.assert_allclose(tables.density(np.exp(tables.log_p_grid)), tables.rho_up,
                               rtol=1e-4)


def test_density_extrapolates_linearly(tables: gas_tables.GasTables) -> None:
    r, p = tables.rho_grid, tables.p_of_rho
    slope_hi = (p[-1] - p[-2]) / (r[-1] - r[-2])
    assert tables.pressure(r[-1] + 1.0) == pytest.approx(p[-1] + slope_hi, rel=1e-12)
    assert tables.density(p[0] - 10.0) < r[0]


def test_scalar_properties(tables: gas_tables.GasTables) -> None:
    # N2 near ambient: kappa ~ 1.40, mu ~ 1.76e-5 Pa s (textbook values).
    assert tables.kappa == pytest.approx(1.40, abs=5e-3)
    assert tables.mu_pa_s == pytest.approx(1.76e-5, rel=2e-2)
    assert not tables.G_nozzle.flags.writeable
    np.testing.assert_array_equal(tables.G_nozzle[:, -1], 0.0)
    assert gas_tables.build_gas_tables("Nitrogen", T0, P_MIN, P_MAX) is tables


# ---------------------------------------------------------------------------
# input validation
# ---------------------------------------------------------------------------


def test_bad_fluid_name() -> None:
    with pytest.raises(ValueError, match="Nitrogenn.*CoolProp fluid name"):
        gas_tables.build_gas_tables("Nitrogenn", T0, P_MIN, P_MAX)


@pytest.mark.parametrize("bad_T0", [10.0, 5000.0, -3.0, float("nan")])
def test_bad_temperature(bad_T0: float) -> None:
    # The message names the parameter and the offending value.
    with pytest.raises(ValueError, match=rf"T0_K.*{re.escape(repr(bad_T0))}"):
        gas_tables.build_gas_tables("Nitrogen", bad_T0, P_MIN, P_MAX)


def test_bad_pressures() -> None:
    with pytest.raises(ValueError, match="p_min_pa must be < p_max_pa"):
        gas_tables.build_gas_tables("Nitrogen", T0, 5e5, 5e5)
    with pytest.raises(ValueError, match="p_min_pa"):
        gas_tables.build_gas_tables("Nitrogen", T0, 0.0, 5e5)
    with pytest.raises(ValueError, match="n_pr"):
        gas_tables.build_gas_tables("Nitrogen", T0, 1e5, 5e5, n_pr=2)
    # R134a condenses at ~5.7 bar at 20 C: a gas table up to 10 bar is rejected.
    with pytest.raises(ValueError, match="p_max_pa=1000000.0.*condenses"):
        gas_tables.build_gas_tables("R134a", T0, 1e5, 10e5)


def test_ideal_gas_reference_validation() -> None:
    with pytest.raises(ValueError, match="p1"):
        ideal_gas.isentropic_ideal_gas_flux(1e5, 2e5, T0, 296.8, 1.4)
    with pytest.raises(ValueError, match="kappa"):
        ideal_gas.isentropic_ideal_gas_flux(2e5, 1e5, T0, 296.8, 1.0)
    assert ideal_gas.isentropic_ideal_gas_flux(2e5, 2e5, T0, 296.8, 1.4) == 0.0


# ---------------------------------------------------------------------------
# nopython compilation
# ---------------------------------------------------------------------------


@numba.njit(cache=True)
def _kernel_like(log_p_grid, pr_grid, G, rho_grid, p_of_rho, rho_a, rho_b):
    # Mimics the lead's kernel: densities -> pressures -> flux, plus range flag.
    p_a = flux.pressure_from_density(rho_grid, p_of_rho, rho_a)
    p_b = flux.pressure_from_density(rho_grid, p_of_rho, rho_b)
    f = flux.flux_signed(log_p_grid, pr_grid, G, p_a, p_b)
    ok = flux.flux_in_range(log_p_grid, p_a, p_b)
    rho_back = flux.density_from_pressure(rho_grid, p_of_rho, p_a)
    return f, ok, rho_back


def test_njit_functions_compile_in_nopython(tables: gas_tables.GasTables) -> None:
    rho_a, rho_b = float(tables.rho_up[80]), float(tables.rho_up[30])
    f, ok, rho_back = _kernel_like(tables.log_p_grid, tables.pr_grid, tables.G_nozzle,
                                   tables.rho_grid, tables.p_of_rho, rho_a, rho_b)
    p_a, p_b = tables.pressure(rho_a), tables.pressure(rho_b)
    assert f == tables.flux(p_a, p_b)
    assert f > 0.0
    assert ok
    assert rho_back == pytest.approx(rho_a, rel=1e-12)
    # Also with writeable copies (a kernel may hold its own arrays).
    f2, _, _ = _kernel_like(tables.log_p_grid.copy(), tables.pr_grid.copy(),
                            tables.G_nozzle.copy(), tables.rho_grid.copy(),
                            tables.p_of_rho.copy(), rho_a, rho_b)
    assert f2 == f
