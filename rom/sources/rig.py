"""The nitrogen test rig: supply pressure, solenoid throttling and opening.

A supply held at the test pressure by the decompression valve (effective
orifice), a line volume, the solenoid valve (open for ``solenoid_duration_s``
from ``solenoid_open_s``), the valve chamber, the reed valve and ambient. Line
and chamber are isothermal at the gas temperature (the thermocouple reading),
real-gas p(rho) from CoolProp. Throttling in both valves is what keeps the
chamber far below the test pressure; the line empties during the surge, so the
chamber pressure peaks and falls while the solenoid is still open, and a higher
test pressure stores more gas, so the open period grows with it.

The transient kernel integrates the rig's volumes itself; this module holds the
rig's formulas so that the kernel, the 1D model and the calibration share them.
"""

from __future__ import annotations

import numpy as np

from rom.scene import Scene

THROTTLE_REFERENCE_BAR = 60.0
"""Test pressure (gauge) at which the solenoid's effective area is ``solenoid_area_m2``."""


def test_pressure_abs_pa(scene: Scene) -> float:
    """Absolute supply pressure [Pa]: the test pressure is a gauge reading."""
    return scene.gas.ambient_pressure_pa + scene.source.test_pressure_bar * 1e5


def effective_solenoid_area_m2(scene: Scene) -> float:
    """Effective flow area of the open solenoid at the scene's test pressure [m^2].

    ``solenoid_area_m2 * (test_pressure_bar / 60) ** throttle_exponent``: the
    empirical throttling of the hand-set decompression valve (see the scene key
    ``source.throttle_exponent``).
    """
    s = scene.source
    throttle = (s.test_pressure_bar / THROTTLE_REFERENCE_BAR) ** s.throttle_exponent
    return s.solenoid_area_m2 * throttle


def solenoid_opening(t_s: float, open_s: float, duration_s: float, ramp_s: float) -> float:
    """Opening fraction of the solenoid at ``t_s`` [-], 0 (shut) to 1 (open).

    sin^2 ramps of ``ramp_s`` at opening and closing, so the forcing stays smooth
    (C1) for the explicit integrator. Plain numpy on scalars so that numba can
    compile the same function for the kernel (:mod:`rom.transient.kernel`).

    Parameters
    ----------
    t_s : float
        Time [s].
    open_s : float
        Time the solenoid starts to open [s].
    duration_s : float
        Time from the start of opening to the start of closing [s].
    ramp_s : float
        Opening (and closing) time [s], > 0.
    """
    if t_s <= open_s or t_s >= open_s + duration_s + ramp_s:
        return 0.0
    if t_s < open_s + ramp_s:
        return np.sin(0.5 * np.pi * (t_s - open_s) / ramp_s) ** 2
    if t_s <= open_s + duration_s:
        return 1.0
    return np.cos(0.5 * np.pi * (t_s - open_s - duration_s) / ramp_s) ** 2
