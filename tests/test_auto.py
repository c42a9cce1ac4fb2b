"""fidelity.auto: the a priori estimates on cases with known answers, the a posteriori
check (it rejects a choice made too coarse, accepts an exact one), the CLI's --tol."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rom.auto import estimates as est
from rom.auto.choose import choose, finer_settings, own_settings
from rom.auto.inputs import estimate_inputs
from rom.auto.run import check_ladder, check_window_s, lift_difference_rel
from rom.cli import main
from rom.scene import SceneError, load_scene


def test_peak_dp_is_the_root_of_the_flow_balance():
    # inflow a (P - dp), outflow b dp: balance at dp = a P / (a + b); the bisection
    # stops when its interval is below 1e-6 of P, so the midpoint is within 1e-6 P
    p_line, p1, a, b = 61e5, 1e5, 2e-8, 3e-8
    span = p_line - p1
    dp = est.peak_dp_quasi_steady(p_line, p1, lambda d: a * (span - d), lambda d: b * d)
    assert abs(dp - a * span / (a + b)) <= 1e-6 * span
    # a valve that passes nothing: the chamber fills to the line pressure
    assert est.peak_dp_quasi_steady(p_line, p1, lambda d: a * (span - d) + 1.0,
                                    lambda d: 0.0) == span


def test_retainer_clearance_and_rigid_retainer_error_by_hand():
    per_n = np.array([1e-4, 2e-4, 0.0])
    gap = np.array([1e-3, 1e-3, np.inf])
    # twice the static deflection (the dynamic load factor of a step): 1e-3 - 2 * 2e-4
    assert est.retainer_clearance_m(per_n, gap, 1.0) == pytest.approx(6e-4, rel=1e-15)
    assert est.retainer_clearance_m(per_n, np.full(3, np.inf), 1.0) == math.inf
    # F / (k_ret x): the published superposition's deflection over the lift
    assert est.rigid_retainer_error(3.2, 3.2e5, 1e-3) == pytest.approx(0.01, rel=1e-15)


def test_hertz_contact_duration_against_the_integrated_impact():
    m, k, v = 1e-4, 1e9, 1.3

    def rhs(_t, y):
        return [y[1], -k * max(y[0], 0.0) ** 1.5 / m]

    def back(_t, y):
        return y[0]

    back.terminal, back.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 1.0), [0.0, v], events=back, rtol=1e-11, atol=1e-16,
                    first_step=1e-12)
    t_c = float(sol.t_events[0][-1])
    # Johnson's constant 2.9432 has five significant digits: 1e-4 relative
    assert est.hertz_contact_duration_s(m, k, v) == pytest.approx(t_c, rel=1e-4)


def test_truncation_errors_of_two_modes_by_hand():
    b, w = np.array([1.0, 1.0]), np.array([1.0, 10.0])
    s = 1.0 + 0.01  # static flexibility b^2 / w^2 summed
    e = est.truncation_errors(b, w, math.inf, math.inf)
    assert e[0] == pytest.approx(0.01 / s, rel=1e-14) and e[1] == 0.0
    # a ramp of rise 1 s leaves mode 2 a free oscillation of 2 / (w t_r) of its static part
    e = est.truncation_errors(b, w, 1.0, math.inf)
    assert e[0] == pytest.approx(0.01 * 1.2 / s, rel=1e-14)
    # an impact of 0.05 s: mode 1 (w t_c < pi/2) impulsive, 1/w; mode 2 quasi-static
    i2 = 0.5 * math.pi / (0.05 * 100.0)
    e = est.truncation_errors(b, w, math.inf, 0.05)
    assert e[0] == pytest.approx(max(0.01 / s, min(0.1, i2) / (1.0 + min(0.1, i2))), rel=1e-14)
    assert est.fewest_modes(np.array([0.5, 0.1, 0.0]), 0.2, 3) == 2
    assert est.fewest_modes(np.array([0.5, 0.3, 0.25]), 0.2, 3) == 3


def test_the_complete_modal_basis_holds_the_static_bore_flexibility():
    # sum over all FE modes of phi_b^2 / w^2 is the bore flexibility 1 / k_bore exactly
    # (spectral decomposition of K^-1); round-off of the eigensolver: 1e-8 relative
    e = estimate_inputs(load_scene("discharge-60bar"))
    flex = float(np.sum(e.reed_phi_bore**2 / e.reed_omega_rad_s**2))
    assert flex == pytest.approx(1.0 / e.k_bore_n_m, rel=1e-8)
    assert est.truncation_errors(e.reed_phi_bore, e.reed_omega_rad_s, e.forcing.rise_s,
                                 e.contact_s)[-1] == 0.0


def test_retainer_out_of_reach_gets_no_retainer_modes():
    # With the compliant clamp the reed first touches the retainer next to the land from
    # 0.11 x_max = 71 um at the bore (the scene file); a 1000 Pa surge holds it at about
    # 13 um statically (26 um with the step's dynamic load factor): out of reach.
    low = load_scene("discharge-surge").with_changes({"source.surge_dp_max_pa": 1000.0})
    c = choose(low, 0.01, estimate_inputs(low))
    assert c.settings["fidelity.retainer"] == "rigid"
    assert any("never reaches" in line for line in c.skipped)
    assert c.estimates["retainer_clearance_m"] > 0.0
    # at the default surge's 3.4 bar it reaches the retainer
    high = load_scene("discharge-surge")
    assert choose(high, 0.01, estimate_inputs(high)).estimates["retainer_clearance_m"] < 0.0


def test_finer_settings_step_back_to_the_scenes_own():
    sc = load_scene("discharge-60bar")
    own = own_settings(sc)
    coarse = {**own, "fidelity.reed_modes": 2, "fidelity.retainer": "rigid"}
    step = finer_settings(sc, coarse, 82)
    assert step["fidelity.reed_modes"] == 4 and step["fidelity.retainer"] == "flexible"
    assert finer_settings(sc, step, 82)["fidelity.reed_modes"] == 6
    assert finer_settings(sc, {**own, "fidelity.reed_modes": 6}, 82) == own


def test_lift_difference_rel():
    t = np.linspace(0.0, 1.0, 11)
    ref = np.sin(t)
    assert lift_difference_rel(t, ref, t, ref) == 0.0
    assert lift_difference_rel(t, ref + 0.01, t, ref) == pytest.approx(0.01 / np.sin(1.0),
                                                                        rel=1e-12)


@pytest.mark.slow
def test_a_posteriori_check_rejects_a_choice_made_too_coarse():
    sc = load_scene("discharge-60bar").with_changes({"run.duration_s": 0.03})
    assert check_window_s(sc) == pytest.approx(0.016, rel=1e-12)
    own = own_settings(sc)
    coarse = {**own, "fidelity.reed_modes": 1, "fidelity.retainer": "rigid"}
    # one mode on a rigid retainer differs from the scene's own model by 0.84 % of max
    # lift over the window (land-only seat; 2.5 % before): a 0.2 % tolerance rejects it
    used, checks = check_ladder(sc, [coarse, own], 0.002)
    assert used == own and len(checks) == 1 and not checks[0]["passed"]
    assert checks[0]["lift_rms_error_rel"] > 0.002
    # the same model on both rungs: identical runs, a difference of exactly 0
    used, checks = check_ladder(sc, [own, own], 0.01)
    assert used == own and checks[0]["passed"] and checks[0]["lift_rms_error_rel"] == 0.0


def test_cli_tol_runs_auto_and_records_the_choice(tmp_path, capsys):
    out = tmp_path / "auto"
    rc = main(["run", "--tol", "0.05", "--set", "run.duration_s=0.03", "--no-plots",
               "--out", str(out)])
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    rec = s["fidelity_auto"]
    assert rec["tol"] == 0.05 and rec["requested"]["reed_modes"] == 8
    assert set(rec["used"]) == {"reed_modes", "retainer", "retainer_modes"}
    assert rec["lines"] and all(isinstance(x, str) for x in rec["lines"])
    printed = capsys.readouterr().out
    assert "fidelity.auto, tol 0.05" in printed
    for line in rec["lines"]:
        assert line in printed


@pytest.mark.parametrize("bad", ["0", "-0.01", "0.6", "nan", "inf", "abc", ""])
def test_cli_bad_tol_is_refused_naming_the_option(bad, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", "--tol", bad])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--tol" in err and "allowed > 0 and <= 0.5" in err or "not a number" in err


def test_scene_keys_refuse_a_bad_tolerance_or_model(capsys):
    assert main(["run", "--set", "fidelity.auto_tol=0", "--no-plots"]) == 2
    assert "fidelity.auto_tol = 0" in capsys.readouterr().err
    with pytest.raises(SceneError, match="fidelity.auto = true needs fidelity.model"):
        load_scene("discharge-60bar", ["fidelity.auto=true", "fidelity.model=1d"])


def test_full_order_hash_ignores_the_auto_keys():
    from rom.compare.full_order import full_order_scene, scene_sha256

    sc = load_scene("discharge-60bar")
    auto = sc.with_changes({"fidelity.auto": True, "fidelity.auto_tol": 0.2})
    assert scene_sha256(full_order_scene(sc)) == scene_sha256(full_order_scene(auto))


def test_a_sweep_row_of_an_auto_scene_runs_auto():
    # the sweep worker picks the model as rom.api.simulate does: with fidelity.auto the
    # run of the fidelity auto chose, not the scene's own
    from rom.api import simulate
    from rom.results.summary import summary
    from rom.sweeps.worker import run_row

    # 100 ms: long enough against the 16 ms check window for a reduction to pay
    sc = load_scene("discharge-60bar", ["fidelity.auto=true", "fidelity.auto_tol=0.05",
                                        "run.duration_s=0.1"])
    row = run_row(0, "k", sc)
    direct = summary(simulate(sc))
    assert row["status"] == "ok", row["error"]
    assert row["max_lift_m"] == direct["max_lift_m"]
    assert direct["fidelity_auto"]["used"] != direct["fidelity_auto"]["requested"]


def test_bench_auto_refuses_a_bad_tol(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["bench", "--auto", "--tol", "1"])
    assert exc.value.code == 2 and "--tol" in capsys.readouterr().err
    from rom.compare.bench_auto import auto_bench

    with pytest.raises(ValueError, match="repeat = 0"):
        auto_bench([], 0.01, repeat=0)
    with pytest.raises(ValueError, match="tol = 0.0"):
        auto_bench([], 0.0)


def test_a_reduction_is_made_only_where_it_pays_for_its_check():
    # cost + density * share * (cost + finer cost) + 2 x 0.7 overhead against the own
    # run's cost, by hand
    assert est.reduction_pays(9.5, 4.5, 6.5, 0.1)       # 4.5 + 0.15 * 11 + 1.4 = 7.55
    assert not est.reduction_pays(9.5, 6.5, 8.5, 0.1)   # 6.5 + 0.15 * 15 + 1.4 = 10.15
    assert not est.reduction_pays(9.5, 4.5, 6.5, 1.0)   # a whole run of each: 16.9
    # a 16 ms scene: its check would run it twice over, so nothing is skipped
    sc = load_scene("discharge-60bar", ["run.duration_s=0.016"])
    c = choose(sc, 0.05, estimate_inputs(sc), window_share=1.0)
    assert c.settings == own_settings(sc) and c.skipped == ()
    assert "save less than their check costs" in c.estimates["kept_because"]


def test_static_contact_lift_by_hand():
    w, b = np.array([100.0]), np.array([2.0])
    # no retainer: the modal static lift F b^2 / w^2
    assert est.static_contact_lift_m(w, b, np.array([[1.0]]), np.array([np.inf]), 3.0,
                                     1e9) == pytest.approx(3.0 * 4.0 / 1e4, rel=1e-14)
    # one contact point at the bore with gap g: the penalty spring's equilibrium
    # b q = b^2 (F + k g) / (w^2 + k b^2), tending to g as k grows
    g, k, f = 1e-4, 1e8, 3.0
    x = est.static_contact_lift_m(w, b, np.array([[2.0]]), np.array([g]), f, k)
    assert x == pytest.approx(4.0 * (f + k * g) / (1e4 + 4.0 * k), rel=1e-12)
    assert abs(x - g) < f / k


def test_one_mode_cannot_hold_the_reed_on_the_retainer():
    # held on the retainer the reed's free bending length shrinks: one mode misses it
    # (measured 4.3 % under the 3.8 mm valve's 3.9 N peak force, 1.8 % under twice that),
    # so a 1 % tolerance keeps more; the scene's own modes by definition not at all
    sc = load_scene("discharge-60bar")
    e = estimate_inputs(sc)
    held = est.held_lift_errors(e.reed_omega_rad_s, e.reed_phi_bore, e.reed_phi_contact,
                                e.gap_m, e.force_max_n, 8, 1e4 * e.k_bore_n_m)
    assert held[0] > 0.01 and held[-1] == 0.0
    assert choose(sc, 0.01, e).settings["fidelity.reed_modes"] > 1
