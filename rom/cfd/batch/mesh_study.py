"""The mesh study of a batch: the same (lift, dp) points on coarser meshes, and the
table's per-point uncertainty from them (``flapper tables build --mesh-study``).

Each coarser resolution factor r is a batch of its own in ``<work>/mesh_res<r>/`` (case
folders named as the table's, ``L00_dp00`` ...; ``r`` written as
:func:`rom.cfd.settings.resolution_text` writes it), with every option of the table's
batch but the resolution: chains in dp, time averages, retries, resume.  So a rerun
resumes a study, and a later, larger study (another factor added) reuses every finished
case of the factors it shares; a finished case of other settings is refused, as in any
batch.  The table's own cases are never touched.  Each study batch also leaves its
table as ``<work>/mesh_res<r>/table.h5`` for inspection (``flapper tables show``).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rom.cfd.batch.levels import check_levels
from rom.cfd.batch.records import TIME_AVERAGE_DIR, BatchError, CaseResult
from rom.cfd.settings import FORMAL_ORDER, MIN_RESOLUTION, Scheme, resolution_text
from rom.tables.schema import LookupTable
from rom.tables.uncertainty_schema import UNCERTAINTY_QUANTITIES, MeshUncertainty

__all__ = ["MESH_DIM", "core_hours", "logged_cpu_hours", "mesh_study_dir", "parse_mesh_study",
           "study_uncertainty"]

MESH_DIM: dict[str, int] = {"axisymmetric": 2, "flapper3d": 3}
"""Dimension of each case kind's mesh for the cell size ``h = (domain / N)**(1/d)``: the
axisymmetric wedge is one cell thick (its cells are those of the 2D slab)."""


def mesh_study_dir(work_dir: Path, resolution: float) -> Path:
    """The batch folder of a study mesh: ``<work>/mesh_res<resolution>``."""
    return Path(work_dir) / f"mesh_res{resolution_text(resolution)}"


def parse_mesh_study(value: str | Sequence[float], table_resolution: float
                     ) -> tuple[float, ...]:
    """The study's resolution factors, finest first, from ``0.707,0.5`` or numbers.

    Raises
    ------
    BatchError
        Naming ``--mesh-study``, the value and what is allowed: distinct factors in
        [MIN_RESOLUTION, table resolution).
    """
    if isinstance(value, str):
        try:
            vals = [float(v) for v in value.split(",") if v.strip()]
        except ValueError:
            raise BatchError(f"--mesh-study {value!r}: expected comma-separated resolution "
                             "factors, e.g. 0.707,0.5") from None
    else:
        vals = [float(v) for v in value]
    shown = repr(value)
    res = sorted(set(vals), reverse=True)
    if not res or len(res) != len(vals):
        raise BatchError(f"--mesh-study {shown}: allowed one or more distinct factors")
    check_levels(res[::-1], "mesh-study", shown)  # finite, > 0
    bad = [r for r in res if not MIN_RESOLUTION <= r < table_resolution]
    if bad:
        raise BatchError(f"--mesh-study {shown}: {bad[0]!r} is not coarser than the table's "
                         f"--resolution {table_resolution:g}: allowed factors in "
                         f"[{MIN_RESOLUTION:g}, {table_resolution:g})")
    return tuple(res)


def _values(table: LookupTable, q: str) -> np.ndarray:
    """(n, m) the table's quantity, NaN where the point is not converged."""
    return np.where(table.converged, np.asarray(getattr(table, q), float), np.nan)


def study_uncertainty(table: LookupTable, results: list[list[CaseResult]],
                      study: Sequence[tuple[float, LookupTable, list[list[CaseResult]]]],
                      *, resolution: float, kind: str, scheme: Scheme) -> MeshUncertainty:
    """The per-point uncertainty of ``table`` (its batch's ``results``) from the study
    meshes ``(resolution, table, results)`` (:func:`rom.tables.uncertainty.mesh_uncertainty`).

    ``kind`` sets the cell size's dimension (:data:`MESH_DIM`), ``scheme`` the formal
    order (:data:`rom.cfd.settings.FORMAL_ORDER`)."""
    from rom.tables.uncertainty import mesh_uncertainty

    tables = [table, *(t for _, t, _ in study)]
    cells = np.stack([np.array([[r.n_cells for r in row] for row in res])
                      for res in (results, *(r for _, _, r in study))], axis=-1)
    values = {q: np.stack([_values(t, q) for t in tables], axis=-1)
              for q in UNCERTAINTY_QUANTITIES}
    return mesh_uncertainty(values, cells, (resolution, *(r for r, _, _ in study)),
                            dim=MESH_DIM[kind], formal_order=FORMAL_ORDER[scheme])


def core_hours(results: list[list[CaseResult]]) -> float:
    """Solver time of a batch's finished cases [core-h] (wall time x MPI ranks)."""
    return sum(r.wall_time_s * r.n_procs for row in results for r in row) / 3600.0


_EXECUTION_TIME = re.compile(rb"ExecutionTime = ([0-9.eE+-]+) s")


def logged_cpu_hours(folder: Path, n_procs: int = 1) -> float:
    """CPU time the solver logs of a batch folder report [h]: the last ``ExecutionTime``
    of every case's steady and time-averaged log, kept attempts (``<case>.unconverged*``)
    included, times the MPI ranks.

    Why beside :func:`core_hours`: wall time overstates the CPU on a shared machine (the
    3.8 mm axisymmetric batch: 16.1 core-h of wall time, 9.5 h in its logs). A lower bound
    still: a rerun overwrites its case's earlier log."""
    total = 0.0
    for case_dir in Path(folder).glob("L*_dp*"):
        for log in (case_dir / "log.rhoPimpleFoam",
                    case_dir / TIME_AVERAGE_DIR / "log.rhoPimpleFoam"):
            if not log.is_file():
                continue
            with log.open("rb") as fh:  # the last ExecutionTime is near the end
                fh.seek(max(log.stat().st_size - 65536, 0))
                found = _EXECUTION_TIME.findall(fh.read())
            if found:
                total += float(found[-1])
    return total * n_procs / 3600.0
