"""Time-accurate continuation of a steady (LTS) case, averaged over physical time.

Where the plenum jet of a fine mesh stays unsteady, the local-time-stepping solver
never settles and its pseudo-time "window means" are not averages of anything
physical.  A CFD engineer then continues the run in true time (URANS) and averages
mass flow and reed force over a window of physical time after the start-up transient
has passed.  This module does that for a finished case directory of either kind:

1. copy the mesh, the set-up and the latest (LTS) fields into a new case, restarted at
   t = 0 (``0/uniform`` dropped);
2. switch it to physical time with foamlib: ``ddtSchemes Euler``, ``adjustTimeStep``
   at ``maxCo`` (flow Courant number; the pressure-based solver treats acoustics
   implicitly);
3. run rhoPimpleFoam through foamlib and average the function-object series over
   ``[discard_s, duration_s]`` with trapezoid weights (the time step varies).

The run also averages p (``fieldAverage``, from ``discard_s``) and samples p and its
mean on the reed's lower face at every write (``postProcessing/reedFaces``, field
``pMean``), so that a table point can take its pressure distribution from the same
window as its mass flow and force.

The result is written atomically to ``average.json`` in the new case; a rerun returns
it without solving again.  It is used by ``tools/mesh_independence.py`` and by the batch
runner (``flapper tables build --time-average-s``), which accepts a time average for a
table point only when :func:`rom.cfd.averaging.acceptance` finds nothing wrong with it;
the steady criteria of :mod:`rom.cfd.convergence` are not relaxed.  The settings, the
record and the acceptance criteria are :mod:`rom.cfd.averaging`.
"""

from __future__ import annotations

import asyncio
import json
import shutil
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from rom.atomic import atomic_path
from rom.cfd.averaging import (
    AVERAGE_FILE,
    TIMED_OUT,
    TimeAverage,
    read_average,
    window_mean,
)
from rom.cfd.commands import (
    foam_case,
    reconstruct_latest,
    run_step,
    run_steps,
    set_stop_now,
    write_decompose_dict,
)
from rom.cfd.foam import latest_time, use_openfoam_env
from rom.cfd.monitors import read_force_history, read_series

__all__ = [
    "MEAN_FIELD",
    "MIN_DT_S",
    "last_time_step",
    "measure_window",
    "merged_series",
    "prepare_time_accurate",
    "run_time_averaged",
    "run_time_averaged_async",
]

_POLL_S = 2.0

MIN_DT_S = 1e-13
"""A time step below this (the run starts at 1e-10 s and grows 20 % per step) means the
continuation has blown up; the run is stopped and reported, not waited for."""

MEAN_FIELD = "pMean"
"""Name of the time-mean pressure field sampled on the reed faces."""

