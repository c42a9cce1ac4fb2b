"""Meshing and solving a rendered FSI case, resumably, with its cost recorded.

The case folder tells what is done: a mesh (``constant/polyMesh/faces``) is not made
again, and the controlDict's ``startFrom latestTime`` resumes the solver from its last
written time; every solver start writes its own log (``log.rhoPimpleFoam``,
``log.rhoPimpleFoam.1``, ...), which :mod:`rom.cfd.fsi.history` reads in order.  The
commands run under ``nice`` (the machine is shared), with the environment of
:func:`rom.cfd.foam.openfoam_env`.
"""

from __future__ import annotations

import os
import re
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from rom.cfd.foam import latest_time, openfoam_env
from rom.errors import SolveFailed

__all__ = ["FsiRun", "is_finished", "run_fsi_case", "solver_logs", "solver_times"]

_SOLVER = "rhoPimpleFoam"
_END_TIME = re.compile(r"^endTime\s+([^;]+);", re.M)
_EXEC = re.compile(r"^ExecutionTime = (\S+) s\s+ClockTime = (\S+) s", re.M)


@dataclass(frozen=True)
class FsiRun:
    """Outcome of :func:`run_fsi_case`.

    Attributes
    ----------
    case_dir : Path
    end_time_s : float
        The controlDict's end time, reached.
    cpu_time_s, clock_time_s : float
        Solver CPU and wall-clock time summed over every start (OpenFOAM's
        ``ExecutionTime`` and ``ClockTime`` at the end of each log).
    n_starts : int
        Solver starts (1 unless the run was resumed).
    """

    case_dir: Path
    end_time_s: float
    cpu_time_s: float
    clock_time_s: float
    n_starts: int


def solver_logs(case_dir: Path) -> list[Path]:
    """The solver's logs in the order they were written."""
    logs = [p for p in Path(case_dir).glob(f"log.{_SOLVER}*")]

    def index(p: Path) -> int:
        tail = p.name[len(f"log.{_SOLVER}"):]
        return int(tail[1:]) if tail else 0

    return sorted(logs, key=index)


def solver_times(case_dir: Path) -> tuple[float, float]:
    """(CPU, wall-clock) seconds of every solver start, summed from the logs."""
    cpu = clock = 0.0
    for log in solver_logs(case_dir):
        found = _EXEC.findall(log.read_text(errors="replace"))
        if found:
            cpu += float(found[-1][0])
            clock += float(found[-1][1])
    return cpu, clock


def _end_time(case_dir: Path) -> float:
    text = (Path(case_dir) / "system" / "controlDict").read_text()
    m = _END_TIME.search(text)
    if m is None:
        raise ValueError(f"{case_dir}/system/controlDict has no endTime")
    return float(m.group(1))


def is_finished(case_dir: Path) -> bool:
    """Whether the solver reached the end time and ended normally (its last log ends
    with ``End``)."""
    logs = solver_logs(case_dir)
    if not logs:
        return False
    last = logs[-1].read_text(errors="replace").rstrip().splitlines()
    t = latest_time(Path(case_dir))
    return bool(last) and last[-1].strip() == "End" and t is not None and (
        float(t) >= _end_time(case_dir) * (1.0 - 1e-9))


def _running_pid(case_dir: Path) -> int | None:
    """The pid in the case's ``solver.pid`` if that process is alive."""
    try:
        pid = int((case_dir / "solver.pid").read_text())
        os.kill(pid, 0)
    except (OSError, ValueError):
        return None
    return pid


def _run(cmd: list[str], case_dir: Path, log: Path, env: dict[str, str], nice: int,
         timeout_s: float | None) -> int:
    with log.open("w") as fh:
        proc = subprocess.Popen(["nice", "-n", str(nice), *cmd], cwd=case_dir, env=env,
                                stdout=fh, stderr=subprocess.STDOUT)
        # a second runner on this folder would start a second solver on the same times
        (case_dir / "solver.pid").write_text(str(proc.pid))
        try:
            return proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.terminate()  # our own child only
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            raise


def _tail(log: Path, n: int = 15) -> str:
    return "\n".join(log.read_text(errors="replace").splitlines()[-n:])


def run_fsi_case(case_dir: Path, *, nice: int = 0, timeout_s: float | None = None,
                 progress: Callable[[str], None] | None = None) -> FsiRun:
    """Mesh (if not meshed) and solve (from the latest written time) a rendered FSI case.

    Parameters
    ----------
    case_dir : Path
        A case written by :func:`rom.cfd.fsi.case.render_case`.
    nice : int
        ``nice`` increment of every command on top of the caller's niceness (0: run
        as nice as the caller; start the study with ``nice -n 5`` on a shared machine).
    timeout_s : float, optional
        Wall-clock limit of this solver start; the solver is stopped at it (the run
        resumes from its last written time when called again).
    progress : callable, optional
        Receives one line per step of the work.

    Returns
    -------
    FsiRun

    Raises
    ------
    rom.cfd.foam.OpenFoamMissing
        OpenFOAM is not usable.
    rom.errors.SolveFailed
        A command failed or the solver stopped before the end time (the log's tail is
        in the message); a timeout.
    """
    case_dir = Path(case_dir)
    env = openfoam_env()
    say = progress or (lambda _line: None)
    if not (case_dir / "constant" / "polyMesh" / "faces").is_file():
        for cmd in ("blockMesh", "extrudeMesh"):
            log = case_dir / f"log.{cmd}"
            say(f"{case_dir.name}: {cmd}")
            if _run([cmd], case_dir, log, env, nice, None) != 0:
                raise SolveFailed(f"{case_dir}: {cmd} failed:\n{_tail(log)}")
    busy = _running_pid(case_dir)
    if busy is not None:
        raise SolveFailed(f"{case_dir}: a command is already running in it (pid {busy}, "
                          "solver.pid); wait for it to end")
    if not is_finished(case_dir):
        n = len(solver_logs(case_dir))
        log = case_dir / (f"log.{_SOLVER}" + (f".{n}" if n else ""))
        start = latest_time(case_dir)
        say(f"{case_dir.name}: {_SOLVER} from t = {start} s to {_end_time(case_dir):g} s "
            f"(log {log.name})")
        t0 = time.perf_counter()
        try:
            rc = _run([_SOLVER], case_dir, log, env, nice, timeout_s)
        except subprocess.TimeoutExpired:
            raise SolveFailed(f"{case_dir}: {_SOLVER} stopped at the {timeout_s:g} s limit "
                              f"at t = {latest_time(case_dir)} s; run again to resume") from None
        say(f"{case_dir.name}: {_SOLVER} ended ({rc}) after {time.perf_counter() - t0:.0f} s")
        if rc != 0 or not is_finished(case_dir):
            raise SolveFailed(f"{case_dir}: {_SOLVER} ended with code {rc} before the end "
                              f"time (latest time {latest_time(case_dir)}):\n{_tail(log)}")
    cpu, clock = solver_times(case_dir)
    return FsiRun(case_dir, _end_time(case_dir), cpu, clock, len(solver_logs(case_dir)))
