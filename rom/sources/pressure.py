"""Pressure sources upstream of the reed.

* ``prescribed``: p0(t) from a CSV file (columns ``t_s,p0_pa``).
* ``surge``: a smooth analytic surge (sin^2 rise, hold, sin^2 fall).
* ``test_rig``: the nitrogen test rig: a supply held at the test pressure by the
  decompression valve (effective orifice), a line volume, the solenoid valve
  (open for ``solenoid_duration_s`` from ``solenoid_open_s``), the valve
  chamber, the reed valve and ambient. Line and chamber are isothermal at the
  gas temperature (the thermocouple reading), real-gas p(rho) from CoolProp.
  Throttling in both valves is what keeps the chamber far below the test
  pressure; the line empties during the surge, so the chamber pressure peaks
  and falls while the solenoid is still open, and a higher test pressure stores
  more gas, so the open period grows with it.
* ``free``: no flow, dp = 0; the reed starts from ``initial.*``.

The transient kernel evaluates the test rig itself (its volumes are states);
this module prepares the parameters and the tabulated p0(t) of the others.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rom.scene import Scene, SceneError

KIND_CODES = {"free": 0, "prescribed": 1, "surge": 1, "test_rig": 2}


@dataclass(frozen=True)
class SourceArrays:
    """What the kernel needs: a kind code and a p0(t) table (unused for the rig)."""

    kind_code: int
    t_s: np.ndarray
    p0_pa: np.ndarray


def surge_p0(scene: Scene, t_s: np.ndarray) -> np.ndarray:
    """Analytic surge p0(t) = p1 + dp_max * envelope(t), smooth (C1) everywhere."""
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


def read_pressure_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Read ``t_s,p0_pa`` columns; refuse non-increasing times or bad numbers."""
    if not path.exists():
        raise SceneError(f"source.csv = '{path}': file does not exist")
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows or [c.strip() for c in rows[0][:2]] != ["t_s", "p0_pa"]:
        raise SceneError(f"source.csv = '{path}': first line must be the header 't_s,p0_pa'")
    try:
        data = np.array([[float(r[0]), float(r[1])] for r in rows[1:] if r], dtype=float)
    except (ValueError, IndexError) as exc:
        raise SceneError(f"source.csv = '{path}': not two numeric columns ({exc})") from None
    if len(data) < 2:
        raise SceneError(f"source.csv = '{path}': needs at least two rows of data")
    t, p = data[:, 0], data[:, 1]
    if not np.all(np.isfinite(data)):
        raise SceneError(f"source.csv = '{path}': contains NaN or inf")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        raise SceneError(f"source.csv = '{path}': t_s must increase, row {bad[0] + 2} does not")
    if np.any(p <= 0):
        raise SceneError(f"source.csv = '{path}': p0_pa must be > 0 (absolute pressure)")
    return t, p


def source_arrays(scene: Scene) -> SourceArrays:
    kind = scene.source.kind
    if kind == "prescribed":
        t, p = read_pressure_csv(scene.base_dir / scene.source.csv)
    elif kind == "surge":
        t = np.linspace(0.0, scene.run.duration_s, max(2001, int(scene.run.duration_s / 1e-5)))
        p = surge_p0(scene, t)
    else:
        t = np.array([0.0, 1.0])
        p = np.full(2, scene.gas.ambient_pressure_pa)
    return SourceArrays(KIND_CODES[kind], t, p)


def test_pressure_abs_pa(scene: Scene) -> float:
    """Absolute supply pressure: the test pressure is a gauge reading."""
    return scene.gas.ambient_pressure_pa + scene.source.test_pressure_bar * 1e5


def max_source_pressure_pa(scene: Scene) -> float:
    """Highest pressure any volume can reach (sizes the gas tables)."""
    if scene.source.kind == "test_rig":
        return test_pressure_abs_pa(scene)
    return float(source_arrays(scene).p0_pa.max())