def prepare_time_accurate(steady_dir: Path, dest: Path, *, duration_s: float,
                          max_co: float = 0.5, discard_s: float = 0.0) -> str:
    """Copy a finished steady case to ``dest`` and switch it to physical time.

    p is averaged from ``discard_s`` on (``pMean``) and sampled on the reed's lower face
    at every write, if the case has a ``system/reedFaces`` dictionary.

    Returns the steady case's time directory that became ``dest/0``.
    """
    from foamlib import FoamCase

    steady_dir, dest = Path(steady_dir), Path(dest)
    t_last = latest_time(steady_dir)
    if t_last is None or float(t_last) == 0.0:
        raise RuntimeError(f"{steady_dir} has no solved time directory to continue from")
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    for sub in ("constant", "system"):
        shutil.copytree(steady_dir / sub, dest / sub)
    shutil.copytree(steady_dir / t_last, dest / "0",
                    ignore=shutil.ignore_patterns("uniform", "rDeltaT*"))
    for name in ("case.json",):
        if (steady_dir / name).is_file():
            shutil.copy2(steady_dir / name, dest / name)
    foam = FoamCase(dest)
    with foam.fv_schemes as schemes:
        schemes["ddtSchemes"] = {"default": "Euler"}
    with foam.control_dict as cd:
        cd["startFrom"] = "startTime"
        cd["startTime"] = 0
        cd["stopAt"] = "endTime"
        cd["endTime"] = float(duration_s)
        # a start step far below the Courant limit: adjustTimeStep grows it by at
        # most 20 % per step, the first steps after the LTS field are not violent
        cd["deltaT"] = 1.0e-10
        cd["adjustTimeStep"] = True
        cd["maxCo"] = float(max_co)
        cd["maxDeltaT"] = float(duration_s) / 100.0
        cd["writeControl"] = "adjustableRunTime"
        cd["writeInterval"] = float(duration_s) / 4.0
        cd["purgeWrite"] = 1
        cd["timePrecision"] = 12
        functions: Any = cd["functions"]  # foamlib types a sub-dictionary as a union
        functions["pAverage"] = {
            "type": "fieldAverage", "libs": ["libfieldFunctionObjects.so"],
            "timeStart": float(discard_s), "writeControl": "writeTime",
            "restartOnRestart": False, "restartOnOutput": False, "periodicRestart": False,
            "fields": [("p", {"mean": True, "prime2Mean": False, "base": "time"})],
        }
        functions["domainMass"] = {
            "type": "volFieldValue", "libs": ["libfieldFunctionObjects.so"],
            "writeControl": "timeStep", "writeInterval": 1, "log": False,
            "writeFields": False, "regionType": "all", "operation": "volIntegrate",
            "fields": ["rho"],
        }
        if (dest / "system" / "reedFaces").is_file():
            # listed after pAverage, so pMean exists when the surfaces are written
            functions["reedFaces"] = {  # the directory read_reed_faces reads
                "type": "surfaces", "libs": ["libsampling.so"],
                "timeStart": float(discard_s), "writeControl": "writeTime",
                "interpolationScheme": "cell", "surfaceFormat": "foam",
                "fields": ["p", MEAN_FIELD],
                "surfaces": [("reedLower", {"type": "patch", "patches": ["reedLower"],
                                            "interpolate": False})],
            }
    return t_last


def last_time_step(log: Path) -> float | None:
    """The last ``deltaT = ...`` of a solver log [s] (its tail only), or None."""
    try:
        with log.open("rb") as fh:
            fh.seek(0, 2)
            fh.seek(max(0, fh.tell() - 20000))
            tail = fh.read().decode(errors="replace")
    except OSError:
        return None
    for line in reversed(tail.splitlines()):
        if line.startswith("deltaT ="):
            try:
                return float(line.split("=")[1])
            except ValueError:
                return None
    return None


async def _solve(dest: Path, duration_s: float, timeout_s: float, slurm: bool = False,
                 n_procs: int = 1) -> tuple[bool, float, str]:
    foam = foam_case(dest, slurm=slurm)
    log = dest / "log.rhoPimpleFoam"
    log.unlink(missing_ok=True)
    if n_procs > 1:
        write_decompose_dict(dest, n_procs)
        await run_steps(foam, dest, [("decomposePar", ["decomposePar", "-force"])],
                         slurm=slurm)
    t0 = time.perf_counter()
    task = asyncio.ensure_future(run_step(foam, ["rhoPimpleFoam"], slurm=slurm,
                                           parallel=n_procs > 1, cpus=n_procs))
    why = ""
    while not task.done():
        await asyncio.wait({task}, timeout=_POLL_S)
        if why or task.done():
            continue
        if time.perf_counter() - t0 > timeout_s:
            why = f"{TIMED_OUT} after {timeout_s:g} s"
        elif (dt := last_time_step(log)) is not None and dt < MIN_DT_S:
            why = f"time step collapsed to {dt:.1e} s"
        if why:
            set_stop_now(foam)  # write what was simulated; the means cover it
    code = await task
    if n_procs > 1 and code == 0:
        # the final fields, which the next dp level starts from, as one case
        code = await reconstruct_latest(foam, dest, slurm=slurm)
        if code != 0 and not why:
            why = f"reconstructPar exit code {code}"
    t_end = latest_time(dest)
    done = code == 0 and not why and t_end is not None and (
        float(t_end) >= duration_s * (1 - 1e-9))
    if code != 0 and not why:
        why = f"solver exit code {code}"
    return done, time.perf_counter() - t0, why


