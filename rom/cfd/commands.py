"""OpenFOAM commands of one case through foamlib: one step, a sequence, decomposition,
reconstruction, stopping and killing a solver.

The building blocks of :mod:`rom.cfd.run` (the steady run) and
:mod:`rom.cfd.time_average` (its time-accurate continuation); foamlib is imported only
when a command runs.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

from rom.atomic import atomic_path
from rom.cfd.foam import OpenFoamMissing
from rom.errors import ToolMissing

__all__ = [
    "SlurmMissing",
    "descendants",
    "foam_case",
    "kill_own_processes_in",
    "reconstruct_latest",
    "run_step",
    "run_steps",
    "set_max_co",
    "set_stop_now",
    "write_decompose_dict",
]


class SlurmMissing(ToolMissing):
    """``slurm=True`` was asked for on a machine without Slurm (no ``salloc``)."""


def foam_case(case_dir: Path, slurm: bool) -> Any:
    """foamlib case of ``case_dir``: ``AsyncSlurmFoamCase`` with ``slurm``, else
    ``AsyncFoamCase``.

    Raises
    ------
    SlurmMissing
        If ``slurm`` is asked for and ``salloc`` is not on PATH.
    """
    from foamlib import AsyncFoamCase, AsyncSlurmFoamCase

    if slurm:
        if shutil.which("salloc") is None:
            raise SlurmMissing(
                "slurm=True (--slurm): salloc is not on PATH; run on a Slurm login node "
                "or without --slurm"
            )
        return AsyncSlurmFoamCase(case_dir)
    return AsyncFoamCase(case_dir)


async def run_step(foam: Any, cmd: list[str], *, slurm: bool, **kw: Any) -> int:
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


async def run_steps(foam: Any, case_dir: Path, steps: list[tuple[str, list[str]]], *,
                    slurm: bool) -> dict[str, Path]:
    """Run one-rank utility steps in order (log ``log.<name>``); raise on the first failure
    with its log's tail. Returns the logs by step name."""
    logs: dict[str, Path] = {}
    for name, cmd in steps:
        logs[name] = case_dir / f"log.{name}"
        logs[name].unlink(missing_ok=True)
        code = await run_step(foam, cmd, slurm=slurm, cpus=1)
        if code != 0:
            tail = logs[name].read_text(errors="replace")[-2000:]
            raise RuntimeError(f"{name} failed (code {code}), see {logs[name]}:\n{tail}")
    return logs


async def reconstruct_latest(foam: Any, case_dir: Path, *, slurm: bool) -> int:
    """reconstructPar of the latest time (``log.reconstructPar``); on success the
    processor folders are removed, so the case reads as one again. Returns the exit code."""
    (case_dir / "log.reconstructPar").unlink(missing_ok=True)
    code = await run_step(foam, ["reconstructPar", "-latestTime"], slurm=slurm, cpus=1)
    if code == 0:
        for d in case_dir.glob("processor*"):
            shutil.rmtree(d, ignore_errors=True)
    return code


def write_decompose_dict(case_dir: Path, n_procs: int) -> None:
    """Write ``system/decomposeParDict`` (atomically): ``simple`` decomposition along x
    (scotch is a stub in the Debian build)."""
    text = (
        "FoamFile\n{\n    version 2.0;\n    format ascii;\n    class dictionary;\n"
        "    object decomposeParDict;\n}\n"
        "// Written by rom/cfd/commands.py: n_procs slabs along x (radius / reed axis).\n"
        f"numberOfSubdomains {n_procs};\nmethod simple;\n"
        f"simpleCoeffs\n{{\n    n ({n_procs} 1 1);\n    delta 0.001;\n}}\n"
    )
    with atomic_path(case_dir / "system" / "decomposeParDict") as tmp:
        tmp.write_text(text)


def set_stop_now(foam: Any) -> None:
    """Set ``stopAt writeNow`` in the case's controlDict: the solver writes and ends.

    The edit is made on a copy that is renamed over the controlDict: a running solver
    re-reads the file when its time stamp changes (runTimeModifiable), and an edit in place
    let it read a half-written header and crash (a wall-time stop became a crash).
    """
    from foamlib import FoamFile

    path = Path(foam.path) / "system" / "controlDict"
    with atomic_path(path) as tmp:
        shutil.copyfile(path, tmp)
        with FoamFile(tmp) as cd:
            cd["stopAt"] = "writeNow"


def set_max_co(foam: Any, max_co: float) -> None:
    """Set ``PIMPLE maxCo`` in the case's fvSolution for a running solver, as
    :func:`set_stop_now` edits the controlDict: on a copy renamed over the file (an edit
    in place lets the solver re-read a half-written file and crash)."""
    from foamlib import FoamFile

    path = Path(foam.path) / "system" / "fvSolution"
    with atomic_path(path) as tmp:
        shutil.copyfile(path, tmp)
        with FoamFile(tmp) as fv:
            fv["PIMPLE", "maxCo"] = max_co


def descendants(pid: int) -> list[int]:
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


def kill_own_processes_in(case_dir: Path, sig: int) -> int:
    """Send ``sig`` to this process's descendants working in ``case_dir``.

    Only our own children (the solver, mpiexec and its ranks, or salloc/srun, which
    release a Slurm allocation on SIGTERM), never another user's shell or viewer that
    happens to sit in the case folder.
    """
    target = str(Path(case_dir).resolve())
    n = 0
    for pid in descendants(os.getpid()):
        try:
            if os.readlink(f"/proc/{pid}/cwd") == target:
                os.kill(pid, sig)
                n += 1
        except OSError:
            continue
    return n
