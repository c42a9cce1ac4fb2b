"""Is a lookup table usable?  Schema checks and physical bounds, one entry point.

:func:`validate_table` runs on every table read or written.  First the schema
(attributes, shapes, dtypes, finite values, increasing grids), then the physics of the
converged points: positive coefficients and flows, the flow coefficient below the
choked-flux ceiling (:func:`alpha_ceiling`) and the pressure ratio between vacuum and
the upstream stagnation pressure.  Unconverged points hold placeholders (the batch
writes 0) and are refused as a whole unless ``allow_unconverged``; their values are not
checked against the physics.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from datetime import datetime
from typing import Any

import numpy as np

from rom.tables.consistency import check_consistency
from rom.tables.schema import (
    DEFINITIONS,
    FIELD_ATTRS,
    OTHER_ATTRS,
    PRESSURE_AXES,
    REQUIRED_GEOMETRY,
    SCHEMA_VERSION,
    UNITS,
    LookupTable,
    TableError,
)
from rom.tables.uncertainty_schema import (
    UNCERTAINTY_GROUP,
    UNCERTAINTY_METHODS,
    UNCERTAINTY_QUANTITIES,
    UncertaintyMethod,
)

__all__ = [
    "ALPHA_AREA_MARGIN",
    "CHOKED_FLUX_FACTOR",
    "P_STAR_MAX",
    "alpha_ceiling",
    "check_schema_version",
    "validate_table",
]

_K_MAX = 5.0 / 3.0  # monatomic gas: the largest ratio of specific heats of an ideal gas

CHOKED_FLUX_FACTOR: float = math.sqrt(_K_MAX) * (2.0 / (_K_MAX + 1.0)) ** (
    (_K_MAX + 1.0) / (2.0 * (_K_MAX - 1.0)))
"""Choked mass flux over ``sqrt(p0 rho0)``, 0.726 (k = 5/3; 0.685 for nitrogen, k = 1.4).

No steady adiabatic flow from the stagnation state (p0, rho0) passes more than
``G* = CHOKED_FLUX_FACTOR sqrt(p0 rho0)`` through any cross-section, whatever the
downstream pressure or pressure recovery behind the throat; the factor grows with k,
so the monatomic value bounds every ideal gas."""

ALPHA_AREA_MARGIN: float = 1.25
"""Allowance on :func:`alpha_ceiling` for ``A_flow``, which is the nominal throat.

The real smallest section of a bent, tilted reed is a few per cent larger than
``pi d_bore x``, and dense gases deviate from the ideal-gas ceiling.  The shipped CFD
tables reach 0.96 of the unscaled nitrogen ceiling (0.72 of this bound).  Errors this
check exists for are factors of 2 and more: mass flow in g/s, a wedge sector not scaled
to 360 degrees, the bore radius taken for the diameter."""

P_STAR_MAX: float = 1.25
"""Largest accepted p* = (p - p1)/(p0 - p1).