def run_time_averaged(steady_dir: Path, dest: Path, *, duration_s: float, discard_s: float,
                      force_component: int, force_scale: float = 1.0, max_co: float = 0.5,
                      timeout_s: float = 7200.0, n_procs: int = 1) -> TimeAverage:
    """Continue ``steady_dir`` in physical time and average mdot and reed force.

    Synchronous form of :func:`run_time_averaged_async` (its own event loop).
    """
    return asyncio.run(run_time_averaged_async(
        steady_dir, dest, duration_s=duration_s, discard_s=discard_s,
        force_component=force_component, force_scale=force_scale, max_co=max_co,
        timeout_s=timeout_s, n_procs=n_procs))


async def run_time_averaged_async(
        steady_dir: Path, dest: Path, *, duration_s: float, discard_s: float,
        force_component: int, force_scale: float = 1.0, max_co: float = 0.5,
        timeout_s: float = 7200.0, slurm: bool = False, n_procs: int = 1) -> TimeAverage:
    """Continue ``steady_dir`` in physical time and average mdot and reed force.

    The continuation runs on ``n_procs`` MPI ranks (decomposePar, ``-parallel``,
    reconstructPar of the last time), as Slurm jobs with ``slurm``.

    Parameters
    ----------
    steady_dir : Path
        A finished case of the batch runner (LTS fields in its latest time directory).
    dest : Path
        Directory of the time-accurate case (replaced unless it already holds a result).
    duration_s : float
        Physical time to simulate [s] (> 0).
    discard_s : float
        Start-up time left out of the means [s], 0 <= discard_s < duration_s.
    force_component : int
        0, 1, 2: force component along the valve axis (the case's ``force_component``).
    force_scale : float
        Factor from the modelled sector to the full valve, applied to mdot and force
        (the case's ``force_scale``; 1 keeps sector values).
    max_co : float
        Flow Courant number for ``adjustTimeStep`` (0 < max_co <= 1).
    timeout_s : float
        Solver wall-time limit [s]; a timed-out run averages what it simulated and is
        marked ``completed = False``.
    slurm : bool
        Run every command as a Slurm job (foamlib ``AsyncSlurmFoamCase``).
    n_procs : int
        MPI ranks of the solver (>= 1).

    Returns
    -------
    TimeAverage
        Also written to ``dest/average.json``.
    """
    if not duration_s > 0:
        raise ValueError(f"duration_s must be > 0 s, got {duration_s!r}")
    if not 0 <= discard_s < duration_s:
        raise ValueError(f"discard_s must be in [0, duration_s={duration_s!r}), got "
                         f"{discard_s!r}")
    if not 0 < max_co <= 1:
        raise ValueError(f"max_co must be in (0, 1], got {max_co!r}")
    if force_component not in (0, 1, 2):
        raise ValueError(f"force_component must be 0, 1 or 2, got {force_component!r}")
    if isinstance(n_procs, bool) or not isinstance(n_procs, int) or n_procs < 1:
        raise ValueError(f"n_procs must be an int >= 1, got {n_procs!r}")
    dest = Path(dest)
    done = read_average(dest)
    if done is not None:
        return done
    use_openfoam_env()
    t_last = prepare_time_accurate(steady_dir, dest, duration_s=duration_s, max_co=max_co,
                                   discard_s=discard_s)
    completed, wall, why = await _solve(dest.resolve(), duration_s, timeout_s, slurm, n_procs)
    avg = measure_window(dest, steady_from=f"{steady_dir}/{t_last}", duration_s=duration_s,
                         discard_s=discard_s, force_component=force_component,
                         force_scale=force_scale, wall_time_s=wall, completed=completed,
                         stop_reason=why)
    with atomic_path(dest / AVERAGE_FILE) as tmp:
        tmp.write_text(json.dumps(asdict(avg), indent=1))
    return avg


