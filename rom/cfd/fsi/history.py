"""The FSI run's histories (disk motion, force, mass flows) and its reference file.

Where each series comes from:

* lift and velocity: the ``sixDoFRigidBodyDisplacement`` condition's report in the
  solver log (``Centre of mass``, ``Linear velocity``; the last report of each time
  step, after its final outer corrector); lift = centre of mass - half the thickness;
* force on the disk: the ``reedForces`` function object (pressure and viscous, axial
  component, relative to p1), scaled from the wedge's sector to the whole disk;
* mass flows: the ``mdotIn`` / ``mdotOut`` function objects (sum of phi over the patch),
  scaled likewise; into the valve at the inlet and out of the domain at the outlet are
  positive.

A resumed run has several logs and several function-object folders (one per start):
each later start replaces what an earlier one wrote after its start time.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rom.atomic import atomic_path
from rom.cfd.fsi.run import solver_logs, solver_times
from rom.errors import SolveFailed

__all__ = ["FORCE_FIT_START_S", "FsiHistory", "gas_force_fit", "oscillation_figures",
           "read_history", "write_reference"]

FORCE_FIT_START_S: float = 4.0e-4
"""Start of the gas-force fit's window [s]: after the pressure step's acoustic start-up in
the bore (the force rings at about 15 kHz for 0.4 ms)."""

_TIME = re.compile(r"^Time = (\S+)\s*$", re.M)
_CM = re.compile(r"Centre of mass: \(\S+ (\S+) \S+\)")
_VEL = re.compile(r"Linear velocity: \(\S+ (\S+) \S+\)")
_DT = re.compile(r"^deltaT = (\S+)", re.M)
_VEC = re.compile(r"\(([^()]*)\)")


@dataclass(frozen=True)
class FsiHistory:
    """Time series of one FSI run, whole-disk values in SI units.

    Attributes
    ----------
    t_s, lift_m, velocity_m_s, force_n, mdot_in_kg_s, mdot_out_kg_s : numpy.ndarray
        One value per time step.
    dt_s : numpy.ndarray
        The time steps taken.
    record : dict
        The case's ``case.json``.
    cpu_time_s, wall_time_s : float
        Solver CPU and wall-clock time, all starts.
    """

    t_s: np.ndarray
    lift_m: np.ndarray
    velocity_m_s: np.ndarray
    force_n: np.ndarray
    mdot_in_kg_s: np.ndarray
    mdot_out_kg_s: np.ndarray
    dt_s: np.ndarray
    record: dict = field(default_factory=dict)
    cpu_time_s: float = float("nan")
    wall_time_s: float = float("nan")


def _log_motion(text: str) -> tuple[list[float], list[float], list[float], list[float]]:
    """(time, centre-of-mass y, velocity y, deltaT) of every completed time step."""
    marks = list(_TIME.finditer(text))
    ts, ys, vs, dts = [], [], [], []
    for k, m in enumerate(marks):
        end = marks[k + 1].start() if k + 1 < len(marks) else len(text)
        block = text[m.end():end]
        cm, vel = _CM.findall(block), _VEL.findall(block)
        if not cm or not vel or (k + 1 == len(marks) and "ExecutionTime" not in block):
            continue  # an unfinished last step
        ts.append(float(m.group(1)))
        ys.append(float(cm[-1]))
        vs.append(float(vel[-1]))
        before = text[marks[k - 1].end() if k else 0:m.start()]
        dt = _DT.findall(before)
        dts.append(float(dt[-1]) if dt else float("nan"))
    return ts, ys, vs, dts


def _splice(parts: list[tuple[float, np.ndarray]]) -> np.ndarray:
    """Rows of successive starts (each (start time, rows with time in column 0)), each
    start replacing the earlier rows from its start time on."""
    out: np.ndarray | None = None
    for t0, rows in sorted(parts, key=lambda p: p[0]):
        if out is not None:
            out = out[out[:, 0] < t0 - 1e-15]
            out = np.vstack([out, rows]) if rows.size else out
        else:
            out = rows
    if out is None:
        raise SolveFailed("no function-object output")
    return out


def _fo_rows(folder: Path, fo: str, filename: str, columns: list[int]) -> np.ndarray:
    parts = []
    for d in (folder / "postProcessing" / fo).glob("*"):
        files = sorted(d.glob(filename))
        if not files:
            continue
        rows = []
        for line in files[-1].read_text().splitlines():
            if not line.strip() or line.startswith("#"):
                continue
            nums = [float(line.split()[0])]
            vecs = _VEC.findall(line)
            flat = [float(v) for vec in vecs for v in vec.split()] if vecs else [
                float(v) for v in line.split()[1:]]
            nums += flat
            rows.append([nums[c] for c in columns])
        parts.append((float(d.name), np.array(rows, dtype=float).reshape(-1, len(columns))))
    if not parts:
        raise SolveFailed(f"{folder}: no postProcessing/{fo} output")
    return _splice(parts)


def read_history(folder: Path) -> FsiHistory:
    """Read the histories of a run FSI case (see the module docstring).

    Parameters
    ----------
    folder : Path
        The case folder.

    Returns
    -------
    FsiHistory

    Raises
    ------
    rom.errors.SolveFailed
        A log or function-object output is missing, or a series is not finite.
    """
    folder = Path(folder)
    record = json.loads((folder / "case.json").read_text())
    scale = 1.0 / float(record["sector_fraction"])
    half_t = 0.5 * float(record["base"]["reed_thickness_m"])
    motion_parts = []
    for log in solver_logs(folder):
        ts, ys, vs, dts = _log_motion(log.read_text(errors="replace"))
        if ts:
            motion_parts.append((ts[0], np.column_stack([ts, ys, vs, dts])))
    if not motion_parts:
        raise SolveFailed(f"{folder}: no completed time step in the solver logs")
    motion = _splice(motion_parts)
    force = _fo_rows(folder, "reedForces", "force*.dat", [0, 2])  # total force, y
    m_in = _fo_rows(folder, "mdotIn", "surfaceFieldValue*.dat", [0, 1])
    m_out = _fo_rows(folder, "mdotOut", "surfaceFieldValue*.dat", [0, 1])
    t = motion[:, 0]

    def on_t(rows: np.ndarray) -> np.ndarray:
        return np.interp(t, rows[:, 0], rows[:, 1])

    hist = FsiHistory(
        t_s=t, lift_m=motion[:, 1] - half_t, velocity_m_s=motion[:, 2],
        force_n=scale * on_t(force), mdot_in_kg_s=-scale * on_t(m_in),
        mdot_out_kg_s=scale * on_t(m_out), dt_s=motion[:, 3], record=record)
    for name in ("lift_m", "velocity_m_s", "force_n", "mdot_in_kg_s", "mdot_out_kg_s"):
        if not np.all(np.isfinite(getattr(hist, name))):
            raise SolveFailed(f"{folder}: the {name} history is not finite")
    cpu, wall = solver_times(folder)
    return FsiHistory(**{**hist.__dict__, "cpu_time_s": cpu, "wall_time_s": wall})


def write_reference(hist: FsiHistory, path: Path, level: str = "") -> Path:
    """Write an FSI history as a reference file (HDF5, atomically) that
    :func:`rom.compare.reference.read_reference` reads.

    Datasets (unit in each ``units`` attribute): ``t``, ``lift``, ``velocity``,
    ``force``, ``mdot`` (inlet: into the valve), ``mdot_outlet``, ``p0``, ``dp``.
    Attributes: ``wall_time_s`` and ``cpu_time_s`` (solver, all starts), ``n_cells``,
    the time-step settings and the steps taken, the mesh (``level``: the study level's
    name, ``corner_cell_ratio``: 0 = no corner refinement), the simulated end time
    ``t_end_s``, the whole case record as JSON (``case_json``), and what made it
    (``source``).

    Parameters
    ----------
    hist : FsiHistory
        The run's histories (:func:`read_history`).
    path : Path
        The file to write.
    level : str
        The level of :data:`rom.cfd.fsi.levels.LEVELS` the run is ("" = not one of them).

    Returns
    -------
    Path
        ``path``.
    """
    import h5py

    rec = hist.record
    base = rec["base"]
    p1 = float(base["p1_pa"])
    p0 = p1 + float(base["dp_pa"])
    series = {
        "t": (hist.t_s, "s"), "lift": (hist.lift_m, "m"),
        "velocity": (hist.velocity_m_s, "m/s"), "force": (hist.force_n, "N"),
        "mdot": (hist.mdot_in_kg_s, "kg/s"), "mdot_outlet": (hist.mdot_out_kg_s, "kg/s"),
        "p0": (np.full_like(hist.t_s, p0), "Pa"), "dp": (np.full_like(hist.t_s, p0 - p1), "Pa"),
    }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    dt = hist.dt_s[np.isfinite(hist.dt_s)]
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        for name, (values, unit) in series.items():
            ds = f.create_dataset(name, data=np.asarray(values, dtype=float))
            ds.attrs["units"] = unit
        f.attrs.update({
            "source": "OpenFOAM v1912 rhoPimpleFoam, moving mesh (displacementLaplacian), "
                      "rigid disk on a linear spring (sixDoFRigidBodyDisplacement); "
                      "rom.cfd.fsi",
            "wall_time_s": hist.wall_time_s, "cpu_time_s": hist.cpu_time_s,
            "n_cells": int(rec["n_cells"]), "n_gap": int(rec["n_gap"]),
            "resolution": float(base["resolution"]), "max_co": float(rec["max_co"]),
            "n_outer_correctors": int(rec["n_outer_correctors"]),
            "n_steps": int(hist.t_s.size), "level": level,
            "corner_cell_ratio": float(base.get("corner_cell_ratio") or 0.0),
            "t_end_s": float(hist.t_s[-1]),
            "dt_min_s": float(dt.min()) if dt.size else float("nan"),
            "dt_mean_s": float(dt.mean()) if dt.size else float("nan"),
            "dt_max_s": float(dt.max()) if dt.size else float("nan"),
            "disk_mass_kg": float(rec["disk_mass_kg"]),
            "spring_stiffness_n_m": float(rec["spring_stiffness_n_m"]),
            "initial_lift_m": float(base["lift_m"]), "dp_pa": float(base["dp_pa"]),
            "p1_pa": p1, "fluid": str(base["fluid"]),
            "case_json": json.dumps(rec),
        })
    return path


def gas_force_fit(hist: FsiHistory, t0_s: float, t1_s: float) -> tuple[float, float]:
    """Damping and stiffness of the gas force on the disk: least squares of
    ``F = F0 - k_gas (x - mean x) - c_gas v`` over ``[t0_s, t1_s]``.

    A second measure of the damping, from the force rather than the motion: it does not
    involve the structural step (a lag of the spring there changes the motion's decay,
    not the gas force's phase) and needs no count of extrema.  The damping ratio it
    gives is ``c_gas / (2 sqrt(m (k + k_gas)))``.

    Returns
    -------
    (c_gas_n_s_m, k_gas_n_m) : tuple of float

    Raises
    ------
    ValueError
        Fewer than 10 time steps in the window.
    """
    sel = (hist.t_s >= t0_s) & (hist.t_s <= t1_s)
    if int(sel.sum()) < 10:
        raise ValueError(f"gas_force_fit: {int(sel.sum())} time steps in [{t0_s:g}, {t1_s:g}] s")
    x, v = hist.lift_m[sel], hist.velocity_m_s[sel]
    a = np.column_stack([np.ones_like(x), x - x.mean(), v])
    coef = np.linalg.lstsq(a, hist.force_n[sel], rcond=None)[0]
    return float(-coef[2]), float(-coef[1])


def oscillation_figures(hist: FsiHistory, t_end_s: float | None = None) -> dict[str, float]:
    """The figures the time-step and mesh study compares: first swing, damped frequency
    and damping ratio of the lift (:func:`rom.results.oscillation.damped_oscillation`), mean
    lift and mean inlet mass flow over the run (or up to ``t_end_s``: levels compared over
    one window), peak lift, cost; and the gas force's damping and stiffness
    (:func:`gas_force_fit` from :data:`FORCE_FIT_START_S` to the window's end) with the
    damping ratio they give.

    The extrema are counted from the first maximum: the disk starts at rest at its lowest
    lift, where the step is applied, so a dip of its first steps (on the corner-refined
    mesh the disk sinks by 0.01 um before it rises) is no extremum of the free
    oscillation, and its "swing" to the first peak is the step's response, not a decay."""
    from rom.results.oscillation import damped_oscillation, turning_points

    keep = hist.t_s <= (hist.t_s[-1] if t_end_s is None else t_end_s)
    t, lift, mdot = hist.t_s[keep], hist.lift_m[keep], hist.mdot_in_kg_s[keep]
    idx = turning_points(lift, 0.01 * float(np.ptp(lift)))
    # start on the rise to the first peak (its extremum is then the first one found)
    start = (idx[0] + idx[1]) // 2 if idx.size >= 2 and lift[idx[0]] < lift[idx[1]] else 0
    osc = damped_oscillation(t[start:], lift[start:])
    span = t[-1] - t[0]
    c_gas, k_gas = gas_force_fit(hist, FORCE_FIT_START_S, float(t[-1]))
    m, k = float(hist.record["disk_mass_kg"]), float(hist.record["spring_stiffness_n_m"])
    return {
        "first_swing_m": osc.first_swing_m, "frequency_hz": osc.frequency_hz,
        "damping_ratio": osc.damping_ratio, "n_extrema": osc.n_extrema,
        "gas_damping_n_s_m": c_gas, "gas_stiffness_n_m": k_gas,
        "gas_damping_ratio": c_gas / (2.0 * float(np.sqrt(m * (k + k_gas)))),
        "peak_lift_m": float(lift.max()), "t_end_s": float(t[-1]),
        "mean_lift_m": float(np.trapezoid(lift, t) / span),
        "mean_mdot_kg_s": float(np.trapezoid(mdot, t) / span),
        "n_cells": int(hist.record["n_cells"]), "n_steps": int(t.size),
        "cpu_time_s": hist.cpu_time_s, "wall_time_s": hist.wall_time_s,
    }
