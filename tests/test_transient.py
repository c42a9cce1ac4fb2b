"""Physics tests of the transient ROM: energy, integrator order, forcing, mass flow.

The modal coordinates are mass-normalised (``phi^T M phi = I``), so the
mechanical energy of the reed and retainer is ``sum(qdot^2 + omega^2 q^2) / 2``
(``Result.modal_*`` and ``Result.*_omega_rad_s``). Hunt-Crossley contact with
restitution 1 is the gradient of ``2/5 k delta^2.5``: with zero structural
damping and no squeeze film the model is conservative, and between contacts
(contact forces zero) the modal energy alone must stay constant.
"""

from __future__ import annotations

import dataclasses
import json
import math

import CoolProp
import numpy as np
import pytest
import scipy.integrate
from scipy.interpolate import RegularGridInterpolator

from rom.flow.forcing import build_fluid_grids, closed_valve_pressure
from rom.flow.ideal_gas import isentropic_ideal_gas_flux
from rom.results.result_file import SERIES, Result, read_result, summary, write_result
from rom.scene import SCENES_DIR, load_scene
from rom.structure.beam import static_solve
from rom.structure.bodies import build_structure
from rom.transient import kernel as kn
from rom.transient import layout as ly
from rom.transient.assembly import assemble, initial_modal_state
from rom.transient.inputs import load_scene_table, scene_gas_tables
from rom.transient.simulate import run_assembled, simulate

# Undamped, conservative contact (see module docstring); 0.2 mm initial bore lift
# in the static bore-load shape, released at rest: the reed swings onto the seat
# at ~1 m/s and chatters, and near the land edge also touches the retainer.
CONSERVATIVE = {
    "source.kind": "free", "initial.bore_lift_m": 0.2e-3, "reed.damping_ratio": 0.0,
    "retainer.damping_ratio": 0.0, "contact.squeeze_film": False, "contact.restitution": 1.0,
    "run.duration_s": 0.02,
}
# Tolerances under which the energy is resolved (see test_energy_conserved...).
TIGHT = {"run.rtol": 1e-10, "run.atol_lift_m": 1e-15}


def modal_energy(res: Result) -> np.ndarray:
    e = 0.5 * np.sum(res.modal_reed_velocity**2 + (res.reed_omega_rad_s * res.modal_reed) ** 2,
                     axis=1)
    e += 0.5 * np.sum(res.modal_retainer_velocity**2
                      + (res.retainer_omega_rad_s * res.modal_retainer) ** 2, axis=1)
    return e


def contact_free(res: Result) -> np.ndarray:
    return (res.seat_force_n == 0.0) & (res.retainer_force_n == 0.0)


@pytest.fixture(scope="module")
def scene():
    return load_scene()


# ---------------------------------------------------------------------------
# energy
# ---------------------------------------------------------------------------


def test_energy_conserved_elastic_contact() -> None:
    res = simulate(load_scene(None, {**CONSERVATIVE, **TIGHT}))
    assert not res.stats["failed"]
    assert res.stats["impacts_seat"] > 50  # the test is about contact, so make sure
    e = modal_energy(res)
    free = contact_free(res)
    assert free[0] and free.sum() > 0.5 * free.size
    drift = (e[free].max() - e[free].min()) / e[0]
    # Error budget: DP5 with error control keeps the local error per step below
    # ~tol (here rtol = 1e-10, atol 1e-15 m ~ 5e-12 of the lift); over the
    # ~2e5 steps the accumulated energy error is ~1e-5 (measured 4.6e-5 after
    # 1200 seat impacts). 1e-4 is the stated requirement.
    assert drift < 1e-4, drift
    # Energy bound: the static bore-load shape is the least-strain-energy shape
    # with a given bore lift, so a conservative system starting from it at rest
    # can never exceed its initial bore lift (1e-6 relative: the drift above).
    assert res.lift_m.max() <= res.lift_m[0] * (1 + 1e-6)


