"""A large fully converged sub-grid of a lookup table (``flapper tables trim``).

A CFD batch can leave some (lift, dp) points unconverged; the ROM refuses such a table
(:func:`rom.tables.table_file.read_table`), because an unconverged point must never be used
silently.  This module drops whole lift rows and dp columns, never single values, until
every remaining point is converged, and records what it dropped in the provenance, so a
user can run the ROM on what the batch did converge while the rest is being fixed.
"""

from __future__ import annotations

import json
import re
from dataclasses import replace

import numpy as np

from rom.tables.schema import LookupTable, TableError

__all__ = ["POINT_LIST_ATTRS", "converged_subgrid", "trim_table"]

# Attributes holding a JSON list of [lift index, dp index, ...] points of the table (the
# batch's time-averaged points, their windows [i, j, start, end], its LTS-mean points):
# their indices must
# follow the kept rows and columns.
POINT_LIST_ATTRS = ("time_averaged_points", "time_average_windows", "lts_mean_points")


def _remap_points(text: str, rows: np.ndarray, cols: np.ndarray) -> str:
    """A JSON list of [i, j, ...] points restated in the kept grid's indices (dropped
    points leave the list; what follows the indices is kept)."""
    row_at = {int(r): k for k, r in enumerate(rows)}
    col_at = {int(c): k for k, c in enumerate(cols)}
    kept = [[row_at[p[0]], col_at[p[1]], *p[2:]] for p in json.loads(text)
            if p[0] in row_at and p[1] in col_at]
    return json.dumps(kept)


def _remap_text(text: str, rows: np.ndarray, cols: np.ndarray) -> str:
    """``[i, j]`` points named in a text (the ``time_averaging`` note) restated in the
    kept grid's indices, ``[dropped]`` where the point left the table."""
    row_at = {int(r): k for k, r in enumerate(rows)}
    col_at = {int(c): k for k, c in enumerate(cols)}

    def sub(m: re.Match[str]) -> str:
        i, j = int(m.group(1)), int(m.group(2))
        return f"[{row_at[i]}, {col_at[j]}]" if i in row_at and j in col_at else "[dropped]"

    return re.sub(r"\[(\d+), (\d+)\]", sub, text)


def converged_subgrid(converged: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of a large all-converged sub-grid (greedy).

    Repeatedly drops the lift row or dp column with the largest fraction of unconverged
    points (ties: the one that loses fewer converged points, then rows before columns),
    until no unconverged point is left.

    Parameters
    ----------
    converged : np.ndarray
        (n, m) bool.

    Returns
    -------
    tuple of np.ndarray
        Kept row indices and kept column indices (increasing).

    Raises
    ------
    TableError
        If nothing is left (no converged point).
    """
    ok = np.asarray(converged, dtype=bool)
    rows = list(range(ok.shape[0]))
    cols = list(range(ok.shape[1]))
    while rows and cols:
        sub = ok[np.ix_(rows, cols)]
        if sub.all():
            return np.array(rows), np.array(cols)
        bad_r = (~sub).sum(axis=1)
        bad_c = (~sub).sum(axis=0)
        cands = [(bad_r[i] / len(cols), -(len(cols) - bad_r[i]), 0, i) for i in range(len(rows))]
        cands += [(bad_c[j] / len(rows), -(len(rows) - bad_c[j]), 1, j) for j in range(len(cols))]
        _, _, kind, k = max(cands, key=lambda c: (c[0], c[1], -c[2]))
        if kind == 0:
            rows.pop(k)
        else:
            cols.pop(k)
    raise TableError("no converged point: nothing to keep")


def trim_table(table: LookupTable) -> LookupTable:
    """``table`` restricted to :func:`converged_subgrid` (unchanged if all converged).

    The result's ``provenance`` attribute says which lifts and dp levels were dropped and
    from which file; ``trimmed_from`` holds the source's sha256.
    """
    try:
        rows, cols = converged_subgrid(table.converged)
    except TableError as exc:
        raise TableError(f"{table.where}: {exc}") from None
    if rows.size == table.lift_m.size and cols.size == table.dp_pa.size:
        return table
    gone_l = [float(x) for i, x in enumerate(table.lift_m) if i not in set(rows.tolist())]
    gone_dp = [float(x) for j, x in enumerate(table.dp_pa) if j not in set(cols.tolist())]
    ix = np.ix_(rows, cols)
    attrs = dict(table.attrs)
    note = (f"trimmed to its converged sub-grid from {table.path.name if table.path else '?'}:"
            f" dropped lifts {json.dumps([round(x * 1e3, 4) for x in gone_l])} mm and dp "
            f"{json.dumps([round(x / 1e5, 3) for x in gone_dp])} bar (unconverged points)")
    attrs["provenance"] = f"{note}; {attrs.get('provenance', '')}"
    attrs["trimmed_from"] = table.file_sha256 or "unknown"
    for key in POINT_LIST_ATTRS:
        if key in attrs:
            attrs[key] = _remap_points(str(attrs[key]), rows, cols)
    if "time_averaging" in attrs:  # its text names points by index too
        attrs["time_averaging"] = _remap_text(str(attrs["time_averaging"]), rows, cols)
    # a new file: its own creation time and revision (the source's stay in the provenance)
    for key in ("created_utc", "project_revision"):
        if key in attrs:
            attrs[f"source_{key}"] = attrs.pop(key)
    return replace(
        table, lift_m=table.lift_m[rows], dp_pa=table.dp_pa[cols], alpha=table.alpha[ix],
        c_pv=table.c_pv[ix], mdot_kg_s=table.mdot_kg_s[ix], force_n=table.force_n[ix],
        converged=table.converged[ix], pressure_star=table.pressure_star[ix], attrs=attrs,
        uncertainty=(None if table.uncertainty is None
                     else table.uncertainty.subset(rows, cols)),
        path=None, file_sha256=None,
    )
