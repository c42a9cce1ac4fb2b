"""Lookup-table schema: the :class:`LookupTable` record, its field names, units and version.

A lookup table holds steady-flow results at discrete valve lifts ``lift_m`` and
pressure differences ``dp_pa``.  This module defines what a table *is*; it has no file
access beyond hashing and no HDF5 (:mod:`rom.tables.table_file` reads and writes files,
:mod:`rom.tables.validate` checks tables).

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

Optional group ``mesh_uncertainty`` (:class:`MeshUncertainty`, tables with a mesh study;
a table without it reads with ``uncertainty = None``): per point and quantity (``alpha``,
``c_pv``) the discretisation uncertainty ``<q>`` (n, m), its method ``<q>_method`` (n, m,
int8, codes in :data:`UNCERTAINTY_METHODS`, also stored in its ``codes`` attribute), the
observed order ``<q>_order`` (n, m) and the values on every mesh ``<q>_meshes`` (n, m, k),
with ``n_cells`` and ``h_rel`` (n, m, k) of each mesh; every dataset carries ``units`` and
``description`` attributes, the group ``resolutions`` and the method's constants.

Attributes: ``schema_version`` (int), ``geometry`` (JSON object with at least
``bore_diameter_m`` and ``seat_outer_diameter_m``), ``gas`` (CoolProp fluid name),
``T0_K``, ``p1_pa`` (downstream pressure), ``solver``, ``openfoam_version``,
``mesh_cells`` (JSON string), ``created_utc`` (ISO 8601), ``project_revision``,
``provenance``, ``pressure_axis`` (``"radius"``: radial distance from the bore axis,
axisymmetric tables; ``"reed_s"``: arc length along the reed from its clamp) and the
coefficient definitions ``def_c_pv``, ``def_alpha``, ``def_pressure_star`` (text,
must equal :data:`DEFINITIONS`).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

# the uncertainty record is a part of the schema, defined beside it (module size)
from rom.tables.uncertainty_schema import (
    UNCERTAINTY_METHODS,
    UNCERTAINTY_QUANTITIES,
    MeshUncertainty,
    UncertaintyMethod,
)

__all__ = [
    "ARRAY_FIELDS",
    "UNCERTAINTY_METHODS",
    "UNCERTAINTY_QUANTITIES",
    "MeshUncertainty",
    "UncertaintyMethod",
    "AUTO_ATTRS",
    "DEFINITIONS",
    "FIELD_ATTRS",
    "IN_MEMORY",
    "OTHER_ATTRS",
    "PRESSURE_AXES",
    "RADIAL_S_M",
    "REQUIRED_ATTRS",
    "REQUIRED_DATASETS",
    "REQUIRED_GEOMETRY",
    "SCHEMA_VERSION",
    "UNITS",
    "LookupTable",
    "TableError",
    "file_sha256",
]

SCHEMA_VERSION: int = 1
"""Schema version written by the writer and required by the reader."""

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

ARRAY_FIELDS: tuple[str, ...] = (*REQUIRED_DATASETS, "y_m")
"""Every array field of :class:`LookupTable`, in file order."""

UNITS: dict[str, str] = {
    "lift_m": "m",
    "dp_pa": "Pa",
    "alpha": "1",
    "c_pv": "1",
    "mdot_kg_s": "kg/s",
    "force_n": "N",
    "converged": "bool",
    "pressure_star": "1",
    "s_m": "m",
    "y_m": "m",
    "T0_K": "K",
    "p1_pa": "Pa",
}
"""Unit of each array field and numeric attribute (``"1"``: dimensionless)."""

FIELD_ATTRS: tuple[str, ...] = ("geometry", "gas", "T0_K", "p1_pa", "pressure_axis")
"""File attributes that map to dedicated :class:`LookupTable` fields."""

OTHER_ATTRS: tuple[str, ...] = (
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

REQUIRED_ATTRS: tuple[str, ...] = FIELD_ATTRS + OTHER_ATTRS
"""Attributes every table file must carry."""

AUTO_ATTRS: tuple[str, ...] = ("schema_version", "created_utc", "project_revision", *DEFINITIONS)
"""Attributes the writer fills in when ``LookupTable.attrs`` lacks them."""

REQUIRED_GEOMETRY: tuple[str, ...] = ("bore_diameter_m", "seat_outer_diameter_m")
"""Keys the ``geometry`` attribute must hold (positive lengths in m)."""


def _radial_s_m() -> np.ndarray:
    grid = np.linspace(0.0, 5.0e-3, 51)
    grid.flags.writeable = False  # shared by every producer: nobody may edit it in place
    return grid


RADIAL_S_M: np.ndarray = _radial_s_m()
"""Radial pressure stations [m] of a ``pressure_axis = "radius"`` table: 0..5 mm, 0.1 mm apart.

The one definition of the axisymmetric table's pressure grid: the CFD case samples p*
there and the batch and the provisional-table tool store it as ``s_m``.  It reaches past
the 4 mm seat and has the 4.5 mm reed head radius as a node (the force integral of p*
over the head needs no interpolation at its edge).  The schema itself accepts any
strictly increasing ``s_m``; tables already written keep their own grid."""

IN_MEMORY = "<in-memory table>"
"""Name used in messages for a table that has no file."""


class TableError(ValueError):
    """A lookup table (file or in-memory object) violates the schema."""


def file_sha256(path: Path) -> str:
    """SHA-256 hex digest of the bytes of ``path``."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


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
        bool.  The writer fills in ``schema_version``, ``created_utc``,
        ``project_revision`` and the ``def_*`` texts if absent.
    uncertainty : MeshUncertainty or None
        Per-point mesh uncertainty of a mesh study; None = the table has none.
    path : Path or None
        File the table was read from, if any.
    file_sha256 : str or None
        SHA-256 of the file bytes, set by the reader.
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
    uncertainty: MeshUncertainty | None = None
    path: Path | None = None
    file_sha256: str | None = None

    def __post_init__(self) -> None:
        for name in ARRAY_FIELDS:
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
    def where(self) -> str:
        """The file name for messages, or ``<in-memory table>``."""
        return str(self.path) if self.path is not None else IN_MEMORY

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
            raise TableError(f"{IN_MEMORY}: no file, so no sha256")
        return file_sha256(self.path)