def test_energy_bounded_with_shipped_tolerances() -> None:
    """Same undamped run, integrator tolerances as shipped (atol_lift_m = 1e-9 m).

    Budget: the step control accepts local errors of ~atol = 1e-9 m, i.e. ~5e-6
    of the 0.2 mm lift, per step; even if all ~1.6e4 steps added up coherently
    that is an energy error of < 10 %, and it must not create energy beyond that.
    The energy bound of the previous test limits the bore lift to its initial
    value; sqrt(1.1) = 1.049 -> 5 %.
    """
    res = simulate(load_scene(None, {**CONSERVATIVE, "run.rtol": 1e-8}))
    e = modal_energy(res)
    free = contact_free(res)
    gain = e[free].max() / e[0]
    assert gain < 1.1, f"undamped elastic run gains energy: E_max / E_0 = {gain:.3f}"
    assert res.lift_m.max() < 1.05 * res.lift_m[0], res.lift_m.max() / res.lift_m[0]


def test_restitution_dissipates_only_at_impacts(scene) -> None:
    sc = load_scene(None, {**CONSERVATIVE, **TIGHT, "contact.restitution": 0.7})
    res = simulate(sc)
    e = modal_energy(res)
    idx = np.flatnonzero(contact_free(res))
    ef = e[idx]
    # Between two contact-free samples only contacts act (no damping), and
    # Hunt-Crossley with e < 1 only removes energy. Allowed gain: 1e-4 relative,
    # far above the integration error (largest measured gain 3.3e-7 with TIGHT).
    gains = np.diff(ef) / ef[:-1]
    assert gains.max() < 1e-4, gains.max()
    # ... and it does remove it: e = 0.7 at ~1 m/s impacts loses ~half the impact
    # energy each time; after 20 ms of chatter well under half remains (0.3 %).
    assert ef[-1] < 0.5 * e[0]
    # Contact stiffness is sized so that penetrations stay below the scene's
    # accepted tolerance (measured 3.7 um on the seat).
    tol = sc.contact.penetration_tolerance_m
    assert res.stats["max_seat_penetration_m"] < tol
    assert res.stats["max_retainer_penetration_m"] < tol
    assert res.stats["max_seat_penetration_m"] > 0.0  # the reed did hit the seat


# ---------------------------------------------------------------------------
# integrator order
# ---------------------------------------------------------------------------


def test_fixed_step_convergence_order() -> None:
    # Contact-free smooth case: no retainer, reed released from 0.05 mm, run for
    # 0.4 ms (< quarter period of the 400 Hz free reed, so it never reaches the
    # seat), two modes, dp = 0. The modes are then decoupled damped oscillators
    # with a closed-form solution.
    T = 4e-4
    sc = load_scene(None, {"source.kind": "free", "initial.bore_lift_m": 0.05e-3,
                           "retainer.present": False, "contact.squeeze_film": False,
                           "fidelity.reed_modes": 2, "run.duration_s": T,
                           "run.output_interval_s": 4e-5})
    asm = assemble(sc)
    st = asm.structure
    w = st.reed.modes.omega_rad_s
    z = sc.reed.damping_ratio
    q0, qd0 = initial_modal_state(st, sc.initial.bore_lift_m, 0.0)

    def exact_lift(t: np.ndarray) -> np.ndarray:
        wd = w * math.sqrt(1 - z * z)
        tt = t[:, None]
        q = np.exp(-z * w * tt) * (q0 * np.cos(wd * tt) + (qd0 + z * w * q0) / wd
                                   * np.sin(wd * tt))
        return q @ st.phi_bore

    errs = []
    for h in (2e-5, 1e-5):
        res = run_assembled(asm, fixed_step_s=h)
        assert res.stats["impacts_seat"] == 0 and np.all(res.seat_force_n == 0.0)
        # Samples every 4e-5 s coincide with step ends for both h, so they are
        # step values, not dense-output interpolants.
        errs.append(np.abs(res.lift_m - exact_lift(res.t_s)).max())
    order = math.log2(errs[0] / errs[1])
    # omega_2 h = 0.37 / 0.19: asymptotic regime, errors 3.7e-14 / 1.1e-15 m
    # (observed order 5.08) on a 27 um lift, far above round-off (~1e-20 m). DP5 is
    # 5th order; the band 4..6 allows pre-asymptotic terms.
    assert 4.0 < order < 6.0, (errs, order)
    assert errs[0] < 1e-8 * sc.initial.bore_lift_m


