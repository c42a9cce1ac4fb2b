"""The full-order structural reference (issue 14): its structure, its integrator, the ROM
converging to it as reed modes are added, the bench's JSON, the shipped files."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rom.compare.full_order import (
    FullOrderSettings,
    full_order_scene,
    provenance_matches,
    read_provenance,
    reference_file_name,
    run_full_order,
)
from rom.compare.full_order_convergence import as_reference
from rom.compare.metrics import compare
from rom.compare.reference import read_reference
from rom.resources import tables_dir
from rom.results.oscillation import open_threshold_m
from rom.scene import load_scene
from rom.structure.beam import static_solve
from rom.structure.bodies import build_structure, retainer_body
from rom.transient.assembly import initial_modal_state
from rom.transient.simulate import simulate_modal

SHIPPED = ("discharge-10bar", "discharge-30bar", "discharge-60bar", "discharge-120bar")


def _full_structure():
    return build_structure(full_order_scene(load_scene("discharge-60bar")))


def test_all_modes_reproduce_the_fe_static_deflection() -> None:
    """With every mode, the modal flexibility sum_j phi_j phi_j^T / omega_j^2 is K^-1: the
    static deflection under a point load at the bore axis equals the FE solve. The sum
    is exact but for rounding, amplified by the condition number (omega_max/omega_1)^2
    (1.4e9 for the reed): tolerance 1e-16 x that x 10."""
    st = _full_structure()
    for body, row in ((st.reed, st.reed.rows(np.array([st.planform.bore_axis_s_m]))[0]),
                      (st.retainer, st.retainer.rows(np.array([st.planform.bore_axis_s_m]))[0])):
        om = body.modes.omega_rad_s
        cond = (om[-1] / om[0]) ** 2
        u_fe = static_solve(body.k, row.copy(), body.fixed)
        u_modal = body.modes.phi @ ((body.modes.phi.T @ row) / om**2)
        assert np.abs(u_modal - u_fe).max() <= 10 * 1e-16 * cond * np.abs(u_fe).max()


def test_full_order_retainer_is_the_analytic_cantilever() -> None:
    """The retainer (uniform, clamped at its land) at full order: static stiffness at the
    bore axis P a^3 / (3 E I) inverted (Hermite elements reproduce it exactly; the
    modal sum to rounding, as above: 1e-6), and the first frequency of a uniform
    cantilever (beta L)^2 / (2 pi) sqrt(E I / (mu L^4)), beta L = 1.8751: Hermite
    elements converge as (beta h)^4 (h the element length), allowed here."""
    scene = load_scene("discharge-60bar")
    st = _full_structure()
    r = st.retainer
    row = r.rows(np.array([st.planform.bore_axis_s_m]))[0]
    flex = float(row @ r.modes.phi @ (r.modes.phi.T @ row / r.modes.omega_rad_s**2))
    assert 1.0 / flex == pytest.approx(scene.retainer.stiffness_n_m, rel=1e-6)
    ret = scene.retainer
    t = st.retainer_thickness_m
    length = scene.reed.free_length_m - ret.land_length_m
    ei = ret.youngs_modulus_pa * ret.width_m * t**3 / 12
    mu = ret.density_kg_m3 * ret.width_m * t
    bl = 1.875104068711961
    f1 = bl**2 / (2 * math.pi) * math.sqrt(ei / (mu * length**4))
    h = length / ret.elements
    assert r.modes.freq_hz[0] == pytest.approx(f1, rel=(bl * h / length) ** 4)
    # every FE DOF is a mode: the free DOFs of the retainer mesh
    assert r.modes.omega_rad_s.size == r.mesh.n_dof - r.fixed.size
    assert retainer_body(scene, None).modes.freq_hz[0] == pytest.approx(r.modes.freq_hz[0])


@pytest.mark.slow
def test_full_order_free_oscillation_is_the_exact_modal_solution() -> None:
    """The full-order run of the free reed (no flow, no contact) against the closed-form
    solution of each FE mode, q_j = e^{-zeta w t}(q0 cos w_d t + zeta w q0 / w_d sin w_d t):
    frequencies and modal damping C = M Phi diag(2 zeta omega) Phi^T M as the FE model
    has them. The integrator propagates the oscillators exactly (no load): only
    rounding over ~1e3 steps remains, 1e-10 of the amplitude allowed."""
    scene = load_scene("free-oscillation").with_changes({"run.duration_s": 0.01})
    run = run_full_order(scene, FullOrderSettings(contact_points=24))
    fo = run.scene
    st = build_structure(fo)
    q0, _ = initial_modal_state(st, fo.initial.bore_lift_m, 0.0)
    om = st.reed.modes.omega_rad_s
    z = fo.reed.damping_ratio
    wd = om * math.sqrt(1 - z * z)
    t = run.result.t_s[:, None]
    q = np.exp(-z * om * t) * (q0 * np.cos(wd * t) + z * om * q0 / wd * np.sin(wd * t))
    lift = q @ st.phi_bore
    assert st.n_reed_modes == st.reed.mesh.n_dof - st.reed.fixed.size
    assert np.abs(run.result.lift_m - lift).max() <= 1e-10 * fo.initial.bore_lift_m


@pytest.mark.slow
def test_rom_error_against_full_order_falls_as_reed_modes_are_added() -> None:
    """A short 60 bar opening (12 ms: the surge starts at 6 ms) at full order against the
    ROM with 2, 4 and 8 reed modes (the same contact points). The truncation error of
    a beam's quasi-static response falls like sum_{j>n} omega_j^-2 ~ n^-3 (omega_j ~ j^2):
    a factor 8 per doubling; at least 2 is required (the contact and the dynamics are
    not quasi-static). The reference has the ROM's contact points (the scene's): with 24
    against the ROM's 48 the contact points' difference alone is 3.9e-3, whatever the
    modes. Measured at e9a29f7 (24 points, no film): 2.6e-2, 3.6e-3, 2.9e-4."""
    scene = load_scene("discharge-60bar").with_changes({"run.duration_s": 0.012})
    points = scene.fidelity.contact_points
    ref = as_reference(run_full_order(scene, FullOrderSettings(contact_points=points)))
    thr = open_threshold_m(scene)
    errors = []
    for n in (2, 4, 8):
        r = simulate_modal(scene.with_changes({"fidelity.reed_modes": n}))
        errors.append(compare(r.t_s, r.lift_m, r.mdot_kg_s, ref,
                              open_threshold_m=thr).lift_rms_error_rel)
    assert errors[0] > 2 * errors[1] > 4 * errors[2], errors


@pytest.mark.slow
def test_bench_json_has_the_keys(tmp_path) -> None:
    from rom.compare.bench import run_bench

    scene = load_scene("discharge-60bar").with_changes({"run.duration_s": 0.008})
    out = run_bench(scene, json_file=tmp_path / "b.json", png=tmp_path / "b.png", quiet=True)
    d = json.loads((tmp_path / "b.json").read_text())
    for key in ("rom_wall_s", "baseline_1d_radau_wall_s", "full_order_wall_s",
                "rom_lift_rms_error_rel", "points"):
        assert key in d, key
    assert d["reference_source"].startswith("computed")  # no shipped file for 8 ms
    names = {p["name"] for p in d["points"]}
    assert {"default", "1D model (Radau)", "reed modes 2"} <= names
    for p in d["points"]:
        for key in ("settings", "wall_s", "lift_rms_error_rel", "peak_lift_error_rel",
                    "interval_frequency_error_rel", "mass_error_rel", "on_front",
                    "retainer_deflection_error_rel"):
            assert key in p, key
        assert p["wall_s"] > 0
    assert d["rom_wall_s"] == out.point("default").wall_s
    assert (tmp_path / "b.png").stat().st_size > 0


def test_pareto_front_over_several_errors() -> None:
    """A point cheaper and better in RMS lift but worse in another figure does not
    dominate; a column NaN everywhere is no figure; a NaN in a kept column is off."""
    from rom.compare.bench import pareto_front

    cost = [1.0, 0.8, 2.0]
    assert pareto_front(cost, [0.5, 0.4, 0.3]) == [False, True, True]  # one figure
    errs = [(0.5, 0.0, 0.01), (0.4, 0.3, 0.02), (0.3, 0.0, 0.01)]
    assert pareto_front(cost, errs) == [True, True, True]
    errs = [(0.5, 0.0, 0.03), (0.4, 0.0, 0.02), (0.3, 0.0, 0.01)]
    assert pareto_front(cost, errs) == [False, True, True]
    nan = float("nan")
    errs = [(0.5, 0.1, nan), (0.4, 0.05, nan), (0.3, 0.2, nan)]
    assert pareto_front(cost, errs) == [False, True, True]  # the NaN column is dropped
    errs = [(0.5, 0.1, 0.1), (0.4, 0.05, nan), (0.3, 0.2, 0.1)]
    assert pareto_front(cost, errs) == [True, False, True]


def test_retainer_deflection_error_is_relative_and_absent_when_untouched() -> None:
    from rom.compare.bench import RETAINER_FIGURE_SHARE, retainer_deflection_error_rel
    from rom.compare.reference import Reference

    t = np.linspace(0.0, 0.01, 101)
    lift = 6e-4 * np.sin(np.pi * t / 0.01)
    ret = 2e-5 * np.sin(np.pi * t / 0.01) ** 2
    ref = Reference(name="r", t_s=t, lift_m=lift, retainer_lift_m=ret)
    assert retainer_deflection_error_rel(t, 0.98 * ret, ref) == pytest.approx(-0.02, rel=1e-12)
    # the run covers only the first half: its window's maxima are compared
    half = t <= 0.005
    assert retainer_deflection_error_rel(t[half], 1.1 * ret[half], ref) == pytest.approx(
        0.1, rel=1e-12)
    small = Reference(name="r", t_s=t, lift_m=lift,
                      retainer_lift_m=0.99 * RETAINER_FIGURE_SHARE * 6e-4 * np.ones_like(t))
    assert np.isnan(retainer_deflection_error_rel(t, ret, small))
    assert np.isnan(retainer_deflection_error_rel(t, ret, Reference(name="r", t_s=t,
                                                                        lift_m=lift)))


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_full_order_reference_reads_back_with_provenance(name: str) -> None:
    path = tables_dir() / "reference" / reference_file_name(name)
    ref = read_reference(path)
    scene = load_scene(name)
    assert ref.t_s[-1] == pytest.approx(scene.run.duration_s)
    for series in (ref.retainer_lift_m, ref.p0_pa, ref.dp_pa, ref.mdot_kg_s):
        assert series is not None and series.shape == ref.t_s.shape
    assert 0.0 < ref.lift_m.max() < 1.2 * scene.retainer.lift_at_bore_m
    assert ref.wall_time_s is not None and ref.wall_time_s > 0
    prov = read_provenance(path)
    assert prov["scene"] == name
    assert json.loads(prov["fidelity_json"])["contact_points"] > 0
    assert prov["commit"] and "dirty" not in prov["commit"]
    fo = json.loads(prov["scene_json"])
    assert fo["fidelity"]["reed_modes"] == 0 and fo["fidelity"]["retainer_modes"] == 0


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_full_order_reference_is_current(name: str) -> None:
    """The file stands for the scene, its table and the model's code as they are now;
    after a physics change: regenerate with tools/build_full_order_references.py."""
    ok, why = provenance_matches(tables_dir() / "reference" / reference_file_name(name),
                                 load_scene(name))
    assert ok, why


@pytest.mark.slow
def test_rom_at_the_reference_tolerances_agrees_within_the_error_estimates() -> None:
    """The same 8-mode ROM over a 60 bar opening (12 ms, impacts on the retainer
    included) at the scene's tolerances and at the full-order reference's (rtol, atol,
    largest step: FullOrderSettings()): the lift differs by no more than the sum of the
    two runs' own global error estimates, and that bound is small against the lift. (The
    ROM and the reference share the integrator, rom.transient.expint; this checks its
    error estimate across the settings the reference uses.)

    The estimates are the propagated ones (rom.transient.expint_global): the opening
    creeps 0.5 -> 10 um against the seat's squeeze film (6.0-7.0 ms), and the lift at
    7.5 ms is 18-20 times as sensitive to a lift error made there, so the sum of the local
    lift estimates (3.6e-9 m) is below the difference (8.9e-9 m) and is no bound; the
    propagated estimate (6.6e-8 + 1.9e-9 m) carries that amplification. Asking for it
    changes nothing in the solution."""
    from rom.transient.assembly import assemble
    from rom.transient.simulate import run_assembled

    scene = load_scene("discharge-60bar").with_changes({"run.duration_s": 0.012})
    fo = FullOrderSettings()
    tight = scene.with_changes({"run.rtol": fo.rtol, "run.atol_lift_m": fo.atol_lift_m,
                                "run.max_step_s": fo.max_step_s})
    a = run_assembled(assemble(scene), global_error=True)
    b = run_assembled(assemble(tight), global_error=True)
    assert a.stats["integrator"] == b.stats["integrator"] == "exponential"
    assert np.array_equal(run_assembled(assemble(scene)).lift_m, a.lift_m)
    bound = a.stats["integrator_global_error_m"] + b.stats["integrator_global_error_m"]
    assert np.abs(a.lift_m - b.lift_m).max() <= bound
    assert bound < 1e-3 * a.lift_m.max()  # and the bound says something


def test_the_references_hash_every_module_that_decides_the_solution() -> None:
    """The shipped references go stale when any model module changes: every module numba
    compiles for the kernel (rom.jit.NUMBA_SOURCES, but the results' signal tools) and
    the contact strips are in the hash's sources."""
    from rom import jit
    from rom.compare.full_order import MODEL_SOURCES

    kernel = {n for n in jit.NUMBA_SOURCES if not n.startswith("results/")}
    assert kernel <= set(MODEL_SOURCES), kernel - set(MODEL_SOURCES)
    assert {"structure/strips.py", "transient/assembly.py", "flow/forcing.py"} <= set(
        MODEL_SOURCES)
