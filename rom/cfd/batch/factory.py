"""Case factories: the cases of a batch, from a scene; and a case rebuilt from its folder.

Importing this module is cheap (no foamlib, CoolProp or h5py): the case classes are
imported when a factory of their kind is made.
"""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rom.cfd.batch.records import BatchError
from rom.cfd.gas import check_fluid
from rom.cfd.kind import CaseFactory, CfdCase
from rom.cfd.settings import (
    CASE_KINDS,
    DEFAULT_SCHEME,
    DEFAULT_TURBULENCE,
    CaseKind,
    Scheme,
    Turbulence,
    WallFunction,
)

if TYPE_CHECKING:
    from rom.cfd.axisymmetric import AxisymmetricCase
    from rom.cfd.flapper3d.case import Flapper3DCase
    from rom.scene import Scene

__all__ = ["case_factory", "load_case"]


def case_factory(kind: CaseKind, scene: Scene, *, resolution: float = 1,
                 scheme: Scheme = DEFAULT_SCHEME, land_cells: int = 10,
                 gap_cells: int | None = None, turbulence: Turbulence = DEFAULT_TURBULENCE,
                 max_iter: int | None = None,
                 corner_cell_ratio: float | None = None, max_co: float | None = None,
                 n_outer_correctors: int | None = None,
                 wall_function: WallFunction | None = None,
                 corner_cell_m: float | None = None,
                 cold_start_max_co: float | None = None) -> CaseFactory:
    """``(lift_m, dp_pa) -> case`` of ``kind`` built from the scene's valve geometry.

    Parameters
    ----------
    kind : str
        ``"axisymmetric"`` (:class:`rom.cfd.axisymmetric.AxisymmetricCase`) or ``"flapper3d"``
        (:class:`rom.cfd.flapper3d.case.Flapper3DCase`, reed bent in the scene's structural
        model's static shape at each lift, :func:`rom.structure.statics.shape_at_lift`).
    scene : rom.scene.Scene
        Bore, seat, reed planform and thickness, gas (``gas.fluid``, one of
        :data:`rom.cfd.gas.PERFECT_GASES`) and ambient state come from here.
    resolution, scheme, land_cells, gap_cells, turbulence, max_iter, corner_cell_ratio
        Mesh and solver settings (``land_cells`` is axisymmetric only; ``corner_cell_ratio``
        refines the gap's entry and exit corners of both kinds, see
        :class:`rom.cfd.axisymmetric.AxisymmetricCase` and
        :mod:`rom.cfd.flapper3d.corner`; ``gap_cells`` and ``max_iter`` None = the case
        kind's default).  ``scheme``
        defaults to :data:`rom.cfd.settings.DEFAULT_SCHEME` for both kinds, ``turbulence``
        to :data:`rom.cfd.settings.DEFAULT_TURBULENCE`.
    corner_cell_m
        Fixed corner cell size [m] at every lift (axisymmetric only, exclusive with
        ``corner_cell_ratio``; :attr:`rom.cfd.axisymmetric.AxisymmetricCase.corner_cell_m`):
        the corner cells of an FSI level's mesh, which keeps its initial lift's.
    max_co, n_outer_correctors
        LTS Courant number and PIMPLE outer correctors (None = the case kind's default).
    cold_start_max_co
        LTS Courant number of the runs that start from rest
        (:attr:`rom.cfd.settings.SolverSettings.cold_start_max_co`; None = ``max_co``).
    wall_function
        Wall treatment of nut, a key of :data:`rom.cfd.settings.WALL_FUNCTIONS` (None =
        the case kind's default).

    Returns
    -------
    CaseFactory
        ``(lift_m, dp_pa) -> case``; cases are validated when made.

    Raises
    ------
    BatchError
        If ``kind`` is not one of :data:`rom.cfd.settings.CASE_KINDS`, the scene's
        ``gas.fluid`` is not a gas the cases can model, or ``corner_cell_m`` is given with
        ``corner_cell_ratio`` or for flapper3d.
    """
    v, r, g = scene.valve, scene.reed, scene.gas
    try:
        check_fluid(g.fluid)
    except ValueError as exc:
        raise BatchError(str(exc)) from None
    # settings left None keep the case kind's defaults (and so earlier batches' provenance)
    given = {"gap_cells": gap_cells, "max_iter": max_iter, "max_co": max_co,
             "n_outer_correctors": n_outer_correctors, "wall_function": wall_function,
             "cold_start_max_co": cold_start_max_co}
    extra: dict[str, Any] = {k: val for k, val in given.items() if val is not None}
    if corner_cell_ratio is not None:
        extra["corner_cell_ratio"] = corner_cell_ratio
    if corner_cell_m is not None:
        if corner_cell_ratio is not None:
            raise BatchError(f"--corner-cell-m {corner_cell_m!r} and --corner-cell-ratio "
                             f"{corner_cell_ratio!r}: give one of them, not both")
        if kind != "axisymmetric":
            raise BatchError(f"--corner-cell-m {corner_cell_m!r}: only for --case "
                             f"axisymmetric, not {kind!r} (use --corner-cell-ratio)")
        extra["corner_cell_m"] = corner_cell_m
    if kind == "axisymmetric":
        from rom.cfd.axisymmetric import AxisymmetricCase

        def make_axi(lift_m: float, dp_pa: float) -> AxisymmetricCase:
            return AxisymmetricCase(
                lift_m=float(lift_m), dp_pa=float(dp_pa), bore_diameter_m=v.bore_diameter_m,
                seat_outer_diameter_m=v.seat_outer_diameter_m,
                head_diameter_m=r.head_diameter_m, reed_thickness_m=r.thickness_m,
                p1_pa=g.ambient_pressure_pa, T0_K=g.temperature_k, fluid=g.fluid,
                resolution=resolution, scheme=scheme, land_cells=land_cells,
                turbulence=turbulence, **extra)

        return make_axi
    if kind == "flapper3d":
        from rom.cfd.flapper3d.case import Flapper3DCase
        from rom.cfd.flapper3d.geometry import Flapper3DGeometry
        from rom.structure.bodies import build_structure
        from rom.structure.statics import shape_at_lift

        geom = Flapper3DGeometry(
            bore_diameter_m=v.bore_diameter_m, seat_outer_diameter_m=v.seat_outer_diameter_m,
            head_diameter_m=r.head_diameter_m, neck_width_m=r.neck_width_m,
            bore_axis_s_m=r.free_length_m - 0.5 * r.head_diameter_m,
            reed_thickness_m=r.thickness_m)
        structure = build_structure(scene)
        s_shape = np.linspace(0.0, r.free_length_m, 85)
        shapes: dict[float, np.ndarray] = {}  # the bisection per lift runs once

        def make_3d(lift_m: float, dp_pa: float) -> Flapper3DCase:
            if float(lift_m) not in shapes:
                shapes[float(lift_m)] = shape_at_lift(structure, float(lift_m), s_shape)
            w = shapes[float(lift_m)]
            return Flapper3DCase(
                lift_m=float(lift_m), dp_pa=float(dp_pa), shape_s_m=tuple(s_shape),
                shape_w_m=tuple(float(x) for x in w), geometry=geom,
                p1_pa=g.ambient_pressure_pa, T0_K=g.temperature_k, fluid=g.fluid,
                resolution=resolution, scheme=scheme, turbulence=turbulence, **extra)

        return make_3d
    raise BatchError(f"--case {kind!r}: allowed {', '.join(CASE_KINDS)}")