# ---------------------------------------------------------------------------
# fluid forcing
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def unreduced(scene):
    """All reed modes (complete basis) with the default table and gas."""
    sc = scene.with_changes({"fidelity.reed_modes": 0})
    st = build_structure(sc)
    table = load_scene_table(sc)
    gas = scene_gas_tables(sc, table)
    return sc, st, table, gas, build_fluid_grids(st, table, gas)


def _planform_line_load(st, p_star, s: np.ndarray) -> np.ndarray:
    """Independent width integral of p*(r) at stations s (200-point Gauss)."""
    pf = st.planform
    yg, wg = np.polynomial.legendre.leggauss(200)
    half = 0.5 * pf.width_m(s)
    y = half[:, None] * yg[None, :]
    r = np.hypot(s[:, None] - pf.bore_axis_s_m, y)
    return (p_star(r) * wg).sum(axis=1) * half


def test_force_table_and_projection_scale(unreduced) -> None:
    sc, st, table, _, fl = unreduced
    a_bore = math.pi / 4 * sc.valve.bore_diameter_m**2
    # The resultant is rescaled to the table's measured force by construction.
    np.testing.assert_allclose(fl.force_per_pa[1:], table.c_pv * a_bore, rtol=1e-12)
    # The table's force and its own pressure distribution integrated over the
    # reed planform are two CFD outputs of the same flow: they must agree to 2 %
    # (measured 0.9993..1.0042 with p* from the reed faces; the rest is the rim and
    # upper faces and the planform's neck beyond the disk at p* = 0), or the table is
    # inconsistent.
    assert 0.98 < fl.projection_scale.min() and fl.projection_scale.max() < 1.02
    # Closed row (lift 0): p* = 1 on the bore, linear to 0 across the land; the
    # seat disk lies entirely under the head, so the force per Pa is the ring
    # integral pi rb^2 + 2 pi/(rs - rb) int_rb^rs (rs - r) r dr.
    rb, rs = 0.5 * sc.valve.bore_diameter_m, 0.5 * sc.valve.seat_outer_diameter_m
    f_closed = math.pi * rb**2 + 2 * math.pi / (rs - rb) * (
        rs * (rs**2 - rb**2) / 2 - (rs**3 - rb**3) / 3)
    # The ROM integrates with 4 Gauss points per element x 16 across the width,
    # across the kinks of p* at rb and rs: measured -4.9e-4. 2e-3 allows it.
    np.testing.assert_allclose(fl.force_per_pa[0], f_closed, rtol=2e-3)


# rows of the force table: 0 = closed valve, then the default scene's table lifts
@pytest.mark.parametrize(("row", "j"), [("closed", 0), ("mid", 2), ("max", -1)],
                         ids=["closed", "mid", "max-lift-max-dp"])
