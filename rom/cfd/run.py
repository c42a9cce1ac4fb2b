"""Running a rendered OpenFOAM case through foamlib: mesh, map, decompose, solve, reconstruct.

Second step of the CFD-to-table pipeline (after :func:`rom.cfd.axisymmetric.render_case` and
:func:`rom.cfd.flapper3d.case.render_case`).  Every OpenFOAM command goes through a foamlib
``AsyncFoamCase`` (``AsyncSlurmFoamCase`` with ``slurm=True``), so a batch runs cases
concurrently in one event loop with foamlib's CPU accounting (``AsyncFoamCase.max_cpus``),
``n_procs > 1`` decomposes the case (``decomposePar``, ``mpiexec -n K ... -parallel``,
``reconstructPar``) and on a cluster each command is an ``salloc``/``srun`` job.

The solver is watched while it runs: once :func:`rom.cfd.post.live_converged` holds, or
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
import os
import shutil
import signal
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "CaseRun",
    "KILL_GRACE_S",
    "OPENFOAM_PROJECT_DIR",
    "OpenFoamMissing",
    "SlurmMissing",
    "openfoam_env",
    "run_case",
    "run_case_async",
]

OPENFOAM_PROJECT_DIR: str = "/usr/share/openfoam"
"""``WM_PROJECT_DIR`` of the Debian OpenFOAM v1912 package."""

KILL_GRACE_S: float = 60.0
"""Seconds a solver may take to write and end after ``stopAt writeNow`` on a timeout."""

_POLL_S: float = 2.0
_DEFAULT_MESH_COMMANDS: tuple[tuple[str, ...], ...] = (("blockMesh",), ("extrudeMesh",))


class OpenFoamMissing(RuntimeError):
    """OpenFOAM is not installed or not usable (commands or etc/controlDict missing)."""


class SlurmMissing(RuntimeError):
    """``slurm=True`` was asked for on a machine without Slurm (no ``salloc``)."""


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


def openfoam_env() -> dict[str, str]:
    """Environment for OpenFOAM commands (``WM_PROJECT_DIR`` set, MPI allowed as root).

    Returns
    -------
    dict of str to str
        A copy of ``os.environ`` with ``WM_PROJECT_DIR`` set if it was missing and, when
        running as root, Open MPI's ``OMPI_ALLOW_RUN_AS_ROOT`` confirmations.

    Raises
    ------
    OpenFoamMissing
        If blockMesh, extrudeMesh or rhoPimpleFoam is not on PATH, or no OpenFOAM
        ``etc/controlDict`` can be found for ``WM_PROJECT_DIR``.
    """
    env = dict(os.environ)
    env.setdefault("WM_PROJECT_DIR", OPENFOAM_PROJECT_DIR)
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    missing = [c for c in ("blockMesh", "extrudeMesh", "rhoPimpleFoam") if not shutil.which(c)]
    if missing:
        raise OpenFoamMissing(
            f"OpenFOAM commands not on PATH: {', '.join(missing)}; install OpenFOAM v1912 "
            "(Debian: apt-get install openfoam) or put its binaries on PATH"
        )
    etc = Path(env["WM_PROJECT_DIR"]) / "etc" / "controlDict"
    if not etc.is_file():
        raise OpenFoamMissing(
            f"WM_PROJECT_DIR={env['WM_PROJECT_DIR']!r} has no etc/controlDict; set "
            "WM_PROJECT_DIR to the OpenFOAM installation (Debian: /usr/share/openfoam)"
        )
    return env


def _use_openfoam_env() -> None:
    """Put :func:`openfoam_env` into ``os.environ`` (foamlib passes ``os.environ`` on)."""
    for key, value in openfoam_env().items():
        os.environ.setdefault(key, value)


def latest_time(case_dir: Path) -> str | None:
    """Name of the latest numeric time directory in ``case_dir`` (None if none)."""
    best: tuple[float, str] | None = None
    for d in Path(case_dir).iterdir():
        if d.is_dir():
            try:
                t = float(d.name)
            except ValueError:
                continue
            if best is None or t > best[0]:
                best = (t, d.name)
    return None if best is None else best[1]


def _mesh_commands(case_dir: Path) -> list[list[str]]:
    try:
        record = json.loads((case_dir / "case.json").read_text())
    except (FileNotFoundError, ValueError):
        record = {}
    cmds = record.get("mesh_commands", _DEFAULT_MESH_COMMANDS)
    return [list(c) for c in cmds]


def _foam_case(case_dir: Path, slurm: bool):  # noqa: ANN202 - foamlib types
    from foamlib import AsyncFoamCase, AsyncSlurmFoamCase

    if slurm:
        if shutil.which("salloc") is None:
            raise SlurmMissing(
                "slurm=True (--slurm): salloc is not on PATH; run on a Slurm login node "
                "or without --slurm"
            )
        return AsyncSlurmFoamCase(case_dir)
    return AsyncFoamCase(case_dir)


async def _run_steps(foam: Any, case_dir: Path, steps: list[tuple[str, list[str]]], *,
                     slurm: bool) -> dict[str, Path]:
    """Run one-rank utility steps in order (log ``log.<name>``); raise on the first failure
    with its log's tail. Returns the logs by step name."""
    logs: dict[str, Path] = {}
    for name, cmd in steps:
        logs[name] = case_dir / f"log.{name}"
        logs[name].unlink(missing_ok=True)
        code = await _run_step(foam, cmd, slurm=slurm, cpus=1)
        if code != 0:
            tail = logs[name].read_text(errors="replace")[-2000:]
            raise RuntimeError(f"{name} failed (code {code}), see {logs[name]}:\n{tail}")
    return logs


