"""Post-processing of one axisymmetric valve case run by :mod:`rom.cfd.axisymmetric`.

Reads the function-object outputs of the rendered ``controlDict`` and the solver log:

* ``postProcessing/mdotIn/0/surfaceFieldValue.dat``, ``.../mdotOut/...``: sum(phi) on the
  inlet and outlet patches per iteration (mass flow of the wedge sector, inlet negative);
* ``postProcessing/reedForces/0/force.dat``: force on the reed disk (lower, rim and upper
  faces) with ``pRef = p1``, i.e. the net gas force; ``reedLowerForces`` the lower face;
* ``postProcessing/reedFaces/<t>/reedLower/{faceCentres,scalarField/p}``: p on every
  face of the disk's lower face at the latest time, written after the solve by
  :func:`rom.cfd.run.sample_reed_faces` in OpenFOAM's list format and read back with
  foamlib (:func:`read_reed_faces`); ``pressure_star`` on the table's radial stations
  ``s_m`` (0..5 mm) is interpolated linearly in r between face centres (beyond the disk
  rim R_h = 4.5 mm, where the real reed's neck still lies, the plenum's p* = 0);
* ``log.rhoPimpleFoam``: initial residuals and execution time.

Wedge quantities are scaled by ``360 / wedge_deg`` to the full valve.  The 3D half model
(``flapper3d``, :mod:`rom.cfd.flapper3d.case`) is read the same way with its own conventions
(``case.force_scale`` = 2, ``case.force_component`` = z, the valve axis there; p* on the
case's (s, y) grid, flattened s-major; residual targets :data:`RESIDUAL_TARGETS_3D`).

Convergence criteria (all must hold, see :data:`RESIDUAL_TARGETS`): the largest first
initial residual of p, Ux, Uy, h, k, omega over the last 10 iterations below its target
(Uz is excluded: on a wedge it is a round-off field normalised by ~0); inlet mass flow,
outlet mass flow and reed force each flat over the last 10 % of the iterations,
(max - min) / |mean| < ``FLAT_TOL`` = 0.1 % (outlet mass flow ``FLAT_TOL_OUTLET`` = 1 %);
inlet mass flow and the window-mean outlet mass flow agree within ``BALANCE_TOL`` = 0.5 %;
the solver ended normally with at least 100 iterations.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rom.cfd.axisymmetric import SAMPLE_S_M, AxisymmetricCase

__all__ = [
    "BALANCE_TOL",
    "FLAT_TOL",
    "FLAT_TOL_OUTLET",
    "live_converged",
    "RESIDUAL_TARGETS",
    "RESIDUAL_TARGETS_3D",
    "CasePost",
    "post_process",
    "read_force_history",
    "read_residuals",
    "read_series",
]

RESIDUAL_TARGETS: dict[str, float] = {
    "p": 1e-4,
    "Ux": 1e-4,
    "Uy": 1e-4,
    "h": 1e-4,
    "k": 1e-4,
    "omega": 1e-4,
}
"""Targets for the first initial residual of each equation per iteration.

On the wedge Uz is a round-off field normalised by ~0 and left out; the 3D case has
its own targets, :data:`RESIDUAL_TARGETS_3D`."""

RESIDUAL_TARGETS_3D: dict[str, float] = {
    **RESIDUAL_TARGETS, "Ux": 1e-3, "Uy": 1e-3, "Uz": 1e-3, "h": 5e-4,
}
"""Targets of the 3D case (``flapper3d``).

The velocity components' first initial residuals stall at 4-6e-4 on the 3D hex mesh
(cell aspect ratio up to 260 in the gap at small lift, first-order upwind, LTS) while
inlet and outlet mass flow and reed force are flat to < 2e-4 and the other equations
reach 1e-4 (0.028 mm, 0.3 bar: 2400 iterations); their target is 1e-3 there.  In the
transonic 3D runs (3.4 bar) the energy residual stalls at 1.1-2.1e-4 after 2500
iterations with the monitors flat and balanced; its 3D target is 5e-4.  The monitors'
flatness (0.1 %) and the mass balance (0.5 %) are the same as on the wedge."""

FLAT_TOL: float = 1e-3
"""Allowed relative spread of mdot and force over the last 10 % of iterations."""

FLAT_TOL_OUTLET: float = 1e-2
"""Allowed relative spread of the outlet mass flow over the last 10 % of iterations.

