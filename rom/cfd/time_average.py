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
table point only when :func:`acceptance` finds nothing wrong with it; the steady
criteria of :mod:`rom.cfd.post` are not relaxed.
"""

from __future__ import annotations

import asyncio
import json
import shutil
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from rom.atomic import atomic_path
from rom.cfd.post import read_force_history, read_series
from rom.cfd.run import (
    _foam_case,
    _reconstruct_latest,
    _run_step,
    _run_steps,
    _set_stop_now,
    _use_openfoam_env,
    _write_decompose_dict,
    latest_time,
)

AVERAGE_FILE = "average.json"
_POLL_S = 2.0

DRIFT_TOL = 5e-3
"""Largest accepted |drift| (mean of the window's second half over its first half, minus
1) of the inlet mass flow and of the reed force.  A statistically steady window drifts
by its sampling noise only (0.04-0.3 % at 0.2 mm with a 0.4 ms window); 0.5 % keeps the
bias of the mean well inside the tables' 2 % mesh target."""

BALANCE_TOL = 5e-3
"""Largest accepted |mean inlet - mean outlet - d(stored mass)/dt| / mean inlet over the
window: the 0.5 % the steady criterion asks of a converged run, with the change of the
mass held in the domain counted.  At small lift the plenum holds some 60 ms of the valve's
mass flow, so the density it inherits from the pseudo-time start relaxes for far longer
than any affordable window (at 0.038 mm the raw window means differ by 12 %) while the
gap flow is steady; the storage term is measured (``domainMass``), not assumed."""

MIN_DT_S = 1e-13
"""A time step below this (the run starts at 1e-10 s and grows 20 % per step) means the
continuation has blown up; the run is stopped and reported, not waited for."""

MEAN_FIELD = "pMean"
"""Name of the time-mean pressure field sampled on the reed faces."""


@dataclass(frozen=True)
class TimeAveraging:
    """Settings of a time-accurate continuation (see :func:`run_time_averaged`).

    Parameters
    ----------
    duration_s : float
        Physical time to simulate [s], > 0.
    discard_s : float
        Start-up time left out of the means [s], 0 <= discard_s < duration_s.
    max_co : float
        Flow Courant number of ``adjustTimeStep``, 0 < max_co <= 1.
    """

    duration_s: float
    discard_s: float
    max_co: float = 1.0

    def __post_init__(self) -> None:
        if not (isinstance(self.duration_s, (int, float)) and self.duration_s > 0):
            raise ValueError(f"time average duration_s {self.duration_s!r}: allowed > 0 s")
        if not (isinstance(self.discard_s, (int, float))
                and 0 <= self.discard_s < self.duration_s):
            raise ValueError(f"time average discard_s {self.discard_s!r}: allowed "
                             f"0 <= discard_s < duration_s = {self.duration_s!r} s")
        if not (isinstance(self.max_co, (int, float)) and 0 < self.max_co <= 1):
            raise ValueError(f"time average max_co {self.max_co!r}: allowed (0, 1]")

    def label(self) -> str:
        """Short description, recorded with every time-averaged table point."""
        return (f"time average {self.discard_s:g}-{self.duration_s:g} s, Euler, "
                f"maxCo {self.max_co:g}")