async def _reconstruct_latest(foam: Any, case_dir: Path, *, slurm: bool) -> int:
    """reconstructPar of the latest time (``log.reconstructPar``); on success the
    processor folders are removed, so the case reads as one again. Returns the exit code."""
    (case_dir / "log.reconstructPar").unlink(missing_ok=True)
    code = await _run_step(foam, ["reconstructPar", "-latestTime"], slurm=slurm, cpus=1)
    if code == 0:
        for d in case_dir.glob("processor*"):
            shutil.rmtree(d, ignore_errors=True)
    return code


def _write_decompose_dict(case_dir: Path, n_procs: int) -> None:
    """``simple`` decomposition along x (scotch is a stub in the Debian build)."""
    text = (
        "FoamFile\n{\n    version 2.0;\n    format ascii;\n    class dictionary;\n"
        "    object decomposeParDict;\n}\n"
        "// Written by rom/cfd_run.py: n_procs slabs along x (radius / reed axis).\n"
        f"numberOfSubdomains {n_procs};\nmethod simple;\n"
        f"simpleCoeffs\n{{\n    n ({n_procs} 1 1);\n    delta 0.001;\n}}\n"
    )
    (case_dir / "system" / "decomposeParDict").write_text(text)


def _set_stop_now(foam) -> None:  # noqa: ANN001 - foamlib case
    with foam.control_dict as cd:
        cd["stopAt"] = "writeNow"


def _descendants(pid: int) -> list[int]:
    """Process ids of all descendants of ``pid`` (Linux /proc), children first."""
    children: dict[int, list[int]] = {}
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            stat = (proc / "stat").read_text()
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(int(proc.name))
    out: list[int] = []
    todo = list(children.get(pid, []))
    while todo:
        p = todo.pop()
        out.append(p)
        todo.extend(children.get(p, []))
    return out


def _kill_own_processes_in(case_dir: Path, sig: int) -> int:
    """Send ``sig`` to this process's descendants working in ``case_dir``.

    Only our own children (the solver, mpiexec and its ranks, or salloc/srun, which
    release a Slurm allocation on SIGTERM), never another user's shell or viewer that
    happens to sit in the case folder.
    """
    target = str(Path(case_dir).resolve())
    n = 0
    for pid in _descendants(os.getpid()):
        try:
            if os.readlink(f"/proc/{pid}/cwd") == target:
                os.kill(pid, sig)
                n += 1
        except OSError:
            continue
    return n


async def _run_step(foam, cmd: list[str], *, slurm: bool, **kw) -> int:  # noqa: ANN001
    """Run one command through foamlib; return its exit code (foamlib raises on != 0)."""
    from foamlib import CalledProcessError

    extra = {"fallback": False} if slurm else {}
    try:
        await foam.run(cmd, check=True, log=True, **kw, **extra)
    except CalledProcessError as exc:
        return int(exc.returncode)
    except FileNotFoundError as exc:
        raise OpenFoamMissing(f"{cmd[0]} not found: {exc}") from exc
    return 0


REED_FACES_DICT = "system/reedFaces"
"""Function-object dictionary that samples p on the reed's lower face after the solve."""


