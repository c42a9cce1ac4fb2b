"""Convergence criteria of a steady (LTS) case, after the run and while it runs.

All must hold (see :data:`RESIDUAL_TARGETS`): the largest first initial residual of p,
Ux, Uy, h, k, omega over the last 10 iterations below its target (Uz is excluded: on a
wedge it is a round-off field normalised by ~0; the 3D case has
:data:`RESIDUAL_TARGETS_3D`); inlet mass flow, outlet mass flow and reed force each flat
over the last 10 % of the iterations, (max - min) / |mean| < ``FLAT_TOL`` = 0.1 % (outlet
mass flow ``FLAT_TOL_OUTLET`` = 1 %); inlet mass flow and the window-mean outlet mass
flow agree within ``BALANCE_TOL`` = 0.5 %.  :func:`rom.cfd.post.post_process` adds that
the solver ended normally with at least 100 iterations; :func:`live_converged` is the
early stop of :mod:`rom.cfd.run`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rom.cfd.monitors import read_force_history, read_residuals, read_series

__all__ = [
    "BALANCE_TOL",
    "FLAT_TOL",
    "FLAT_TOL_OUTLET",
    "LIVE_MARGIN",
    "RESIDUAL_TARGETS",
    "RESIDUAL_TARGETS_3D",
    "Criteria",
    "evaluate_criteria",
    "live_converged",
    "relative_spread",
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
    **RESIDUAL_TARGETS, "Ux": 1e-3, "Uy": 1e-3, "Uz": 1e-3, "h": 5e-4, "k": 3e-4,
}
"""Targets of the 3D case (``flapper3d``).

The velocity components' first initial residuals stall at 4-6e-4 on the 3D hex mesh
(cell aspect ratio up to 260 in the gap at small lift, first-order upwind, LTS) while
inlet and outlet mass flow and reed force are flat to < 2e-4 and the other equations
reach 1e-4 (0.028 mm, 0.3 bar: 2400 iterations); their target is 1e-3 there.  In the
transonic 3D runs (3.4 bar) the energy residual stalls at 1.1-2.1e-4 after 2500
iterations with the monitors flat and balanced; its 3D target is 5e-4.  On the
corner-refined mesh (``corner_cell_ratio`` 0.25; 3.8 mm valve, 0.1265 mm, 1.4 bar,
80,882 cells) the k residual stalls at 1.0-1.6e-4 from iteration 400 to 955 while every
other criterion holds from iteration 610 (inlet mass flow flat to 1e-5, in/out 0.03 %,
force to 2e-5 between 610 and 955); its 3D target is 3e-4, so that the early stop's
gate (:data:`LIVE_MARGIN` x target, 2.4e-4) lies above that stall.  Without it the point
runs 2000 iterations and a time average, an estimated 12 times the CPU time (docs/cfd_tables.md,
"flapper3d of the 3.8 mm valve").  The monitors' flatness (0.1 %) and the mass balance
(0.5 %) are the same as on the wedge."""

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


@dataclass(frozen=True)
class Criteria:
    """Outcome of :func:`evaluate_criteria`.

    Attributes
    ----------
    spreads : dict of str to float
        ``mdot_in``, ``mdot_out``, ``force`` -> relative spread over the window.
    residuals : dict of str to float
        Field -> largest first initial residual over the last 10 iterations.
    reasons : list of str
        The failed criteria (empty: all hold).
    """

    spreads: dict[str, float]
    residuals: dict[str, float]
    reasons: list[str]


def relative_spread(values: np.ndarray) -> float:
    """(max - min) / |mean| of ``values`` (inf for an empty or zero-mean series)."""
    if values.size == 0:
        return math.inf
    mean = abs(float(np.mean(values)))
    return math.inf if mean == 0.0 else float(np.ptp(values)) / mean


def flatness_tail(n_iter: int, min_tail: int) -> int:
    """Iterations of the flatness window: the last ``max(min_tail, n_iter // 10)``."""
    return max(min_tail, n_iter // 10)


def evaluate_criteria(
    m_in: np.ndarray,
    m_out: np.ndarray,
    f_tot: np.ndarray,
    history: dict[str, list[float]],
    *,
    min_tail: int,
    laminar: bool = False,
    three_d: bool = False,
    margin: float = 1.0,
) -> Criteria:
    """Spreads, residuals and failed criteria (residual, flatness, balance) of a run.

    ``m_in``, ``m_out`` and ``f_tot`` are (n, 2) (iteration, value) series of inlet and
    outlet mass flow and reed force, ``history`` the residuals of
    :func:`rom.cfd.monitors.read_residuals`.

    ``margin`` < 1 tightens every tolerance (the early stop uses it, so that the one
    more iteration a stopped solver runs cannot tip a criterion back over its limit).

    The flatness window is the last ``max(min_tail, n // 10)`` iterations; a ``laminar``
    case has no k and omega equations.
    """
    reasons: list[str] = []
    n_iter = int(m_in.shape[0])
    tail = flatness_tail(n_iter, min_tail)
    spreads = {
        "mdot_in": relative_spread(m_in[-tail:, 1]),
        "mdot_out": relative_spread(m_out[-tail:, 1]),
        "force": relative_spread(f_tot[-tail:, 1]),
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
    return Criteria(spreads, residuals, reasons)


def _case_record(case_dir: Path) -> dict[str, Any]:
    """``case.json`` of a rendered case ({} if missing or unreadable)."""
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

    Same criteria as :func:`rom.cfd.post.post_process` (residuals, flatness, balance),
    but the flatness window is at least ``window`` iterations and at least
    ``min_iterations`` must have run, so that a stop here is followed by ``converged``
    in :func:`rom.cfd.post.post_process`.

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
    reasons = evaluate_criteria(
        m_in, m_out, f_tot, history, min_tail=window, laminar=_is_laminar(Path(case_dir)),
        three_d=three_d, margin=LIVE_MARGIN,
    ).reasons
    return not reasons


def live_flat(case_dir: Path, *, min_iterations: int, max_spread: float) -> bool:
    """Whether a running case may stop for the LTS-mean rule (:mod:`rom.cfd.lts_mean`):
    at least ``min_iterations`` done, the inlet mass flow and the reed force flat to
    ``LIVE_MARGIN * max_spread`` over the last tenth of the iterations, and the window
    means of inlet and outlet flow within ``LIVE_MARGIN * BALANCE_TOL`` (what the rule
    accepts; the margin: the iterations a stopped solver still runs cannot tip the final
    figures over the rule's limits).
    """
    pp = Path(case_dir) / "postProcessing"
    try:
        m_in = read_series(pp / "mdotIn" / "0" / "surfaceFieldValue.dat")
        m_out = read_series(pp / "mdotOut" / "0" / "surfaceFieldValue.dat")
        f_tot = read_force_history(pp / "reedForces" / "0" / "force.dat",
                                   component=2 if _is_3d(Path(case_dir)) else 1)
    except (FileNotFoundError, ValueError, IndexError):
        return False
    n = min(m_in.shape[0], m_out.shape[0], f_tot.shape[0])
    if n < min_iterations:
        return False
    tail = flatness_tail(n, 2)  # rom.cfd.post's window: the last tenth
    limit = LIVE_MARGIN * max_spread
    inlet, outlet = -float(np.mean(m_in[n - tail:n, 1])), float(np.mean(m_out[n - tail:n, 1]))
    balanced = inlet > 0 and abs(inlet - outlet) / inlet <= LIVE_MARGIN * BALANCE_TOL
    return (balanced and relative_spread(m_in[n - tail:n, 1]) <= limit
            and relative_spread(f_tot[n - tail:n, 1]) <= limit)