Looser than :data:`FLAT_TOL`: above ~0.8 bar the outlet flux keeps a slow oscillation of
a few 0.1 % (mass stored and released by the large plenum cells in LTS pseudo-time) while
inlet mdot and force are flat to < 0.05 %.  The balance test uses the window mean.
"""

BALANCE_TOL: float = 5e-3
"""Allowed relative difference of inlet and outlet mass flow."""

LIVE_MARGIN: float = 0.8
"""The early stop needs every criterion met with 20 % to spare: after ``stopAt writeNow``
the solver runs one more iteration, which once put a residual at 1.01e-4 against 1e-4."""

_TURBULENCE_FIELDS = ("k", "omega")

_SOLVING = re.compile(r"Solving for (\w+), Initial residual = ([-+0-9.eE]+)")


@dataclass(frozen=True)
class CasePost:
    """Evaluated result of one case (full 360 deg valve, SI).

    Attributes
    ----------
    converged : bool
        All convergence criteria hold.
    reason : str
        ``"converged"`` or the failed criteria, ``"; "``-separated.
    mdot_in_kg_s, mdot_out_kg_s : float
        Mass flow through inlet and outlet at the last iteration [kg/s].
    force_n : float
        Net axial gas force on the reed disk (gauge to p1, opening positive) [N].
    force_lower_n : float
        Part of ``force_n`` on the disk's lower face [N].
    s_m : np.ndarray
        Radial stations [m].
    pressure_star : np.ndarray
        (p - p1) / (p0 - p1) at ``s_m`` (NaN where no sample was written).
    residuals : dict
        Field -> largest first initial residual over the last 10 iterations.
    iterations : int
        Iterations run.
    wall_time_s : float
        Solver execution time from the log [s].
    spreads : dict
        ``mdot_in``, ``mdot_out``, ``force`` -> relative spread over the last 10 %.
    """

    converged: bool
    reason: str
    mdot_in_kg_s: float
    mdot_out_kg_s: float
    force_n: float
    force_lower_n: float
    s_m: np.ndarray
    pressure_star: np.ndarray
    residuals: dict[str, float]
    iterations: int
    wall_time_s: float
    spreads: dict[str, float] = field(default_factory=dict)


def read_series(path: Path) -> np.ndarray:
    """Two-column (time, value) function-object file, ``#`` comments skipped.

    Parameters
    ----------
    path : Path
        ``surfaceFieldValue.dat``.

    Returns
    -------
    np.ndarray
        (n, 2) array; if a run was restarted, later rows replace earlier ones.
    """
    rows: dict[float, float] = {}
    for line in Path(path).read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        parts = line.split()
        rows[float(parts[0])] = float(parts[1])
    if not rows:
        return np.empty((0, 2))
    t = np.array(sorted(rows))
    return np.column_stack([t, [rows[x] for x in t]])


def read_force_history(path: Path, component: int = 1) -> np.ndarray:
    """(time, total force component) from a v1912 ``forces`` ``force.dat``.

    Parameters
    ----------
    path : Path
        ``force.dat`` (columns time, (total), (pressure), (viscous)).
    component : int
        0, 1, 2 for x, y, z (y is the valve axis).

    Returns
    -------
    np.ndarray
        (n, 2) array.
    """
    rows: dict[float, float] = {}
    for line in Path(path).read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        parts = line.replace("(", " ").replace(")", " ").split()
        rows[float(parts[0])] = float(parts[1 + component])
    t = np.array(sorted(rows))
    return np.column_stack([t, [rows[x] for x in t]]) if rows else np.empty((0, 2))


def read_residuals(log: Path) -> tuple[dict[str, list[float]], float]:
    """First initial residual of every equation per iteration, and the execution time.

    Parameters
    ----------
    log : Path
        Solver log.

    Returns
    -------
    tuple of (dict, float)
        Field -> list of residuals (one per iteration), and the last ``ExecutionTime`` [s]
        (NaN if absent).
    """
    history: dict[str, list[float]] = {}
    seen: set[str] = set()
    exec_time = math.nan
    for line in Path(log).read_text(errors="replace").splitlines():
        if line.startswith("Time = "):
            seen = set()
        elif line.startswith("ExecutionTime"):
            exec_time = float(line.split()[2])
        else:
            m = _SOLVING.search(line)
            if m and m.group(1) not in seen:
                seen.add(m.group(1))
                history.setdefault(m.group(1), []).append(float(m.group(2)))
    return history, exec_time


def _latest_dir(parent: Path) -> Path | None:
    """Subdirectory of ``parent`` with the largest numeric name."""
    best: tuple[float, Path] | None = None
    if not parent.is_dir():
        return None
    for d in parent.iterdir():
        try:
            t = float(d.name)
        except ValueError:
            continue
        if best is None or t > best[0]:
            best = (t, d)
    return None if best is None else best[1]


def read_reed_faces(case_dir: Path, field: str = "p") -> tuple[np.ndarray, np.ndarray] | None:
    """Face centres and pressure on the reed's lower face, read back with foamlib.

    Reads the latest ``postProcessing/reedFaces/<time>/reedLower`` written by
    :func:`rom.cfd.run.sample_reed_faces` (OpenFOAM's ``foam`` surface format: the
    ``faceCentres`` and ``scalarField/<field>`` lists).

    Parameters
    ----------
    case_dir : Path
        A solved case.
    field : str
        Sampled pressure field: ``"p"``, or ``"pMean"`` (the time mean of a
        time-accurate continuation, :mod:`rom.cfd.time_average`).

    Returns
    -------
    (centres, p) or None
        ``centres`` (n, 3) [m] and ``p`` (n,) [Pa] of the modelled sector's faces; None if
        the sampling output is missing or empty.
    """
    from foamlib import FoamFile

    d = _latest_dir(Path(case_dir) / "postProcessing" / "reedFaces")
    if d is None:
        return None
    surf = d / "reedLower"
    if not (surf / "faceCentres").is_file() or not (surf / "scalarField" / field).is_file():
        return None
    centres = np.asarray(FoamFile(surf / "faceCentres")[None], dtype=float).reshape(-1, 3)
    p = np.asarray(FoamFile(surf / "scalarField" / field)[None], dtype=float).ravel()
    if p.size == 0 or centres.shape[0] != p.size:
        return None
    return centres, p


def _pressure_star(case_dir: Path, case: AxisymmetricCase, s_m: np.ndarray,
                   field: str = "p") -> np.ndarray:
    """p* on the radial stations ``s_m`` from the reed faces (linear in r between centres).

    Between the axis and the first face centre the first value holds (dp/dr = 0 on the
    axis), and from the last centre to the rim R_h the last one.  Beyond the rim there is
    no disk: the ROM lays the radial p* over the real reed planform, whose neck reaches
    past R_h, so those stations get the plenum's pressure, p* = 0 (the outlet condition;
    the former point sampling at the disk's height measured |p*| <= 0.004 at 4.7-5 mm).
    """
    faces = read_reed_faces(case_dir, field)
    if faces is None:
        return np.full(s_m.shape, np.nan)
    r, p = faces[0][:, 0], faces[1]
    order = np.argsort(r)
    out = np.interp(s_m, r[order], (p[order] - case.p1_pa) / case.dp_pa)
    out[s_m > 0.5 * case.head_diameter_m * (1 + 1e-9)] = 0.0
    return out


def _pressure_star_3d(case_dir: Path, case: object, field: str = "p") -> np.ndarray:
    """p* on the case's (s, y) grid, flattened s-major, from the reed faces.

    Linear interpolation on a Delaunay triangulation of the face centres in plan (x = s,
    y), mirrored at the symmetry plane y = 0 so that stations on it are interior.
    Stations off the reed (the ROM's planform integral does not use them) get the
    triangulation's value where they lie inside the convex hull of the face centres
    (beside the neck) and the nearest face's value outside it.
    """
    from scipy.interpolate import LinearNDInterpolator, NearestNDInterpolator

    from rom.cfd.flapper3d.case import sample_grid

    s, y = sample_grid(case.geometry)  # type: ignore[attr-defined]
    ss, yy = np.meshgrid(s, y, indexing="ij")
    stations = np.column_stack([ss.ravel(), yy.ravel()])
    faces = read_reed_faces(case_dir, field)
    if faces is None:
        return np.full(stations.shape[0], np.nan)
    xy = faces[0][:, :2]
    p_star = (faces[1] - case.p1_pa) / case.dp_pa  # type: ignore[attr-defined]
    both = np.vstack([xy, xy * np.array([1.0, -1.0])])
    values = np.concatenate([p_star, p_star])
    out = LinearNDInterpolator(both, values)(stations)
    outside = ~np.isfinite(out)
    if outside.any():
        out[outside] = NearestNDInterpolator(both, values)(stations[outside])
    return out


def reed_pressure_star(case_dir: Path, case: object,
                       s_m: Sequence[float] | np.ndarray = SAMPLE_S_M, *,
                       field: str = "p") -> np.ndarray:
    """The table's ``pressure_star`` of a solved case, from :func:`read_reed_faces`.

    Parameters
    ----------
    case_dir : Path
        Solved case (reed faces sampled).
    case : AxisymmetricCase or Flapper3DCase
        The case it was rendered from.
    s_m : sequence of float
        Radial stations of an axisymmetric case [m] (flapper3d uses its own (s, y) grid,
        :func:`rom.cfd.flapper3d.case.sample_grid`).
    field : str
        Sampled pressure field (``"pMean"`` for a time average).

    Returns
    -------
    np.ndarray
        (k,) radial, or (n_s * n_y,) s-major for flapper3d; all NaN if no faces were
        sampled.
    """
    if getattr(case, "kind", "") == "flapper3d":
        return _pressure_star_3d(Path(case_dir), case, field)
    return _pressure_star(Path(case_dir), case, np.asarray(s_m, dtype=float), field)


def _spread(values: np.ndarray) -> float:
    """(max - min) / |mean| of ``values`` (inf for an empty or zero-mean series)."""
    if values.size == 0:
        return math.inf
    mean = abs(float(np.mean(values)))
    return math.inf if mean == 0.0 else float(np.ptp(values)) / mean


def _criteria(
    m_in: np.ndarray,
    m_out: np.ndarray,
    f_tot: np.ndarray,
    history: dict[str, list[float]],
    *,
    min_tail: int,
    laminar: bool = False,
    three_d: bool = False,
    margin: float = 1.0,
) -> tuple[dict[str, float], dict[str, float], list[str]]:
    """Spreads, residuals and failed criteria (residual, flatness, balance) of a run.

    ``margin`` < 1 tightens every tolerance (the early stop uses it, so that the one
    more iteration a stopped solver runs cannot tip a criterion back over its limit).

    The flatness window is the last ``max(min_tail, n // 10)`` iterations; a ``laminar``
    case has no k and omega equations.
    """
    reasons: list[str] = []
    n_iter = int(m_in.shape[0])
    tail = max(min_tail, n_iter // 10)
    spreads = {
        "mdot_in": _spread(m_in[-tail:, 1]),
        "mdot_out": _spread(m_out[-tail:, 1]),
        "force": _spread(f_tot[-tail:, 1]),
    }
    residuals: dict[str, float] = {}
    targets = RESIDUAL_TARGETS_3D if three_d else RESIDUAL_TARGETS
    for name, target in targets.items():
        if laminar and name in _TURBULENCE_FIELDS:
            continue
        hist = history.get(name, [])
        residuals[name] = max(hist[-10:]) if hist else math.nan
        if not hist:
            reasons.append(f"no residuals for {name}")
        elif not residuals[name] < margin * target:
            reasons.append(f"residual {name} {residuals[name]:.2e} >= {target:.0e}")
    for key, value in spreads.items():
        tol = FLAT_TOL_OUTLET if key == "mdot_out" else FLAT_TOL
        if not value < margin * tol:
            reasons.append(f"{key} not flat over last 10 % ({value:.2e} >= {tol:.0e})")
    mdot_in = -float(m_in[-1, 1]) if n_iter else math.nan
    # window mean: the outlet flux carries a slow plenum "breathing" of a few 0.1 %
    mdot_out = float(np.mean(m_out[-tail:, 1])) if m_out.shape[0] else math.nan
    balance = abs(mdot_in - mdot_out) / abs(mdot_in) if mdot_in else math.inf
    if not balance < margin * BALANCE_TOL:
        reasons.append(f"inlet/outlet mdot differ by {balance:.2e} >= {BALANCE_TOL:.0e}")
    return spreads, residuals, reasons


def _case_record(case_dir: Path) -> dict:
    """``case.json`` of a rendered case ({} if missing or unreadable)."""
    import json

    try:
        return json.loads((case_dir / "case.json").read_text())
    except (FileNotFoundError, ValueError):
        return {}


def _is_laminar(case_dir: Path) -> bool:
    """Whether the rendered case (``case.json``) is laminar."""
    return _case_record(case_dir).get("turbulence") == "laminar"


def _is_3d(case_dir: Path) -> bool:
    """Whether the rendered case is the 3D half model (valve axis z, not y)."""
    return _case_record(case_dir).get("kind") == "flapper3d"


def live_converged(case_dir: Path, *, min_iterations: int = 200, window: int = 100) -> bool:
    """Whether a running case already meets the convergence criteria (early stop).

    Same criteria as :func:`post_process` (residuals, flatness, balance), but the flatness
    window is at least ``window`` iterations and at least ``min_iterations`` must have run,
    so that a stop here is followed by ``converged`` in :func:`post_process`.

    Parameters
    ----------
    case_dir : Path
        Case directory of a running (or finished) rhoPimpleFoam case.
    min_iterations : int
        Iterations required before a stop.
    window : int
        Minimum flatness window [iterations].

    Returns
    -------
    bool
        True if the run may be stopped now.
    """
    pp = Path(case_dir) / "postProcessing"
    try:
        m_in = read_series(pp / "mdotIn" / "0" / "surfaceFieldValue.dat")
        m_out = read_series(pp / "mdotOut" / "0" / "surfaceFieldValue.dat")
        three_d = _is_3d(Path(case_dir))
        f_tot = read_force_history(pp / "reedForces" / "0" / "force.dat",
                                   component=2 if three_d else 1)
        history, _ = read_residuals(Path(case_dir) / "log.rhoPimpleFoam")
    except (FileNotFoundError, ValueError, IndexError):
        return False
    n = min(m_in.shape[0], m_out.shape[0], f_tot.shape[0])
    if n < max(min_iterations, 100, window):
        return False
    m_in, m_out, f_tot = m_in[:n], m_out[:n], f_tot[:n]
    _, _, reasons = _criteria(
        m_in, m_out, f_tot, history, min_tail=window, laminar=_is_laminar(Path(case_dir)),
        three_d=three_d, margin=LIVE_MARGIN,
    )
    return not reasons


def post_process(
    case_dir: Path,
    case: AxisymmetricCase,
    s_m: Sequence[float] | np.ndarray = SAMPLE_S_M,
) -> CasePost:
    """Evaluate a solved case: mass flows, force, pressure profile and convergence.

    Parameters
    ----------
    case_dir : Path
        Case directory after :func:`rom.cfd.run.run_case`.
    case : AxisymmetricCase
        The case it was rendered from.
    s_m : sequence of float
        Radial stations [m] for ``pressure_star`` (default: the table's 0..5 mm grid).

    Returns
    -------
    CasePost
        The evaluation; ``converged`` False with a ``reason`` if any criterion fails
        (including missing output).
    """
    case_dir = Path(case_dir)
    s = np.asarray(s_m, dtype=float)
    scale = case.force_scale
    pp = case_dir / "postProcessing"
    reasons: list[str] = []
    try:
        m_in = read_series(pp / "mdotIn" / "0" / "surfaceFieldValue.dat")
        m_out = read_series(pp / "mdotOut" / "0" / "surfaceFieldValue.dat")
        comp = case.force_component
        f_tot = read_force_history(pp / "reedForces" / "0" / "force.dat", component=comp)
        f_low = read_force_history(pp / "reedLowerForces" / "0" / "force.dat", component=comp)
    except (FileNotFoundError, ValueError, IndexError) as exc:
        nan = math.nan
        return CasePost(False, f"missing function-object output: {exc}", nan, nan, nan, nan,
                        s, np.full(case.n_pressure_samples, np.nan), {}, 0, nan)
    history, exec_time = read_residuals(case_dir / "log.rhoPimpleFoam")
    n_iter = int(m_in.shape[0])
    mdot_in = -float(m_in[-1, 1]) * scale if n_iter else math.nan
    mdot_out = float(m_out[-1, 1]) * scale if m_out.shape[0] else math.nan
    force = float(f_tot[-1, 1]) * scale if f_tot.shape[0] else math.nan
    force_low = float(f_low[-1, 1]) * scale if f_low.shape[0] else math.nan

    spreads, residuals, crit = _criteria(
        m_in, m_out, f_tot, history, min_tail=2, laminar=case.turbulence == "laminar",
        three_d=case.kind == "flapper3d",
    )
    reasons.extend(crit)
    if n_iter < 100:
        reasons.append(f"only {n_iter} iterations")
    # serial logs end with "End"; parallel ones add "Finalising parallel run"
    tail = (case_dir / "log.rhoPimpleFoam").read_text(errors="replace").splitlines()[-4:]
    if "End" not in (line.strip() for line in tail):
        reasons.append("solver did not end normally")
    if not all(math.isfinite(v) for v in (mdot_in, mdot_out, force)):
        reasons.append("non-finite mdot or force")
    return CasePost(
        converged=not reasons,
        reason="converged" if not reasons else "; ".join(reasons),
        mdot_in_kg_s=mdot_in,
        mdot_out_kg_s=mdot_out,
        force_n=force,
        force_lower_n=force_low,
        s_m=s,
        pressure_star=reed_pressure_star(case_dir, case, s),
        residuals=residuals,
        iterations=n_iter,
        wall_time_s=exec_time,
        spreads=spreads,
    )
