"""HDF5 lookup tables that drive the ROM: schema, validating reader and atomic writer.

A lookup table holds steady-flow results at discrete valve lifts ``lift_m`` and
pressure differences ``dp_pa``.  This module knows only the file layout and how to
check it; it contains no physics.

Schema (``schema_version`` = 1)
-------------------------------
Datasets (``n`` lifts, ``m`` pressure differences, ``k`` pressure stations):

=================  ==============  ==============================================
name               shape           meaning
=================  ==============  ==============================================
``lift_m``         (n,)            valve lift, strictly increasing, > 0
``dp_pa``          (m,)            p0 - p1, strictly increasing, > 0
``alpha``          (n, m)          flow coefficient (see ``def_alpha``)
``c_pv``           (n, m)          force coefficient (see ``def_c_pv``)
``mdot_kg_s``      (n, m)          mass flow rate
``force_n``        (n, m)          gas force on the reed
``converged``      (n, m) bool     solver converged at this point
``s_m``            (k,)            pressure stations, strictly increasing
``y_m``            (l,) optional   second pressure coordinate, strictly increasing
``pressure_star``  (n, m, k)       (p - p1) / (p0 - p1) at ``s_m``;
                   (n, m, k, l)    ... at (``s_m``, ``y_m``) when ``y_m`` exists
=================  ==============  ==============================================

Attributes: ``schema_version`` (int), ``geometry`` (JSON object with at least
``bore_diameter_m`` and ``seat_outer_diameter_m``), ``gas`` (CoolProp fluid name),
``T0_K``, ``p1_pa`` (downstream pressure), ``solver``, ``openfoam_version``,
``mesh_cells`` (JSON string), ``created_utc`` (ISO 8601), ``project_revision``,
``provenance``, ``pressure_axis`` (``"radius"``: radial distance from the bore axis,
axisymmetric tables; ``"reed_s"``: arc length along the reed from its clamp) and the
coefficient definitions ``def_c_pv``, ``def_alpha``, ``def_pressure_star`` (text,
must equal :data:`DEFINITIONS`).

Use :func:`write_table` and :func:`read_table`; both run :func:`validate_table`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import subprocess
import tempfile
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import h5py
import numpy as np

__all__ = [
    "DEFINITIONS",
    "PRESSURE_AXES",
    "REQUIRED_ATTRS",
    "REQUIRED_DATASETS",
    "SCHEMA_VERSION",
    "LookupTable",
    "TableError",
    "read_table",
    "validate_table",
    "write_table",
]

SCHEMA_VERSION: int = 1
"""Schema version written by :func:`write_table` and required by :func:`read_table`."""

PRESSURE_AXES: tuple[str, ...] = ("radius", "reed_s")
"""Allowed values of the ``pressure_axis`` attribute."""

DEFINITIONS: dict[str, str] = {
    "def_c_pv": "c_pv = force_n / (A_bore * dp_pa), A_bore = pi/4 d_bore^2",
    "def_alpha": (
        "alpha = mdot / (A_flow(x) * sqrt(2 * dp * rho0)), "
        "A_flow = min(pi d_bore x, pi/4 d_bore^2), rho0 = upstream density at (p1+dp, T0)"
    ),
    "def_pressure_star": "(p - p1) / (p0 - p1)",
}
"""Coefficient definitions, stored verbatim as text attributes."""

REQUIRED_DATASETS: tuple[str, ...] = (
    "lift_m",
    "dp_pa",
    "alpha",
    "c_pv",
    "mdot_kg_s",
    "force_n",
    "converged",
    "pressure_star",
    "s_m",
)
"""Datasets every table must contain (``y_m`` is optional)."""

_FIELD_ATTRS: tuple[str, ...] = ("geometry", "gas", "T0_K", "p1_pa", "pressure_axis")
"""File attributes that map to dedicated :class:`LookupTable` fields."""

_OTHER_ATTRS: tuple[str, ...] = (
    "schema_version",
    "solver",
    "openfoam_version",
    "mesh_cells",
    "created_utc",
    "project_revision",
    "provenance",
    *DEFINITIONS,
)
"""Required file attributes that live in ``LookupTable.attrs``."""

REQUIRED_ATTRS: tuple[str, ...] = _FIELD_ATTRS + _OTHER_ATTRS
"""Attributes every table file must carry."""

_AUTO_ATTRS: tuple[str, ...] = ("schema_version", "created_utc", "project_revision", *DEFINITIONS)
"""Attributes :func:`write_table` fills in when ``LookupTable.attrs`` lacks them."""

_REQUIRED_GEOMETRY: tuple[str, ...] = ("bore_diameter_m", "seat_outer_diameter_m")

_ARRAY_FIELDS: tuple[str, ...] = (*REQUIRED_DATASETS, "y_m")

_IN_MEMORY = "<in-memory table>"


class TableError(ValueError):
    """A lookup table (file or in-memory object) violates the schema."""


@dataclass(frozen=True, kw_only=True, eq=False)
class LookupTable:
    """One steady-flow lookup table, as stored in an HDF5 file.

    Arrays are copied on construction and made read-only.  Shapes use ``n`` lifts,
    ``m`` pressure differences and ``k`` (and optionally ``l``) pressure stations.

    Parameters
    ----------
    lift_m : np.ndarray
        (n,) valve lifts [m], strictly increasing, > 0.
    dp_pa : np.ndarray
        (m,) pressure differences p0 - p1 [Pa], strictly increasing, > 0.
    alpha : np.ndarray
        (n, m) flow coefficient, see ``DEFINITIONS["def_alpha"]``.
    c_pv : np.ndarray
        (n, m) force coefficient, see ``DEFINITIONS["def_c_pv"]``.
    mdot_kg_s : np.ndarray
        (n, m) mass flow rate [kg/s].
    force_n : np.ndarray
        (n, m) gas force on the reed [N].
    converged : np.ndarray
        (n, m) bool, whether the solver converged at each point.
    pressure_star : np.ndarray
        (n, m, k) or, with ``y_m``, (n, m, k, l) normalised pressure (p - p1)/(p0 - p1).
    s_m : np.ndarray
        (k,) pressure stations [m], strictly increasing; meaning set by ``pressure_axis``.
    y_m : np.ndarray or None
        (l,) optional second pressure coordinate [m], strictly increasing.
    pressure_axis : str
        ``"radius"`` (distance from the bore axis) or ``"reed_s"`` (arc length along
        the reed from its clamp).
    geometry : dict
        Valve geometry; at least ``bore_diameter_m`` and ``seat_outer_diameter_m``.
    gas : str
        CoolProp fluid name, e.g. ``"Nitrogen"``.
    T0_K : float
        Upstream stagnation temperature [K].
    p1_pa : float
        Downstream (ambient) pressure [Pa].
    attrs : dict
        All remaining file attributes (``schema_version``, ``solver``,
        ``openfoam_version``, ``mesh_cells``, ``created_utc``, ``project_revision``,
        ``provenance``, ``def_*`` and any extras).  Values must be str, int, float or
        bool.  :func:`write_table` fills in ``schema_version``, ``created_utc``,
        ``project_revision`` and the ``def_*`` texts if absent.
    path : Path or None
        File the table was read from, if any.
    file_sha256 : str or None
        SHA-256 of the file bytes, set by :func:`read_table`.
    """

    lift_m: np.ndarray
    dp_pa: np.ndarray
    alpha: np.ndarray
    c_pv: np.ndarray
    mdot_kg_s: np.ndarray
    force_n: np.ndarray
    converged: np.ndarray
    pressure_star: np.ndarray
    s_m: np.ndarray
    y_m: np.ndarray | None = None
    pressure_axis: str
    geometry: dict[str, Any]
    gas: str
    T0_K: float
    p1_pa: float
    attrs: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None
    file_sha256: str | None = None

    def __post_init__(self) -> None:
        for name in _ARRAY_FIELDS:
            value = getattr(self, name)
            if value is None and name == "y_m":
                continue
            arr = np.array(value, copy=True)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "geometry", dict(self.geometry))
        object.__setattr__(self, "attrs", dict(self.attrs))
        if self.path is not None:
            object.__setattr__(self, "path", Path(self.path))

    @property
    def bore_diameter_m(self) -> float:
        """Bore diameter d_bore [m] from ``geometry``."""
        return float(self.geometry["bore_diameter_m"])

    def sha256(self) -> str:
        """SHA-256 hex digest of the table file.

        Returns
        -------
        str
            ``file_sha256`` recorded at read time, or else the hash of the file at
            ``path``.

        Raises
        ------
        TableError
            If the table has neither a recorded hash nor a path.
        """
        if self.file_sha256 is not None:
            return self.file_sha256
        if self.path is None:
            raise TableError(f"{_IN_MEMORY}: no file, so no sha256")
        return _file_sha256(self.path)


# --------------------------------------------------------------------------- validation


def _where(table: LookupTable) -> str:
    return str(table.path) if table.path is not None else _IN_MEMORY


def _fail(where: str, problem: str) -> TableError:
    return TableError(f"{where}: {problem}")


def _check_grid(where: str, name: str, arr: np.ndarray, *, positive: bool) -> None:
    if arr.ndim != 1 or arr.size == 0:
        raise _fail(where, f"shape mismatch for dataset {name!r}: found {arr.shape}, "
                    "expected a non-empty 1-D array")
    _check_numeric(where, name, arr)
    if positive and not np.all(arr > 0):
        i = int(np.argmax(~(arr > 0)))
        raise _fail(where, f"dataset {name!r} must be > 0: {name}[{i}] = {float(arr[i])!r}")
    steps = np.diff(arr)
    if not np.all(steps > 0):
        i = int(np.argmax(~(steps > 0)))
        raise _fail(
            where,
            f"dataset {name!r} is not strictly increasing: "
            f"{name}[{i}] = {float(arr[i])!r} >= {name}[{i + 1}] = {float(arr[i + 1])!r}",
        )


def _check_numeric(where: str, name: str, arr: np.ndarray) -> None:
    if arr.dtype.kind not in "fiu":
        raise _fail(where, f"dataset {name!r} has non-numeric dtype {arr.dtype}")
    bad = ~np.isfinite(arr)
    if np.any(bad):
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        first = idx[0] if len(idx) == 1 else idx
        raise _fail(
            where,
            f"dataset {name!r} has {int(bad.sum())} NaN/inf value(s); "
            f"first at index {first}: {float(arr[idx])!r}",
        )


def _check_shape(where: str, name: str, arr: np.ndarray, expected: tuple[int, ...]) -> None:
    if arr.shape != expected:
        raise _fail(where, f"shape mismatch for dataset {name!r}: found {arr.shape}, "
                    f"expected {expected}")


def _check_positive_scalar(where: str, name: str, value: Any) -> None:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or value <= 0:
        raise _fail(where, f"attribute {name!r} must be a finite number > 0, found {value!r}")


def validate_table(table: LookupTable, *, allow_unconverged: bool = False) -> None:
    """Check an in-memory table against the schema.

    Parameters
    ----------
    table : LookupTable
        Table to check.  It must carry the complete attribute set (as read from a file
        or as completed by :func:`write_table`).
    allow_unconverged : bool, optional
        Accept points whose ``converged`` flag is false.  Default False.

    Raises
    ------
    TableError
        On the first violation found; the message names the file (or
        ``<in-memory table>``) and the problem.
    """
    where = _where(table)

    # --- attributes
    attrs = table.attrs
    for key in _FIELD_ATTRS:
        if key in attrs:
            raise _fail(where, f"attribute {key!r} belongs in the LookupTable field, "
                        "not in attrs")
    missing = [k for k in _OTHER_ATTRS if k not in attrs]
    if missing:
        raise _fail(where, f"missing required attribute(s): {', '.join(missing)}")
    version = attrs["schema_version"]
    if isinstance(version, bool) or not isinstance(version, int) or version != SCHEMA_VERSION:
        raise _fail(where, f"wrong schema_version: found {version!r}, "
                    f"expected {SCHEMA_VERSION}")
    for key, value in attrs.items():
        if not isinstance(key, str) or not isinstance(value, str | int | float | bool):
            raise _fail(where, f"attribute {key!r} has unsupported type "
                        f"{type(value).__name__} (need str, int, float or bool)")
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
    if not isinstance(table.gas, str) or not table.gas:
        raise _fail(where, f"attribute 'gas' must be a non-empty string, found {table.gas!r}")
    _check_positive_scalar(where, "T0_K", table.T0_K)
    _check_positive_scalar(where, "p1_pa", table.p1_pa)
    if not isinstance(table.geometry, dict):
        raise _fail(where, "attribute 'geometry' must be a JSON object")
    for key in _REQUIRED_GEOMETRY:
        if key not in table.geometry:
            raise _fail(where, f"attribute 'geometry' lacks required key {key!r}")
        _check_positive_scalar(where, f"geometry[{key!r}]", table.geometry[key])
    try:
        json.dumps(table.geometry, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise _fail(where, f"attribute 'geometry' is not JSON-serialisable: {exc}") from None

    # --- grids
    _check_grid(where, "lift_m", table.lift_m, positive=True)
    _check_grid(where, "dp_pa", table.dp_pa, positive=True)
    _check_grid(where, "s_m", table.s_m, positive=False)
    if table.y_m is not None:
        _check_grid(where, "y_m", table.y_m, positive=False)

    # --- fields
    n, m, k = table.lift_m.size, table.dp_pa.size, table.s_m.size
    for name in ("alpha", "c_pv", "mdot_kg_s", "force_n", "converged"):
        _check_shape(where, name, getattr(table, name), (n, m))
    p_shape = (n, m, k) if table.y_m is None else (n, m, k, table.y_m.size)
    _check_shape(where, "pressure_star", table.pressure_star, p_shape)
    for name in ("alpha", "c_pv", "mdot_kg_s", "force_n", "pressure_star"):
        _check_numeric(where, name, getattr(table, name))
    if table.converged.dtype != np.bool_:
        raise _fail(where, f"dataset 'converged' must be bool, found dtype "
                    f"{table.converged.dtype}")

    # --- convergence
    bad = np.argwhere(~table.converged)
    if bad.size and not allow_unconverged:
        first = ", ".join(
            f"(lift={table.lift_m[i]:.6g} m, dp={table.dp_pa[j]:.6g} Pa)" for i, j in bad[:5]
        )
        more = ", ..." if len(bad) > 5 else ""
        raise _fail(
            where,
            f"{len(bad)} of {table.converged.size} point(s) unconverged "
            f"(converged == False): {first}{more}; pass allow_unconverged=True to accept",
        )


# --------------------------------------------------------------------------- writing


def _project_revision() -> str:
    repo = Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(
            ["git", "-C", str(repo), "describe", "--always", "--dirty"],
            capture_output=True, text=True, timeout=10, check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "unknown"


def _completed(table: LookupTable, path: Path) -> LookupTable:
    attrs = dict(table.attrs)
    defaults: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        **DEFINITIONS,
    }
    for key in _AUTO_ATTRS:
        if key not in attrs:
            attrs[key] = defaults[key] if key != "project_revision" else _project_revision()
    return dataclasses.replace(table, attrs=attrs, path=path, file_sha256=None)


def _fsync_path(path: Path, *, directory: bool = False) -> None:
    flags = os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0)
    try:
        fd = os.open(path, flags)
    except OSError:
        if directory:  # not all platforms can open a directory
            return
        raise
    try:
        os.fsync(fd)
    except OSError:
        if not directory:
            raise
    finally:
        os.close(fd)


def write_table(path: str | os.PathLike[str], table: LookupTable) -> Path:
    """Validate ``table`` and write it atomically to ``path``.

    Missing ``schema_version``, ``created_utc`` (now, UTC), ``project_revision``
    (``git describe`` of this project, else ``"unknown"``) and ``def_*`` attributes
    are filled in.  The file is written to a temporary file in the target directory,
    fsynced and moved into place with :func:`os.replace`, so an interrupted write
    never leaves a partial table at ``path``.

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
        If the table fails :func:`validate_table`.
    """
    path = Path(path)
    full = _completed(table, path)
    validate_table(full, allow_unconverged=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        umask = os.umask(0)  # mkstemp creates 0600; give the table ordinary permissions
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        with h5py.File(tmp, "w") as f:
            for name in REQUIRED_DATASETS:
                f.create_dataset(name, data=getattr(full, name))
            if full.y_m is not None:
                f.create_dataset("y_m", data=full.y_m)
            f.attrs["geometry"] = json.dumps(full.geometry, sort_keys=True)
            f.attrs["gas"] = full.gas
            f.attrs["T0_K"] = float(full.T0_K)
            f.attrs["p1_pa"] = float(full.p1_pa)
            f.attrs["pressure_axis"] = full.pressure_axis
            for key, value in full.attrs.items():
                f.attrs[key] = value
        _fsync_path(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_path(path.parent, directory=True)
    return path


# --------------------------------------------------------------------------- reading


def _file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def _plain(value: Any) -> Any:
    """HDF5 attribute value -> plain Python value."""
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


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
        If the file is missing, not HDF5 or violates the schema; the message names
        the file and the problem.
    """
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise _fail(where, "file not found")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise _fail(where, f"not a readable HDF5 file ({exc})") from None
    with f:
        raw_attrs = {key: _plain(f.attrs[key]) for key in f.attrs}
        if "schema_version" not in raw_attrs:
            raise _fail(where, "missing required attribute(s): schema_version")
        version = raw_attrs["schema_version"]
        if isinstance(version, bool) or not isinstance(version, int) or version != SCHEMA_VERSION:
            raise _fail(where, f"wrong schema_version: found {version!r}, "
                        f"expected {SCHEMA_VERSION}")
        for name in REQUIRED_DATASETS:
            if name not in f:
                raise _fail(where, f"missing dataset {name!r}")
            if not isinstance(f[name], h5py.Dataset):
                raise _fail(where, f"{name!r} is not a dataset")
        arrays = {name: f[name][()] for name in REQUIRED_DATASETS}
        arrays["y_m"] = f["y_m"][()] if "y_m" in f else None
    missing = [k for k in REQUIRED_ATTRS if k not in raw_attrs]
    if missing:
        raise _fail(where, f"missing required attribute(s): {', '.join(missing)}")
    try:
        geometry = json.loads(raw_attrs.pop("geometry"))
    except (TypeError, json.JSONDecodeError) as exc:
        raise _fail(where, f"attribute 'geometry' is not valid JSON: {exc}") from None
    table = LookupTable(
        **arrays,
        geometry=geometry,
        gas=raw_attrs.pop("gas"),
        T0_K=raw_attrs.pop("T0_K"),
        p1_pa=raw_attrs.pop("p1_pa"),
        pressure_axis=raw_attrs.pop("pressure_axis"),
        attrs=raw_attrs,
        path=path,
        file_sha256=_file_sha256(path),
    )
    validate_table(table, allow_unconverged=allow_unconverged)
    return table