def test_modal_load_does_the_work_of_the_pressure(unreduced, row: str, j: int) -> None:
    """Virtual work of the modal load on the bore-load shape vs 2-D quadrature.

    With a complete basis, u = phi a with a = phi^T M u, so the modal load g does
    the work g . a = f . u = integral of p*(x, y) w(x) dA (times the force
    rescaling). This checks width integration, consistent loads, the clamp cut
    and the projection together against an independent integral.
    """
    sc, st, table, _, fl = unreduced
    i = {"closed": 0, "mid": table.lift_m.size // 2, "max": table.lift_m.size}[row]
    body = st.reed
    eb = body.rows(np.array([st.planform.bore_axis_s_m]))[0]
    u = static_solve(body.k, eb.copy(), body.fixed)
    a = body.modes.phi.T @ (body.m @ u)
    work_modal = float(fl.modal_load[i, j] @ a)
    if i == 0:
        def p_star(r):
            return closed_valve_pressure(r, sc.valve.bore_diameter_m,
                                         sc.valve.seat_outer_diameter_m)
    else:
        ps = table.pressure_star[i - 1, j]

        def p_star(r):
            return np.interp(r, table.s_m, ps, right=ps[-1])
    s = np.linspace(st.clamp_end_s_m, sc.reed.free_length_m, 20001)
    w = body.rows(s) @ u
    work_ref = fl.projection_scale[i, j] * scipy.integrate.trapezoid(
        _planform_line_load(st, p_star, s) * w, s)
    # Limited by the ROM's Gauss rule across the kinks of p*(r) at the bore and seat
    # edges (the reference resolves them ~100x better): with the CFD table and 64 points
    # across the width measured |err| <= 1.2e-4 (16 points gave 7.9e-3 at "mid").
    assert work_modal == pytest.approx(work_ref, rel=2e-3)


# ---------------------------------------------------------------------------
# mass flow at a prescribed state, straight through the kernel's rhs
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def asm_unreduced(scene):
    # All modes, so the bore-load shape reproduces the requested lift exactly.
    return assemble(scene.with_changes({"fidelity.reed_modes": 0, "source.kind": "surge"}))


def _rhs_at(asm, lift: float, p0: float) -> np.ndarray:
    st = asm.structure
    q, _ = initial_modal_state(st, lift, 0.0)
    y = asm.y0.copy()
    y[: st.n_reed_modes] = q
    src = (np.array([0.0, 1.0]), np.array([p0, p0]))
    dy = np.zeros_like(y)
    aux = np.zeros(ly.N_AUX)
    kn.rhs(0.5, y, asm.par, asm.st, asm.fl, asm.gs, src, dy, aux)
    assert np.all(np.isfinite(dy))
    return aux


@pytest.mark.parametrize(("i", "j"), [(1, 0), (4, 1), (7, 4), (8, 2)])
def test_mass_flow_reproduces_table_at_nodes(asm_unreduced, i: int, j: int) -> None:
    table = asm_unreduced.table
    aux = _rhs_at(asm_unreduced, table.lift_m[i], table.p1_pa + table.dp_pa[j])
    assert aux[ly.A_LIFT] == pytest.approx(table.lift_m[i], rel=1e-9)
    # At a table node the coefficient is the table's own mdot / (A G), so the
    # kernel must return the CFD mass flow to round-off of the gas-table lookups.
    assert aux[ly.A_MDOT] == pytest.approx(table.mdot_kg_s[i, j], rel=1e-9)
    # Resultant fluid force = c_pv A_bore dp, likewise exact at a node.
    assert aux[ly.A_FFLUID] == pytest.approx(
        table.c_pv[i, j] * asm_unreduced.structure.seat.bore_area_m2 * table.dp_pa[j],
        rel=1e-9)


@pytest.mark.parametrize(("lift", "dp"), [(0.1e-3, 0.3e5), (0.33e-3, 2.7e5), (0.6e-3, 7.0e5)],
                         ids=["subcritical", "near-critical", "choked"])
def test_mass_flow_is_isentropic_nozzle(asm_unreduced, lift: float, dp: float) -> None:
    asm = asm_unreduced
    p1 = asm.par[ly.P_P1]
    t0 = asm.scene.gas.temperature_k
    aux = _rhs_at(asm, lift, p1 + dp)
    fl = asm.fluid
    cd = RegularGridInterpolator((fl.lift_grid_m, fl.dp_grid_pa), fl.cd_nozzle)(
        [[lift, dp]])[0]
    a_flow = min(math.pi * asm.scene.valve.bore_diameter_m * lift,
                 math.pi / 4 * asm.scene.valve.bore_diameter_m**2)
    n2 = CoolProp.AbstractState("HEOS", "Nitrogen")
    r_spec = n2.gas_constant() / n2.molar_mass()
    n2.update(CoolProp.PT_INPUTS, p1 + 0.5 * dp, t0)
    kappa = n2.cpmass() / n2.cvmass()
    g_ideal = isentropic_ideal_gas_flux(p1 + dp, p1, t0, r_spec, kappa)
    # Nitrogen at <= 8 bar, 20 C: Z within 0.3 % of 1, kappa varies ~0.5 % over the
    # expansion; gas-table interpolation ~0.1 %. Measured <= 0.3 %; 1 % bound.
    assert aux[ly.A_MDOT] == pytest.approx(cd * a_flow * g_ideal, rel=1e-2)
    assert 0.3 < cd < 1.0  # a plausible discharge coefficient


def test_closed_valve_has_no_flow(asm_unreduced) -> None:
    aux = _rhs_at(asm_unreduced, 0.0, asm_unreduced.par[ly.P_P1] + 3e5)
    assert aux[ly.A_MDOT] == 0.0
    assert aux[ly.A_FFLUID] > 0.0  # closed-valve pressure still lifts the reed


# ---------------------------------------------------------------------------
# reverse flow and zero dp from a prescribed source
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("p0", [0.7e5, 101325.0], ids=["backflow", "dp0"])
def test_prescribed_source_reverse_and_zero_dp(tmp_path, p0: float) -> None:
    text = (SCENES_DIR / "_reference-discharge.toml").read_text()
    assert text.count('kind = "test_rig"') == 1
    # Relative csv path: resolved against the scene file's folder.
    (tmp_path / "scene.toml").write_text(
        text.replace('kind = "test_rig"', 'kind = "prescribed"\ncsv = "p0.csv"'))
    (tmp_path / "p0.csv").write_text(f"t_s,p0_pa\n0.0,{p0}\n1.0,{p0}\n")
    sc = load_scene(tmp_path / "scene.toml",
                    {"run.duration_s": 0.005, "initial.bore_lift_m": 0.3e-3})
    res = simulate(sc)
    for name in ("lift_m", "mdot_kg_s", "mass_kg", "fluid_force_n", "seat_force_n"):
        assert np.all(np.isfinite(getattr(res, name))), name
    dp = sc.gas.ambient_pressure_pa - p0
    tol = sc.contact.penetration_tolerance_m
    open_ = res.lift_m > 0
    assert open_[0]
    if p0 < sc.gas.ambient_pressure_pa:
        np.testing.assert_allclose(res.dp_pa, -dp, rtol=1e-12)
        # Gas flows back into the chamber while the valve is open...
        assert np.all(res.mdot_kg_s[open_ & (res.t_s > 0)] < 0.0)
        assert res.mass_kg[-1] < 0.0
        # ... and the reverse dp presses the reed onto its seat: at the end it
        # rests there (lift <= 0) with a penetration below the scene tolerance.
        assert np.all(res.lift_m[-100:] <= 0.0)
        assert np.all(res.lift_m >= -tol)
        assert np.all(res.fluid_force_n[-100:] < 0.0)
        assert res.stats["max_seat_penetration_m"] < tol
    else:
        # dp = 0: interpolating a constant p0(t) leaves ~1 ulp of 1e5 Pa.
        assert np.abs(res.dp_pa).max() <= 1e-9
        # No pressure difference, no flow and no load (1e-12 kg/s is 1e-10 of the
        # open-valve flow at 60 bar; the ulp-level dp above gives ~1e-17).
        assert np.abs(res.mdot_kg_s).max() <= 1e-12
        assert np.abs(res.fluid_force_n).max() <= 1e-9
        assert res.lift_m.max() <= res.lift_m[0] * (1 + 1e-6)  # damped, unforced


# ---------------------------------------------------------------------------
# the shipped scene end to end
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def default_run(scene):
    return simulate(scene.with_changes({"run.duration_s": 0.03}))


def test_default_scene_opens(default_run) -> None:
    res = default_run
    s = summary(res)
    # Published maximum lift at the bore axis is the retainer's 0.642 mm; the reed
    # reaches it and bends the flexible retainer slightly (k_ret 3.2e5 N/m at
    # ~10 N is ~30 um): 0.55..0.8 mm.
    assert 0.55e-3 < s["max_lift_m"] < 0.8e-3
    assert s["time_of_max_lift_s"] > res.scene.source.solenoid_open_s
    assert s["peak_mdot_kg_s"] > 0.0 and s["mass_kg"] > 0.0
    assert s["open_duration_s"] > 0.0 and s["impacts"] >= 1
    assert not res.stats["failed"]
    tol = res.scene.contact.penetration_tolerance_m
    assert res.stats["max_seat_penetration_m"] < tol
    assert res.stats["max_retainer_penetration_m"] < tol
    # The documented summary keys (others may exist).
    documented = {"max_lift_m", "time_of_max_lift_s", "max_retainer_deflection_m",
                  "open_duration_s", "impacts", "interval_frequencies_hz", "interval_times_s",
                  "peak_mdot_kg_s", "mass_kg", "wall_time_s", "n_steps"}
    assert documented <= set(s)
    json.dumps(s)  # JSON-serialisable as written by --summary-json
    assert len(s["interval_frequencies_hz"]) == len(s["interval_times_s"])
    # Mass conservation of the outflow: mass_kg is the integrated state d m/dt =
    # mdot; the trapezoid rule on the 1e-5 s samples agrees to 3.5e-8 (the flow
    # changes on the ~1 ms scale of the reed); 1e-4 leaves room for impacts.
    m_int = scipy.integrate.trapezoid(res.mdot_kg_s, res.t_s)
    assert res.mass_kg[-1] == pytest.approx(m_int, rel=1e-4)


def test_result_hdf5_round_trip(default_run, tmp_path) -> None:
    path = write_result(tmp_path / "run.h5", default_run)
    back = read_result(path)
    for name in SERIES:
        np.testing.assert_array_equal(getattr(back, name), getattr(default_run, name),
                                      err_msg=name)
    assert {"t_s", "lift_m", "mdot_kg_s", "mass_kg", "retainer_deflection_m"} <= set(SERIES)


def test_rigid_retainer_does_not_deflect(scene) -> None:
    res = simulate(scene.with_changes({"run.duration_s": 0.012, "fidelity.retainer": "rigid"}))
    assert res.modal_retainer.shape[1] == 0
    assert np.all(res.retainer_deflection_m == 0.0)
    assert res.lift_m.max() > 0.5 * scene.retainer.lift_at_bore_m  # it did open


def test_1d_model_returns_same_fields(scene, default_run) -> None:
    res = simulate(scene.with_changes({"run.duration_s": 0.01, "fidelity.model": "1d"}))
    assert isinstance(res, Result) and res.model == "1d"
    n = res.t_s.size
    assert n == int(round(0.01 / scene.run.output_interval_s)) + 1
    for f in dataclasses.fields(Result):
        v = getattr(res, f.name)
        ref = getattr(default_run, f.name)
        assert type(v) is type(ref), f.name
        if isinstance(v, np.ndarray) and v.ndim >= 1 and ref.shape[0] == default_run.t_s.size:
            assert v.shape[0] == n, f.name
    assert set(summary(res)) == set(summary(default_run))
    assert np.all(np.isfinite(res.lift_m)) and res.lift_m.max() > 0.0


def test_free_oscillation_scene_rings_at_the_free_reed_frequency():
    """Manual excitation test (valve_facts: FEA 400 Hz): reed without retainer or plate.

    The lift-maxima intervals of the released reed give its damped first frequency;
    with 2 % damping that is 0.02 % below the undamped one, and the higher modes
    excited by the static release shape are small, so 0.5 % is ample.
    """
    from rom import load_scene, modes_summary, simulate, summary

    sc = load_scene("free-oscillation", {"run.duration_s": 0.02})
    f = summary(simulate(sc))["interval_frequencies_hz"]
    assert len(f) >= 5
    f_free = modes_summary(sc, 1).reed_free_hz[0]
    assert np.median(f) == pytest.approx(f_free, rel=5e-3)
