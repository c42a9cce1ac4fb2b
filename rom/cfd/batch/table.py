"""Assembly of a batch's results into a lookup table (:class:`rom.tables.schema.LookupTable`).

Unconverged points keep finite placeholders and ``converged = false``; time-averaged
points are listed in the table's attributes (``time_averaged_points``, and with the
window each used, ``time_average_windows``: ``[i, j, start_s, end_s]``).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from rom.cfd.batch.coefficients import flow_coefficients
from rom.cfd.batch.records import CaseResult, legacy_window
from rom.tables.schema import RADIAL_S_M, LookupTable

__all__ = ["assemble_table"]

"""Radius grid of the axisymmetric table's ``pressure_star`` [m]."""


def assemble_table(results: list[list[CaseResult]], *, geometry: dict[str, Any], gas: str,
                   T0_K: float, p1_pa: float, solver: str, openfoam_version: str,
                   provenance: str, s_m: np.ndarray = RADIAL_S_M, y_m: np.ndarray | None = None,
                   pressure_axis: str = "radius") -> LookupTable:
    """Coefficients from raw mdot and force (definitions in rom.tables.schema.DEFINITIONS).

    ``s_m`` (and ``y_m``) are the pressure grid the cases sampled (flattened s-major in
    ``CaseResult.pressure_star``): the radius grid of the axisymmetric case, or stations
    along the reed and across its half width (``pressure_axis="reed_s"``) for flapper3d.
    The other keywords are the table's attributes
    (:func:`rom.cfd.batch.metadata.table_metadata`).
    """
    lifts = np.array([row[0].lift_m for row in results])
    dps = np.array([r.dp_pa for r in results[0]])
    # time-averaged points: the inlet's mean (results written before this rule kept the
    # mean of inlet and outlet, which the plenum's stored mass biases)
    mdot = np.array([[r.mdot_in_kg_s if (r.time_averaged or r.lts_mean) else r.mdot_kg_s
                      for r in row] for row in results])
    force = np.array([[r.force_n for r in row] for row in results])
    conv = np.array([[r.converged for r in row] for row in results])
    p_shape = (s_m.size,) if y_m is None else (s_m.size, y_m.size)
    pstar = np.array([[np.reshape(r.pressure_star, p_shape) for r in row] for row in results])
    alpha, c_pv = flow_coefficients(mdot, force, lifts, dps,
                                    bore_diameter_m=float(geometry["bore_diameter_m"]),
                                    p1_pa=p1_pa, T0_K=T0_K, gas=gas)
    # Unconverged points keep finite placeholders (the reader refuses them unless asked)
    # so the file stays valid; their raw values are in the case folders.
    # a converged point whose pressure samples were not all written is not usable either
    p_ok = np.isfinite(pstar).all(axis=tuple(range(2, pstar.ndim)))
    bad = ~conv | ~np.isfinite(alpha) | ~np.isfinite(c_pv) | ~p_ok
    conv = conv & ~bad
    for arr in (alpha, c_pv, mdot, force):
        arr[bad] = 0.0
    pstar[bad] = 0.0
    cells = sorted({r.n_cells for row in results for r in row if r.n_cells > 0})
    averaged = [[i, j] for i, row in enumerate(results) for j, r in enumerate(row)
                if r.time_averaged and conv[i, j]]
    extra: dict[str, str] = {}
    if averaged:
        # which points are physical-time means, and how they were taken
        extra["time_averaged_points"] = json.dumps(averaged)
        extra["time_averaging"] = "; ".join(sorted(
            {r.averaging for row in results for r in row if r.time_averaged})) + (
            "; mdot of these points is the inlet's window mean")
        # the window each point used: its setting's, or longer where a retry continued
        # a drifting one (rom.cfd.batch.extension)
        used = {(i, j): results[i][j].window_s for i, j in averaged
                if len(results[i][j].window_s) == 2}
        extra["time_average_windows"] = json.dumps([[i, j, *w] for (i, j), w in used.items()])
        longer = [f"[{i}, {j}] {w[0]:g}-{w[1]:g} s" for (i, j), w in used.items()
                  if w != legacy_window(results[i][j].averaging)]
        if longer:
            extra["time_averaging"] += ("; windows continued to a longer one (drift alone "
                                        "failed the first): " + ", ".join(longer))
    lts = [[i, j] for i, row in enumerate(results) for j, r in enumerate(row)
           if r.lts_mean and conv[i, j]]
    if lts:
        # the points whose values are their stalled steady run's means (rom.cfd.lts_mean)
        extra["lts_mean_points"] = json.dumps(lts)
        extra["lts_mean"] = ("means of the steady run's last 10 % of iterations where its "
                             "inlet flow and force were flat (rom.cfd.lts_mean); mdot of "
                             "these points is the inlet's")
    return LookupTable(
        lift_m=lifts, dp_pa=dps, alpha=alpha, c_pv=c_pv, mdot_kg_s=mdot, force_n=force,
        converged=conv, pressure_star=pstar, s_m=np.asarray(s_m), y_m=y_m,
        pressure_axis=pressure_axis,
        geometry=geometry, gas=gas, T0_K=T0_K, p1_pa=p1_pa,
        attrs={"solver": solver, "openfoam_version": openfoam_version,
               "mesh_cells": json.dumps({"per_case": cells}), "provenance": provenance,
               **extra})