@dataclass(frozen=True)
class TimeAverage:
    """Physical-time means of a time-accurate continuation.

    Attributes
    ----------
    case_dir : str
        The time-accurate case.
    steady_from : str
        The steady case (and its time directory) the run started from.
    duration_s, discard_s : float
        Simulated physical time, and the start-up part left out of the means [s].
    n_steps : int
        Time steps in the averaging window.
    mean_dt_s : float
        Mean time step in the window [s].
    mdot_in_kg_s, mdot_out_kg_s : float
        Mean mass flow through inlet and outlet (positive, for the modelled sector).
    force_n : float
        Mean reed force component (the case's ``force_component``, sector value).
    mdot_in_rel_sd, force_rel_sd : float
        Time-weighted standard deviation in the window over the mean.
    mdot_in_rel_drift, force_rel_drift : float
        Mean of the second half of the window over the mean of the first half, minus 1:
        a window that still drifts is not a statistically steady average.
    wall_time_s : float
        Solver wall time [s].
    completed : bool
        The solver reached ``duration_s`` (False: timed out or failed; the means then
        cover what was simulated).
    storage_kg_s : float
        Mean rate of change of the mass in the domain over the window (sector value
        times ``force_scale``, as the mass flows); NaN for runs made before it was
        recorded.
    stop_reason : str
        Why the run ended early ("" if it did not).
    """

    case_dir: str
    steady_from: str
    duration_s: float
    discard_s: float
    n_steps: int
    mean_dt_s: float
    mdot_in_kg_s: float
    mdot_out_kg_s: float
    force_n: float
    mdot_in_rel_sd: float
    force_rel_sd: float
    mdot_in_rel_drift: float
    force_rel_drift: float
    wall_time_s: float
    completed: bool
    storage_kg_s: float = float("nan")
    stop_reason: str = ""

    @property
    def balance(self) -> float:
        """|mean inlet - mean outlet| / mean inlet."""
        return abs(self.mdot_in_kg_s - self.mdot_out_kg_s) / self.mdot_in_kg_s

    @property
    def storage_balance(self) -> float:
        """|mean inlet - mean outlet - d(stored mass)/dt| / mean inlet (NaN if unknown)."""
        return abs(self.mdot_in_kg_s - self.mdot_out_kg_s - self.storage_kg_s) / (
            self.mdot_in_kg_s)


def acceptance(avg: TimeAverage, *, min_steps: int = 200) -> list[str]:
    """Why a time average cannot stand for a table point (empty list: it can).

    It must have reached its end time, hold at least ``min_steps`` steps in the window,
    drift by less than :data:`DRIFT_TOL` in inlet mass flow and force, and balance the
    inlet mean against the outlet mean plus the change of stored mass within
    :data:`BALANCE_TOL`.
    """
    reasons = []
    if not avg.completed:
        why = f" ({avg.stop_reason})" if avg.stop_reason else ""
        reasons.append(f"time-accurate run did not reach its end time{why}")
    if avg.n_steps < min_steps:
        reasons.append(f"only {avg.n_steps} steps in the window (< {min_steps})")
    values = (avg.mdot_in_kg_s, avg.mdot_out_kg_s, avg.force_n, avg.mdot_in_rel_drift,
              avg.force_rel_drift)
    if not all(np.isfinite(v) for v in values) or avg.mdot_in_kg_s == 0:
        reasons.append("non-finite or zero means")
        return reasons
    for name, drift in (("mdot_in", avg.mdot_in_rel_drift), ("force", avg.force_rel_drift)):
        if not abs(drift) < DRIFT_TOL:
            reasons.append(f"{name} drifts by {drift:+.2e} over the window "
                           f"(|drift| >= {DRIFT_TOL:.0e})")
    if not np.isfinite(avg.storage_kg_s):
        reasons.append("no record of the domain's mass (storage term unknown)")
    elif not avg.storage_balance < BALANCE_TOL:
        reasons.append(f"mean inlet - outlet - storage is {avg.storage_balance:.2e} of the "
                       f"inlet (>= {BALANCE_TOL:.0e})")
    return reasons


def _window_mean(series: np.ndarray, t_a: float) -> tuple[float, float, float, int]:
    """Trapezoid mean, relative sd and half-window drift of ``series`` for t >= t_a."""
    t, v = series[:, 0], series[:, 1]
    keep = t >= t_a
    t, v = t[keep], v[keep]
    if t.size < 3:
        raise RuntimeError(f"only {t.size} samples after t = {t_a:g} s: nothing to average")
    span = t[-1] - t[0]
    mean = float(np.trapezoid(v, t) / span)
    sd = float(np.sqrt(np.trapezoid((v - mean) ** 2, t) / span))
    mid = 0.5 * (t[0] + t[-1])
    first, second = t <= mid, t >= mid
    m1 = np.trapezoid(v[first], t[first]) / (t[first][-1] - t[first][0])
    m2 = np.trapezoid(v[second], t[second]) / (t[second][-1] - t[second][0])
    return mean, sd / abs(mean), float(m2 / m1 - 1.0), int(t.size)