def merged_series(folder: Path, file: str,
                  read: Callable[[Path], np.ndarray] = read_series) -> np.ndarray:
    """One function object's series over every piece of a restarted run.

    A restarted run writes ``<folder>/<start time>/<file>``; the pieces are joined in
    order of their start, each cutting the earlier ones at its start time (a piece
    stopped after its last write leaves rows the next one computes again).  (0, 2)
    if there is none.
    """
    pieces = sorted((float(d.name), d / file) for d in Path(folder).glob("*")
                    if d.is_dir() and _is_number(d.name) and (d / file).is_file())
    out = np.empty((0, 2))
    for t0, path in pieces:
        out = np.concatenate([out[out[:, 0] <= t0], read(path)])
    return out


def _is_number(name: str) -> bool:
    try:
        float(name)
    except ValueError:
        return False
    return True


def measure_window(dest: Path, *, steady_from: str, duration_s: float, discard_s: float,
                   force_component: int, force_scale: float, wall_time_s: float,
                   completed: bool, stop_reason: str,
                   continued_from_s: list[float] | None = None) -> TimeAverage:
    """The :class:`TimeAverage` of the time-accurate case ``dest`` over
    ``[discard_s, duration_s]``, from its function-object series (every piece of a
    restarted run, :func:`merged_series`); the other fields are recorded as given.

    A run stopped before the window holds 3 samples (time-step collapse, timeout) gets
    NaN means, so that the record says why instead of failing on an empty window.
    """
    pp = Path(dest) / "postProcessing"
    m_in = merged_series(pp / "mdotIn", "surfaceFieldValue.dat")
    m_out = merged_series(pp / "mdotOut", "surfaceFieldValue.dat")
    force = merged_series(pp / "reedForces", "force.dat",
                          lambda f: read_force_history(f, force_component))
    # the run may have passed duration_s in its last step only by rounding; a window
    # continued further is cut at the end it is asked for
    m_in = m_in[m_in[:, 0] <= duration_s * (1 + 1e-9)]
    m_out = m_out[m_out[:, 0] <= duration_s * (1 + 1e-9)]
    force = force[force[:, 0] <= duration_s * (1 + 1e-9)]
    m_in[:, 1] *= -force_scale
    m_out[:, 1] *= force_scale
    force[:, 1] *= force_scale
    t_win = m_in[m_in[:, 0] >= discard_s, 0]
    if t_win.size < 3 and not completed:
        mi = mi_sd = mi_drift = mo = fo = fo_sd = fo_drift = float("nan")
        n, mean_dt = int(t_win.size), float("nan")
    else:
        mi, mi_sd, mi_drift, n = window_mean(m_in, discard_s)
        mo, _, _, _ = window_mean(m_out, discard_s)
        fo, fo_sd, fo_drift, _ = window_mean(force, discard_s)
        mean_dt = float((t_win[-1] - t_win[0]) / (n - 1))
    storage = float("nan")
    mass = merged_series(pp / "domainMass", "volFieldValue.dat")
    mass = mass[(mass[:, 0] >= discard_s) & (mass[:, 0] <= duration_s * (1 + 1e-9))]
    if mass.shape[0] >= 2 and mass[-1, 0] > mass[0, 0]:
        storage = float((mass[-1, 1] - mass[0, 1]) / (mass[-1, 0] - mass[0, 0])
                        * force_scale)
    return TimeAverage(
        case_dir=str(dest), steady_from=steady_from, duration_s=duration_s,
        discard_s=discard_s, n_steps=n, mean_dt_s=mean_dt,
        mdot_in_kg_s=mi, mdot_out_kg_s=mo, force_n=fo, mdot_in_rel_sd=mi_sd,
        force_rel_sd=fo_sd, mdot_in_rel_drift=mi_drift, force_rel_drift=fo_drift,
        wall_time_s=wall_time_s, completed=completed, storage_kg_s=storage,
        stop_reason=stop_reason, continued_from_s=list(continued_from_s or []))
