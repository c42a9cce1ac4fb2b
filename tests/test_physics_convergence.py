"""Discretisation convergence of the default scene's opening (modes and contact points).

Independent criterion: a consistent discretisation converges, so the change of an
output between successive refinement levels must shrink (Roache, Verification and
Validation in Computational Science and Engineering: the basis of the grid
convergence index). Outputs: the maximum bore lift and the frequency of the first
opening interval (first interval between lift maxima, ``interval_frequencies_hz[0]``
of the summary), over the opening (0.03 s: surge at 6 ms, first retainer contacts).

Noise floor: below it a difference is integrator noise, not discretisation error,
and need not shrink further. Lift: 10 x ``run.atol_lift_m`` (1e-8 m). Frequency:
a lift error dx shifts a maximum by about dx / (omega A) (A ~ 0.1 mm the first
oscillation's amplitude, omega = 2 pi 1.6 kHz): 1e-8 s for dx = 1e-8 m, and the
interval frequency by f^2 * 2 dt = 0.05 Hz.
"""

from __future__ import annotations

import numpy as np
import pytest

from rom import load_scene, simulate, summary

DURATION = 0.03
REED_MODES = [4, 6, 8, 12, 16]
CONTACT_POINTS = [12, 24, 48, 96]
FREQ_FLOOR_HZ = 0.05


def _outputs(overrides: dict) -> tuple[float, float]:
    sc = load_scene(None, {"run.duration_s": DURATION, **overrides})
    s = summary(simulate(sc))
    assert s["interval_frequencies_hz"], "the reed must oscillate during the opening"
    return s["max_lift_m"], s["interval_frequencies_hz"][0]


def _assert_shrinking(values: list[float], floor: float, what: str) -> None:
    d = np.abs(np.diff(values))
    for k in range(len(d) - 1):
        assert d[k + 1] < d[k] or d[k + 1] < floor, (
            f"{what}: change between levels grows: {d.tolist()} (values {values})")


@pytest.mark.slow
def test_converges_with_reed_modes() -> None:
    """Measured (modes 4/6/8/12/16): max lift 658.98/659.61/659.85/659.91/659.90 um
    (changes 0.63, 0.23, 0.059, 0.006 um); first interval 1646.3/1611.2/1616.1/
    1616.3/1616.4 Hz (changes 35, 4.9, 0.16, 0.10 Hz)."""
    floor_lift = 10 * load_scene().run.atol_lift_m
    out = [_outputs({"fidelity.reed_modes": n}) for n in REED_MODES]
    _assert_shrinking([o[0] for o in out], floor_lift, "max lift vs reed modes")
    _assert_shrinking([o[1] for o in out], FREQ_FLOOR_HZ, "first interval frequency vs modes")


@pytest.mark.slow
def test_converges_with_contact_points() -> None:
    """Measured (points 12/24/48/96): max lift 660.27/659.85/659.97/659.92 um
    (changes 0.42, 0.12, 0.046 um); first interval 1610.7/1616.1/1619.7/1619.7 Hz
    (changes 5.4, 3.6, 0.025 Hz)."""
    floor_lift = 10 * load_scene().run.atol_lift_m
    out = [_outputs({"fidelity.contact_points": n}) for n in CONTACT_POINTS]
    _assert_shrinking([o[0] for o in out], floor_lift, "max lift vs contact points")
    _assert_shrinking([o[1] for o in out], FREQ_FLOOR_HZ, "first interval frequency vs points")
