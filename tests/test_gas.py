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


def _iso5167_nozzle_expansibility(kappa: float, tau: float) -> float:
    """ISO 5167-3 nozzle expansibility for beta = 0, written out (independent of fluids):
    eps = sqrt(kappa tau^(2/kappa) / (kappa - 1) * (1 - tau^((kappa-1)/kappa)) / (1 - tau))."""
    return math.sqrt(kappa * tau ** (2.0 / kappa) / (kappa - 1.0)
                     * (1.0 - tau ** ((kappa - 1.0) / kappa)) / (1.0 - tau))


def _log_p_step(tables: gas_tables.GasTables) -> float:
    return float(tables.log_p_grid[1] - tables.log_p_grid[0])


def _direct_nozzle_flux(state: CoolProp.AbstractState, p0: float, p1: float) -> float:
    """Unchoked isentropic real-gas flux straight from CoolProp (no table)."""
    state.update(CoolProp.PT_INPUTS, p0, T0)
    s0, h0 = state.smass(), state.hmass()
    state.update(CoolProp.PSmass_INPUTS, p1, s0)
    return state.rhomass() * math.sqrt(2.0 * (h0 - state.hmass()))


# ---------------------------------------------------------------------------
# nozzle form vs. ideal-gas theory
# ---------------------------------------------------------------------------


# Both cases are choked (pr = 0.5 and 0.125 < pr_crit = 0.528); the first one only
# just, at a low p0 where the gas is nearly ideal.
@pytest.mark.parametrize(("p0", "p1"), [(2e5, 1e5), (8e5, 1e5)], ids=["choked-2bar", "choked-8bar"])
def test_nozzle_matches_ideal_gas(tables: gas_tables.GasTables, n2: CoolProp.AbstractState,
                                  p0: float, p1: float) -> None:
    # Precondition: nitrogen is near-ideal here (first-order terms below suffice).
    n2.update(CoolProp.PT_INPUTS, p0, T0)
    z0 = n2.compressibility_factor()
    kappa0 = n2.cpmass() / n2.cvmass()
    assert abs(z0 - 1.0) < 3e-3

    R = n2.gas_constant() / n2.molar_mass()
    # kappa at the mean state of the expansion (the ideal-gas formula assumes one
    # constant kappa; real cp/cv varies by ~1 % between 1 and 8 bar).
    n2.update(CoolProp.PT_INPUTS, 0.5 * (p0 + p1), T0)
    kappa = n2.cpmass() / n2.cvmass()
    g_ideal = ideal_gas.isentropic_ideal_gas_flux(p0, p1, T0, R, kappa)
    g_table = tables.flux(p0, p1)
    # Derived bound, three first-order terms:
    # * compressibility: the ideal formula has rho = p / (R T); the real flux scales
    #   like 1/sqrt(Z) at fixed p, T: |Z0 - 1| / 2 (Z is closest to 1 downstream);
    # * one constant kappa: |d ln G / d kappa| * |kappa0 - kappa_mean| (d ln G*/d kappa
    #   = 0.245 at 1.4, by central difference of the ideal formula);
    # * table interpolation: choked, so flat in pr; in ln p0 G ~ p0 = e^x, so the
    #   linear-interpolation error is at most h_x^2 / 8 * |G''/G| = h_x^2 / 8 (1.5e-4).
    # Bound 6.2e-4 (2 bar), 2.6e-3 (8 bar); measured 1.8e-4, 1.2e-3.
    dk = 1e-4
    g_hi = ideal_gas.isentropic_ideal_gas_flux(p0, p1, T0, R, kappa + dk)
    g_lo = ideal_gas.isentropic_ideal_gas_flux(p0, p1, T0, R, kappa - dk)
    dlng_dk = (math.log(g_hi) - math.log(g_lo)) / (2 * dk)
    bound = (0.5 * abs(z0 - 1.0) + abs(dlng_dk) * abs(kappa0 - kappa)
             + _log_p_step(tables) ** 2 / 8)
    assert g_table == pytest.approx(g_ideal, rel=bound)


