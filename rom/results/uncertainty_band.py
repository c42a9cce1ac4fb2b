"""The band of a run's outputs over the table's mesh uncertainty (``uncertainty.json``).

The runs of ``flapper run --uncertainty`` are the 3 x 3 grid of shifts ``(s_alpha,
s_c_pv)`` in {-1, 0, +1}^2 of the table's alpha (with mass flow) and c_pv (with force
and the distribution's resultant) by their per-point uncertainty
(:mod:`rom.tables.perturb`); (0, 0) is the nominal run.  The band of an output is its
range over the nine runs.  The four corners bound it if the output is monotone in each
shift; the edge midpoints test that on the grid: where an output is monotone along
every row and column of the grid its extremes are at corners (``monotone_in_alpha``,
``monotone_in_c_pv``, ``extremes_at_corners`` say whether that held), where it is not
(a threshold such as a new contact or a lost oscillation interval) the range over the
nine runs is still reported, and it is only a sample of the band.

Every function here takes the summaries (:func:`rom.results.summary.summary`) and
returns JSON-ready values.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["CORNERS", "GRID", "RUN_KEYS", "SCALAR_OUTPUTS", "band_record", "interval_band",
           "run_name", "scalar_band", "uncertainty_band"]

Shift = tuple[int, int]

GRID: tuple[Shift, ...] = tuple((a, c) for a in (-1, 0, 1) for c in (-1, 0, 1))
"""The runs' ``(s_alpha, s_c_pv)``, nominal (0, 0) included."""

CORNERS: tuple[Shift, ...] = tuple(s for s in GRID if 0 not in s)
"""The four corners of the grid."""

SCALAR_OUTPUTS: tuple[str, ...] = ("max_lift_m", "peak_mdot_kg_s", "max_dp_pa")
"""Summary keys whose band is reported."""

RUN_KEYS: tuple[str, ...] = (
    "max_lift_m", "time_of_max_lift_s", "peak_mdot_kg_s", "max_dp_pa", "mass_kg",
    "seat_impacts", "retainer_impacts", "interval_times_s",
    "opening_interval_frequencies_hz", "closing_interval_frequencies_hz")
"""Summary keys each run records in ``uncertainty.json`` (``runs``)."""

UNCERTAINTY_SCHEMA_VERSION = 1
"""Version of the keys of ``uncertainty.json``."""


def run_name(shift: Shift) -> str:
    """``nominal`` or ``alpha+U_c_pv-U`` (``0`` for an unshifted quantity)."""
    if shift == (0, 0):
        return "nominal"

    def part(s: int) -> str:
        return {-1: "-U", 0: "0", 1: "+U"}[s]

    return f"alpha{part(shift[0])}_c_pv{part(shift[1])}"


def _monotone(v: list[float]) -> bool:
    d = np.diff(v)
    return bool(np.all(d >= 0) or np.all(d <= 0))


def scalar_band(values: Mapping[Shift, float]) -> dict[str, Any]:
    """Band of one output over the grid runs ``{(s_alpha, s_c_pv): value}``.

    Returns
    -------
    dict
        ``nominal``, ``low``, ``high``, ``low_run``, ``high_run`` (run names),
        ``low_rel`` / ``high_rel`` (relative to nominal), ``monotone_in_alpha`` and
        ``monotone_in_c_pv`` (along every row / column of the grid),
        ``extremes_at_corners``.
    """
    nominal = float(values[(0, 0)])
    lo = min(values, key=lambda k: values[k])
    hi = max(values, key=lambda k: values[k])
    levels = (-1, 0, 1)
    in_a = all(_monotone([values[(a, c)] for a in levels]) for c in levels)
    in_c = all(_monotone([values[(a, c)] for c in levels]) for a in levels)
    corner_vals = [values[k] for k in CORNERS]
    at_corners = min(corner_vals) == values[lo] and max(corner_vals) == values[hi]
    rel = (lambda x: x / nominal - 1.0) if nominal != 0 else (lambda x: float("nan"))
    return {"nominal": nominal, "low": float(values[lo]), "high": float(values[hi]),
            "low_run": run_name(lo), "high_run": run_name(hi),
            "low_rel": rel(float(values[lo])), "high_rel": rel(float(values[hi])),
            "monotone_in_alpha": in_a, "monotone_in_c_pv": in_c,
            "extremes_at_corners": bool(at_corners)}


