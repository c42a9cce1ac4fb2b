"""Calibration of the reed's mounting against the published modal figures.

Published (``valve_facts.md``, discharge reed 0.25 mm): free first mode measured
366 Hz, FEA 400 Hz; mounted (the retainer land shortening the free length) FEA
829 Hz. Both FEA figures are rigid-clamp figures, so the free length and the land
length are calibrated to them with a rigid clamp (``reed.clamp_effective_length_m
= 0``); the clamp's effective length ``l_c`` is then calibrated so that the free
first mode is the measured one. Gas added mass and damping lower the free
frequency by at most about 0.3 % (issue 13), so the structure carries the rest of
the 9 % and ``l_c`` absorbs those 0.3 % too. The mounted first mode with the
compliant clamp is a prediction (no measurement of it is published).

Each function returns the unrounded value; the scene stores it rounded, and the
tool ``tools/calibrate_mount.py`` prints both with the frequency the rounded value
gives.
"""

from __future__ import annotations

import scipy.optimize

from rom.scene import Scene
from rom.structure.bodies import reed_body

MEASURED_FREE_HZ = 366.0
FEA_FREE_HZ = 400.0
FEA_MOUNTED_HZ = 829.0
# Brent's method stops when the bracket is below this (relative to the value): far
# below the scene's 4-5 printed digits.
XTOL_REL = 1e-10


def first_mode_hz(scene: Scene, *, mounted: bool) -> float:
    """First natural frequency of the reed, free (valve-plate clamp only) or mounted."""
    return float(reed_body(scene, 1, mounted=mounted).modes.freq_hz[0])


def _solve(scene: Scene, key: str, lo: float, hi: float, target_hz: float, *,
           mounted: bool) -> float:
    def residual(x: float) -> float:
        return first_mode_hz(scene.with_changes({key: x}), mounted=mounted) - target_hz

    r_lo, r_hi = residual(lo), residual(hi)
    if r_lo * r_hi > 0.0:
        raise ValueError(f"{key}: the first {'mounted' if mounted else 'free'} mode is "
                         f"{r_lo + target_hz:.6g} Hz at {lo!r} and {r_hi + target_hz:.6g} Hz at "
                         f"{hi!r}: {target_hz:g} Hz is not in between")
    return float(scipy.optimize.brentq(residual, lo, hi, xtol=XTOL_REL * hi, rtol=XTOL_REL))


def calibrate_free_length(scene: Scene, target_hz: float = FEA_FREE_HZ) -> float:
    """``reed.free_length_m`` whose free first mode is ``target_hz`` with a rigid clamp."""
    rigid = scene.with_changes({"reed.clamp_effective_length_m": 0.0})
    r, v = scene.reed, scene.valve
    # Shortest reed the scene allows (seat beyond the clamp) to 4 times the scene's.
    lo = 0.5 * (r.head_diameter_m + v.seat_outer_diameter_m) * 1.001
    if rigid.retainer.present:
        lo = max(lo, rigid.retainer.land_length_m + 0.5 * (r.head_diameter_m
                                                            + v.seat_outer_diameter_m) * 1.001)
    return _solve(rigid, "reed.free_length_m", lo, 4.0 * r.free_length_m, target_hz,
                  mounted=False)


def calibrate_land_length(scene: Scene, target_hz: float = FEA_MOUNTED_HZ) -> float:
    """``retainer.land_length_m`` whose mounted first mode is ``target_hz`` with a rigid clamp."""
    rigid = scene.with_changes({"reed.clamp_effective_length_m": 0.0,
                                "retainer.present": True})
    r, v = scene.reed, scene.valve
    hi = (r.free_length_m - 0.5 * r.head_diameter_m - 0.5 * v.seat_outer_diameter_m) * 0.999
    return _solve(rigid, "retainer.land_length_m", 0.0, hi, target_hz, mounted=True)


def calibrate_clamp_length(scene: Scene, target_hz: float = MEASURED_FREE_HZ) -> float:
    """``reed.clamp_effective_length_m`` whose free first mode is ``target_hz``.

    The free first mode falls monotonically from its rigid-clamp value as ``l_c``
    grows (the clamp spring softens), so the root is unique in ``(0, free length]``.
    """
    return _solve(scene, "reed.clamp_effective_length_m", 0.0, scene.reed.free_length_m,
                  target_hz, mounted=False)
