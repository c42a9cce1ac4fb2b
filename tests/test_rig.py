"""The test-rig source reproduces the published maximum pressure differences."""

from __future__ import annotations

import pytest

from rom import load_scene, simulate

# valve_facts.md: test pressure -> max dp, and half a unit in the last quoted digit
# of each published value (its stated precision). The rig has four fitted parameters
# for four maxima and the 60 bar peak time (tools/calibrate_rig.py, with the CFD
# table and the compliant reed clamp); the least-squares fit leaves residuals of
# +0.0/+0.5/-0.9/+0.6 %.
PUBLISHED = [(10, 0.47, 0.005), (30, 1.4, 0.05), (60, 3.4, 0.05), (120, 7.6, 0.05)]


@pytest.mark.calibration
@pytest.mark.parametrize(("test_bar", "dp_bar", "half_digit"), PUBLISHED)
def test_max_dp_matches_published(test_bar, dp_bar, half_digit):
    """Calibration check: the rig was fitted to the published max dp 0.47/1.4/3.4/7.6 bar.

    Tolerance: the published values' own precision, half a unit in the last quoted
    digit (1.1 / 3.6 / 1.5 / 0.66 %): a fit cannot be asked to match rounded data
    better. The numerics add nothing visible: sampling the maximum every 5e-5 s
    instead of 1e-5 s changes it by <= 6e-7, rtol 1e-8 instead of 1e-5 by <= 5e-11.
    Measured: +0.01 / +0.45 / -0.91 / +0.55 %.
    """
    sc = load_scene(f"discharge-{test_bar}bar", {"run.duration_s": 0.04,
                                                 "run.output_interval_s": 5e-5})
    res = simulate(sc)
    assert res.dp_pa.max() / 1e5 == pytest.approx(dp_bar, abs=half_digit)


def test_surge_starts_at_solenoid_opening():
    res = simulate(load_scene(None, {"run.duration_s": 0.02}))
    t_first = res.t_s[res.dp_pa > 1e3][0]
    # The solenoid opens at 6 ms with a 1 ms sin^2 ramp: dp reaches 1 kPa within it
    # (a bracket from the scene's timing, not a numeric tolerance).
    assert 0.006 < t_first < 0.0075


def test_open_period_grows_with_test_pressure():
    # Published: more gas mass to expand at higher test pressure -> longer open period.
    from rom.results.summary import summary

    d = [summary(simulate(load_scene(f"discharge-{p}bar", {"run.output_interval_s": 5e-5})))
         for p in (10, 60)]
    assert d[1]["open_duration_s"] > d[0]["open_duration_s"]
    assert d[1]["mass_kg"] > d[0]["mass_kg"]
