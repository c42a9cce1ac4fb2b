"""``flapper tables build`` as a function: a scene's CFD batch, run or resumed, into a table."""

from __future__ import annotations

import shutil
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from rom.cfd.averaging import MAX_WINDOW_FACTOR
from rom.cfd.batch.factory import case_factory
from rom.cfd.batch.mesh_study import (
    core_hours,
    logged_cpu_hours,
    mesh_study_dir,
    parse_mesh_study,
    study_uncertainty,
)
from rom.cfd.batch.metadata import table_metadata
from rom.cfd.batch.options import (
    averaging_of,
    check_positive_int,
    check_table_path,
    check_timeout,
    levels_of,
)
from rom.cfd.batch.persist import kept_here, restore_results
from rom.cfd.batch.persist import save_results as persist_results
from rom.cfd.batch.records import BatchError, CaseResult
from rom.cfd.batch.scheduler import run_batch
from rom.cfd.batch.table import assemble_table
from rom.cfd.commands import SlurmMissing
from rom.cfd.foam import openfoam_env
from rom.cfd.gas import perfect_gas
from rom.cfd.kind import CaseFactory
from rom.cfd.settings import (
    DEFAULT_SCHEME,
    DEFAULT_TURBULENCE,
    CaseKind,
    Scheme,
    Turbulence,
    WallFunction,
)
from rom.scene import Scene

__all__ = ["BuiltTable", "build_table", "openfoam_version"]


@dataclass(frozen=True)
class BuiltTable:
    """What :func:`build_table` produced.

    Attributes
    ----------
    table_path : Path
        The table file written.
    work_dir : Path
        The batch folder (one case folder per point).
    name : str
        The table's name.
    n_converged : int
        Points of the table usable (converged, or accepted time averages).
    n_points : int
        Points of the table (lifts x dp levels).
    n_time_averaged : int
        Of ``n_converged``, the points that are accepted time averages.
    openfoam_version : str
        The OpenFOAM version recorded in the table.
    core_hours : float
        Solver time of the table's cases [core-h] (wall time x MPI ranks).
    cpu_hours : float
        The CPU time their solver logs report [h]
        (:func:`rom.cfd.batch.mesh_study.logged_cpu_hours`).
    mesh_study : tuple of float
        Resolution factors of the mesh study (empty without one).
    study_converged, study_core_hours, study_cpu_hours : tuple
        Per study mesh: converged points, solver time [core-h] and logged CPU [h].
    n_with_uncertainty : int
        Points with a mesh-uncertainty estimate of both alpha and c_pv.
    save_error : str
        Why the batch's last save to ``save_results`` failed ("" if it did not, or
        without saving): the table is written, the saved copy is not up to date.
    """

    table_path: Path
    work_dir: Path
    name: str
    n_converged: int
    n_points: int
    n_time_averaged: int
    openfoam_version: str
    core_hours: float = 0.0
    cpu_hours: float = 0.0
    mesh_study: tuple[float, ...] = ()
    study_converged: tuple[int, ...] = ()
    study_core_hours: tuple[float, ...] = ()
    study_cpu_hours: tuple[float, ...] = ()
    n_with_uncertainty: int = 0
    save_error: str = ""

    @property
    def all_converged(self) -> bool:
        """Whether every point of the table converged."""
        return self.n_converged == self.n_points


def openfoam_version(env: dict[str, str]) -> str:
    """``v1912 (Debian <package version>)`` of the installed OpenFOAM package."""
    ver = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "openfoam"], env=env,
                         capture_output=True, text=True, check=False).stdout.strip()
    return f"v1912 (Debian {ver or 'unknown'})"


