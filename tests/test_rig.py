"""The test-rig source: the calibrated 60 bar surge, and what it predicts elsewhere."""

from __future__ import annotations

import pytest

from rom import load_scene, simulate


@pytest.mark.calibration
def test_60bar_max_dp_and_peak_time_are_the_calibration_targets():
    """Calibration check: the solenoid area and line volume were fitted (tools/calibrate_rig.py)
    to the published 60 bar max dp 3.4 bar and a pressure peak at 27 ms.

    Tolerance: the published value's own precision, half a unit in its last quoted digit
    (0.05 bar); the peak time to a fifth of a millisecond (the fit's tolerance; the output
    is sampled every 5e-5 s).
    """
    sc = load_scene("discharge-60bar", {"run.duration_s": 0.04, "run.output_interval_s": 5e-5})
    res = simulate(sc)
    assert res.dp_pa.max() / 1e5 == pytest.approx(3.4, abs=0.05)
    assert float(res.t_s[res.dp_pa.argmax()]) == pytest.approx(0.027, abs=2e-4)


def test_max_dp_rises_with_test_pressure():
    """A prediction, not a fit: nothing in the rig depends on the test pressure, and more
    supply pressure gives a higher chamber pressure (0.47/1.4/3.4/7.6 bar published; the
    model's errors are in the README)."""
    dp = [simulate(load_scene(f"discharge-{p}bar", {"run.duration_s": 0.04,
                                                    "run.output_interval_s": 5e-5})).dp_pa.max()
          for p in (10, 30, 60, 120)]
    assert all(b > a for a, b in zip(dp, dp[1:], strict=False))


def test_surge_starts_at_solenoid_opening():
    res = simulate(load_scene(None, {"run.duration_s": 0.02}))
    t_first = res.t_s[res.dp_pa > 1e3][0]
    # The solenoid opens at 6 ms with a 1 ms sin^2 ramp: dp reaches 1 kPa within it
    # (a bracket from the scene's timing, not a numeric tolerance).
    assert 0.006 < t_first < 0.0075


def test_open_period_grows_with_test_pressure():
    # Published: more gas mass to expand at higher test pressure -> longer open period.
    from rom.results.summary import summary

    # both runs last until the valve has closed: a duration cut by the run's end would
    # compare the runs' lengths, not the surges
    d = [summary(simulate(load_scene(f"discharge-{p}bar", {"run.output_interval_s": 5e-5,
                                                            "run.duration_s": 0.45})))
         for p in (10, 60)]
    assert not d[0]["open_at_end"] and not d[1]["open_at_end"]
    assert d[1]["open_duration_s"] > d[0]["open_duration_s"]
    assert d[1]["mass_kg"] > d[0]["mass_kg"]


def test_chamber_empties_after_the_solenoid_closes():
    """The solenoid shuts at 107 ms: from then on the chamber only drains, so dp falls
    monotonically (sampled every 1 ms, well above the reed's period)."""
    res = simulate(load_scene(None, {"run.output_interval_s": 1e-4}))
    after = res.dp_pa[(res.t_s >= 0.108)][::10]
    assert (after[1:] < after[:-1]).all()
    assert after[-1] < 0.05 * res.dp_pa.max()
