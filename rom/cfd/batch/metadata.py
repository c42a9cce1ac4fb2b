"""The descriptive attributes of a batch's table: geometry, gas, solver, provenance."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from rom.cfd.kind import CfdCase

if TYPE_CHECKING:
    from rom.scene import Scene

__all__ = ["table_metadata"]


def table_metadata(case: CfdCase, scene: Scene, work_dir: Path, openfoam_version: str
                   ) -> dict[str, Any]:
    """Keyword arguments of :func:`rom.cfd.batch.table.assemble_table` for a batch of
    cases like ``case``.

    Parameters
    ----------
    case : CfdCase
        A case of the batch (its kind, resolution, settings and, for flapper3d, box).
    scene : rom.scene.Scene
        The scene the batch was built from (valve, reed, gas).
    work_dir : Path
        The batch folder (recorded in the provenance).
    openfoam_version : str
        Recorded as the table's ``openfoam_version``.

    Returns
    -------
    dict
        ``geometry``, ``gas``, ``T0_K``, ``p1_pa``, ``solver``, ``openfoam_version``,
        ``provenance`` and, for flapper3d, the (s, y) pressure grid.
    """
    v, r, g = scene.valve, scene.reed, scene.gas
    geometry: dict[str, Any] = {
        "name": scene.name, "bore_diameter_m": v.bore_diameter_m,
        "seat_outer_diameter_m": v.seat_outer_diameter_m,
        "reed_head_diameter_m": r.head_diameter_m, "reed_thickness_m": r.thickness_m,
        "case": case.kind, "resolution": case.resolution,
    }
    grid: dict[str, Any] = {}
    if case.kind == "flapper3d":
        from rom.cfd.flapper3d.case import Flapper3DCase

        if not isinstance(case, Flapper3DCase):
            raise TypeError(f"a flapper3d case must be a Flapper3DCase, got {type(case)!r}")
        geometry.update({"reed_neck_width_m": r.neck_width_m,
                         "bore_axis_s_m": case.geometry.bore_axis_s_m,
                         "box": {f: getattr(case.geometry, f) for f in (
                             "upstream_extent_m", "downstream_extent_m", "half_width_m",
                             "top_height_m", "recess_depth_m", "bore_length_m")}})
        s, y = case.pressure_grid()
        grid = {"s_m": s, "y_m": y, "pressure_axis": "reed_s"}
    return {
        "geometry": geometry, "gas": g.fluid, "T0_K": g.temperature_k,
        "p1_pa": g.ambient_pressure_pa,
        "solver": f"rhoPimpleFoam (LTS), {case.turbulence}",
        "openfoam_version": openfoam_version,
        "provenance": f"CFD batch '{case.kind}' ({work_dir}): {case.provenance()}; "
                      "transonic where p0/p1 > 1.5",
        **grid,
    }