def load_case(case_dir: Path) -> CfdCase:
    """Rebuild the case object a rendered case directory was written from (``case.json``).

    Parameters
    ----------
    case_dir : Path
        A case rendered by :meth:`AxisymmetricCase.render` or :meth:`Flapper3DCase.render`.

    Returns
    -------
    CfdCase
        An :class:`rom.cfd.axisymmetric.AxisymmetricCase` or
        :class:`rom.cfd.flapper3d.case.Flapper3DCase`.

    Raises
    ------
    BatchError
        If ``case.json`` is missing, unreadable or of an unknown kind.
    """
    path = Path(case_dir) / "case.json"
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise BatchError(f"{path}: cannot read the case record ({exc})") from exc
    # records written before flapper3d existed carry no kind: they are axisymmetric
    kind = record.get("kind", "axisymmetric")
    cls: type[AxisymmetricCase] | type[Flapper3DCase]
    if kind == "axisymmetric":
        from rom.cfd.axisymmetric import AxisymmetricCase

        cls = AxisymmetricCase
    elif kind == "flapper3d":
        from rom.cfd.flapper3d.case import Flapper3DCase
        from rom.cfd.flapper3d.geometry import Flapper3DGeometry

        cls = Flapper3DCase
        record["geometry"] = Flapper3DGeometry(**record["geometry"])
        for key in ("shape_s_m", "shape_w_m"):
            record[key] = tuple(record[key])
    else:
        raise BatchError(f"{path}: case kind {kind!r} is not one of {CASE_KINDS}")
    names = {f.name for f in fields(cls)}
    return cls(**{k: v for k, v in record.items() if k in names})
