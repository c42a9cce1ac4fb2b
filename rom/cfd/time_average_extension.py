"""Continuing a finished time average to a longer window (restart, not rerun).

A time average rejected only because its window drifts (:func:`rom.cfd.averaging.
extended_end_s`) is continued from its latest time, in the same case directory, with the
same solver settings: ``startFrom latestTime`` and a later ``endTime`` in its
controlDict.  OpenFOAM restarts its time step from the stored ``uniform/time``, and the
``fieldAverage`` of p (``restartOnRestart no``) its mean and averaging time from the
stored ``functionObjectProperties``, so the ``pMean`` the reed faces sample at the new
end is the mean over the whole longer window ``[discard_s, end]``.  The function objects
write each piece of the run under ``postProcessing/<name>/<start time>/``;
:func:`rom.cfd.time_average.measure_window` joins the pieces.

The longer window's record replaces ``average.json`` atomically once the run has
ended; the earlier record's window ends are listed in ``continued_from_s`` and its
solver log is kept as ``log.rhoPimpleFoam.<start>``.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from rom.atomic import atomic_path
from rom.cfd.averaging import AVERAGE_FILE, TimeAverage, read_average

__all__ = ["extend_time_averaged_async"]


def _continue_control_dict(dest: Path, t_start: float, end_s: float) -> None:
    """Point the controlDict of ``dest`` at its latest time and the new end."""
    from foamlib import FoamCase

    with FoamCase(dest).control_dict as cd:
        cd["startFrom"] = "latestTime"
        cd["endTime"] = float(end_s)
        # adjustableRunTime counts write times from the start time: two writes, the
        # second at the new end (the sampled pMean is the one at the end)
        # (rounded to the 12 digits of timePrecision, so the end is not missed by 1 ulp)
        cd["writeInterval"] = float(f"{(float(end_s) - t_start) / 2.0:.12g}")


async def extend_time_averaged_async(
        dest: Path, *, end_s: float, force_component: int, force_scale: float = 1.0,
        timeout_s: float = 7200.0, slurm: bool = False, n_procs: int = 1) -> TimeAverage:
    """Continue the finished time-accurate case ``dest`` to ``end_s`` and average
    ``[discard_s, end_s]``.

    Parameters
    ----------
    dest : Path
        A time-accurate case of :func:`rom.cfd.time_average.run_time_averaged_async`
        with its ``average.json`` (its ``discard_s`` is kept).
    end_s : float
        New end of the window [s], later than the stored one.
    force_component, force_scale : int, float
        As for :func:`rom.cfd.time_average.run_time_averaged_async` (the case's).
    timeout_s : float
        Solver wall-time limit of this piece [s]; a timed-out piece averages what it
        simulated and is marked ``completed = False``.
    slurm : bool
        Run the solver as a Slurm job.
    n_procs : int
        MPI ranks (>= 1).

    Returns
    -------
    TimeAverage
        Over ``[discard_s, end_s]``; also written to ``dest/average.json``.

    Raises
    ------
    ValueError
        If ``dest`` holds no average, or ``end_s`` is not later than its window's end.
    RuntimeError
        If ``dest`` holds no time directory after its start to continue from.
    """
    from rom.cfd import time_average as cfd_ta
    from rom.cfd.foam import latest_time, use_openfoam_env

    dest = Path(dest).resolve()
    old = read_average(dest)
    if old is None:
        raise ValueError(f"{dest} holds no {AVERAGE_FILE}: nothing to continue")
    if not end_s > old.duration_s * (1 + 1e-9):
        raise ValueError(f"end_s {end_s!r}: allowed later than the stored window's end "
                         f"{old.duration_s!r} s")
    t_last = latest_time(dest)
    if t_last is None or float(t_last) <= old.discard_s:
        raise RuntimeError(f"{dest} has no time directory inside its window to continue "
                           f"from (latest {t_last!r})")
    use_openfoam_env()
    _continue_control_dict(dest, float(t_last), end_s)
    log = dest / "log.rhoPimpleFoam"
    if log.is_file():
        log.rename(log.with_name(f"{log.name}.{t_last}"))
    completed, wall, why = await cfd_ta._solve(dest, end_s, timeout_s, slurm, n_procs)
    avg = cfd_ta.measure_window(
        dest, steady_from=old.steady_from, duration_s=end_s, discard_s=old.discard_s,
        force_component=force_component, force_scale=force_scale,
        wall_time_s=old.wall_time_s + wall, completed=completed, stop_reason=why,
        continued_from_s=[*old.continued_from_s, old.duration_s])
    with atomic_path(dest / AVERAGE_FILE) as tmp:
        tmp.write_text(json.dumps(asdict(avg), indent=1))
    return avg
