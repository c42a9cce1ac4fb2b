"""A lookup table shifted by its mesh uncertainty (``flapper run --uncertainty``).

Two independent shifts, each by a multiple ``s`` in [-1, 1] of the per-point
uncertainty U (:class:`rom.tables.uncertainty_schema.MeshUncertainty`) at every point
of the table at once:

* ``s_alpha``: alpha -> alpha + s U_alpha, and the raw mass flow by the same factor
  (the ROM rebuilds its nozzle-form cd and the published law's alpha from the mass
  flow, :func:`rom.flow.forcing.build_fluid_grids`, so both move with alpha);
* ``s_c_pv``: c_pv -> c_pv + s U_c_pv and the reed force by the same factor.  The
  pressure distribution p* moves with it: the ROM scales each distribution so that its
  resultant is the table's force, so the modal load is scaled by the same factor.  p*
  itself is kept (its stagnation value 1 in the bore is physics, not mesh error); the
  mesh dependence of the distribution's *shape* is not propagated.

The shift is the same sign at every point: the mesh error of a first-order solution is
systematic (the docs' refinement series move alpha the same way at every mid lift),
so a correlated shift is the band's edge, and independent errors per point would
partly cancel along the trajectory.
"""

from __future__ import annotations

import re
from dataclasses import replace
from typing import Any

import numpy as np

from rom.tables.schema import LookupTable, TableError
from rom.tables.uncertainty_schema import UNCERTAINTY_METHODS, UncertaintyMethod

__all__ = ["check_uncertainty_usable", "mesh_study_hint", "perturbed_table",
           "uncertainty_digest"]

# the batch's provenance starts "CFD batch '<kind>' (<work folder>): ..."
_BATCH_FOLDER = re.compile(r"CFD batch '[\w]+' \(([^()]*)\)")


def mesh_study_hint(table: LookupTable) -> str:
    """What to run to add a mesh uncertainty to ``table``: its build command again, with
    the same work folder (read from its provenance when recorded) and ``--mesh-study``."""
    m = _BATCH_FOLDER.search(str(table.attrs.get("provenance", "")))
    work = f" --work {m.group(1)}" if m else " --work <its work folder>"
    return ("run the table's 'flapper tables build' command again, with the same options and"
            f"{work}, adding --mesh-study 0.707,0.5 (its finished cases are reused; the "
            "coarser meshes cost about half the table's solver time); see docs/cfd_tables.md,"
            " 'Mesh uncertainty'")


def uncertainty_digest(table: LookupTable) -> dict[str, Any]:
    """JSON-ready digest of a table's mesh uncertainty: meshes, and per quantity the
    points per method (``gci``, ``two_mesh``, ``two_mesh_diverging``, ... : the
    :class:`~rom.tables.uncertainty_schema.UncertaintyMethod` names) and the median and
    largest U / |value| over the converged points."""
    u = table.uncertainty
    if u is None:
        return {}
    out: dict[str, Any] = {"resolutions": list(u.resolutions), "formal_order": u.formal_order,
                           "safety_factor_gci": u.safety_factor_gci,
                           "safety_factor_two_mesh": u.safety_factor_two_mesh}
    for q, method in u.method.items():
        rel = u.relative(q, getattr(table, q))[table.converged]
        out[q] = {"methods": {UncertaintyMethod(c).name.lower(): int((method == c).sum())
                              for c in UNCERTAINTY_METHODS if (method == c).any()},
                  "median_rel": float(np.nanmedian(rel)) if np.isfinite(rel).any() else None,
                  "max_rel": float(np.nanmax(rel)) if np.isfinite(rel).any() else None}
    return out


def check_uncertainty_usable(table: LookupTable, build_hint: str) -> None:
    """Refuse a table whose converged points do not all carry a mesh uncertainty.

    Parameters
    ----------
    table : LookupTable
    build_hint : str
        What to run to add it (named in the message).

    Raises
    ------
    TableError
        Naming the table, the points without an estimate and ``build_hint``.
    """
    u = table.uncertainty
    if u is None:
        raise TableError(f"{table.where}: the table has no mesh uncertainty, so "
                         f"--uncertainty has nothing to propagate; add it: {build_hint}")
    for q, method in u.method.items():
        none = table.converged & (method == UncertaintyMethod.NONE)
        if none.any():
            pts = ", ".join(f"({table.lift_m[i] * 1e3:.4g} mm, {table.dp_pa[j] / 1e5:.4g} bar)"
                            for i, j in np.argwhere(none)[:5])
            raise TableError(f"{table.where}: {int(none.sum())} converged point(s) have no "
                             f"mesh uncertainty of {q} (no study mesh converged there or at a "
                             f"neighbour), e.g. "
                             f"{pts}; rerun the mesh study with --retry-failed, or add a "
                             f"mesh: {build_hint}")


def perturbed_table(table: LookupTable, s_alpha: float, s_c_pv: float) -> LookupTable:
    """``table`` with alpha (and mass flow) shifted by ``s_alpha`` U and c_pv (and force)
    by ``s_c_pv`` U at every converged point (module docstring).

    Returns
    -------
    LookupTable
        A new in-memory table without uncertainty; its ``provenance`` says the shift.

    Raises
    ------
    TableError
        If the table has no usable uncertainty (:func:`check_uncertainty_usable`), ``s``
        is outside [-1, 1], or a shifted coefficient would not be > 0.
    """
    for name, s in (("s_alpha", s_alpha), ("s_c_pv", s_c_pv)):
        if not (np.isfinite(s) and -1.0 <= s <= 1.0):
            raise TableError(f"{table.where}: {name} = {s!r}, allowed -1 to 1")
    check_uncertainty_usable(table, "a mesh study")
    u = table.uncertainty
    assert u is not None
    ok = table.converged
    scaled = {}
    for q, s, raw in (("alpha", s_alpha, "mdot_kg_s"), ("c_pv", s_c_pv, "force_n")):
        value = np.asarray(getattr(table, q), float)
        new = np.where(ok, value + s * np.nan_to_num(u.u[q]), value)
        bad = ok & ~(new > 0)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise TableError(f"{table.where}: {q} {value[i, j]:.4g} shifted by {s:+g} x its "
                             f"uncertainty {u.u[q][i, j]:.4g} at ({table.lift_m[i] * 1e3:.4g} "
                             f"mm, {table.dp_pa[j] / 1e5:.4g} bar) is not > 0: the band "
                             "reaches a non-physical value")
        factor = np.where(ok, new / np.where(value != 0, value, 1.0), 1.0)
        scaled[q] = new
        scaled[raw] = np.asarray(getattr(table, raw), float) * factor
    attrs = dict(table.attrs)
    attrs["provenance"] = (f"mesh-uncertainty shift alpha {s_alpha:+g} U, c_pv {s_c_pv:+g} U "
                           f"of {table.path.name if table.path else 'an in-memory table'} "
                           f"(sha256 {table.file_sha256 or '?'}); "
                           f"{attrs.get('provenance', '')}")
    # a new table: the writer stamps its own creation time and revision (as trim does)
    for key in ("created_utc", "project_revision"):
        if key in attrs:
            attrs[f"source_{key}"] = attrs.pop(key)
    return replace(table, alpha=scaled["alpha"], mdot_kg_s=scaled["mdot_kg_s"],
                   c_pv=scaled["c_pv"], force_n=scaled["force_n"], attrs=attrs,
                   uncertainty=None, path=None, file_sha256=None)
