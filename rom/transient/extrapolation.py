"""The record of a run's excursions outside its lookup table.

Outside the table's (lift, |dp|) grid both models hold the coefficients at the
table edge; the result says, per bound, how often and by how much at most. The
record is a plain dict (JSON as written to the result file):

    {"lift_low":  {"count": int, "max_excess": float, "table_limit": float, "unit": "m"},
     "lift_high": {...}, "dp_high": {..., "unit": "Pa"}}

with only the bounds that were exceeded (empty: no extrapolation). ``count`` is
accepted integrator steps (modal ROM) or output samples (1D model);
``max_excess`` is the largest distance beyond ``table_limit`` (the grid's first
lift, last lift, last dp level). What counts is :func:`rom.transient.lookup.table_excess`,
for both models: a lift below a lowest row at lift 0 is not extrapolation (the closed
valve: a seat penetration is still closed), and neither, in this record, is |dp| below
the lowest dp level, where the coefficients are held at that level too. That one is
not dp-independent (the CFD's coefficients still change with dp there,
docs/cfd_tables.md), so :func:`low_dp_note` reports, apart, how long the open valve
ran below it and which way the table's trend says the held value errs.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rom.errors import SolveFailed
from rom.transient.lookup import table_excess

BOUND_UNITS = {"lift_low": "m", "lift_high": "m", "dp_high": "Pa"}
"""The bounds recorded, with the unit of their excess."""

_BOUND_TEXT = {"lift_low": "lift below the table's lowest lift",
               "lift_high": "lift above the table's highest lift",
               "dp_high": "|dp| above the table's highest dp level"}


def extrapolation_record(counts: dict[str, int], max_excess: dict[str, float],
                         limits: dict[str, float]) -> dict[str, dict[str, Any]]:
    """Assemble the record (see module docstring) from per-bound figures.

    Parameters
    ----------
    counts, max_excess, limits : dict
        Keyed by the names in :data:`BOUND_UNITS`.
    """
    return {name: {"count": int(counts[name]), "max_excess": float(max_excess[name]),
                   "table_limit": float(limits[name]), "unit": unit}
            for name, unit in BOUND_UNITS.items() if counts[name] > 0}


def sampled_extrapolation(lift_m: np.ndarray, dp_pa: np.ndarray, lift_grid_m: np.ndarray,
                          dp_grid_pa: np.ndarray) -> dict[str, dict[str, Any]]:
    """The record from sampled lift and dp (the 1D model's output samples)."""
    ex = np.array([table_excess(float(x), abs(float(d)), lift_grid_m, dp_grid_pa)
                   for x, d in zip(lift_m, dp_pa, strict=True)]).reshape(-1, 3)
    excess = {"lift_low": ex[:, 0], "lift_high": ex[:, 1], "dp_high": ex[:, 2]}
    limits = {"lift_low": float(lift_grid_m[0]), "lift_high": float(lift_grid_m[-1]),
              "dp_high": float(dp_grid_pa[-1])}
    counts = {k: int(np.sum(v > 0.0)) for k, v in excess.items()}
    worst = {k: float(np.max(v, initial=0.0)) for k, v in excess.items()}
    return extrapolation_record(counts, worst, limits)


def extrapolation_notes(record: dict[str, dict[str, Any]], counted: str) -> list[str]:
    """One sentence per exceeded bound of a record, for the run summary.

    Parameters
    ----------
    record : dict
        As returned by :func:`extrapolation_record`.
    counted : str
        What ``count`` counts ("accepted steps", "output samples").
    """
    return [f"{_BOUND_TEXT[name]} {r['table_limit']:.6g} {r['unit']} by up to "
            f"{r['max_excess']:.3g} {r['unit']} ({counted}: {r['count']}; coefficients "
            "held at the table edge)" for name, r in record.items()]


def low_dp_note(t_s: np.ndarray, lift_m: np.ndarray, dp_pa: np.ndarray,
                dp_grid_pa: np.ndarray, lift_grid_m: np.ndarray, coef: np.ndarray
                ) -> list[str]:
    """A sentence when the open valve (lift > 0) ran with 0 < |dp| below the table's lowest
    dp level, from the output samples (each counts one output interval); else none.

    The coefficients are held at the lowest level there. Which way that errs is the
    table's own trend between its two lowest levels at the lifts the run held, read from
    ``coef`` (the mass-flow coefficient the run used, ``(lift, dp)`` on ``lift_grid_m`` x
    ``dp_grid_pa``): where it falls towards low dp the held value is too high and the mass
    flow there is likely overstated; where it rises, understated (the disk table falls
    there at 0.02 mm, friction over the seat land, and rises above 0.1 mm, the orifice).
    """
    t = np.asarray(t_s, dtype=float)
    adp = np.abs(np.asarray(dp_pa, dtype=float))
    low = float(dp_grid_pa[0])
    lift = np.asarray(lift_m, dtype=float)
    held = (lift > 0.0) & (adp > 0.0) & (adp < low)
    n = int(held.sum())
    if n == 0 or t.size < 2:
        return []
    dt = float(t[1] - t[0])
    text = (f"|dp| below the table's lowest dp level {low / 1e5:.3g} bar while the valve is "
            f"open, for about {n * dt * 1e3:.3g} ms ({n} output samples): coefficients held "
            "at that level")
    c = np.asarray(coef, dtype=float)
    if c.ndim != 2 or c.shape[1] < 2:
        return [f"{text} (one dp level: no trend to say which way that errs)"]
    lg = np.asarray(lift_grid_m, dtype=float)
    c0 = np.interp(lift[held], lg, c[:, 0])
    c1 = np.interp(lift[held], lg, c[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        change = c0 / c1 - 1.0  # the lowest level against the next, at each held lift
    falls = int(np.sum(change < 0.0))
    span = (f"the table's coefficient at {low / 1e5:.3g} bar is {100 * np.nanmin(change):+.1f}"
            f" to {100 * np.nanmax(change):+.1f} % of that at {float(dp_grid_pa[1]) / 1e5:.3g} "
            "bar at the lifts held")
    if falls == n:
        verdict = "it falls towards low dp there, so the mass flow there is likely overstated"
    elif falls == 0:
        verdict = "it rises towards low dp there, so the mass flow there is likely understated"
    else:
        verdict = (f"it falls towards low dp at {100 * falls / n:.0f} % of those samples and "
                   "rises at the rest, so the mass flow there is over- or understated by lift")
    return [f"{text}; {span}: {verdict} (docs/cfd_tables.md)"]


def table_notes(record: dict[str, dict[str, Any]], counted: str, t_s: np.ndarray,
                lift_m: np.ndarray, dp_pa: np.ndarray, dp_grid_pa: np.ndarray,
                lift_grid_m: np.ndarray, coef: np.ndarray) -> list[str]:
    """A run's ``extrapolation_notes``: :func:`extrapolation_notes` of its record, then
    :func:`low_dp_note` of its output samples (``coef``: its mass-flow coefficient grid)."""
    return [*extrapolation_notes(record, counted),
            *low_dp_note(t_s, lift_m, dp_pa, dp_grid_pa, lift_grid_m, coef)]


def refuse_unallowed(record: dict[str, dict[str, Any]], *, extrapolate: bool, source_kind: str,
                     where: str) -> None:
    """Raise SolveFailed where a test-rig run went beyond the table's dp range although
    ``tables.extrapolate`` is false.

    A prescribed or surge source's pressures are known before the run and refused then
    (:func:`rom.transient.inputs.check_scene_resources`); the rig's dp is the run's own
    outcome, so it is checked here, after it.
    """
    r = record.get("dp_high")
    if extrapolate or source_kind != "test_rig" or r is None:
        return
    raise SolveFailed(
        f"{where}: the test rig's |dp| went beyond the table's highest dp level "
        f"{r['table_limit']:.6g} Pa by up to {r['max_excess']:.3g} Pa ({r['count']} "
        "steps or samples), and tables.extrapolate = false refuses coefficients held at the "
        "table edge: use a table that covers the dp, lower source.test_pressure_bar, or "
        "set tables.extrapolate = true")
