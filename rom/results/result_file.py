"""Run results: the time series, the summary figures, and the HDF5/JSON writers."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from scipy.signal import find_peaks

from rom import __version__
from rom.atomic import atomic_path
from rom.scene import Scene

# Lift maxima closer than this (in lift) to their neighbouring minima are ripple,
# not oscillation: 1 um is ~0.15 % of the maximum lift, above integrator noise.
PEAK_PROMINENCE_M = 1e-6


@dataclass(frozen=True)
class Result:
    """Time series of one run (all SI) and run statistics.

    Every model level fills the same fields; modal arrays have zero columns
    where a level has no modes.
    """

    scene: Scene
    model: str
    t_s: np.ndarray
    lift_m: np.ndarray
    tip_lift_m: np.ndarray
    retainer_deflection_m: np.ndarray
    p0_pa: np.ndarray
    dp_pa: np.ndarray
    mdot_kg_s: np.ndarray
    mass_kg: np.ndarray
    seat_force_n: np.ndarray
    retainer_force_n: np.ndarray
    fluid_force_n: np.ndarray
    line_pressure_pa: np.ndarray
    modal_reed: np.ndarray
    modal_reed_velocity: np.ndarray
    modal_retainer: np.ndarray
    modal_retainer_velocity: np.ndarray
    reed_omega_rad_s: np.ndarray
    retainer_omega_rad_s: np.ndarray
    stats: dict[str, Any] = field(default_factory=dict)
    table_sha256: str = ""
    wall_time_s: float = 0.0


def open_threshold_m(scene: Scene) -> float:
    """Lift above which the valve counts as open: 1 % of the maximum lift."""
    return 0.01 * scene.retainer.lift_at_bore_m


def interval_frequencies(t_s: np.ndarray, lift_m: np.ndarray, threshold_m: float
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Oscillation frequency per interval between successive lift maxima.

    Returns the interval mid-times and ``1 / interval``. Only maxima of the open
    valve with at least ``PEAK_PROMINENCE_M`` prominence count.
    """
    peaks, _ = find_peaks(lift_m, prominence=PEAK_PROMINENCE_M)
    peaks = peaks[lift_m[peaks] > threshold_m]
    if len(peaks) < 2:
        return np.zeros(0), np.zeros(0)
    # Parabolic refinement of each maximum: removes the output-interval quantisation.
    inner = (peaks > 0) & (peaks < len(lift_m) - 1)
    pk = peaks[inner]
    ym, y0, yp = lift_m[pk - 1], lift_m[pk], lift_m[pk + 1]
    den = ym - 2 * y0 + yp
    off = np.where(den < 0, 0.5 * (ym - yp) / np.where(den == 0, 1, den), 0.0)
    tp = t_s[pk] + np.clip(off, -0.5, 0.5) * (t_s[1] - t_s[0])
    if len(tp) < 2:
        return np.zeros(0), np.zeros(0)
    return 0.5 * (tp[1:] + tp[:-1]), 1.0 / np.diff(tp)


def summary(res: Result) -> dict[str, Any]:
    """The summary figures (the keys of ``--summary-json``)."""
    thr = open_threshold_m(res.scene)
    i_max = int(np.argmax(res.lift_m))
    open_idx = np.flatnonzero(res.lift_m > thr)
    open_dur = float(res.t_s[open_idx[-1]] - res.t_s[open_idx[0]]) if open_idx.size else 0.0
    t_int, f_int = interval_frequencies(res.t_s, res.lift_m, thr)
    st = res.stats
    return {
        "scene": res.scene.name,
        "model": res.model,
        "max_lift_m": float(res.lift_m[i_max]),
        "time_of_max_lift_s": float(res.t_s[i_max]),
        "max_retainer_deflection_m": float(np.max(res.retainer_deflection_m)),
        "open_duration_s": open_dur,
        "impacts": int(st.get("impacts_seat", 0) + st.get("impacts_retainer", 0)),
        "impacts_seat": int(st.get("impacts_seat", 0)),
        "impacts_retainer": int(st.get("impacts_retainer", 0)),
        "interval_frequencies_hz": [float(f) for f in f_int],
        "interval_times_s": [float(t) for t in t_int],
        "peak_mdot_kg_s": float(np.max(res.mdot_kg_s)),
        "mass_kg": float(res.mass_kg[-1]),
        "max_dp_pa": float(np.max(res.dp_pa)),
        "wall_time_s": float(res.wall_time_s),
        "n_steps": int(st.get("n_steps", 0)),
        "integrator_error_estimate_m": float(st.get("integrator_error_estimate_m", 0.0)),
        "max_penetration_m": float(max(st.get("max_seat_penetration_m", 0.0),
                                       st.get("max_retainer_penetration_m", 0.0))),
        "table_out_of_range_steps": int(st.get("table_out_of_range_steps", 0)),
    }


def write_json(path: str | os.PathLike[str], data: dict[str, Any]) -> Path:
    """Write JSON atomically (temp file + rename)."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2) + "\n")
    return Path(path)


SERIES = ("t_s", "lift_m", "tip_lift_m", "retainer_deflection_m", "p0_pa", "dp_pa",
          "mdot_kg_s", "mass_kg", "seat_force_n", "retainer_force_n", "fluid_force_n",
          "line_pressure_pa")


def write_result(path: str | os.PathLike[str], res: Result) -> Path:
    """Write the result HDF5 atomically: series, modal coordinates, scene, provenance."""
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        g = f.create_group("series")
        for name in SERIES:
            g.create_dataset(name, data=getattr(res, name), compression="gzip")
        if res.scene.outputs.modal_coordinates:
            m = f.create_group("modal")
            for name in ("modal_reed", "modal_reed_velocity", "modal_retainer",
                         "modal_retainer_velocity"):
                m.create_dataset(name, data=getattr(res, name), compression="gzip")
            m.create_dataset("reed_omega_rad_s", data=res.reed_omega_rad_s)
            m.create_dataset("retainer_omega_rad_s", data=res.retainer_omega_rad_s)
        f.attrs["scene_json"] = json.dumps(res.scene.to_dict())
        f.attrs["summary_json"] = json.dumps(summary(res))
        f.attrs["stats_json"] = json.dumps(res.stats)
        f.attrs["model"] = res.model
        f.attrs["table_file"] = str(res.scene.tables_path())
        f.attrs["table_sha256"] = res.table_sha256
        f.attrs["project_version"] = __version__
    return Path(path)


def read_result_series(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Read back the time series of a result file."""
    with h5py.File(path, "r") as f:
        return {k: f["series"][k][()] for k in f["series"]}