def build_table(
    scene: Scene,
    *,
    lifts: str | Sequence[float] | np.ndarray,
    dp: str | Sequence[float] | np.ndarray,
    case: CaseKind = "axisymmetric",
    jobs: int = 1,
    n_procs: int = 1,
    slurm: bool = False,
    resolution: float = 1,
    scheme: Scheme = DEFAULT_SCHEME,
    land_cells: int = 10,
    gap_cells: int | None = None,
    turbulence: Turbulence = DEFAULT_TURBULENCE,
    max_iter: int | None = None,
    corner_cell_ratio: float | None = None,
    corner_cell_m: float | None = None,
    max_co: float | None = None,
    cold_start_max_co: float | None = None,
    n_outer_correctors: int | None = None,
    wall_function: WallFunction | None = None,
    time_average_s: float | None = None,
    discard_s: float | None = None,
    time_average_max_co: float = 1.0,
    time_average_max_window: float = MAX_WINDOW_FACTOR,
    lts_mean_max_spread: float | None = None,
    lts_mean_min_iter: int | None = None,
    timeout_s: float = 1800.0,
    assemble_only: bool = False,
    reevaluate: bool = False,
    retry_failed: bool = False,
    rerun_errors: bool = False,
    chain_start_dp_pa: float | None = None,
    name: str | None = None,
    out: str | Path | None = None,
    work: str | Path | None = None,
    mesh_study: str | Sequence[float] | None = None,
    save_results: str | Path | None = None,
    progress: bool = True,
) -> BuiltTable:
    """Run (or resume) the CFD batch of ``scene`` and write its lookup table.

    Every argument is checked, and every case built, before anything runs.  Progress
    (the batch line, the progress bar, unconverged points) is printed as it happens.

    Parameters
    ----------
    scene : rom.scene.Scene
        Valve and reed geometry, gas (``gas.fluid``, ``gas.temperature_k``,
        ``gas.ambient_pressure_pa``) and structural model of the cases.
    lifts, dp : str or sequence of float
        Lift levels [m] and pressure differences [Pa]: numbers, or the CLI's text
        ``a,b,c`` / ``geom:START:STOP:N`` / ``lin:START:STOP:N``; finite, > 0, strictly
        increasing.
    case : {"axisymmetric", "flapper3d"}
        Case kind.
    jobs : int
        Cases running at once (>= 1).
    n_procs : int
        MPI ranks per case (>= 1; ``--np``).
    slurm : bool
        Run every OpenFOAM command as a Slurm job (needs ``salloc``).
    resolution, scheme, land_cells, gap_cells, turbulence, max_iter, corner_cell_ratio, \
max_co, cold_start_max_co, n_outer_correctors, wall_function
        Mesh and solver settings, see :func:`rom.cfd.batch.factory.case_factory` (None =
        the case kind's default).
    corner_cell_m : float or None
        Fixed corner cell size [m] at every lift (``--corner-cell-m``; exclusive with
        ``corner_cell_ratio``), recorded in the table's provenance.  A mesh study's
        coarser resolution ``r`` uses ``corner_cell_m * resolution / r`` (its corners
        coarsened like every other cell).
    time_average_s : float or None
        Continue unconverged steady cases for this physical time [s] and use accepted
        window means (:class:`rom.cfd.averaging.TimeAveraging`); None = no averaging.
    discard_s : float or None
        Start-up time left out of the means [s]; None = ``time_average_s / 3``.  Needs
        ``time_average_s``.
    time_average_max_co : float
        Courant number of the time-accurate continuation, in (0, 1].
    time_average_max_window : float
        With ``retry_failed``: the longest window a time average rejected for its drift
        alone is continued to, in units of its first window (>= 1; 1 = never), see
        :mod:`rom.cfd.batch.extension`.
    lts_mean_max_spread : float or None
        The LTS-mean rule (:mod:`rom.cfd.lts_mean`): an unconverged steady case whose
        inlet flow and force are flat to this relative spread over its last 10 % of
        iterations takes their means instead of a time average; needs ``time_average_s``
        (the others are still averaged). None: off.
    lts_mean_min_iter : int or None
        With the rule: a steady run stops as soon as it has run this many iterations
        and is flat to the rule's spread (:attr:`rom.cfd.averaging.TimeAveraging.
        lts_mean_min_iter`); None: it runs to ``max_iter``.
    timeout_s : float
        Wall-time limit per solver run [s], finite and > 0.
    assemble_only, reevaluate, retry_failed, rerun_errors : bool
        See :func:`rom.cfd.batch.scheduler.run_batch`.
    chain_start_dp_pa : float or None
        The dp level [Pa] each lift's chain starts from rest (one of ``dp``): up from it,
        then down from it by continuation (``run_batch``'s ``chain_start``); None: the
        lowest level.
    name : str or None
        Table name; None = ``<scene name>-<case>``.
    out : str or Path or None
        Table file; None = ``tables/<name>.h5``.
    work : str or Path or None
        Batch folder; None = ``runs/<name>`` (a rerun resumes it).
    save_results : str or Path or None
        Folder the batch's finished results are saved to as each case ends, and
        restored from before it starts (:mod:`rom.cfd.batch.persist`): the batch resumes
        on another machine from it (``tools/batch_results.py`` does the same by hand).
    mesh_study : str or sequence of float or None
        Coarser resolution factors (``"0.707,0.5"``): after the table's batch, the same
        points run on each of these meshes in ``<work>/mesh_res<r>/`` with the same
        options (:mod:`rom.cfd.batch.mesh_study`), and the table stores the per-point
        uncertainty they give (:mod:`rom.tables.uncertainty`).  The table is written
        before the study starts and again with the uncertainty at its end.
    progress : bool
        Show the progress bar.

    Returns
    -------
    BuiltTable
        The table file, the batch folder and how many points converged.

    Raises
    ------
    rom.cfd.batch.records.BatchError
        A bad option (named with its value and what is allowed: ``--np``, ``--jobs``,
        ``--timeout``, ``--out`` (a folder, or in a folder that is neither writable nor
        creatable), ``--lifts``, ``--dp``, ``--case``, ``--discard-s``,
        ``--time-average-s``, ``--time-average-max-co``, ``--time-average-max-window``,
        ``--mesh-study``), a gas the
        cases cannot model
        (``gas.fluid``), or a work folder of another batch.
    ValueError
        A case setting out of range (named by the case's field, e.g. ``resolution``).
    rom.cfd.foam.OpenFoamMissing
        OpenFOAM is not installed or not usable.
    rom.cfd.commands.SlurmMissing
        ``slurm`` without ``salloc`` on PATH.
    OSError
        The table or the work folder cannot be written.
    """
    from rom.tables.table_file import write_table

    check_positive_int(n_procs, "np", "MPI ranks per case")
    check_positive_int(jobs, "jobs", "cases at once")
    check_timeout(timeout_s)
    table_name = name or f"{scene.name}-{case}"
    out_path = Path(out) if out else Path("tables") / f"{table_name}.h5"
    check_table_path(out_path)
    lifts_m = levels_of(lifts, "lifts")
    dps_pa = levels_of(dp, "dp")
    g = scene.gas
    try:
        perfect_gas(g.fluid, g.temperature_k, g.ambient_pressure_pa)
    except ValueError as exc:
        raise BatchError(str(exc)) from None
    study = () if mesh_study is None else parse_mesh_study(mesh_study, resolution)

    def factory(res: float) -> CaseFactory:
        return case_factory(case, scene, resolution=res, scheme=scheme,
                            land_cells=land_cells, gap_cells=gap_cells,
                            turbulence=turbulence, max_iter=max_iter,
                            corner_cell_ratio=corner_cell_ratio, max_co=max_co,
                            cold_start_max_co=cold_start_max_co,
                            n_outer_correctors=n_outer_correctors,
                            wall_function=wall_function,
                            corner_cell_m=None if corner_cell_m is None
                            else corner_cell_m * resolution / res)

    make_case = factory(resolution)
    averaging = averaging_of(time_average_s, discard_s, time_average_max_co,
                             time_average_max_window, lts_mean_max_spread, lts_mean_min_iter)
    chain_start = 0
    if chain_start_dp_pa is not None:
        hit = np.flatnonzero(np.isclose(dps_pa, float(chain_start_dp_pa), rtol=1e-9, atol=0.0))
        if hit.size != 1:
            raise BatchError(f"--chain-start-dp {chain_start_dp_pa!r}: allowed one of the dp "
                             f"levels {', '.join(f'{p:g}' for p in dps_pa)} Pa")
        chain_start = int(hit[0])
    work_dir = Path(work) if work else Path("runs") / table_name
    # every case is validated before anything starts
    first = [make_case(float(x), float(p)) for x in lifts_m for p in dps_pa][0]
    study_cases = [(r, factory(r)) for r in study]
    study_first = [[mk(float(x), float(p)) for x in lifts_m for p in dps_pa][0]
                   for _, mk in study_cases]
    env = openfoam_env()
    if slurm and shutil.which("salloc") is None:
        raise SlurmMissing("--slurm: salloc is not on PATH; run on a Slurm login node or "
                           "without --slurm")
    print(f"CFD batch {table_name} ({case}): {lifts_m.size} lifts x {dps_pa.size} dp levels, "
          f"jobs {jobs}, np {n_procs}{', Slurm' if slurm else ''}, work folder {work_dir}",
          flush=True)

    saved = None if save_results is None else Path(save_results)
    if saved is not None and saved.is_dir():
        n = restore_results(saved, work_dir)
        kept = kept_here(saved, work_dir)
        print(f"restored {n} finished case(s) from {saved}" + (
            f"; {len(kept)} not, their case folders here have no result and run again "
            f"({', '.join(kept[:6])}{' ...' if len(kept) > 6 else ''})" if kept else ""),
            flush=True)
    elif saved is not None:
        print(f"restored nothing: no folder {saved} yet (the first save creates it)",
              flush=True)
    save_error = ""

    def save() -> None:
        nonlocal save_error
        if saved is None or assemble_only:
            return
        try:
            persist_results(work_dir, saved)
            save_error = ""
        except (OSError, ValueError) as exc:  # the batch goes on; the next save retries
            save_error = f"{type(exc).__name__}: {exc}"
            print(f"warning: --save-results {saved}: results not saved ({save_error})",
                  file=sys.stderr, flush=True)

    def batch(mk: CaseFactory, folder: Path) -> list[list[CaseResult]]:
        return run_batch(mk, lifts_m, dps_pa, folder, jobs=jobs, n_procs=n_procs,
                         slurm=slurm, timeout_s=timeout_s, progress=progress,
                         retry_failed=retry_failed, rerun_errors=rerun_errors,
                         assemble_only=assemble_only, reevaluate=reevaluate,
                         averaging=averaging, chain_start=chain_start, on_result=save)

    results = batch(make_case, work_dir)
    version = openfoam_version(env)
    table = assemble_table(results, **table_metadata(first, scene, work_dir, version))
    write_table(out_path, table)
    n_averaged = sum(1 for i, row in enumerate(results) for j, r in enumerate(row)
                     if r.time_averaged and bool(table.converged[i, j]))
    done = []
    for (res, mk), case_1 in zip(study_cases, study_first, strict=True):
        d = mesh_study_dir(work_dir, res)
        print(f"mesh study: resolution {res:g} (table's {resolution:g}), work folder {d}",
              flush=True)
        res_r = batch(mk, d)
        table_r = assemble_table(res_r, **table_metadata(case_1, scene, d, version))
        write_table(d / "table.h5", table_r)
        done.append((res, table_r, res_r))
    n_unc = 0
    if done:
        unc = study_uncertainty(table, results, done, resolution=resolution, kind=case,
                                scheme=scheme)
        table = replace(table, uncertainty=unc)
        write_table(out_path, table)
        n_unc = int(np.sum((unc.method["alpha"] > 0) & (unc.method["c_pv"] > 0)))
    return BuiltTable(table_path=out_path, work_dir=work_dir, name=table_name,
                      n_converged=int(table.converged.sum()),
                      n_points=int(table.converged.size), n_time_averaged=n_averaged,
                      openfoam_version=version, core_hours=core_hours(results),
                      cpu_hours=logged_cpu_hours(work_dir, n_procs),
                      mesh_study=study,
                      study_converged=tuple(int(t.converged.sum()) for _, t, _ in done),
                      study_core_hours=tuple(core_hours(r) for _, _, r in done),
                      study_cpu_hours=tuple(logged_cpu_hours(mesh_study_dir(work_dir, r),
                                                             n_procs) for r, _, _ in done),
                      n_with_uncertainty=n_unc, save_error=save_error)