async def _sample_reed_faces(foam, case_dir: Path, app: str, *, slurm: bool  # noqa: ANN001
                             ) -> int:
    log = case_dir / "log.reedFaces"
    log.unlink(missing_ok=True)
    # foamlib names the log after the command: log.<app>; keep the solver's log intact
    solver_log = case_dir / f"log.{app}"
    kept = solver_log.with_name(f".{solver_log.name}.kept")
    if solver_log.is_file():
        solver_log.rename(kept)
    try:
        code = await _run_step(foam, [app, "-postProcess", "-latestTime", "-dict",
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
    _use_openfoam_env()
    foam = _foam_case(case_dir, slurm)
    code = asyncio.run(_sample_reed_faces(foam, case_dir, str(foam.application), slurm=slurm))
    if code != 0:
        raise RuntimeError(f"reed-face sampling failed (code {code}), see "
                           f"{case_dir / 'log.reedFaces'}")
    return case_dir / "postProcessing" / "reedFaces" / t / "reedLower"


async def run_case_async(
    case_dir: Path,
    *,
    initial_from: Path | None = None,
    timeout_s: float,
    stop_when_converged: bool = True,
    min_iterations: int = 200,
    n_procs: int = 1,
    slurm: bool = False,
) -> CaseRun:
    """Mesh and solve a rendered case (coroutine; see :func:`run_case`)."""
    from rom.cfd.post import live_converged

    if isinstance(n_procs, bool) or not isinstance(n_procs, int) or n_procs < 1:
        raise ValueError(f"n_procs must be an int >= 1, got {n_procs!r}")
    if not timeout_s > 0:
        raise ValueError(f"timeout_s must be > 0, got {timeout_s!r}")
    _use_openfoam_env()
    case_dir = Path(case_dir).resolve()
    foam = _foam_case(case_dir, slurm)
    logs: dict[str, Path] = {}
    t_mesh = time.perf_counter()
    steps = [(c[0], c) for c in _mesh_commands(case_dir)]
    steps.append(("checkMesh", ["checkMesh", "-constant"]))
    if initial_from is not None:
        src = Path(initial_from).resolve()
        if latest_time(src) is None:
            raise RuntimeError(f"initial_from={src} has no time directory")
        steps.append(
            ("mapFields", ["mapFields", str(src), "-consistent", "-sourceTime", "latestTime"])
        )
    if n_procs > 1:
        _write_decompose_dict(case_dir, n_procs)
        steps.append(("decomposePar", ["decomposePar", "-force"]))
    logs.update(await _run_steps(foam, case_dir, steps, slurm=slurm))
    n_cells = None
    for line in logs["checkMesh"].read_text(errors="replace").splitlines():
        if line.strip().startswith("cells:"):
            n_cells = int(line.split()[-1])
            break
    mesh_time = time.perf_counter() - t_mesh

    app = str(foam.application)
    logs["solver"] = case_dir / f"log.{app}"
    logs["solver"].unlink(missing_ok=True)
    t0 = time.perf_counter()
    solver = asyncio.ensure_future(
        _run_step(foam, [app], slurm=slurm, parallel=n_procs > 1, cpus=n_procs)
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
                    _kill_own_processes_in(case_dir, signal.SIGKILL)
                if now > killed_at + 30.0:
                    solver.cancel()  # nothing left to kill: do not wait forever
                    break
            elif now >= t_end and not (timed_out or stopped):
                timed_out = True
                _set_stop_now(foam)
                t_end = now + KILL_GRACE_S
            elif now >= t_end:
                # writeNow was set (timeout, or converged and still writing) and the
                # grace period is over: SIGTERM first (salloc releases its allocation)
                timed_out = True
                _kill_own_processes_in(case_dir, signal.SIGTERM)
                killed_at = now
            elif stop_when_converged and not stopped and live_converged(
                case_dir, min_iterations=min_iterations
            ):
                _set_stop_now(foam)
                stopped = True
                t_end = now + KILL_GRACE_S
    finally:
        if not solver.done():  # cancelled from outside (Ctrl-C, a failing sibling)
            _kill_own_processes_in(case_dir, signal.SIGKILL)
            solver.cancel()
    try:
        code = await solver
    except asyncio.CancelledError:
        code = -9
    wall = time.perf_counter() - t0
    if n_procs > 1 and code == 0:
        logs["reconstructPar"] = case_dir / "log.reconstructPar"
        code = await _reconstruct_latest(foam, case_dir, slurm=slurm)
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
    converged case on the same mesh, boundary conditions stay those of ``case_dir``),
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
        Stop the run (``stopAt writeNow``) as soon as :func:`rom.cfd.post.live_converged`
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
    OpenFoamMissing
        If OpenFOAM is not installed or not usable.
    SlurmMissing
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