def test_choked_flux_independent_of_back_pressure(tables: gas_tables.GasTables) -> None:
    p0 = 8e5
    g01 = tables.flux(p0, 0.1 * p0)
    g03 = tables.flux(p0, 0.3 * p0)
    # Below the critical ratio the tabulated nodes are the same number (nozzle_rows
    # assigns g_crit to every choked node), and both points use the same ln-p weight:
    # the bilinear formula g0 + v * (g1 - g0) with g1 == g0 returns g0 exactly.
    assert g01 == g03
    # Ideal-gas critical ratio (2/(k+1))^(k/(k-1)) over the tabulated kappa_up range
    # (1.400..1.421 -> 0.5283..0.5247), widened by the real-gas departure |Z - 1| at
    # p_max (first order in Z - 1; 2.7e-3). Measured: table 0.5268..0.5283, largest
    # deviation from the ideal ratio at the row's own kappa_up 2.0e-3.
    def crit(k: float) -> float:
        return (2.0 / (k + 1.0)) ** (k / (k - 1.0))
    n2 = CoolProp.AbstractState("HEOS", "Nitrogen")
    n2.update(CoolProp.PT_INPUTS, P_MAX, T0)
    dz = abs(n2.compressibility_factor() - 1.0)
    lo = crit(float(tables.kappa_up.max())) - dz
    hi = crit(float(tables.kappa_up.min())) + dz
    assert np.all((tables.pr_crit > lo) & (tables.pr_crit < hi)), (lo, hi)
    # Flux is maximal at (and constant below) the critical ratio: slightly above it
    # the flux must already be lower.
    i = int(np.searchsorted(tables.pr_grid, tables.pr_crit.max())) + 1
    assert tables.flux(p0, tables.pr_grid[i] * p0) < g01


def test_table_interpolation_error(tables: gas_tables.GasTables,
                                   n2: CoolProp.AbstractState) -> None:
    # Mid-cell points against CoolProp directly. At the centre of a cell the error of
    # linear interpolation is, to leading order, +h^2/8 f" in each direction
    # (bilinear: the two add). In x = ln p0, G ~ p0 = e^x: f"/f = 1. In pr, the shape
    # is the ideal-gas g(pr) = sqrt(pr^(2/k) - pr^((k+1)/k)) (independent closed form;
    # g"/g by central difference). Predicted: rel ~ h_x^2/8 + h_pr^2/8 g"/g, from
    # +1.3e-4 at pr = 0.55 to -1.47e-3 at pr = 0.9775.
    # Remainder: the next term of the midpoint expansion, h^4/384 f^(4), with
    # g ~ sqrt(1 - pr) -> |g^(4)/g| = 15/16 (1 - pr)^-4, is 6e-6 at pr = 0.9775; the
    # real-gas curvature in ln p0 adds ~|Z-1| h_x^2/8 ~ 4e-7: 1e-5 per point.
    # Measured: worst |rel| 1.48e-3, worst |rel - predicted| 6.3e-6.
    lp, pg = tables.log_p_grid, tables.pr_grid
    hx, hpr = lp[1] - lp[0], pg[1] - pg[0]

    def g_ideal(pr: float, k: float) -> float:
        return math.sqrt(pr ** (2.0 / k) - pr ** ((k + 1.0) / k))

    worst = 0.0
    for i in (3, 40, 77, 110):
        p0 = math.exp(0.5 * (lp[i] + lp[i + 1]))
        n2.update(CoolProp.PT_INPUTS, p0, T0)
        k = n2.cpmass() / n2.cvmass()
        for j in range(110, 196, 5):  # pr from 0.5525 to 0.9775, all unchoked
            pr = 0.5 * (pg[j] + pg[j + 1])
            rel = tables.flux(p0, pr * p0) / _direct_nozzle_flux(n2, p0, pr * p0) - 1.0
            d = 1e-4
            g2 = (g_ideal(pr + d, k) - 2 * g_ideal(pr, k) + g_ideal(pr - d, k)) / d**2
            predicted = hx**2 / 8 + hpr**2 / 8 * g2 / g_ideal(pr, k)
            assert abs(rel - predicted) < 1e-5, (p0, pr, rel, predicted)
            worst = max(worst, abs(rel))
    # The largest predicted error (1.47e-3 at pr = 0.9775) plus the remainder.
    assert worst < 1.48e-3 + 1e-5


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
    # G(pr=1) = 0 exactly and the last cell is linear, so each side gives
    # delta * (npr-1) * g_ref (to O(delta)): jump = 2 delta (npr-1) g_ref = 4e-8 g_ref.
    # Tolerance: 1 - pr is formed from pr = p_dn/p_up rounded to ~2 ulp of 1
    # (2.2e-16), i.e. 2.2e-16/delta = 2.2e-6 relative per side: rel 1e-5.
    # Measured: jump / expected - 1 = 8e-7.
    npr1 = tables.pr_grid.size - 1
    assert jump == pytest.approx(2 * delta * npr1 * g_ref, rel=1e-5)
    # ...and shrinks proportionally with dp (no finite step hiding at dp -> 0): same
    # law at 1e-12, where the same 2 ulp are 2.2e-4 relative: rel 1e-3 (measured 1.8e-5).
    small = tables.flux(p_a, p_a * (1 - 1e-12))
    assert small == pytest.approx(1e-12 * npr1 * g_ref, rel=1e-3)


