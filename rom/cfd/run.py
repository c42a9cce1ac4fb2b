"""Running a rendered OpenFOAM case through foamlib: mesh, map, decompose, solve, reconstruct.

Second step of the CFD-to-table pipeline (after :func:`rom.cfd.axisymmetric.render_case` and
:func:`rom.cfd.flapper3d.case.render_case`).  Every OpenFOAM command goes through a foamlib
``AsyncFoamCase`` (``AsyncSlurmFoamCase`` with ``slurm=True``), so a batch runs cases
concurrently in one event loop with foamlib's CPU accounting (``AsyncFoamCase.max_cpus``),
``n_procs > 1`` decomposes the case (``decomposePar``, ``mpiexec -n K ... -parallel``,
``reconstructPar``) and on a cluster each command is an ``salloc``/``srun`` job.

The solver is watched while it runs: once :func:`rom.cfd.convergence.live_converged` holds, or
the wall-time limit is reached, ``stopAt writeNow`` is set in the controlDict
(``runTimeModifiable``), so the solver writes its last state and ends normally; a solver
that does not end within :data:`KILL_GRACE_S` after that gets SIGTERM, then SIGKILL (only
this process's own descendants working in the case folder).  Under Slurm the signals
reach the local ``salloc``, which releases its allocation on SIGTERM.

The case directory tells the runner what to do: ``case.json`` (written by the renderer)
lists the mesh commands (``mesh_commands``; the axisymmetric case uses blockMesh and
extrudeMesh) and the solver comes from the controlDict's ``application``.
"""

from __future__ import annotations

import asyncio
import json
import signal
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rom.cfd.checkmesh import CHECK_MESH_STEP, read_check_mesh
from rom.cfd.commands import (
    foam_case,
    kill_own_processes_in,
    reconstruct_latest,
    run_step,
    run_steps,
    set_max_co,
    set_stop_now,
    write_decompose_dict,
)
from rom.cfd.foam import latest_time, use_openfoam_env
from rom.cfd.monitors import read_series
from rom.cfd.settings import COLD_START_ITERATIONS

__all__ = [
    "CaseRun",
    "KILL_GRACE_S",
    "REED_FACES_DICT",
    "cold_start_max_co",
    "run_case",
    "run_case_async",
    "sample_reed_faces",
]

KILL_GRACE_S: float = 60.0
"""Seconds a solver may take to write and end after ``stopAt writeNow`` on a timeout."""

_POLL_S: float = 2.0
_DEFAULT_MESH_COMMANDS: tuple[tuple[str, ...], ...] = (("blockMesh",), ("extrudeMesh",))


@dataclass(frozen=True)
class CaseRun:
    """Outcome of :func:`run_case`.

    Attributes
    ----------
    case_dir : Path
        Case directory.
    ok : bool
        All steps returned 0 and the solver did not time out.
    solver_returncode : int or None
        Solver return code (None if it timed out).
    timed_out : bool
        The solver was stopped at ``timeout_s``.
    wall_time_s : float
        Solver wall time [s].
    mesh_time_s : float
        Meshing (and mapping, decomposition) wall time [s].
    n_cells : int or None
        Cells reported by checkMesh.
    logs : dict
        Step name -> log file.
    stopped_early : bool
        The run met the convergence criteria before ``max_iter`` and was stopped.
    n_procs : int
        MPI ranks of the solver (1 = serial).
    """

    case_dir: Path
    ok: bool
    solver_returncode: int | None
    timed_out: bool
    wall_time_s: float
    mesh_time_s: float
    n_cells: int | None
    logs: dict[str, Path]
    stopped_early: bool = False
    n_procs: int = 1


def _mesh_commands(case_dir: Path) -> list[list[str]]:
    try:
        record = json.loads((case_dir / "case.json").read_text())
    except (FileNotFoundError, ValueError):
        record = {}
    cmds = record.get("mesh_commands", _DEFAULT_MESH_COMMANDS)
    return [list(c) for c in cmds]


REED_FACES_DICT = "system/reedFaces"
"""Function-object dictionary that samples p on the reed's lower face after the solve."""


async def _sample_reed_faces(foam: Any, case_dir: Path, app: str, *, slurm: bool) -> int:
    log = case_dir / "log.reedFaces"
    log.unlink(missing_ok=True)
    # foamlib names the log after the command: log.<app>; keep the solver's log intact
    solver_log = case_dir / f"log.{app}"
    kept = solver_log.with_name(f".{solver_log.name}.kept")
    if solver_log.is_file():
        solver_log.rename(kept)
    try:
        code = await run_step(foam, [app, "-postProcess", "-latestTime", "-dict",
                                      REED_FACES_DICT], slurm=slurm, cpus=1)
        if solver_log.is_file():
            solver_log.rename(log)
    finally:
        if kept.is_file():
            kept.rename(solver_log)
    return code


