"""Lookup tables as HDF5 files: the validating reader and the atomic writer.

The only module of the project that opens table files with h5py.  Both directions run
:func:`rom.tables.validate.validate_table`, so no file that breaks the schema or the
physical bounds is written or handed to the ROM.  Every way a file can be unusable
(missing, a directory, truncated, corrupted bytes, wrong content) ends in a
:class:`~rom.tables.schema.TableError` that names the file.

Datasets are written with HDF5's Fletcher-32 checksum, so a flipped byte in a table
written here is reported by the reader as corruption instead of being read as data.
Tables written before that (the shipped ones) rely on the physical bounds instead.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from rom.atomic import atomic_path
from rom.tables.provenance import completed
from rom.tables.schema import (
    ARRAY_FIELDS,
    REQUIRED_ATTRS,
    REQUIRED_DATASETS,
    UNITS,
    LookupTable,
    TableError,
    file_sha256,
)
from rom.tables.uncertainty_schema import (
    UNCERTAINTY_GROUP,
    UNCERTAINTY_METHODS,
    UNCERTAINTY_QUANTITIES,
    MeshUncertainty,
    uncertainty_datasets,
)
from rom.tables.validate import check_schema_version, validate_table

# LookupTable and TableError come along so that a reader or writer of table files needs
# one import line; they are defined in rom.tables.schema.
__all__ = ["LookupTable", "TableError", "read_table", "write_table"]

# What h5py and numpy raise on damaged files, depending on which structure the damage
# hits: OSError (unreadable block, bad checksum), RuntimeError and KeyError (broken
# B-tree, heap or link), ValueError/TypeError (nonsense datatype or shape; also
# UnicodeDecodeError of a damaged string), MemoryError and OverflowError (a corrupted
# dimension that asks for an impossible array).
_DAMAGE = (OSError, RuntimeError, KeyError, ValueError, TypeError, IndexError,
           OverflowError, MemoryError)


# HDF5 1.10 file format: superblock, object headers and chunk indexes carry checksums
# (the 1.8 and earlier formats HDF5 picks by default have none), so damaged metadata is
# reported instead of read as, say, a dataset of fill values.  Any HDF5 >= 1.10 (2016)
# reads it.
_LIBVER = ("v110", "v110")


def _unreadable(where: str, exc: BaseException) -> TableError:
    return TableError(f"{where}: not a readable HDF5 table file: it is corrupted or "
                      f"truncated ({type(exc).__name__}: {exc})")


def _check_target(path: Path, *, must_exist: bool) -> None:
    where = str(path)
    if path.is_dir():
        raise TableError(f"{where}: is a directory; expected an HDF5 table file (.h5)")
    if must_exist and not path.exists():
        raise TableError(f"{where}: file not found")
    if path.exists() and not path.is_file():
        raise TableError(f"{where}: not a regular file; expected an HDF5 table file (.h5)")


def write_table(path: str | os.PathLike[str], table: LookupTable) -> Path:
    """Validate ``table`` and write it atomically to ``path``.

    Missing ``schema_version``, ``created_utc`` (now, UTC), ``project_revision``
    (``git describe`` of this project, else ``"unknown"``) and ``def_*`` attributes
    are filled in (:func:`rom.tables.provenance.completed`).  The file is written
    through :func:`rom.atomic.atomic_path`, so an interrupted write never leaves a
    partial table at ``path`` and an earlier table there stays intact.

    Parameters
    ----------
    path : str or os.PathLike
        Target file; parent directories are created.
    table : LookupTable
        Table to write.  Unconverged points are allowed (the reader decides).

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    TableError
        If the table fails :func:`~rom.tables.validate.validate_table` or ``path`` is
        a directory.
    """
    path = Path(path)
    full = completed(table, path)
    validate_table(full, allow_unconverged=True)
    _check_target(path, must_exist=False)
    with atomic_path(path) as tmp, h5py.File(tmp, "w", libver=_LIBVER) as f:
        for name in ARRAY_FIELDS:
            value = getattr(full, name)
            if value is not None:
                f.create_dataset(name, data=value, fletcher32=True)
        f.attrs["geometry"] = json.dumps(full.geometry, sort_keys=True)
        f.attrs["gas"] = full.gas
        f.attrs["T0_K"] = float(full.T0_K)
        f.attrs["p1_pa"] = float(full.p1_pa)
        f.attrs["pressure_axis"] = full.pressure_axis
        for key, value in full.attrs.items():
            f.attrs[key] = value
        if full.uncertainty is not None:
            _write_uncertainty(f, full.uncertainty)
    return path


def _write_uncertainty(f: h5py.File, u: MeshUncertainty) -> None:
    """The group :data:`UNCERTAINTY_GROUP`: every dataset with units and description."""
    g = f.create_group(UNCERTAINTY_GROUP)
    g.attrs["resolutions"] = json.dumps(list(u.resolutions))
    g.attrs["quantities"] = json.dumps(list(UNCERTAINTY_QUANTITIES))
    g.attrs["formal_order"] = u.formal_order
    g.attrs["safety_factor_gci"] = u.safety_factor_gci
    g.attrs["safety_factor_two_mesh"] = u.safety_factor_two_mesh
    g.attrs["description"] = (
        "per-point mesh uncertainty (rom.tables.uncertainty): three-mesh GCI, U = "
        "safety_factor_gci |f2 - f1| / (r21**min(p, formal_order) - 1), else two-mesh, "
        "U = safety_factor_two_mesh |f2 - f1| / (r21**formal_order - 1); r21 = h2 / h1")
    data: dict[str, np.ndarray] = {"n_cells": u.n_cells, "h_rel": u.h_rel}
    for q in UNCERTAINTY_QUANTITIES:
        data.update({q: u.u[q], f"{q}_method": u.method[q], f"{q}_order": u.order[q],
                     f"{q}_meshes": u.values[q]})
    codes = json.dumps({str(int(k)): v for k, v in UNCERTAINTY_METHODS.items()})
    for name, (units, description) in uncertainty_datasets(UNITS).items():
        ds = g.create_dataset(name, data=data[name], fletcher32=True)
        ds.attrs["units"] = units
        ds.attrs["description"] = description
        if name.endswith("_method"):
            ds.attrs["codes"] = codes


def _read_uncertainty(f: h5py.File, where: str) -> MeshUncertainty | None:
    """The table's :class:`MeshUncertainty`, or None for a table without the group."""
    if UNCERTAINTY_GROUP not in f:
        return None
    g = f[UNCERTAINTY_GROUP]
    if not isinstance(g, h5py.Group):
        raise TableError(f"{where}: {UNCERTAINTY_GROUP!r} is not a group")
    names = uncertainty_datasets(UNITS)
    missing = [n for n in names if n not in g]
    missing += [a for a in ("resolutions", "formal_order", "safety_factor_gci",
                            "safety_factor_two_mesh") if a not in g.attrs]
    if missing:
        raise TableError(f"{where}: group {UNCERTAINTY_GROUP!r} lacks {', '.join(missing)}")
    try:
        resolutions = json.loads(_plain(g.attrs["resolutions"]))
    except (TypeError, json.JSONDecodeError) as exc:
        raise TableError(f"{where}: {UNCERTAINTY_GROUP}/resolutions is not JSON: {exc}"
                         ) from None
    arr = {n: g[n][()] for n in names}
    qs = UNCERTAINTY_QUANTITIES
    return MeshUncertainty(
        resolutions=tuple(resolutions), n_cells=arr["n_cells"], h_rel=arr["h_rel"],
        values={q: arr[f"{q}_meshes"] for q in qs}, u={q: arr[q] for q in qs},
        method={q: arr[f"{q}_method"] for q in qs}, order={q: arr[f"{q}_order"] for q in qs},
        formal_order=float(_plain(g.attrs["formal_order"])),
        safety_factor_gci=float(_plain(g.attrs["safety_factor_gci"])),
        safety_factor_two_mesh=float(_plain(g.attrs["safety_factor_two_mesh"])))