def test_out_of_range_is_clamped_and_flagged(tables: gas_tables.GasTables) -> None:
    assert tables.in_range(5e5, 1e5)
    assert not tables.in_range(P_MAX * 2, 1e5)
    assert not tables.in_range(P_MIN / 2, P_MIN / 4)
    assert flux.flux_in_range(tables.log_p_grid, tables.p_max_pa, 0.0)
    assert not flux.flux_in_range(tables.log_p_grid, -1.0, -2.0)
    # Beyond the grid the edge row is scaled by p_up/p_edge (exact for an ideal
    # gas); continuous at the edge and no exception.
    g_edge = tables.flux(P_MAX, 0.5 * P_MAX)
    # Continuity: a 1e-12 relative step in p_up moves G (~ p_up) by 1e-12, plus
    # round-off: rel 2e-12 (measured 1.0e-12, i.e. the step itself).
    assert tables.flux(P_MAX * (1 + 1e-12), 0.5 * P_MAX * (1 + 1e-12)) == pytest.approx(
        g_edge, rel=2e-12)
    # Exact scaling by p_up / p_edge, so round-off only: exp(ln p) carries |ln p| <= 14
    # ulp (3e-15), the weights and the scale a few more; 1e-13 is ~400 ulp
    # (measured 0 and 9e-16).
    assert tables.flux(2 * P_MAX, P_MAX) == pytest.approx(2 * g_edge, rel=1e-13)
    assert tables.flux(P_MIN / 4, P_MIN / 8) == pytest.approx(
        tables.flux(P_MIN, P_MIN / 2) / 4, rel=1e-13)
    # Non-physical pressures do not raise either.
    assert tables.flux(1e5, -5.0) == tables.flux(1e5, 0.0)
    assert tables.flux(-1.0, -2.0) == 0.0


# ---------------------------------------------------------------------------
# published (ISO 5167 expansibility) form
# ---------------------------------------------------------------------------


def test_published_form_on_grid_node(tables: gas_tables.GasTables,
                                     n2: CoolProp.AbstractState) -> None:
    # Grid node => bilinear interpolation returns the node value. The table row is
    # built with fluids.nozzle_expansibility; the reference is the ISO 5167-3
    # expression written out here (an independent implementation; calling fluids on
    # both sides would only check the lookup). pr = 0.8 is inside the formula's
    # validated range (pr >= 0.75) and subcritical.
    # Tolerance: round-off only. ln/exp of the node pressure ~14 ulp, the weights'
    # residue (~1e-14) times the cell's relative change in G (3 %), and the
    # cancellation in (1 - tau^((k-1)/k)) / (1 - tau) at tau = 0.8 (~5 ulp): 1e-12 is
    # >1000 ulp. Measured 0 (fluids' value: 7e-16).
    i, j = 57, 160
    p0 = math.exp(tables.log_p_grid[i])
    pr = tables.pr_grid[j]
    assert pr == pytest.approx(0.8, abs=1e-15)  # linspace(0, 1, 201)[160], ~1 ulp
    n2.update(CoolProp.PT_INPUTS, p0, T0)
    rho0, k = n2.rhomass(), n2.cpmass() / n2.cvmass()
    eps = _iso5167_nozzle_expansibility(k, pr)
    expected = eps * math.sqrt(2.0 * (p0 - pr * p0) * rho0)
    assert tables.flux(p0, pr * p0, form="published") == pytest.approx(expected, rel=1e-12)


