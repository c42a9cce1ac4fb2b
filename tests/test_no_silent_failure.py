"""Issue 15 item 4, no silent failure: what a run cannot do ends in a clear error.

A run that runs past its step budget or diverges (a bore lift beyond
:func:`rom.transient.budget.lift_bound_m`) raises SolveFailed naming the cause and the
scene keys to change; the CLI exits 1 and writes nothing. Keys that can collapse the
step have ranges whose reason is in their description; an initial state inside a
contact is refused; the 1D model honours ``contact.seat``; the table-extrapolation
note counts only where a coefficient outside the table is used.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from rom import load_scene, simulate
from rom.cli import main
from rom.errors import SolveFailed
from rom.scene import SceneError
from rom.transient.assembly import assemble
from rom.transient.budget import BUDGET_FACTOR, lift_bound_m
from rom.transient.simulate import expected_steps, run_assembled, step_budget

# ---------------------------------------------------------------------------
# step budget
# ---------------------------------------------------------------------------


def test_a_run_past_its_step_budget_fails_naming_the_keys() -> None:
    # The first 12 ms of the default scene take 976 steps (lift-off and the first
    # retainer impact); a budget of 800 (above the 600 of free flight at 2e-5 s, which
    # the scene check asks for) stops it.
    sc = load_scene(None, {"run.duration_s": 0.012, "run.max_steps": 800})
    with pytest.raises(SolveFailed) as exc:
        simulate(sc)
    msg = str(exc.value)
    assert "stopped at its step budget: 800 steps" in msg
    for key in ("run.max_steps", "run.max_step_s", "contact.stiffness_n_m25", "run.rtol"):
        assert key in msg
    t_reached = float(msg.split("reached t = ")[1].split(" s")[0])
    assert 0.0 < t_reached < 0.012


def test_the_cli_exits_1_and_writes_nothing_when_the_budget_is_used_up(tmp_path, capsys
                                                                         ) -> None:
    out = tmp_path / "out"
    rc = main(["run", "--out", str(out), "--no-plots", "--set", "run.duration_s=0.012",
               "--set", "run.max_steps=800"])
    assert rc == 1
    assert "step budget" in capsys.readouterr().err
    # nothing half-written: no result, no summary, no scene record (not even the folder)
    assert not out.exists() or not any(out.iterdir())
    assert not list(tmp_path.rglob("*.tmp*"))


def test_the_automatic_budget_leaves_the_default_scene_ten_times_its_need() -> None:
    """The automatic budget is BUDGET_FACTOR times the a priori expected steps
    (duration times the fastest of 1 / max_step_s and the highest kept mode or the
    contact frequency, at one step per radian). That figure is an upper estimate of
    what a run needs: the default scene's first 30 ms (lift-off, retainer impact and
    the resting contact) must take fewer steps than it, so the budget only stops a
    run that needs ten times more than any sound one."""
    asm = assemble(load_scene(None, {"run.duration_s": 0.03}))
    n_exp = expected_steps(asm)
    assert step_budget(asm) == int(BUDGET_FACTOR * n_exp) + 1000
    res = run_assembled(asm)
    assert res.stats["n_steps"] + res.stats["n_rejected"] < n_exp


def test_the_1d_model_fails_at_its_step_budget(monkeypatch) -> None:
    # 12 ms of the default scene take the 1D model 508 Radau steps; a budget of 100
    # (the scene key cannot go below the modal ROM's free-flight 600: set it directly)
    import rom.baseline.model1d as m1

    monkeypatch.setattr(m1, "_step_budget", lambda scene: 100)
    sc = load_scene(None, {"fidelity.model": "1d", "run.duration_s": 0.012})
    with pytest.raises(SolveFailed) as exc:
        m1.simulate_1d(sc)
    msg = str(exc.value)
    assert "gave up after 100 accepted steps" in msg and "step budget of 100" in msg
    assert "run.max_step_s" in msg and "run.max_steps" in msg


def test_the_1d_automatic_budget_is_ten_times_its_expected_steps() -> None:
    import rom.baseline.model1d as m1
    from rom.transient.budget import contact_frequency_rad_s

    sc = load_scene(None, {"fidelity.model": "1d", "run.duration_s": 0.012})
    rate = max(1.0 / (10 * sc.run.max_step_s), contact_frequency_rad_s(sc))
    assert m1._step_budget(sc) == int(BUDGET_FACTOR * 0.012 * rate) + 1000
    assert m1._step_budget(sc.with_changes({"run.max_steps": 700})) == 700


def test_a_budget_below_the_free_flight_steps_is_refused() -> None:
    with pytest.raises(SceneError, match=re.escape("allowed 0 (automatic) or >= 11000")):
        load_scene(None, {"run.max_steps": 100})


# ---------------------------------------------------------------------------
# divergence and non-finite states
# ---------------------------------------------------------------------------


def _with_reed_zeta(asm, value: float):
    st = list(asm.st)
    st[1] = np.full_like(st[1], value)  # reed modal damping ratios
    return dataclasses.replace(asm, st=tuple(st))


def test_a_diverging_run_fails_at_the_lift_bound() -> None:
    # Negative modal damping (zeta = -0.3: every mode grows as exp(0.3 omega t); no
    # scene can set it, the kernel's inputs are changed here) from a released 10 um
    # lift, no seat, no retainer, no gas load: the error estimate sees nothing (the
    # modes are exact), so only the lift bound can stop the growth.
    sc = load_scene("free-oscillation", {"initial.bore_lift_m": 1e-5, "run.duration_s": 0.05})
    asm = _with_reed_zeta(assemble(sc), -0.3)
    with pytest.raises(SolveFailed) as exc:
        run_assembled(asm)
    msg = str(exc.value)
    assert "diverged" in msg and "reed.free_length_m" in msg
    reached = float(msg.split("lift reached ")[1].split(" m")[0])
    assert np.isfinite(reached) and abs(reached) > lift_bound_m(sc)
    t_reached = float(msg.split("reached t = ")[1].split(" s")[0])
    assert 0.0 < t_reached < 0.05


def test_a_last_interval_short_by_round_off_is_sampled_at_the_end() -> None:
    """0.01 s / 3.33333333334e-5 s is 300 intervals less 6e-10 of one, which the sample
    count takes as 300: the last sample lay 2e-14 s past the run's end, where no step
    reached, and stayed zeros (lift 0, mass 0: the summary's total mass was 0 g) in a
    run that exited 0. It is taken at the end now, the time no step passes."""
    res = simulate(load_scene("free-oscillation", {"initial.bore_lift_m": 1e-5,
                                                   "run.duration_s": 0.01,
                                                   "run.output_interval_s": 3.33333333334e-5}))
    assert res.t_s.size == 301 and res.t_s[-1] == 0.01
    # an undamped-ish free oscillation of 10 um never passes exactly through 0 at a sample
    assert res.lift_m[-1] != 0.0 and abs(res.lift_m[-1]) <= 1.01e-5


def test_the_scene_check_the_kernel_and_the_1d_sampler_count_intervals_alike() -> None:
    """1 ms in intervals of 1 ms / (1000 - 5e-7): 5e-7 of an interval short of 1000,
    within the relative slack (1e-9 of the ratio, rom.baseline.sampling.whole_intervals),
    so the scene accepts it. The kernel counted floor(r + 1e-9) = 999 intervals then and
    dropped the run's last sample (review finding); the scene check, the modal kernel and
    the 1D model's sampler now count 1000 alike, the last sample at the run's end."""
    from rom.baseline.sampling import output_times
    from rom.scene.intervals import whole_intervals

    d = 1e-3
    dt = d / (1000.0 - 5e-7)
    assert whole_intervals(d, dt) == 1000
    assert whole_intervals(0.18, 1e-5) == 18000 and whole_intervals(0.18, 7e-6) is None
    t = output_times(d, dt)
    assert t.size == 1001 and t[-1] == d
    over = {"initial.bore_lift_m": 1e-5, "run.duration_s": d, "run.output_interval_s": dt}
    for model in ("modal", "1d"):
        res = simulate(load_scene("free-oscillation", {**over, "fidelity.model": model}))
        assert res.t_s.size == 1001 and res.t_s[-1] == d, model


def test_non_finite_loads_say_so() -> None:
    asm = assemble(load_scene(None, {"run.duration_s": 0.002}))
    with pytest.raises(SolveFailed) as exc:
        run_assembled(_with_reed_zeta(asm, np.nan))
    msg = str(exc.value)
    assert "gave up" in msg and "not finite (NaN or inf)" in msg


def test_the_1d_model_fails_at_the_lift_bound(monkeypatch) -> None:
    import rom.baseline.events as ev
    import rom.baseline.model1d as m1

    real = ev.solve_ivp

    def runaway(*args, **kwargs):
        sol = real(*args, **kwargs)
        sol.y[0, -1] = 1.0  # finite, but 1 m of lift
        return sol

    monkeypatch.setattr(ev, "solve_ivp", runaway)
    sc = load_scene(None, {"fidelity.model": "1d", "run.duration_s": 0.002})
    with pytest.raises(SolveFailed, match=r"lift reached 1 m, beyond the bound"):
        m1.simulate_1d(sc)


# ---------------------------------------------------------------------------
# ranges of the keys that can collapse the step
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(("key", "value", "allowed"), [
    ("contact.penetration_tolerance_m", 0.3e-6, ">= 1e-06 and <= 0.0001"),
    ("contact.penetration_tolerance_m", 1e-3, "<= 0.0001"),
    ("contact.stiffness_n_m25", 1e8, ">= 1e+09 and <= 1e+15"),
    ("contact.stiffness_n_m25", 1e16, "<= 1e+15"),
    ("run.output_interval_s", 1e-9, ">= 1e-08"),
    ("run.max_step_s", 1e-16, ">= 1e-08"),
    ("run.rtol", 1e-13, ">= 1e-12 and <= 0.1"),
    ("run.rtol", 0.5, "<= 0.1"),
    ("initial.bore_velocity_m_s", 1e6, "<= 50"),
    ("initial.bore_velocity_m_s", -1e6, ">= -50 and <= 50"),
    ("run.max_steps", -1, ">= 0"),
])
def test_keys_that_collapse_the_step_have_ranges(key: str, value: float, allowed: str) -> None:
    with pytest.raises(SceneError) as exc:
        load_scene(None, {key: value})
    msg = str(exc.value)
    assert f"{key} = {value!r} is out of range: allowed {allowed} (" in msg
    # the description says why the bound is where it is
    assert re.search(r"(At least|At most|Within|Must)", msg), msg


def test_the_cli_refuses_a_tiny_max_step_before_running(tmp_path, capsys) -> None:
    # before the ranges, run.max_step_s = 1e-16 ran on without end (killed after 120 s)
    out = tmp_path / "out"
    assert main(["run", "--out", str(out), "--set", "run.max_step_s=1e-16"]) == 2
    err = capsys.readouterr().err
    assert "run.max_step_s = 1e-16 is out of range" in err
    assert not out.exists()


# ---------------------------------------------------------------------------
# initial states inside a contact
# ---------------------------------------------------------------------------


def test_an_initial_lift_pressing_into_the_retainer_is_refused() -> None:
    # the compliant clamp's static shape touches the retainer next to its land edge
    # from about 0.31 mm bore lift on (0.49 x_max on the exponent-1.5 profile,
    # tools/calibrate_retainer_profile.py)
    sc = load_scene(None, {"source.kind": "free", "initial.bore_lift_m": 4e-4})
    with pytest.raises(SceneError) as exc:
        assemble(sc)
    msg = str(exc.value)
    assert "initial.bore_lift_m = 0.0004 starts the reed inside a contact" in msg
    assert "the retainer" in msg
    hi = float(msg.split("Allowed for this scene: >= 0 and <= ")[1].split(" m")[0])
    assert 0.0 < hi < 4e-4
    # the largest lift allowed starts free: no contact force in the first sample
    res = simulate(sc.with_changes({"initial.bore_lift_m": 0.999 * hi,
                                    "run.duration_s": 1e-4}))
    assert res.retainer_contact_points[0] == 0 and res.seat_contact_points[0] == 0


def test_an_initial_lift_below_the_seat_is_refused_by_both_models() -> None:
    sc = load_scene(None, {"source.kind": "free", "initial.bore_lift_m": -1e-5})
    with pytest.raises(SceneError, match="presses into the seat"):
        assemble(sc)
    with pytest.raises(SceneError, match=r"inside the seat.*allowed for this scene: >= 0"):
        simulate(sc.with_changes({"fidelity.model": "1d"}))


def test_without_seat_and_retainer_any_initial_lift_is_free() -> None:
    sc = load_scene("free-oscillation", {"initial.bore_lift_m": -0.2e-3})
    asm = assemble(sc)  # no contact to be inside
    assert asm.y0[0] != 0.0


# ---------------------------------------------------------------------------
# the 1D model honours contact.seat
# ---------------------------------------------------------------------------


def test_the_1d_model_without_seat_reports_no_seat_penetration(tmp_path, capsys) -> None:
    # free-oscillation has no seat: the reed swings 0.2 mm through the seat plane; before,
    # the 1D model reported that as a 188 um seat penetration and the CLI warned of it
    out = tmp_path / "out"
    assert main(["run", "free-oscillation", "--out", str(out), "--no-plots", "--set",
                 "fidelity.model=1d", "--set", "run.duration_s=0.005"]) == 0
    printed = capsys.readouterr().out
    assert "WARNING" not in printed
    import json

    s = json.loads((out / "summary.json").read_text())
    assert s["max_penetration_m"] == 0.0 and s["seat_impacts"] == 0
    from rom.api import read_result

    res = read_result(out / "result.h5")
    assert res.lift_m.min() < -0.1e-3  # it did swing through the seat plane
    assert res.stats["max_seat_penetration_m"] == 0.0 and res.stats["impacts_seat"] == 0


# ---------------------------------------------------------------------------
# every shipped warning is true: the table note
# ---------------------------------------------------------------------------


def test_a_reed_pressed_into_the_seat_at_dp_0_is_no_table_extrapolation() -> None:
    """A reed striking the seat at 0.5 m/s with no pressure: the bore lift goes below
    0 (into the seat) for many steps, but the table's lowest row is the closed valve
    (lift 0) and dp = 0: no coefficient outside the table is used, none is counted."""
    sc = load_scene(None, {"source.kind": "free", "initial.bore_velocity_m_s": -0.5,
                           "run.duration_s": 0.003})
    res = simulate(sc)
    assert res.stats["max_seat_penetration_m"] > 1e-7  # pressed in
    assert res.lift_m.min() < 0.0
    assert res.stats["table_out_of_range_steps"] == 0
    assert res.stats["extrapolation"] == {} and res.stats["extrapolation_notes"] == []
    assert np.all(res.dp_pa == 0.0)


def test_an_open_valve_below_the_lowest_dp_level_is_noted() -> None:
    """Below the table's lowest dp level the coefficients are held there, which the
    extrapolation record does not count (rom.transient.lookup.table_excess), although
    the CFD's coefficients still change with dp there: the note says how long the open
    valve ran below it, and which way the table's own trend between its two lowest
    levels says the held value errs at the lifts held. Synthetic: 10 samples of 1 ms,
    open in 6 of them, 4 of those at 0 < |dp| < 0.3 bar (one of them backflow), one
    closed and one at dp = 0; lifts 10-20 um."""
    from rom.transient.extrapolation import low_dp_note

    t = np.arange(10) * 1e-3
    lift = np.array([0, 1e-5, 2e-5, 2e-5, 2e-5, 1e-5, 1e-5, 0, 0, 0])
    dp = np.array([1e4, 1e4, 2e4, 5e4, -1e4, 0.0, 2.9e4, 1e4, 0, 0])
    dpg, lg = np.array([3e4, 6e4]), np.array([0.0, 1e-5, 2e-5, 1e-4])
    falling = np.array([[0.4, 0.5]] * 4)  # lower at the lowest level: falls towards low dp
    note = low_dp_note(t, lift, dp, dpg, lg, falling)
    assert len(note) == 1 and "0.3 bar" in note[0] and "(4 output samples)" in note[0]
    assert "about 4 ms" in note[0] and "-20.0 to -20.0 %" in note[0]
    assert "likely overstated" in note[0]
    rising = falling[:, ::-1]
    assert "likely understated" in low_dp_note(t, lift, dp, dpg, lg, rising)[0]
    # falling at 10 um, rising from 20 um: 2 of the 4 held samples each way
    mixed = np.array([[0.4, 0.5], [0.4, 0.5], [0.6, 0.5], [0.6, 0.5]])
    m = low_dp_note(t, lift, dp, dpg, lg, mixed)[0]
    assert "falls towards low dp at 50 % of those samples" in m and "by lift" in m
    assert low_dp_note(t, lift, 10 * dp + 3e4 * np.sign(dp), dpg, lg, falling) == []
    # a real surge: the 60 bar scene's opening and closing pass below 0.3 bar while open
    res = simulate(load_scene(None, {"run.duration_s": 0.012}))
    assert any("below the table's lowest dp level" in n
               for n in res.stats["extrapolation_notes"])


# ---------------------------------------------------------------------------
# the random-scene campaign's other findings, on the exponential core
# ---------------------------------------------------------------------------


def _modal_energy(res) -> np.ndarray:
    return 0.5 * np.sum(res.modal_reed_velocity ** 2
                        + (res.reed_omega_rad_s * res.modal_reed) ** 2, axis=1)


@pytest.mark.parametrize("rtol", [1e-3, 0.1])
def test_an_undamped_free_oscillation_keeps_its_energy_at_loose_tolerances(rtol: float
                                                                          ) -> None:
    """Found by the campaign on the former explicit core: an undamped free oscillation
    at rtol 1e-3 diverged to 3.8e12 m with exit code 0, and at rtol 0.1 the integrator
    gave up and wrote zero-filled series. The exponential core integrates a free mode
    exactly: each step multiplies its complex coordinate by exp(h lambda) (a few ulp),
    so over the 2500 steps of 50 ms the energy drifts by about 2500 x 4 ulp = 2e-12
    relative; 1e-10 allows 50 times that, at any tolerance."""
    res = simulate(load_scene("free-oscillation", {"reed.damping_ratio": 0.0,
                                                   "run.rtol": rtol}))
    e = _modal_energy(res)
    assert np.all(np.isfinite(e)) and e[0] > 0.0
    assert np.abs(e / e[0] - 1.0).max() < 1e-10
    assert np.abs(res.lift_m[-200:]).max() > 0.1e-3  # still swinging, not zero-filled


def test_a_surge_of_no_pressure_has_no_impacts() -> None:
    """Found by the campaign: with no pressure at all the surge scene reported 136 seat
    impacts (sub-nanometre integrator noise). Now the only load is the round-off of
    dp = p0 - p1 (p0 interpolated from a constant: <= 2 ulp of p0, 2.9e-11 Pa), i.e.
    <= 1.1e-15 N on the reed (test_transient's bound), which deflects the bore by at
    most twice that over the reed's bending stiffness (3 E I / L^3 = 430 N/m for the
    free neck, stiffer as mounted): 5e-18 m; 1e-16 m allows 20 times that. No impact is
    reported (the kernel's raw contact counter still sees those attometre touches:
    rom.results.impacts tells them from impacts)."""
    from rom.results.summary import summary

    res = simulate(load_scene("discharge-surge", {"source.surge_dp_max_pa": 0.0}))
    assert np.abs(res.lift_m).max() < 1e-16
    s = summary(res)
    assert s["impacts"] == 0 and s["seat_impacts"] == 0 and s["retainer_impacts"] == 0


def test_the_cli_refuses_a_start_inside_a_contact_before_running(tmp_path, capsys) -> None:
    out = tmp_path / "out"
    assert main(["run", "--out", str(out), "--set", "initial.bore_lift_m=4e-4"]) == 2
    captured = capsys.readouterr()
    assert "running" not in captured.out  # refused by the check before the run
    assert "initial.bore_lift_m = 0.0004 starts the reed inside a contact" in captured.err
    assert not out.exists()


@pytest.mark.parametrize("model", ["modal", "1d"])
def test_a_test_rig_beyond_the_tables_dp_fails_unless_extrapolation_is_allowed(model: str
                                                                                ) -> None:
    """tables.extrapolate = false refuses coefficients held at the table edge: a prescribed
    or surge source is refused before it runs; a test rig's dp is known only after, and
    its run went on, printed a note and exited 0 (review finding). At 300 bar the rig
    reaches about 10 bar in 10 ms, beyond the shipped table's 9 bar."""
    over = {"source.test_pressure_bar": 300.0, "run.duration_s": 0.01,
            "fidelity.model": model}
    with pytest.raises(SolveFailed, match=r"beyond the table's highest dp level .* "
                                          r"tables.extrapolate = false"):
        simulate(load_scene(None, over))
    res = simulate(load_scene(None, {**over, "tables.extrapolate": True}))
    assert res.stats["extrapolation"]["dp_high"]["count"] > 0
    assert res.dp_pa.max() > res.stats["extrapolation"]["dp_high"]["table_limit"]