def _plain(value: Any) -> Any:
    """HDF5 attribute value -> plain Python value."""
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def _load(f: h5py.File, where: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """Attributes and arrays of an open table file (schema checks that need the file)."""
    raw_attrs = {key: _plain(f.attrs[key]) for key in f.attrs}
    if "schema_version" not in raw_attrs:
        raise TableError(f"{where}: missing required attribute(s): schema_version")
    check_schema_version(where, raw_attrs["schema_version"])
    for name in REQUIRED_DATASETS:
        if name not in f:
            raise TableError(f"{where}: missing dataset {name!r}")
        if not isinstance(f[name], h5py.Dataset):
            raise TableError(f"{where}: {name!r} is not a dataset")
    arrays: dict[str, Any] = {name: f[name][()] for name in REQUIRED_DATASETS}
    arrays["y_m"] = f["y_m"][()] if "y_m" in f else None
    arrays["uncertainty"] = _read_uncertainty(f, where)
    return raw_attrs, arrays


def read_table(path: str | os.PathLike[str], *, allow_unconverged: bool = False) -> LookupTable:
    """Read and validate a lookup table file.

    Parameters
    ----------
    path : str or os.PathLike
        HDF5 table file.
    allow_unconverged : bool, optional
        Accept tables with points whose ``converged`` flag is false.  Default False.

    Returns
    -------
    LookupTable
        The table, with ``path`` and ``file_sha256`` set.

    Raises
    ------
    TableError
        If the file is missing, a directory, not HDF5, truncated or corrupted, or
        violates the schema or the physical bounds; the message names the file and the
        problem.
    """
    path = Path(path)
    where = str(path)
    _check_target(path, must_exist=True)
    try:
        with h5py.File(path, "r") as f:
            raw_attrs, arrays = _load(f, where)
        sha = file_sha256(path)
    except TableError:
        raise
    except _DAMAGE as exc:
        raise _unreadable(where, exc) from None
    missing = [k for k in REQUIRED_ATTRS if k not in raw_attrs]
    if missing:
        raise TableError(f"{where}: missing required attribute(s): {', '.join(missing)}")
    try:
        geometry = json.loads(raw_attrs.pop("geometry"))
    except (TypeError, json.JSONDecodeError) as exc:
        raise TableError(f"{where}: attribute 'geometry' is not valid JSON: {exc}") from None
    table = LookupTable(
        **arrays,
        geometry=geometry,
        gas=raw_attrs.pop("gas"),
        T0_K=raw_attrs.pop("T0_K"),
        p1_pa=raw_attrs.pop("p1_pa"),
        pressure_axis=raw_attrs.pop("pressure_axis"),
        attrs=raw_attrs,
        path=path,
        file_sha256=sha,
    )
    validate_table(table, allow_unconverged=allow_unconverged)
    return table