Static pressure cannot exceed the upstream stagnation pressure (p* <= 1) in adiabatic
flow; the stagnation point overshoots in CFD and in the interpolation of face values
(1.025 in the shipped 3D table).  A p referenced to vacuum instead of p1 reaches
p* = 1 + p1/dp, 4.4 at 0.3 bar: a table with any low dp level is refused."""


def alpha_ceiling(dp_pa: np.ndarray | float, p1_pa: float) -> np.ndarray:
    """Largest physical flow coefficient at pressure difference ``dp_pa``.

    ``alpha = mdot / (A_flow sqrt(2 dp rho0))`` and ``mdot <= G* A_flow`` with
    ``G* = CHOKED_FLUX_FACTOR sqrt(p0 rho0)`` give
    ``alpha <= CHOKED_FLUX_FACTOR sqrt(p0 / (2 dp))`` (rho0 cancels, p0 = p1 + dp),
    times :data:`ALPHA_AREA_MARGIN`.  For nitrogen at p1 = 1 atm this is 1.34 at
    0.3 bar and 0.68 at 7.6 bar; the ceiling exceeds 1 at small dp because the
    reference flux ``sqrt(2 dp rho0)`` is the incompressible one.

    Parameters
    ----------
    dp_pa : array_like
        Pressure difference p0 - p1 [Pa], > 0.
    p1_pa : float
        Downstream pressure [Pa].

    Returns
    -------
    np.ndarray
        Upper bound of alpha, same shape as ``dp_pa``.
    """
    dp = np.asarray(dp_pa, dtype=float)
    return ALPHA_AREA_MARGIN * CHOKED_FLUX_FACTOR * np.sqrt((p1_pa + dp) / (2.0 * dp))


def _fail(where: str, problem: str) -> TableError:
    return TableError(f"{where}: {problem}")


def _point(table: LookupTable, idx: tuple[int, ...]) -> str:
    """``(lift=..., dp=...)`` and, for pressure fields, the station of index ``idx``."""
    text = f"lift={table.lift_m[idx[0]]:.6g} m, dp={table.dp_pa[idx[1]]:.6g} Pa"
    if len(idx) > 2:
        text += f", s={table.s_m[idx[2]]:.6g} m"
    if len(idx) > 3 and table.y_m is not None:
        text += f", y={table.y_m[idx[3]]:.6g} m"
    return f"({text})"


def check_schema_version(where: str, version: Any) -> None:
    """Refuse a ``schema_version`` attribute other than :data:`SCHEMA_VERSION`.

    Raises
    ------
    TableError
        Naming ``where``, the version found and the one expected.
    """
    if isinstance(version, bool) or not isinstance(version, int) or version != SCHEMA_VERSION:
        raise _fail(where, f"wrong schema_version: found {version!r}, "
                    f"expected {SCHEMA_VERSION}")


def _check_grid(where: str, name: str, arr: np.ndarray, *, positive: bool,
                non_negative: bool = False) -> None:
    if arr.ndim != 1 or arr.size == 0:
        raise _fail(where, f"shape mismatch for dataset {name!r}: found {arr.shape}, "
                    "expected a non-empty 1-D array")
    _check_numeric(where, name, arr)
    for wanted, ok, rule in ((positive, arr > 0, "> 0"), (non_negative, arr >= 0, ">= 0")):
        if wanted and not np.all(ok):
            i = int(np.argmax(~ok))
            raise _fail(where, f"dataset {name!r} must be {rule} [{UNITS[name]}]: "
                        f"{name}[{i}] = {float(arr[i])!r}")
    steps = np.diff(arr)
    if not np.all(steps > 0):
        i = int(np.argmax(~(steps > 0)))
        raise _fail(
            where,
            f"dataset {name!r} is not strictly increasing: "
            f"{name}[{i}] = {float(arr[i])!r} >= {name}[{i + 1}] = {float(arr[i + 1])!r}",
        )


def _check_numeric(where: str, name: str, arr: np.ndarray,
                   table: LookupTable | None = None) -> None:
    if arr.dtype.kind not in "fiu":
        raise _fail(where, f"dataset {name!r} has non-numeric dtype {arr.dtype}")
    bad = ~np.isfinite(arr)
    if np.any(bad):
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        first = idx[0] if len(idx) == 1 else idx
        at = f" {_point(table, idx)}" if table is not None and len(idx) >= 2 else ""
        raise _fail(
            where,
            f"dataset {name!r} has {int(bad.sum())} NaN/inf value(s); "
            f"first at index {first}{at}: {float(arr[idx])!r}; allowed: finite numbers",
        )


def _check_shape(where: str, name: str, arr: np.ndarray, expected: tuple[int, ...]) -> None:
    if arr.shape != expected:
        raise _fail(where, f"shape mismatch for dataset {name!r}: found {arr.shape}, "
                    f"expected {expected}")


def _check_positive_scalar(where: str, name: str, value: Any) -> None:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or value <= 0:
        raise _fail(where, f"attribute {name!r} must be a finite number > 0, found {value!r}")


def _is_utf8(text: str) -> bool:
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def _check_attrs(table: LookupTable) -> None:
    where, attrs = table.where, table.attrs
    for key in FIELD_ATTRS:
        if key in attrs:
            raise _fail(where, f"attribute {key!r} belongs in the LookupTable field, "
                        "not in attrs")
    missing = [k for k in OTHER_ATTRS if k not in attrs]
    if missing:
        raise _fail(where, f"missing required attribute(s): {', '.join(missing)}")
    check_schema_version(where, attrs["schema_version"])
    for key, value in attrs.items():
        if not isinstance(key, str) or not isinstance(value, str | int | float | bool):
            raise _fail(where, f"attribute {key!r} has unsupported type "
                        f"{type(value).__name__} (need str, int, float or bool)")
        if isinstance(value, str) and not _is_utf8(value):
            # h5py decodes damaged text with surrogate escapes instead of failing
            raise _fail(where, f"attribute {key!r} is not valid UTF-8 text (corrupted "
                        f"bytes?): {value[:60]!r}; allowed: UTF-8 text")
    for key, text in DEFINITIONS.items():
        if attrs[key] != text:
            raise _fail(where, f"attribute {key!r} is {attrs[key]!r}, expected {text!r}")
    for key in ("solver", "openfoam_version", "mesh_cells", "created_utc",
                "project_revision", "provenance"):
        if not isinstance(attrs[key], str):
            raise _fail(where, f"attribute {key!r} must be a string, found {attrs[key]!r}")
    try:
        json.loads(attrs["mesh_cells"])
    except json.JSONDecodeError as exc:
        raise _fail(where, f"attribute 'mesh_cells' is not valid JSON: {exc}") from None
    try:
        datetime.fromisoformat(attrs["created_utc"])
    except ValueError:
        raise _fail(where, f"attribute 'created_utc' is not an ISO 8601 time: "
                    f"{attrs['created_utc']!r}") from None
    if table.pressure_axis not in PRESSURE_AXES:
        raise _fail(where, f"attribute 'pressure_axis' is {table.pressure_axis!r}, "
                    f"expected one of {PRESSURE_AXES}")
    if not isinstance(table.gas, str) or not table.gas or not _is_utf8(table.gas):
        raise _fail(where, f"attribute 'gas' must be a non-empty string, found {table.gas!r}")
    _check_positive_scalar(where, "T0_K", table.T0_K)
    _check_positive_scalar(where, "p1_pa", table.p1_pa)
    if not isinstance(table.geometry, dict):
        raise _fail(where, "attribute 'geometry' must be a JSON object")
    for key in REQUIRED_GEOMETRY:
        if key not in table.geometry:
            raise _fail(where, f"attribute 'geometry' lacks required key {key!r}")
        _check_positive_scalar(where, f"geometry[{key!r}]", table.geometry[key])
    try:
        json.dumps(table.geometry, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise _fail(where, f"attribute 'geometry' is not JSON-serialisable: {exc}") from None


def _check_arrays(table: LookupTable) -> None:
    where = table.where
    _check_grid(where, "lift_m", table.lift_m, positive=True)
    _check_grid(where, "dp_pa", table.dp_pa, positive=True)
    # a radius cannot be negative; arc length along the reed may start before the clamp
    _check_grid(where, "s_m", table.s_m, positive=False,
                non_negative=table.pressure_axis == "radius")
    if table.y_m is not None:
        _check_grid(where, "y_m", table.y_m, positive=False)
    n, m, k = table.lift_m.size, table.dp_pa.size, table.s_m.size
    for name in ("alpha", "c_pv", "mdot_kg_s", "force_n", "converged"):
        _check_shape(where, name, getattr(table, name), (n, m))
    p_shape = (n, m, k) if table.y_m is None else (n, m, k, table.y_m.size)
    _check_shape(where, "pressure_star", table.pressure_star, p_shape)
    for name in ("alpha", "c_pv", "mdot_kg_s", "force_n", "pressure_star"):
        _check_numeric(where, name, getattr(table, name), table)
    if table.converged.dtype != np.bool_:
        raise _fail(where, f"dataset 'converged' must be bool, found dtype "
                    f"{table.converged.dtype}")


def _refuse_outside(table: LookupTable, name: str, outside: np.ndarray,
                    allowed: str | Callable[[tuple[int, ...]], str]) -> None:
    """Raise for the first converged point of dataset ``name`` where ``outside`` holds.

    ``allowed`` says what is allowed, or gives that for the point (bounds that depend
    on dp).
    """
    mask = table.converged.reshape(table.converged.shape + (1,) * (outside.ndim - 2))
    bad = outside & mask
    if not bad.any():
        return
    idx = tuple(int(i) for i in np.argwhere(bad)[0])
    value = float(getattr(table, name)[idx])
    raise _fail(
        table.where,
        f"dataset {name!r} is non-physical at {int(bad.sum())} converged point(s); first "
        f"{_point(table, idx)}, index {idx}: {value!r} [{UNITS[name]}]; "
        f"allowed: {allowed if isinstance(allowed, str) else allowed(idx)}",
    )


def _check_physics(table: LookupTable) -> None:
    """Bounds at the converged points (see module docstring and the constants)."""
    p1 = float(table.p1_pa)
    ceiling = alpha_ceiling(table.dp_pa, p1)

    def alpha_rule(idx: tuple[int, ...]) -> str:
        return (f"0 < alpha <= {float(ceiling[idx[1]]):.4g} at this dp (choked-flux "
                f"ceiling {ALPHA_AREA_MARGIN:g} * {CHOKED_FLUX_FACTOR:.4f} * sqrt(p0 / (2 dp)), "
                "rom.tables.validate.alpha_ceiling)")

    alpha = table.alpha
    _refuse_outside(table, "alpha", ~((alpha > 0) & (alpha <= ceiling[np.newaxis, :])),
                    alpha_rule)
    for name, rule in (("c_pv", "c_pv > 0 (the gas pushes the reed open)"),
                       ("force_n", "force_n > 0 (the gas pushes the reed open)"),
                       ("mdot_kg_s", "mdot_kg_s > 0 (forward flow at dp > 0)")):
        _refuse_outside(table, name, ~(getattr(table, name) > 0), rule)

    ps = table.pressure_star
    dp = table.dp_pa.reshape((1, -1) + (1,) * (ps.ndim - 2))

    def p_star_rule(idx: tuple[int, ...]) -> str:
        return (f"-p1/dp = {-p1 / float(table.dp_pa[idx[1]]):.4g} (absolute pressure >= 0)"
                f" <= pressure_star <= {P_STAR_MAX:g} (p <= p0, plus CFD overshoot)")

    # p* >= -p1/dp is absolute pressure >= 0
    _refuse_outside(table, "pressure_star", ~((ps >= -p1 / dp) & (ps <= P_STAR_MAX)),
                    p_star_rule)


def _check_converged(table: LookupTable) -> None:
    bad = np.argwhere(~table.converged)
    if not bad.size:
        return
    first = ", ".join(
        f"(lift={table.lift_m[i]:.6g} m, dp={table.dp_pa[j]:.6g} Pa)" for i, j in bad[:5]
    )
    more = ", ..." if len(bad) > 5 else ""
    raise _fail(
        table.where,
        f"{len(bad)} of {table.converged.size} point(s) unconverged "
        f"(converged == False): {first}{more}; pass allow_unconverged=True to accept",
    )


def _check_uncertainty(table: LookupTable) -> None:
    """The mesh uncertainty (if any) fits its table: shapes, codes, bands, fine values."""
    u = table.uncertainty
    if u is None:
        return
    where = f"{table.where}: {UNCERTAINTY_GROUP}"
    res = u.resolutions
    if (len(res) < 2 or not all(math.isfinite(r) and r > 0 for r in res)
            or any(r >= res[0] for r in res[1:]) or len(set(res)) != len(res)):
        raise _fail(where, f"resolutions {list(res)!r}: allowed the table's, then distinct "
                    "smaller (coarser) ones")
    for name in ("formal_order", "safety_factor_gci", "safety_factor_two_mesh"):
        _check_positive_scalar(where, name, getattr(u, name))
    n, m = table.converged.shape
    k = len(res)
    shapes = {"n_cells": u.n_cells, "h_rel": u.h_rel,
              **{f"{q}_meshes": u.values[q] for q in UNCERTAINTY_QUANTITIES}}
    for name, arr in shapes.items():
        _check_shape(where, name, arr, (n, m, k))
    for q in UNCERTAINTY_QUANTITIES:
        for name, arr in ((q, u.u[q]), (f"{q}_method", u.method[q]),
                          (f"{q}_order", u.order[q])):
            _check_shape(where, name, arr, (n, m))
        code = u.method[q]
        if not np.isin(code, list(UNCERTAINTY_METHODS)).all():
            bad = sorted(set(np.unique(code).tolist()) - set(UNCERTAINTY_METHODS))
            raise _fail(where, f"{q}_method has unknown code(s) {bad}: allowed "
                        f"{sorted(UNCERTAINTY_METHODS)}")
        has = code != UncertaintyMethod.NONE
        band = u.u[q]
        if np.any(has & ~table.converged):
            raise _fail(where, f"{q}: an estimate at an unconverged point")
        if np.any(has & ~(np.isfinite(band) & (band >= 0))) or np.any(~has & ~np.isnan(band)):
            raise _fail(where, f"{q}: allowed a finite uncertainty >= 0 where {q}_method is "
                        "not 0, NaN where it is 0")
        fine = u.values[q][..., 0]
        value = np.asarray(getattr(table, q))
        if not np.allclose(fine[has], value[has], rtol=1e-12, atol=0.0):
            raise _fail(where, f"{q}_meshes[..., 0] differs from the table's {q}: the "
                        "uncertainty belongs to another table")
    h0 = u.h_rel[..., 0]
    if not np.allclose(h0[np.isfinite(h0)], 1.0, rtol=1e-12):
        raise _fail(where, "h_rel[..., 0] must be 1 (the table's own mesh)")


def validate_table(table: LookupTable, *, allow_unconverged: bool = False) -> None:
    """Check a table against the schema and the physical bounds.

    Parameters
    ----------
    table : LookupTable
        Table to check.  It must carry the complete attribute set (as read from a file
        or as completed by the writer).
    allow_unconverged : bool, optional
        Accept points whose ``converged`` flag is false.  Default False.  Their values
        are placeholders and are not checked against the physical bounds.

    Raises
    ------
    TableError
        On the first violation found; the message names the file (or
        ``<in-memory table>``), the field, the offending value and (for
        coefficients) the (lift, dp) point, and what is allowed.
    """
    _check_attrs(table)
    _check_arrays(table)
    _check_physics(table)
    check_consistency(table)
    _check_uncertainty(table)
    if not allow_unconverged:
        _check_converged(table)
