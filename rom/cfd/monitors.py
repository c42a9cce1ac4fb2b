"""Readers of a case's monitors: function-object series and the solver log's residuals.

* ``postProcessing/<name>/0/surfaceFieldValue.dat`` (and ``volFieldValue.dat``): one
  value per iteration or time step (:func:`read_series`);
* ``postProcessing/<name>/0/force.dat``: a v1912 ``forces`` function object
  (:func:`read_force_history`);
* ``log.rhoPimpleFoam``: first initial residual of every equation per iteration and the
  execution time (:func:`read_residuals`).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

__all__ = ["read_force_history", "read_residuals", "read_series"]

_SOLVING = re.compile(r"Solving for (\w+), Initial residual = ([-+0-9.eE]+)")


def read_series(path: Path) -> np.ndarray:
    """Two-column (time, value) function-object file, ``#`` comments skipped.

    Parameters
    ----------
    path : Path
        ``surfaceFieldValue.dat``.

    Returns
    -------
    np.ndarray
        (n, 2) array; if a run was restarted, later rows replace earlier ones.
    """
    rows: dict[float, float] = {}
    for line in Path(path).read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        parts = line.split()
        rows[float(parts[0])] = float(parts[1])
    if not rows:
        return np.empty((0, 2))
    t = np.array(sorted(rows))
    return np.column_stack([t, [rows[x] for x in t]])


def read_force_history(path: Path, component: int = 1) -> np.ndarray:
    """(time, total force component) from a v1912 ``forces`` ``force.dat``.

    Parameters
    ----------
    path : Path
        ``force.dat`` (columns time, (total), (pressure), (viscous)).
    component : int
        0, 1, 2 for x, y, z (y is the valve axis).

    Returns
    -------
    np.ndarray
        (n, 2) array.
    """
    rows: dict[float, float] = {}
    for line in Path(path).read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        parts = line.replace("(", " ").replace(")", " ").split()
        rows[float(parts[0])] = float(parts[1 + component])
    t = np.array(sorted(rows))
    return np.column_stack([t, [rows[x] for x in t]]) if rows else np.empty((0, 2))


def read_residuals(log: Path) -> tuple[dict[str, list[float]], float]:
    """First initial residual of every equation per iteration, and the execution time.

    Parameters
    ----------
    log : Path
        Solver log.

    Returns
    -------
    tuple of (dict, float)
        Field -> list of residuals (one per iteration), and the last ``ExecutionTime`` [s]
        (NaN if absent).
    """
    history: dict[str, list[float]] = {}
    seen: set[str] = set()
    exec_time = math.nan
    for line in Path(log).read_text(errors="replace").splitlines():
        if line.startswith("Time = "):
            seen = set()
        elif line.startswith("ExecutionTime"):
            exec_time = float(line.split()[2])
        else:
            m = _SOLVING.search(line)
            if m and m.group(1) not in seen:
                seen.add(m.group(1))
                history.setdefault(m.group(1), []).append(float(m.group(2)))
    return history, exec_time
