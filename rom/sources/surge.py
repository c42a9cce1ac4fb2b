"""The analytic surge source: sin^2 rise, hold, sin^2 fall."""

from __future__ import annotations

import numpy as np

from rom.scene import Scene


def surge_p0(scene: Scene, t_s: np.ndarray) -> np.ndarray:
    """Upstream pressure p0(t) = p1 + dp_max * envelope(t) [Pa], smooth (C1) everywhere.

    Parameters
    ----------
    scene : Scene
        Its ``source.surge_*`` keys and ``gas.ambient_pressure_pa``.
    t_s : numpy.ndarray
        Times [s].
    """
    s = scene.source
    t = np.asarray(t_s) - s.surge_start_s
    t_hold = s.surge_rise_s + s.surge_hold_s
    env = np.where(
        t <= 0.0, 0.0,
        np.where(t < s.surge_rise_s, np.sin(0.5 * np.pi * t / s.surge_rise_s) ** 2,
                 np.where(t <= t_hold, 1.0,
                          np.where(t < t_hold + s.surge_fall_s,
                                   np.cos(0.5 * np.pi * (t - t_hold) / s.surge_fall_s) ** 2,
                                   0.0))))
    return scene.gas.ambient_pressure_pa + s.surge_dp_max_pa * env