def _phase_intervals(s: Mapping[str, Any], phase: str) -> tuple[np.ndarray, np.ndarray]:
    """(mid-times, frequencies) of a run's opening or closing intervals."""
    t = np.asarray(s["interval_times_s"], float)
    f = np.asarray(s["interval_frequencies_hz"], float)
    before = t < float(s["time_of_max_lift_s"])
    keep = before if phase == "opening" else ~before
    return t[keep], f[keep]


def interval_band(summaries: Mapping[Shift, Mapping[str, Any]], phase: str
                  ) -> list[dict[str, Any]]:
    """Per interval of the nominal run's ``phase`` (``opening`` / ``closing``): the band of
    its frequency over the runs.

    Each other run contributes the interval of the same phase nearest in time, if it lies
    within one nominal period (1 / f) of the nominal one; ``n_runs`` counts the runs
    that did (of ``len(summaries)``, the nominal included), ``missing_runs`` names the
    others (the oscillation there moved by more than a period or vanished).
    """
    t0, f0 = _phase_intervals(summaries[(0, 0)], phase)
    others = {k: _phase_intervals(s, phase) for k, s in summaries.items() if k != (0, 0)}
    out = []
    for t, f in zip(t0, f0, strict=True):
        got, missing = [float(f)], []
        for k, (tk, fk) in others.items():
            if tk.size and np.min(np.abs(tk - t)) <= 1.0 / f:
                got.append(float(fk[np.argmin(np.abs(tk - t))]))
            else:
                missing.append(run_name(k))
        out.append({"t_s": float(t), "nominal_hz": float(f), "low_hz": min(got),
                    "high_hz": max(got), "n_runs": len(got), "missing_runs": missing})
    return out


def uncertainty_band(summaries: Mapping[Shift, Mapping[str, Any]]) -> dict[str, Any]:
    """Bands of :data:`SCALAR_OUTPUTS` and of the opening and closing interval
    frequencies over the grid runs (keys ``outputs``, ``opening_intervals``,
    ``closing_intervals``; ``interval_counts``: per run, how many of each)."""
    missing = [run_name(s) for s in GRID if s not in summaries]
    if missing:
        raise ValueError(f"uncertainty_band: runs missing: {', '.join(missing)}")
    return {
        "outputs": {k: scalar_band({s: float(summaries[s][k]) for s in GRID})
                    for k in SCALAR_OUTPUTS},
        "opening_intervals": interval_band(summaries, "opening"),
        "closing_intervals": interval_band(summaries, "closing"),
        "interval_counts": {run_name(s): {
            "opening": len(summaries[s]["opening_interval_frequencies_hz"]),
            "closing": len(summaries[s]["closing_interval_frequencies_hz"])} for s in GRID},
    }


def band_record(summaries: Mapping[Shift, Mapping[str, Any]], *, scene: str, table: str,
                table_sha256: str, digest: Mapping[str, Any],
                table_files: Mapping[str, str]) -> dict[str, Any]:
    """The content of ``uncertainty.json``.

    Keys: ``schema_version``, ``scene``, ``table`` and ``table_sha256`` (the nominal
    table), ``shifts`` (what the runs changed), ``table_uncertainty`` (``digest``:
    meshes, methods, median and largest U / |value|), ``runs`` (per run name: ``s_alpha``,
    ``s_c_pv``, ``table_file`` and the :data:`RUN_KEYS` of its summary), and those of
    :func:`uncertainty_band`: ``outputs`` (per :data:`SCALAR_OUTPUTS` key ``nominal``,
    ``low``, ``high``, ``low_run``, ``high_run``, ``low_rel``, ``high_rel``,
    ``monotone_in_alpha``, ``monotone_in_c_pv``, ``extremes_at_corners``),
    ``opening_intervals`` and ``closing_intervals`` (per nominal interval ``t_s``,
    ``nominal_hz``, ``low_hz``, ``high_hz``, ``n_runs``, ``missing_runs``) and
    ``interval_counts``.  SI units throughout (m, kg/s, Pa, s, Hz).
    """
    return {
        "schema_version": UNCERTAINTY_SCHEMA_VERSION, "scene": scene, "table": table,
        "table_sha256": table_sha256,
        "shifts": "alpha (with mdot and cd) and c_pv (with force and the pressure "
                  "distribution's resultant) each shifted by s_alpha, s_c_pv in {-1, 0, 1} "
                  "times their per-point mesh uncertainty U, at every table point at once; "
                  f"{len(GRID)} runs",
        "table_uncertainty": dict(digest),
        "runs": {run_name(s): {"s_alpha": s[0], "s_c_pv": s[1],
                               "table_file": table_files[run_name(s)],
                               **{k: summaries[s][k] for k in RUN_KEYS}} for s in GRID},
        **uncertainty_band(summaries),
    }
