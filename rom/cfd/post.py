"""Post-processing of one solved case: mass flows, reed force, reed pressure, verdict.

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
case's (s, y) grid, flattened s-major; residual targets
:data:`rom.cfd.convergence.RESIDUAL_TARGETS_3D`).

The convergence criteria are :mod:`rom.cfd.convergence`'s; the monitor files are read by
:mod:`rom.cfd.monitors`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rom.cfd.convergence import evaluate_criteria, flatness_tail
from rom.cfd.foam import latest_time_dir
from rom.cfd.kind import CfdCase
from rom.cfd.monitors import read_force_history, read_residuals, read_series

__all__ = [
    "CasePost",
    "post_process",
    "read_reed_faces",
    "reed_pressure_star",
]


_MIN_TAIL = 2
"""Fewest iterations of the flatness window."""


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
    mdot_in_tail_kg_s, force_tail_n : float
        Inlet mass flow and force averaged over that window (the flatness criterion's,
        :func:`rom.cfd.convergence.flatness_tail`) [kg/s], [N]; the LTS-mean rule's
        values (:mod:`rom.cfd.lts_mean`).
    mdot_out_tail_kg_s : float
        Outlet mass flow averaged over the same window [kg/s]: the rule's balance.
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
    mdot_in_tail_kg_s: float = math.nan
    force_tail_n: float = math.nan
    mdot_out_tail_kg_s: float = math.nan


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

    d = latest_time_dir(Path(case_dir) / "postProcessing" / "reedFaces")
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


def _pressure_star(case_dir: Path, case: CfdCase, s_m: np.ndarray,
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


def _pressure_star_3d(case_dir: Path, case: CfdCase, s: np.ndarray, y: np.ndarray,
                      field: str = "p") -> np.ndarray:
    """p* on the case's (s, y) grid, flattened s-major, from the reed faces.

    Linear interpolation on a Delaunay triangulation of the face centres in plan (x = s,
    y), mirrored at the symmetry plane y = 0 so that stations on it are interior.
    Stations off the reed (the ROM's planform integral does not use them) get the
    triangulation's value where they lie inside the convex hull of the face centres
    (beside the neck) and the nearest face's value outside it.
    """
    from scipy.interpolate import LinearNDInterpolator, NearestNDInterpolator

    ss, yy = np.meshgrid(s, y, indexing="ij")
    stations = np.column_stack([ss.ravel(), yy.ravel()])
    faces = read_reed_faces(case_dir, field)
    if faces is None:
        return np.full(stations.shape[0], np.nan)
    xy = faces[0][:, :2]
    p_star = (faces[1] - case.p1_pa) / case.dp_pa
    both = np.vstack([xy, xy * np.array([1.0, -1.0])])
    values = np.concatenate([p_star, p_star])
    out = LinearNDInterpolator(both, values)(stations)
    outside = ~np.isfinite(out)
    if outside.any():
        out[outside] = NearestNDInterpolator(both, values)(stations[outside])
    return out


def reed_pressure_star(case_dir: Path, case: CfdCase,
                       s_m: Sequence[float] | np.ndarray | None = None, *,
                       field: str = "p") -> np.ndarray:
    """The table's ``pressure_star`` of a solved case, from :func:`read_reed_faces`.

    Parameters
    ----------
    case_dir : Path
        Solved case (reed faces sampled).
    case : CfdCase
        The case it was rendered from.
    s_m : sequence of float or None
        Radial stations of a radial profile [m]; None = the case's own
        (:meth:`rom.cfd.kind.CfdCase.pressure_grid`).  A case with an (s, y) grid
        (flapper3d) always uses its own.
    field : str
        Sampled pressure field (``"pMean"`` for a time average).

    Returns
    -------
    np.ndarray
        (k,) radial, or (n_s * n_y,) s-major for flapper3d; all NaN if no faces were
        sampled.
    """
    s_grid, y_grid = case.pressure_grid()
    if y_grid is not None:
        return _pressure_star_3d(Path(case_dir), case, s_grid, y_grid, field)
    s = s_grid if s_m is None else np.asarray(s_m, dtype=float)
    return _pressure_star(Path(case_dir), case, s, field)


def post_process(
    case_dir: Path,
    case: CfdCase,
    s_m: Sequence[float] | np.ndarray | None = None,
) -> CasePost:
    """Evaluate a solved case: mass flows, force, pressure profile and convergence.

    Parameters
    ----------
    case_dir : Path
        Case directory after :func:`rom.cfd.run.run_case`.
    case : CfdCase
        The case it was rendered from.
    s_m : sequence of float or None
        Radial stations [m] for ``pressure_star`` (None: the case's own grid, for the
        axisymmetric case the table's 0..5 mm).

    Returns
    -------
    CasePost
        The evaluation; ``converged`` False with a ``reason`` if any criterion fails
        (including missing output).
    """
    case_dir = Path(case_dir)
    s = case.pressure_grid()[0] if s_m is None else np.asarray(s_m, dtype=float)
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

    crit = evaluate_criteria(
        m_in, m_out, f_tot, history, min_tail=_MIN_TAIL, laminar=case.turbulence == "laminar",
        three_d=case.kind == "flapper3d",
    )
    window = flatness_tail(n_iter, _MIN_TAIL)
    n_f = int(f_tot.shape[0])
    mdot_in_tail = -float(np.mean(m_in[-window:, 1])) * scale if n_iter else math.nan
    force_tail = float(np.mean(f_tot[-min(window, n_f):, 1])) * scale if n_f else math.nan
    n_o = int(m_out.shape[0])
    mdot_out_tail = float(np.mean(m_out[-min(window, n_o):, 1])) * scale if n_o else math.nan
    reasons.extend(crit.reasons)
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
        residuals=crit.residuals,
        iterations=n_iter,
        wall_time_s=exec_time,
        spreads=crit.spreads,
        mdot_in_tail_kg_s=mdot_in_tail,
        force_tail_n=force_tail,
        mdot_out_tail_kg_s=mdot_out_tail,
    )
