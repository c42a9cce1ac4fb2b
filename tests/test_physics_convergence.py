"""Discretisation convergence of the surge (modes and contact points).

Independent criterion: a consistent discretisation converges, so the change of an
output between successive refinement levels must shrink (Roache, Verification and
Validation in Computational Science and Engineering: the basis of the grid
convergence index). Outputs: the maximum bore lift of the default scene (60 bar: the
reed pressed onto the retainer, where modes and contact points matter most) and the
frequency of its first closing interval (the reed leaving the retainer, 110 ms), from
one 0.12 s run; and the frequency of the first opening interval of the 10 bar scene
(0.03 s), whose reed oscillates all through its opening (since the seat acts on its
land only, the 60 bar reed reaches the retainer in one swing: no opening interval).
Intervals: ``closing_interval_frequencies_hz`` / ``opening_interval_frequencies_hz`` of
the summary. The runs use rtol 1e-7, atol 1e-11 m (the full-order reference's), so that
the integrator's noise lies below the changes tested.

Noise floor: below it a difference is integrator noise, not discretisation error,
and need not shrink further. Each run reports its own global lift error estimate e
(``integrator_error_estimate_m``, the summed embedded error of the bore lift); two runs
differ by up to 2 e in lift. In frequency, a lift error dx shifts a maximum by about
dx / (omega A) (A the oscillation's amplitude, omega = 2 pi f), and the interval
frequency by f^2 * 2 dt: floor 2 f^2 * 2 (2 e) / (omega A). Each output's floor comes
from the estimates of the runs it was read from.
"""

from __future__ import annotations

import numpy as np
import pytest

from rom import load_scene, simulate, summary

TIGHT = {"run.rtol": 1e-7, "run.atol_lift_m": 1e-11}
# Constant refinement ratio 2, as the criterion presumes (Roache): with mixed ratios
# (4/6/8/12/16 before) a converging sequence can show a growing change only because a
# step refines more than the one before it.
REED_MODES = [4, 8, 16, 32]
# From the default's 48 up, at ratio 2.
CONTACT_POINTS = [48, 96, 192]
#: the oscillations' amplitudes for the frequency floors (lift plots, zoomed): the 60 bar
#: closing one and the 10 bar opening one, both about 50 um
AMPLITUDE_M = 5e-5


def _outputs(overrides: dict) -> dict[str, tuple[float, float]]:
    """Each output with its run's lift error estimate."""
    s60 = summary(simulate(load_scene(None, {"run.duration_s": 0.12, **TIGHT, **overrides})))
    s10 = summary(simulate(load_scene("discharge-10bar",
                                      {"run.duration_s": 0.03, **TIGHT, **overrides})))
    assert s60["closing_interval_frequencies_hz"], "the 60 bar reed must ring as it leaves"
    assert s10["opening_interval_frequencies_hz"], "the 10 bar reed must oscillate opening"
    e60, e10 = s60["integrator_error_estimate_m"], s10["integrator_error_estimate_m"]
    return {"max lift": (s60["max_lift_m"], e60),
            "60 bar first closing interval": (s60["closing_interval_frequencies_hz"][0], e60),
            "10 bar first opening interval": (s10["opening_interval_frequencies_hz"][0], e10)}


def _floor(what: str, out: list[dict[str, tuple[float, float]]]) -> float:
    """The noise floor of one output (module docstring) from its runs' estimates."""
    e = max(o[what][1] for o in out)
    if what == "max lift":
        return 2 * e
    f = max(o[what][0] for o in out)
    dt = 2 * e / (2 * np.pi * f * AMPLITUDE_M)
    return 2 * f**2 * dt


def _check(out: list[dict[str, tuple[float, float]]], levels: str) -> None:
    for what in out[0]:
        _assert_shrinking([o[what][0] for o in out], _floor(what, out), f"{what} vs {levels}")


def _assert_shrinking(values: list[float], floor: float, what: str) -> None:
    d = np.abs(np.diff(values))
    for k in range(len(d) - 1):
        assert d[k + 1] < d[k] or d[k + 1] < floor, (
            f"{what}: change between levels grows: {d.tolist()} (values {values})")


@pytest.mark.slow
def test_converges_with_reed_modes() -> None:
    """Measured (modes 4/8/16/32, 48 contact points, annular seat film, rtol 1e-7): max
    lift 641.5211/641.7256/641.7143/641.7143 um (changes 0.20, 0.011, 0.0001 um); 60 bar
    first closing interval 735.842/735.644/735.603/735.602 Hz (changes 0.20, 0.042, 0.001
    Hz); 10 bar first opening interval 786.449/786.387/786.366/786.364 Hz (changes 0.062,
    0.022, 0.0015 Hz). Floors about 0.003 um and 0.01 Hz."""
    _check([_outputs({"fidelity.reed_modes": n}) for n in REED_MODES], "reed modes")


@pytest.mark.slow
def test_converges_with_contact_points() -> None:
    """Measured (points 48/96/192): max lift 641.7256/641.7350/641.7371 um (changes 0.009,
    0.002 um); 60 bar first closing interval 735.644/735.459/735.479 Hz (changes 0.185,
    0.020 Hz); 10 bar first opening interval 786.387/786.373/786.381 Hz (changes 0.014,
    0.007 Hz). Levels from the default's 48 up to 192: every output shrinks."""
    _check([_outputs({"fidelity.contact_points": n}) for n in CONTACT_POINTS],
           "contact points")