def test_published_form_off_grid(tables: gas_tables.GasTables, n2: CoolProp.AbstractState) -> None:
    p0, p1 = 3e5, 2.5e5
    n2.update(CoolProp.PT_INPUTS, p0, T0)
    rho0, k = n2.rhomass(), n2.cpmass() / n2.cvmass()
    tau = p1 / p0
    eps = _iso5167_nozzle_expansibility(k, tau)
    assert eps == pytest.approx(nozzle_expansibility(D=1.0, Do=0.0, P1=p0, P2=p1, k=k,
                                                     beta=0.0), rel=1e-13)  # round-off
    expected = eps * math.sqrt(2.0 * (p0 - p1) * rho0)
    # Off-grid: linear interpolation at fraction w of a cell errs by w(1-w)/2 h^2 f".
    # In x = ln p0 the form ~ p0 (rho0 ~ p0, dp ~ p0): f"/f = 1. In pr the shape is
    # g = eps(pr) sqrt(1 - pr) (g"/g by central difference, -13 at 0.833).
    # Bound: the two added in absolute value, 1.6e-4; measured 8.5e-5 (the two
    # terms have opposite signs).
    lp, pg = tables.log_p_grid, tables.pr_grid
    hx, hpr = lp[1] - lp[0], pg[1] - pg[0]
    w = (math.log(p0) - lp[0]) / hx % 1.0
    v = tau / hpr % 1.0

    def g(x: float) -> float:
        return _iso5167_nozzle_expansibility(k, x) * math.sqrt(1.0 - x)

    d = 1e-4
    g2 = (g(tau + d) - 2 * g(tau) + g(tau - d)) / d**2 / g(tau)
    bound = w * (1 - w) / 2 * hx**2 + v * (1 - v) / 2 * hpr**2 * abs(g2)
    assert tables.flux(p0, p1, form="published") == pytest.approx(expected, rel=bound)


def test_published_form_does_not_choke(tables: gas_tables.GasTables) -> None:
    p0 = 8e5
    # Nozzle form is flat below pr_crit, the published form keeps growing with dp.
    assert tables.flux(p0, 0.1 * p0, form="published") > tables.flux(p0, 0.3 * p0,
                                                                     form="published")
    # Close to pr = 1 both forms agree: both are sqrt(2 dp rho0) (1 - a (1 - pr)), and
    # for an ideal gas the ISO nozzle eps (beta = 0) is the isentropic nozzle exactly.
    # What differs is the exponent of the expansion: cp/cv in the published form, the
    # real gas's isentropic exponent rho c^2 / p in the nozzle form; d ln eps / d ln k
    # = 0.54 (1 - pr) near pr = 1, so the forms differ by <= (1 - pr) |k_s/k - 1|
    # (8e-6 at 8 bar), plus the two tables' different curvature in ln p0 (real gas,
    # <= |Z - 1| h_x^2/8 = 3e-7). Measured 4.4e-6. pr_grid[-2] is a node: no pr error.
    pr = tables.pr_grid[-2]
    g_noz = tables.flux(p0, pr * p0)
    g_pub = tables.flux(p0, pr * p0, form="published")
    n2 = CoolProp.AbstractState("HEOS", "Nitrogen")
    n2.update(CoolProp.PT_INPUTS, p0, T0)
    k_s = n2.rhomass() * n2.speed_sound() ** 2 / p0
    k = n2.cpmass() / n2.cvmass()
    bound = ((1 - pr) * abs(k_s / k - 1) + abs(n2.compressibility_factor() - 1)
             * _log_p_step(tables) ** 2 / 8)
    assert g_pub == pytest.approx(g_noz, rel=bound)


