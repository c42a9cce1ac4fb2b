"""Two tables of the same valve and lifts as one (``flapper tables merge``): more dp levels.

Why: a table's dp levels are fixed when its batch runs. Adding levels later (a low-dp
level below a shipped table's lowest, say) need not rerun the table: a second batch of
the same case at the same lifts computes the new levels only, and this module joins the
two along dp. Nothing is interpolated or changed: every point keeps its values, its
pressure distribution, its convergence flag and, where both tables carry a mesh study of
the same meshes, its mesh uncertainty. What cannot be joined is refused with the field
that differs: lifts, gas, geometry, case settings, pressure stations, overlapping dp
levels, or a mesh study in one table only.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np

from rom.tables.schema import LookupTable, TableError
from rom.tables.trim import POINT_LIST_ATTRS
from rom.tables.uncertainty_schema import MeshUncertainty

__all__ = ["case_settings", "merge_dp_levels"]

# rtol of "the same lift" between two batches of the same lift grid (geom: grids are
# recomputed from their end points in each batch: equal to round-off)
_LIFT_RTOL = 1e-9


_MERGED = "dp levels of two batches merged (flapper tables merge): "


def _settings_of(text: str) -> str:
    if text.startswith(_MERGED):  # a merged table: its first source's (both agree)
        depth, start = 0, text.find("[")
        for k in range(start, len(text)):
            depth += {"[": 1, "]": -1}.get(text[k], 0)
            if depth == 0:
                return _settings_of(text[start + 1:k])
    head, sep, rest = text.partition("): ")
    return rest if sep and head.startswith("CFD batch") else text


def case_settings(table: LookupTable) -> str:
    """The case and solver settings of a batch's provenance (the text after its work
    folder, ``CFD batch 'KIND' (FOLDER): SETTINGS``; of a merged table, its sources'); the
    whole provenance otherwise."""
    return _settings_of(str(table.attrs.get("provenance", "")))


def _mm(x: np.ndarray) -> list[float]:
    return [round(float(v) * 1e3, 5) for v in x]


def _bar(x: np.ndarray) -> list[float]:
    return [round(float(v) / 1e5, 5) for v in x]


def _same(name: str, a: object, b: object, wa: str, wb: str) -> None:
    if a != b:
        raise TableError(f"tables merge: {name} differs: {wa} has {a!r}, {wb} has {b!r}; "
                         "only tables of the same valve, gas and case settings join")


def _join(a: np.ndarray, b: np.ndarray, order: np.ndarray) -> np.ndarray:
    return np.concatenate([np.asarray(a), np.asarray(b)], axis=1)[:, order]


def _join_uncertainty(ua: MeshUncertainty, ub: MeshUncertainty, order: np.ndarray,
                      wa: str, wb: str) -> MeshUncertainty:
    for name in ("resolutions", "formal_order", "safety_factor_gci", "safety_factor_two_mesh"):
        _same(f"mesh study {name}", getattr(ua, name), getattr(ub, name), wa, wb)

    def cat(da: dict[str, np.ndarray], db: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {q: _join(da[q], db[q], order) for q in da}

    return MeshUncertainty(
        resolutions=ua.resolutions, n_cells=_join(ua.n_cells, ub.n_cells, order),
        h_rel=_join(ua.h_rel, ub.h_rel, order), values=cat(ua.values, ub.values),
        u=cat(ua.u, ub.u), method=cat(ua.method, ub.method), order=cat(ua.order, ub.order),
        formal_order=ua.formal_order, safety_factor_gci=ua.safety_factor_gci,
        safety_factor_two_mesh=ua.safety_factor_two_mesh)


def _points(table: LookupTable, key: str, col_at: np.ndarray) -> list[list[object]]:
    """A point-list attribute of ``table`` with its dp indices in the merged grid."""
    if key not in table.attrs:
        return []
    return [[p[0], int(col_at[p[1]]), *p[2:]] for p in json.loads(str(table.attrs[key]))]


def merge_dp_levels(a: LookupTable, b: LookupTable) -> LookupTable:
    """The table with the dp levels of both ``a`` and ``b`` (sorted), same lifts.

    Parameters
    ----------
    a, b : LookupTable
        Tables of the same case (gas, temperatures, geometry, case settings, pressure
        stations) at the same lifts, with no dp level in common. Either both carry a mesh
        uncertainty of the same meshes or neither does.

    Returns
    -------
    LookupTable
        In memory (no path): every point as it was in its source; ``attrs['provenance']``
        names both sources (with their sha256 where known), the point lists
        (time-averaged points, windows, LTS means) restated in the merged grid, the
        other attributes ``a``'s.

    Raises
    ------
    TableError
        Naming the field that differs, or the dp levels both hold.
    """
    wa, wb = a.where, b.where
    if a.lift_m.shape != b.lift_m.shape or not np.allclose(a.lift_m, b.lift_m,
                                                           rtol=_LIFT_RTOL, atol=0.0):
        raise TableError(
            f"tables merge: the lifts differ: {wa} has "
            f"{_mm(a.lift_m)} mm, {wb} {_mm(b.lift_m)} mm; only tables of the same lifts join")
    common = sorted(set(a.dp_pa.tolist()) & set(b.dp_pa.tolist()))
    if common:
        raise TableError(f"tables merge: both {wa} and {wb} hold the dp level(s) "
                         f"{_bar(np.array(common))} bar; allowed: disjoint dp levels")
    for name in ("gas", "T0_K", "p1_pa", "pressure_axis", "geometry"):
        _same(name, getattr(a, name), getattr(b, name), wa, wb)
    _same("case settings", case_settings(a), case_settings(b), wa, wb)
    for name in ("s_m", "y_m"):
        xa, xb = getattr(a, name), getattr(b, name)
        if (xa is None) != (xb is None) or (xa is not None and not np.array_equal(xa, xb)):
            raise TableError(f"tables merge: the pressure stations {name} differ between "
                             f"{wa} and {wb}; only tables of the same stations join")
    if (a.uncertainty is None) != (b.uncertainty is None):
        has, lacks = (wa, wb) if a.uncertainty is not None else (wb, wa)
        raise TableError(f"tables merge: {has} carries a mesh uncertainty and {lacks} does "
                         "not; build the other with the same --mesh-study (or neither)")
    dp = np.concatenate([a.dp_pa, b.dp_pa])
    order = np.argsort(dp, kind="stable")
    col_at = np.empty_like(order)
    col_at[order] = np.arange(order.size)  # source column k -> merged column
    na = a.dp_pa.size
    attrs = dict(a.attrs)
    for key in POINT_LIST_ATTRS:
        pts = _points(a, key, col_at[:na]) + _points(b, key, col_at[na:])
        if pts:
            attrs[key] = json.dumps(sorted(pts, key=lambda p: (p[0], p[1])))
        else:
            attrs.pop(key, None)
    if "time_averaging" in a.attrs or "time_averaging" in b.attrs:  # both, each named
        attrs["time_averaging"] = (
            f"{wa} (dp {_bar(a.dp_pa)} bar, its indices): {a.attrs.get('time_averaging', '-')}"
            f"; {wb} (dp {_bar(b.dp_pa)} bar, its indices): {b.attrs.get('time_averaging', '-')}")
    cells = [json.loads(str(t.attrs.get("mesh_cells", "{}"))) for t in (a, b)]
    per_case = [c.get("per_case") for c in cells]
    attrs["mesh_cells"] = json.dumps(
        {"per_case": sorted(set(per_case[0]) | set(per_case[1]))}
        if all(isinstance(p, list) for p in per_case)
        else {"merged_from": {wa: cells[0], wb: cells[1]}})

    def label(t: LookupTable) -> str:
        return f"{t.where} (sha256 {t.file_sha256[:12]})" if t.file_sha256 else t.where

    attrs["provenance"] = (f"{_MERGED}{label(a)} [{a.attrs.get('provenance', '')}] and {label(b)} "
                           f"[{b.attrs.get('provenance', '')}]")
    for key in ("created_utc", "project_revision"):  # a new file's own (the writer's)
        if key in attrs:
            attrs[f"source_{key}"] = attrs.pop(key)
    unc = (None if a.uncertainty is None or b.uncertainty is None
           else _join_uncertainty(a.uncertainty, b.uncertainty, order, wa, wb))
    return replace(
        a, dp_pa=dp[order], alpha=_join(a.alpha, b.alpha, order),
        c_pv=_join(a.c_pv, b.c_pv, order), mdot_kg_s=_join(a.mdot_kg_s, b.mdot_kg_s, order),
        force_n=_join(a.force_n, b.force_n, order),
        converged=_join(a.converged, b.converged, order),
        pressure_star=_join(a.pressure_star, b.pressure_star, order), attrs=attrs,
        uncertainty=unc, path=None, file_sha256=None)