def sample_reed_faces(case_dir: Path, *, slurm: bool = False) -> Path:
    """Sample p on the reed's lower face of a solved case (latest time), as the runner does.

    Runs ``<application> -postProcess -latestTime -dict system/reedFaces`` through foamlib
    (log ``log.reedFaces``); :func:`rom.cfd.post.read_reed_faces` reads the result.  Used
    by :func:`run_case` after every successful solve, and on its own to re-sample cases
    solved before this step existed.

    Returns
    -------
    Path
        ``postProcessing/reedFaces/<time>/reedLower`` of ``case_dir``.

    Raises
    ------
    FileNotFoundError
        If ``case_dir`` has no ``system/reedFaces`` or no solved time directory.
    RuntimeError
        If the sampling command fails (see ``log.reedFaces``).
    """
    case_dir = Path(case_dir).resolve()
    if not (case_dir / REED_FACES_DICT).is_file():
        raise FileNotFoundError(f"{case_dir / REED_FACES_DICT} is missing")
    t = latest_time(case_dir)
    if t is None or float(t) == 0.0:
        raise FileNotFoundError(f"{case_dir} has no solved time directory")
    use_openfoam_env()
    foam = foam_case(case_dir, slurm)
    code = asyncio.run(_sample_reed_faces(foam, case_dir, str(foam.application), slurm=slurm))
    if code != 0:
        raise RuntimeError(f"reed-face sampling failed (code {code}), see "
                           f"{case_dir / 'log.reedFaces'}")
    return case_dir / "postProcessing" / "reedFaces" / t / "reedLower"


def _iterations_done(case_dir: Path) -> int:
    """LTS iterations a running case has written to its inlet monitor (0 before any)."""
    try:
        return int(read_series(case_dir / "postProcessing" / "mdotIn" / "0"
                               / "surfaceFieldValue.dat").shape[0])
    except (FileNotFoundError, ValueError, IndexError):
        return 0


def cold_start_max_co(case_dir: Path) -> float | None:
    """The LTS Courant number of a start from rest recorded in ``case_dir/case.json``
    (:attr:`rom.cfd.settings.SolverSettings.cold_start_max_co`; None if not set or no
    record): :func:`run_case_async` writes it into ``fvSolution`` when the run has no
    ``initial_from``, and the case's ``maxCo`` back after
    :data:`rom.cfd.settings.COLD_START_ITERATIONS` iterations."""
    try:
        value = json.loads((Path(case_dir) / "case.json").read_text()).get("cold_start_max_co")
    except (FileNotFoundError, ValueError):
        return None
    return None if value is None else float(value)


async def run_case_async(
    case_dir: Path,
    *,
    initial_from: Path | None = None,
    timeout_s: float,
    stop_when_converged: bool = True,
    min_iterations: int = 200,
    n_procs: int = 1,
    slurm: bool = False,
    flat_stop: tuple[int, float] | None = None,
) -> CaseRun:
    """Mesh and solve a rendered case (coroutine; see :func:`run_case`).

    ``flat_stop = (n, s)``: also stop once ``n`` iterations have run and the inlet flow
    and force are flat to ``s`` (:func:`rom.cfd.convergence.live_flat`, the LTS-mean
    rule's early stop); None: only on convergence or at ``max_iter``."""
    from rom.cfd.convergence import live_converged, live_flat

    if isinstance(n_procs, bool) or not isinstance(n_procs, int) or n_procs < 1:
        raise ValueError(f"n_procs must be an int >= 1, got {n_procs!r}")
    if not timeout_s > 0:
        raise ValueError(f"timeout_s must be > 0, got {timeout_s!r}")
    use_openfoam_env()
    case_dir = Path(case_dir).resolve()
    foam = foam_case(case_dir, slurm)
    logs: dict[str, Path] = {}
    t_mesh = time.perf_counter()
    steps = [(c[0], c) for c in _mesh_commands(case_dir)]
    steps.append(CHECK_MESH_STEP)
    if initial_from is not None:
        src = Path(initial_from).resolve()
        if latest_time(src) is None:
            raise RuntimeError(f"initial_from={src} has no time directory")
        steps.append(
            ("mapFields", ["mapFields", str(src), "-consistent", "-sourceTime", "latestTime"])
        )
    # from rest the LTS start is far from the solution (the bore fills through the gap):
    # its first iterations run at the cold-start Courant number, then at the case's own
    cold_co = None if initial_from is not None else cold_start_max_co(case_dir)
    case_co: float | None = None
    if cold_co is not None:
        with foam.fv_solution as fv:
            case_co = float(fv["PIMPLE", "maxCo"])
            fv["PIMPLE", "maxCo"] = cold_co
    if n_procs > 1:
        write_decompose_dict(case_dir, n_procs)
        steps.append(("decomposePar", ["decomposePar", "-force"]))
    logs.update(await run_steps(foam, case_dir, steps, slurm=slurm))
    n_cells = read_check_mesh(case_dir).n_cells
    mesh_time = time.perf_counter() - t_mesh

    app = str(foam.application)
    logs["solver"] = case_dir / f"log.{app}"
    logs["solver"].unlink(missing_ok=True)
    t0 = time.perf_counter()
    solver = asyncio.ensure_future(
        run_step(foam, [app], slurm=slurm, parallel=n_procs > 1, cpus=n_procs)
    )
    stopped = timed_out = False
    t_end = t0 + timeout_s
    killed_at: float | None = None
    try:
        while not solver.done():
            await asyncio.wait({solver}, timeout=_POLL_S)
            if solver.done():
                break
            now = time.perf_counter()
            if killed_at is not None:
                if now > killed_at + 10.0:
                    kill_own_processes_in(case_dir, signal.SIGKILL)
                if now > killed_at + 30.0:
                    solver.cancel()  # nothing left to kill: do not wait forever
                    break
            elif now >= t_end and not (timed_out or stopped):
                timed_out = True
                set_stop_now(foam)
                t_end = now + KILL_GRACE_S
            elif now >= t_end:
                # writeNow was set (timeout, or converged and still writing) and the
                # grace period is over: SIGTERM first (salloc releases its allocation)
                timed_out = True
                kill_own_processes_in(case_dir, signal.SIGTERM)
                killed_at = now
            elif case_co is not None and _iterations_done(case_dir) >= COLD_START_ITERATIONS:
                set_max_co(foam, case_co)  # re-read by the solver (runTimeModifiable)
                case_co = None
            elif not stopped and (
                (stop_when_converged and live_converged(case_dir,
                                                        min_iterations=min_iterations))
                or (flat_stop is not None and live_flat(case_dir,
                                                        min_iterations=flat_stop[0],
                                                        max_spread=flat_stop[1]))
            ):
                set_stop_now(foam)
                stopped = True
                t_end = now + KILL_GRACE_S
    finally:
        if not solver.done():  # cancelled from outside (Ctrl-C, a failing sibling)
            kill_own_processes_in(case_dir, signal.SIGKILL)
            solver.cancel()
    try:
        code = await solver
    except asyncio.CancelledError:
        code = -9
    wall = time.perf_counter() - t0
    if n_procs > 1 and code == 0:
        logs["reconstructPar"] = case_dir / "log.reconstructPar"
        code = await reconstruct_latest(foam, case_dir, slurm=slurm)
    if code == 0 and not timed_out and (case_dir / REED_FACES_DICT).is_file():
        logs["reedFaces"] = case_dir / "log.reedFaces"
        if await _sample_reed_faces(foam, case_dir, app, slurm=slurm) != 0:
            raise RuntimeError(f"reed-face sampling failed, see {logs['reedFaces']}")
    return CaseRun(
        case_dir=case_dir,
        ok=(code == 0 and not timed_out),
        solver_returncode=None if timed_out else code,
        timed_out=timed_out,
        wall_time_s=wall,
        mesh_time_s=mesh_time,
        n_cells=n_cells,
        logs=logs,
        stopped_early=stopped,
        n_procs=n_procs,
    )