def read_average(case_dir: Path) -> TimeAverage | None:
    """The :class:`TimeAverage` stored in ``case_dir``, or None."""
    path = Path(case_dir) / AVERAGE_FILE
    if not path.is_file():
        return None
    return TimeAverage(**json.loads(path.read_text()))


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
        functions = cd["functions"]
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


def _last_dt(log: Path) -> float | None:
    """The last ``deltaT = ...`` of a solver log (its tail only), or None."""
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
    foam = _foam_case(dest, slurm=slurm)
    log = dest / "log.rhoPimpleFoam"
    log.unlink(missing_ok=True)
    if n_procs > 1:
        _write_decompose_dict(dest, n_procs)
        await _run_steps(foam, dest, [("decomposePar", ["decomposePar", "-force"])],
                         slurm=slurm)
    t0 = time.perf_counter()
    task = asyncio.ensure_future(_run_step(foam, ["rhoPimpleFoam"], slurm=slurm,
                                           parallel=n_procs > 1, cpus=n_procs))
    why = ""
    while not task.done():
        await asyncio.wait({task}, timeout=_POLL_S)
        if why or task.done():
            continue
        if time.perf_counter() - t0 > timeout_s:
            why = f"timed out after {timeout_s:g} s"
        elif (dt := _last_dt(log)) is not None and dt < MIN_DT_S:
            why = f"time step collapsed to {dt:.1e} s"
        if why:
            _set_stop_now(foam)  # write what was simulated; the means cover it
    code = await task
    if n_procs > 1 and code == 0:
        # the final fields, which the next dp level starts from, as one case
        code = await _reconstruct_latest(foam, dest, slurm=slurm)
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
    _use_openfoam_env()
    t_last = prepare_time_accurate(steady_dir, dest, duration_s=duration_s, max_co=max_co,
                                   discard_s=discard_s)
    completed, wall, why = await _solve(dest.resolve(), duration_s, timeout_s, slurm, n_procs)
    pp = dest / "postProcessing"
    m_in = read_series(pp / "mdotIn" / "0" / "surfaceFieldValue.dat")
    m_out = read_series(pp / "mdotOut" / "0" / "surfaceFieldValue.dat")
    force = read_force_history(pp / "reedForces" / "0" / "force.dat", force_component)
    m_in[:, 1] *= -force_scale
    m_out[:, 1] *= force_scale
    force[:, 1] *= force_scale
    t_win = m_in[m_in[:, 0] >= discard_s, 0]
    if t_win.size < 3 and not completed:
        # stopped (time step collapse, timeout) before the window: no means, and the
        # record says why instead of failing on an empty window
        mi = mi_sd = mi_drift = mo = fo = fo_sd = fo_drift = float("nan")
        n, mean_dt = int(t_win.size), float("nan")
    else:
        mi, mi_sd, mi_drift, n = _window_mean(m_in, discard_s)
        mo, _, _, _ = _window_mean(m_out, discard_s)
        fo, fo_sd, fo_drift, _ = _window_mean(force, discard_s)
        mean_dt = float((t_win[-1] - t_win[0]) / (n - 1))
    storage = float("nan")
    mass_file = pp / "domainMass" / "0" / "volFieldValue.dat"
    if mass_file.is_file():
        mass = read_series(mass_file)
        mass = mass[mass[:, 0] >= discard_s]
        if mass.shape[0] >= 2 and mass[-1, 0] > mass[0, 0]:
            storage = float((mass[-1, 1] - mass[0, 1]) / (mass[-1, 0] - mass[0, 0])
                            * force_scale)
    avg = TimeAverage(
        case_dir=str(dest), steady_from=f"{steady_dir}/{t_last}", duration_s=duration_s,
        discard_s=discard_s, n_steps=n, mean_dt_s=mean_dt,
        mdot_in_kg_s=mi, mdot_out_kg_s=mo, force_n=fo, mdot_in_rel_sd=mi_sd,
        force_rel_sd=fo_sd, mdot_in_rel_drift=mi_drift, force_rel_drift=fo_drift,
        wall_time_s=wall, completed=completed, storage_kg_s=storage, stop_reason=why,
    )
    with atomic_path(dest / AVERAGE_FILE) as tmp:
        tmp.write_text(json.dumps(asdict(avg), indent=1))
    return avg
