"""Discretisation convergence of the surge's opening (modes and contact points).

Independent criterion: a consistent discretisation converges, so the change of an
output between successive refinement levels must shrink (Roache, Verification and
Validation in Computational Science and Engineering: the basis of the grid
convergence index). Outputs, over the opening (0.03 s: surge at 6 ms): the maximum bore
lift of the default scene (60 bar: the reed pressed onto the retainer, where modes and
contact points matter most), and the frequency of the first opening interval (first
interval between lift maxima, ``interval_frequencies_hz[0]`` of the summary) of the
10 bar scene, whose reed oscillates all through its opening (since the seat acts on
its land only, the 60 bar reed reaches the retainer in one swing: no opening interval).

Noise floor: below it a difference is integrator noise, not discretisation error,
and need not shrink further. Each run reports its own global lift error estimate e
(``integrator_error_estimate_m``, the summed embedded error of the bore lift); two runs
differ by up to 2 e in lift. In frequency, a lift error dx shifts a maximum by about
dx / (omega A) (A the first oscillation's amplitude, omega = 2 pi f), and the
interval frequency by f^2 * 2 dt: floor 2 f^2 * 2 (2 e) / (omega A).
"""

from __future__ import annotations

import numpy as np
import pytest

from rom import load_scene, simulate, summary

DURATION = 0.03
# Constant refinement ratio 2, as the criterion presumes (Roache): with mixed ratios
# (4/6/8/12/16 before) a converging sequence can show a growing change only because a
# step refines more than the one before it.
REED_MODES = [4, 8, 16, 32]
# From the default's 48 up, at ratio 2 (before the land-only seat, the 60 bar first
# opening interval was not in the asymptotic range below 96 points).
CONTACT_POINTS = [48, 96, 192]
FIRST_AMPLITUDE_M = 5e-5  # of the 10 bar first opening oscillation (lift plot, zoom)


def _outputs(overrides: dict) -> tuple[float, float, float]:
    """Max lift of the default scene, first opening interval frequency of the 10 bar
    scene, and the larger of the two runs' lift error estimates."""
    s60 = summary(simulate(load_scene(None, {"run.duration_s": DURATION, **overrides})))
    s10 = summary(simulate(load_scene("discharge-10bar",
                                      {"run.duration_s": DURATION, **overrides})))
    assert s10["interval_frequencies_hz"], "the 10 bar reed must oscillate while opening"
    e = max(s60["integrator_error_estimate_m"], s10["integrator_error_estimate_m"])
    return s60["max_lift_m"], s10["interval_frequencies_hz"][0], e


def _floors(out: list[tuple[float, float, float]]) -> tuple[float, float]:
    """The noise floors of lift and frequency (module docstring) from the runs' own
    error estimates."""
    e = max(o[2] for o in out)
    f = max(o[1] for o in out)
    dt = 2 * e / (2 * np.pi * f * FIRST_AMPLITUDE_M)
    return 2 * e, 2 * f**2 * dt


def _assert_shrinking(values: list[float], floor: float, what: str) -> None:
    d = np.abs(np.diff(values))
    for k in range(len(d) - 1):
        assert d[k + 1] < d[k] or d[k + 1] < floor, (
            f"{what}: change between levels grows: {d.tolist()} (values {values})")


@pytest.mark.slow
def test_converges_with_reed_modes() -> None:
    """Measured (modes 4/8/16/32, 48 contact points, land-only seat): max lift at 60 bar
    641.521/641.726/641.714/641.714 um (changes 0.20, 0.011, 0.0001 um); first interval
    at 10 bar 788.96/788.97/788.97/788.98 Hz (changes at most 0.01 Hz, below the noise
    floor of about 0.1 Hz: off the retainer the first mode alone sets it)."""
    out = [_outputs({"fidelity.reed_modes": n}) for n in REED_MODES]
    floor_lift, floor_freq = _floors(out)
    _assert_shrinking([o[0] for o in out], floor_lift, "max lift vs reed modes")
    _assert_shrinking([o[1] for o in out], floor_freq, "first interval frequency vs modes")


@pytest.mark.slow
def test_converges_with_contact_points() -> None:
    """Measured (points 48/96/192, land-only seat): max lift at 60 bar
    641.726/641.735/641.737 um (changes 0.009, 0.002 um); first interval at 10 bar
    788.97/788.89/788.87 Hz (changes 0.08, 0.02 Hz). Levels from the default's 48 up to
    192: both outputs shrink. For the record, the 10 bar first interval at 24 and 384
    points: 789.16 and 788.86 Hz."""
    out = [_outputs({"fidelity.contact_points": n}) for n in CONTACT_POINTS]
    floor_lift, floor_freq = _floors(out)
    _assert_shrinking([o[0] for o in out], floor_lift, "max lift vs contact points")
    _assert_shrinking([o[1] for o in out], floor_freq, "first interval frequency vs points")