def run_case(
    case_dir: Path,
    *,
    initial_from: Path | None = None,
    timeout_s: float,
    stop_when_converged: bool = True,
    min_iterations: int = 200,
    n_procs: int = 1,
    slurm: bool = False,
) -> CaseRun:
    """Mesh and solve a rendered case.

    Steps (logs ``log.<step>`` in ``case_dir``): the mesh commands of ``case.json``,
    checkMesh, optionally mapFields from ``initial_from`` (continuation: the latest time of a
    converged case on the same mesh, boundary conditions stay those of ``case_dir``; without
    it the case's ``cold_start_max_co``, if set, replaces its LTS Courant number for the
    first :data:`rom.cfd.settings.COLD_START_ITERATIONS` iterations,
    :func:`cold_start_max_co`),
    decomposePar when ``n_procs > 1``, the controlDict's application, reconstructPar, and
    the reed-face pressure sampling (:func:`sample_reed_faces`).

    Parameters
    ----------
    case_dir : Path
        Directory written by a renderer (:func:`rom.cfd.axisymmetric.render_case`).
    initial_from : Path or None
        Solved case to initialise the fields from (same geometry, lower dp).
    timeout_s : float
        Wall-time limit of the solver [s]; then ``stopAt writeNow``, and a kill after
        :data:`KILL_GRACE_S`.  A timed-out run is not ``ok``.
    stop_when_converged : bool
        Stop the run (``stopAt writeNow``) as soon as :func:`rom.cfd.convergence.live_converged`
        holds (flatness window of at least 100 iterations); otherwise run ``max_iter``.
    min_iterations : int
        Iterations before an early stop is allowed.
    n_procs : int
        MPI ranks per case (``simple`` decomposition along x); 1 = serial.
    slurm : bool
        Run every command as a Slurm job (foamlib ``AsyncSlurmFoamCase``).

    Returns
    -------
    CaseRun
        Return codes, wall times, cell count and log paths.

    Raises
    ------
    rom.cfd.foam.OpenFoamMissing
        If OpenFOAM is not installed or not usable.
    rom.cfd.commands.SlurmMissing
        If ``slurm`` is asked for without Slurm.
    RuntimeError
        If meshing, mapping, decomposing or the reed-face sampling fails (see the
        named log).
    """
    return asyncio.run(
        run_case_async(
            case_dir, initial_from=initial_from, timeout_s=timeout_s,
            stop_when_converged=stop_when_converged, min_iterations=min_iterations,
            n_procs=n_procs, slurm=slurm,
        )
    )
