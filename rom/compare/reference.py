"""External references: measured or full-FSI time series to compare a ROM run with.

A reference is a CSV or HDF5 file of time series: time and the lift at the bore axis,
optionally the retainer lift, p0, dp, the mass flow through the valve (``mdot``; a
full-FSI case may add the flow out of its domain, ``mdot_outlet``), the valve's velocity
and the fluid force on it. Units are declared with the
data, so nothing is guessed:

* CSV: a header of ``NAME [UNIT]`` columns, e.g. ``t [ms], lift [mm], mdot [g/s]``;
  a column without a unit takes the one given in ``units`` (or is refused).
* HDF5: one 1-D dataset per quantity (``t``, ``lift``, ...), its unit in the
  dataset's ``units`` attribute (or in ``units``).

``lift_scale`` multiplies the lift (the retainer lift and the velocity) as read: the published
measurements were scaled by 0.83 to remove the vibrometer's misalignment.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: quantity -> (required, unit -> factor to SI)
_LENGTH = {"m": 1.0, "mm": 1e-3, "um": 1e-6}
QUANTITIES: dict[str, tuple[bool, dict[str, float]]] = {
    "t": (True, {"s": 1.0, "ms": 1e-3}),
    "lift": (True, _LENGTH),
    "retainer_lift": (False, _LENGTH),
    "p0": (False, {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "bar": 1e5}),
    "dp": (False, {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "bar": 1e5}),
    "mdot": (False, {"kg/s": 1.0, "g/s": 1e-3}),
    "mdot_outlet": (False, {"kg/s": 1.0, "g/s": 1e-3}),
    "velocity": (False, {"m/s": 1.0, "mm/s": 1e-3}),
    "force": (False, {"N": 1.0, "mN": 1e-3}),
}
_HEADER = re.compile(r"^\s*([A-Za-z_0-9]+)\s*(?:\[\s*([^\]]+?)\s*\])?\s*$")


class ReferenceError(ValueError):
    """A reference file is missing, unreadable, or its columns are not allowed."""


@dataclass(frozen=True)
class Reference:
    """A reference time series in SI units.

    Attributes
    ----------
    name : str
        The file's stem.
    t_s, lift_m : numpy.ndarray
        Strictly increasing time [s] and lift at the bore axis [m].
    retainer_lift_m, p0_pa, dp_pa, mdot_kg_s : numpy.ndarray or None
        The optional series, on ``t_s``.
    mdot_outlet_kg_s, velocity_m_s, force_n : numpy.ndarray or None
        Optional series of a full-FSI reference: mass flow out of its domain, valve
        velocity, fluid force on the valve.
    lift_scale : float
        The factor applied to the lifts as read.
    wall_time_s : float or None
        What the reference cost to compute, if the file says (HDF5 attribute
        ``wall_time_s``).
    """

    name: str
    t_s: np.ndarray
    lift_m: np.ndarray
    retainer_lift_m: np.ndarray | None = None
    p0_pa: np.ndarray | None = None
    dp_pa: np.ndarray | None = None
    mdot_kg_s: np.ndarray | None = None
    lift_scale: float = 1.0
    wall_time_s: float | None = None
    mdot_outlet_kg_s: np.ndarray | None = None
    velocity_m_s: np.ndarray | None = None
    force_n: np.ndarray | None = None


def _factor(where: str, quantity: str, unit: str | None) -> float:
    allowed = QUANTITIES[quantity][1]
    if unit is None:
        raise ReferenceError(f"{where}: column {quantity!r} has no unit: declare it in the "
                             f"header ('{quantity} [UNIT]') or with units; allowed "
                             f"{', '.join(allowed)}")
    if unit not in allowed:
        raise ReferenceError(f"{where}: column {quantity!r} in unknown unit {unit!r}; "
                             f"allowed {', '.join(allowed)}")
    return allowed[unit]


def _read_csv(path: Path) -> dict[str, tuple[np.ndarray, str | None]]:
    try:
        with path.open(newline="") as fh:
            rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
    except (OSError, UnicodeDecodeError) as exc:
        raise ReferenceError(f"{path}: cannot be read as a CSV file ({exc})") from None
    if len(rows) < 3:
        raise ReferenceError(f"{path}: needs a header and at least two rows of data")
    names: list[tuple[str, str | None]] = []
    for cell in rows[0]:
        m = _HEADER.match(cell)
        if not m:
            raise ReferenceError(f"{path}: header cell {cell!r}: expected 'NAME [UNIT]'")
        names.append((m.group(1), m.group(2)))
    seen = [n for n, _ in names]
    twice = sorted({n for n in seen if seen.count(n) > 1})
    if twice:
        raise ReferenceError(f"{path}: column {twice[0]!r} appears twice in the header; "
                             "allowed once")
    try:
        data = np.array([[float(x) for x in r] for r in rows[1:]], dtype=float)
    except ValueError as exc:
        raise ReferenceError(f"{path}: not all numbers ({exc})") from None
    if data.ndim != 2 or data.shape[1] != len(names):
        raise ReferenceError(f"{path}: every row needs {len(names)} numbers")
    return {n: (data[:, k], u) for k, (n, u) in enumerate(names)}


def _read_hdf5(path: Path) -> tuple[dict[str, tuple[np.ndarray, str | None]], float | None]:
    import h5py

    try:
        with h5py.File(path, "r") as f:
            out = {}
            for name, ds in f.items():
                if isinstance(ds, h5py.Dataset):
                    unit = ds.attrs.get("units")
                    if isinstance(unit, bytes | np.bytes_):  # fixed-length strings
                        unit = unit.decode()
                    out[name] = (np.asarray(ds[()], dtype=float).ravel(),
                                 None if unit is None else str(unit))
            wall = f.attrs.get("wall_time_s")
    except OSError as exc:
        raise ReferenceError(f"{path}: not a readable HDF5 file ({exc})") from None
    return out, None if wall is None else float(wall)


def read_reference(path: str | Path, *, units: Mapping[str, str] | None = None,
                   lift_scale: float = 1.0) -> Reference:
    """Read a reference time series (CSV or HDF5) into SI units.

    Parameters
    ----------
    path : str or Path
        ``.csv`` or ``.h5``/``.hdf5`` file.
    units : mapping, optional
        Unit of each quantity the file does not declare, e.g. ``{"lift": "mm"}``.
    lift_scale : float
        Factor on lift and retainer lift (> 0; the published measurements: 0.83).

    Returns
    -------
    Reference

    Raises
    ------
    ReferenceError
        A missing file or column, an unknown column or unit, a non-increasing time, NaN
        or inf, or a bad ``lift_scale``; the message names the file and the column.
    """
    p = Path(path)
    if not p.is_file():
        raise ReferenceError(f"{p}: " + ("is a folder; expected a CSV or HDF5 file"
                                         if p.is_dir() else "file not found"))
    if not (math.isfinite(lift_scale) and lift_scale > 0):
        raise ReferenceError(f"lift_scale = {lift_scale!r}: allowed a finite number > 0")
    wall = None
    if p.suffix.lower() == ".csv":
        cols = _read_csv(p)
    elif p.suffix.lower() in (".h5", ".hdf5"):
        cols, wall = _read_hdf5(p)
    else:
        raise ReferenceError(f"{p}: unknown file type {p.suffix!r}; allowed .csv, .h5, .hdf5")
    units = dict(units or {})
    bad = sorted(set(cols) - set(QUANTITIES))
    if bad:
        raise ReferenceError(f"{p}: unknown column {bad[0]!r}; allowed {', '.join(QUANTITIES)}")
    series: dict[str, np.ndarray] = {}
    for q, (required, _) in QUANTITIES.items():
        if q not in cols:
            if required:
                raise ReferenceError(f"{p}: missing column {q!r} (required: t, lift)")
            continue
        values, unit = cols[q]
        if unit and q in units and units[q] != unit:
            raise ReferenceError(f"{p}: column {q!r} declares unit {unit!r}, --units gives "
                                 f"{units[q]!r}; allowed --units only for a column that "
                                 "declares none")
        if values.shape != cols["t"][0].shape:
            raise ReferenceError(f"{p}: column {q!r} has {values.size} values, 't' has "
                                 f"{cols['t'][0].size}; allowed the same length")
        series[q] = values * _factor(str(p), q, unit or units.get(q))
        if not np.all(np.isfinite(series[q])):
            i = int(np.argmin(np.isfinite(series[q])))
            raise ReferenceError(f"{p}: column {q!r} holds NaN or inf (row {i + 1} of data)")
    t = series["t"]
    if t.size < 2 or np.any(np.diff(t) <= 0):
        i = int(np.argmax(np.diff(t) <= 0)) if t.size >= 2 else 0
        raise ReferenceError(f"{p}: column 't' must increase strictly; row {i + 2} of data "
                             "does not")
    for q in ("lift", "retainer_lift", "velocity"):
        if q in series:
            series[q] = series[q] * lift_scale
    return Reference(
        name=p.stem, t_s=t, lift_m=series["lift"], retainer_lift_m=series.get("retainer_lift"),
        p0_pa=series.get("p0"), dp_pa=series.get("dp"), mdot_kg_s=series.get("mdot"),
        lift_scale=float(lift_scale), wall_time_s=wall,
        mdot_outlet_kg_s=series.get("mdot_outlet"), velocity_m_s=series.get("velocity"),
        force_n=series.get("force"))


def reference_from(ref: Reference, t_from_s: float) -> Reference:
    """The reference from ``t_from_s`` on (every series cut alike).

    Raises
    ------
    ReferenceError
        Fewer than two samples are left.
    """
    import dataclasses

    keep = ref.t_s >= t_from_s
    if keep.sum() < 2:
        raise ReferenceError(f"reference {ref.name!r} ends at {ref.t_s[-1]:.6g} s: nothing to "
                             f"compare from {t_from_s:.6g} s; allowed an earlier time")
    cut = {f.name: getattr(ref, f.name)[keep] for f in dataclasses.fields(ref)
           if isinstance(getattr(ref, f.name), np.ndarray)}
    return dataclasses.replace(ref, **cut)
