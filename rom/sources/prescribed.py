"""The prescribed source: p0(t) read from a CSV file (columns ``t_s,p0_pa``)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from rom.scene import Scene, SceneError


def read_pressure_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Read ``t_s,p0_pa`` columns; refuse non-increasing times or bad numbers.

    Parameters
    ----------
    path : Path
        The CSV file (the scene key ``source.csv``, resolved).

    Returns
    -------
    t_s, p0_pa : numpy.ndarray
        Times [s] (strictly increasing) and absolute pressures [Pa] (> 0).

    Raises
    ------
    SceneError
        Naming ``source.csv``, the file and what is wrong with it.
    """
    if not path.exists():
        raise SceneError(f"source.csv = '{path}': file does not exist")
    if not path.is_file():
        raise SceneError(f"source.csv = '{path}': is a folder; allowed a CSV file with "
                         "columns t_s,p0_pa")
    try:
        with path.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"source.csv = '{path}': cannot be read as text ({exc})") from None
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


def prescribed_csv_path(scene: Scene) -> Path:
    """The scene's ``source.csv``, relative paths taken from the scene file's folder."""
    return scene.base_dir / scene.source.csv