# ---------------------------------------------------------------------------
# isothermal equation of state
# ---------------------------------------------------------------------------


def test_density_pressure_round_trip_and_coolprop(tables: gas_tables.GasTables,
                                                  n2: CoolProp.AbstractState) -> None:
    p = np.geomspace(0.6 * P_MIN, 1.15 * P_MAX, 57)
    rho = tables.density(p)
    # Same piecewise-linear segments both ways: exact inverse up to round-off (a few
    # flops per direction on numbers whose node spacing is < 1 % of p: ~10 ulp;
    # 1e-13 is ~500 ulp). Measured 2.2e-16.
    np.testing.assert_allclose(tables.pressure(rho), p, rtol=1e-13)
    # Against CoolProp: linear interpolation of p(rho) errs by at most
    # h^2/8 max|p"| (absolute), i.e. h^2/8 max|p"| / p relative: 6.5e-7 at the lowest
    # p, 3e-9 at the highest (p" ~ 2 B R T is nearly constant). p" from the table's
    # own CoolProp nodes. The inverse rho(p) has the same relative error times
    # p / (rho dp/drho) = 1 + O(|Z - 1|) (<= 1.003 here). Measured 6.41e-7 (both).
    h = tables.rho_grid[1] - tables.rho_grid[0]
    p2_max = np.abs(np.diff(tables.p_of_rho, 2)).max() / h**2
    for pk, rk in zip(p, rho, strict=True):
        bound = h**2 / 8 * p2_max / pk
        n2.update(CoolProp.PT_INPUTS, pk, T0)
        assert rk == pytest.approx(n2.rhomass(), rel=1.003 * bound)
        n2.update(CoolProp.DmassT_INPUTS, rk, T0)
        assert tables.pressure(rk) == pytest.approx(n2.p(), rel=bound)
    # Upstream density row (CoolProp at the p-grid) vs the EOS table: the same bound
    # (measured 3.3e-7 at the lowest node).
    p_nodes = np.exp(tables.log_p_grid)
    np.testing.assert_array_less(np.abs(tables.density(p_nodes) / tables.rho_up - 1),
                                 1.003 * h**2 / 8 * p2_max / p_nodes)


def test_density_extrapolates_linearly(tables: gas_tables.GasTables) -> None:
    r, p = tables.rho_grid, tables.p_of_rho
    slope_hi = (p[-1] - p[-2]) / (r[-1] - r[-2])
    assert tables.pressure(r[-1] + 1.0) == pytest.approx(p[-1] + slope_hi, rel=1e-12)
    assert tables.density(p[0] - 10.0) < r[0]


def test_scalar_properties(tables: gas_tables.GasTables) -> None:
    # N2 near ambient: kappa ~ 1.40, mu ~ 1.76e-5 Pa s (textbook values).
    # kappa: the quoted 1.40 (7/5, rigid diatomic) is good to half a unit in its last
    # digit, 5e-3 (measured 1.4014).
    assert tables.kappa == pytest.approx(1.40, abs=5e-3)
    # mu: CoolProp's correlation (Lemmon & Jacobsen, Int. J. Thermophys. 25 (2004) 21)
    # states uncertainties "generally within 2 %" for nitrogen (measured -0.38 %).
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
    # rho -> p -> rho through the same linear segment: round-off only (~10 ulp);
    # 1e-12 is ~5000 ulp. Measured 2.2e-16.
    assert rho_back == pytest.approx(rho_a, rel=1e-12)
    # Also with writeable copies (a kernel may hold its own arrays).
    f2, _, _ = _kernel_like(tables.log_p_grid.copy(), tables.pr_grid.copy(),
                            tables.G_nozzle.copy(), tables.rho_grid.copy(),
                            tables.p_of_rho.copy(), rho_a, rho_b)
    assert f2 == f
