"""Writer of the 3D half model's ``constant/polyMesh`` (points, faces, owner, neighbour,
boundary), so that no OpenFOAM command is needed to mesh a flapper3d case
(``MeshInfo.commands`` is empty); :func:`rom.cfd.checkmesh.check_mesh` checks the result.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rom.cfd.flapper3d.extrude import PATCHES, PolyMesh, build_mesh
from rom.cfd.flapper3d.geometry import Flapper3DGeometry

__all__ = ["MAX_ASPECT_RATIO", "MeshInfo", "aspect_ratio", "write_mesh"]

MAX_ASPECT_RATIO: float = 1000.0
"""checkMesh's limit (v1912 ``primitiveMesh::checkClosedCells``): above it the mesh fails a
check, so :func:`write_mesh` refuses such a mesh."""


@dataclass(frozen=True)
class MeshInfo:
    """What :func:`write_mesh` wrote.

    Attributes
    ----------
    n_cells, n_points, n_faces : int
        Mesh size.
    n_gap : int
        Cells across the seat-reed gap (at every plan point).
    smallest_gap_m : float
        Smallest height of the gap layer group under the reed [m] (the seat-reed gap at
        the upstream edge of the land); the smallest cell across the gap is
        ``smallest_gap_m / n_gap`` (uniform spacing across the gap).
    lift_m : float
        w(x_b), the lift at the bore axis [m].
    corner_cell_m : tuple of float or None
        Smallest and largest corner cell at r_b and r_s [m] (``corner_cell_ratio`` x the
        local gap, capped at the land cell; :mod:`rom.cfd.flapper3d.corner`); None when
        the mesh is not corner-refined.
    max_aspect_ratio : float
        Largest cell aspect ratio, as checkMesh reports it (:func:`aspect_ratio`).
    patches : tuple of str
        Patch names, in file order.
    commands : tuple of tuple of str
        OpenFOAM commands to run after :func:`write_mesh` to complete the mesh: empty,
        the polyMesh is written complete.
    """

    n_cells: int
    n_points: int
    n_faces: int
    n_gap: int
    smallest_gap_m: float
    lift_m: float
    patches: tuple[str, ...]
    commands: tuple[tuple[str, ...], ...] = ()
    corner_cell_m: tuple[float, float] | None = None
    max_aspect_ratio: float = float("nan")

    @property
    def smallest_gap_cell_m(self) -> float:
        """Smallest cell size across the gap [m]."""
        return self.smallest_gap_m / self.n_gap


def aspect_ratio(mesh: PolyMesh) -> np.ndarray:
    """Cell aspect ratios as checkMesh computes them (v1912 ``cellClosedness``).

    The larger of the ratio of the largest to the smallest sum of |face area component|
    over the three axes and the hydraulic ratio ``sum |S_f| / (6 V^(2/3))``; faces are
    taken as planar quads (area from the diagonals, centre the vertex mean), which the
    mesh's faces are to round-off.

    Parameters
    ----------
    mesh : PolyMesh
        The mesh.

    Returns
    -------
    np.ndarray
        (n_cells,) aspect ratios.
    """
    pts, f = mesh.points, mesh.faces
    a = pts[f[:, 2]] - pts[f[:, 0]]
    b = pts[f[:, 3]] - pts[f[:, 1]]
    s = 0.5 * np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
                        a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                        a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)
    centre = 0.25 * (pts[f[:, 0]] + pts[f[:, 1]] + pts[f[:, 2]] + pts[f[:, 3]])
    ni, nc = mesh.neighbour.size, mesh.n_cells

    def per_cell(v_own: np.ndarray, v_nei: np.ndarray) -> np.ndarray:
        return (np.bincount(mesh.owner, v_own, minlength=nc)
                + np.bincount(mesh.neighbour, v_nei, minlength=nc))

    comp = np.stack([per_cell(np.abs(s[:, k]), np.abs(s[:ni, k])) for k in range(3)], 1)
    flux = np.sum(s * centre, axis=1) / 3.0  # divergence theorem: V = sum S.x / 3
    vol = per_cell(flux, -flux[:ni])
    hydraulic = comp.sum(axis=1) / 6.0 / np.maximum(vol, 1e-300) ** (2.0 / 3.0)
    return np.maximum(comp.max(axis=1) / comp.min(axis=1), hydraulic)


def _header(cls: str, obj: str, note: str | None = None) -> str:
    note_line = f'    note        "{note}";\n' if note else ""
    return (
        "FoamFile\n{\n    version     2.0;\n    format      ascii;\n"
        f"    class       {cls};\n{note_line}    location    \"constant/polyMesh\";\n"
        f"    object      {obj};\n}}\n"
        "// written by rom/cfd/flapper3d/polymesh.py (flapper3d half model)\n\n"
    )


def _write_labels(path: Path, header: str, labels: np.ndarray) -> None:
    body = "\n".join(map(str, labels.tolist()))
    path.write_text(f"{header}{labels.size}\n(\n{body}\n)\n")


def write_mesh(
    geometry: Flapper3DGeometry,
    shape_s_m: np.ndarray,
    shape_w_m: np.ndarray,
    case_dir: Path,
    *,
    resolution: float = 1,
    gap_cells: int = 8,
    corner_cell_ratio: float | None = None,
) -> MeshInfo:
    """Write ``case_dir/constant/polyMesh`` of the flapper3d half model.

    The mesh is complete when this returns (no blockMesh: ``MeshInfo.commands`` is empty);
    only ``constant/polyMesh`` is written (old files there are replaced).

    Parameters
    ----------
    geometry : Flapper3DGeometry
        Geometry.
    shape_s_m, shape_w_m : array_like
        Reed bending shape: stations s [m] (strictly increasing) and deflections w >= 0 [m]
        (e.g. from ``rom.structure.statics.shape_at_lift``); interpolated by :func:`reed_lower_z`.
    case_dir : Path
        Case directory (created if needed).
    resolution : float
        0.25..4, scales the cell counts in every direction (32 138 cells at 1, 8x at 2;
        rounded at a fractional factor).
    gap_cells : int
        Cells across the gap at resolution 1; ``n_gap = gap_cells * resolution``.
    corner_cell_ratio : float or None
        Corner refinement at the bore and seat edges (:mod:`rom.cfd.flapper3d.corner`):
        corner cells this fraction of the local gap; None = uniform rings.

    Returns
    -------
    MeshInfo
        Sizes, n_gap, smallest gap, patches and (no) follow-up commands.

    Raises
    ------
    ValueError
        If an argument is invalid, the shape makes the reed touch the seat or reach within
        1 mm of the box top, or a cell's aspect ratio exceeds :data:`MAX_ASPECT_RATIO`
        (checkMesh would fail the mesh: corner cells too small for the tall cells above
        and below them, corner_cell_ratio x lift below about 3.5 um).
    """
    mesh = build_mesh(geometry, shape_s_m, shape_w_m, resolution=resolution,
                      gap_cells=gap_cells, corner_cell_ratio=corner_cell_ratio)
    worst = float(aspect_ratio(mesh).max())
    if worst > MAX_ASPECT_RATIO:
        raise ValueError(
            f"the mesh has cells of aspect ratio {worst:.0f} > {MAX_ASPECT_RATIO:g}, which "
            f"checkMesh fails (corner_cell_ratio={corner_cell_ratio!r} at lift "
            f"{mesh.lift_m!r} m; the corner cells are too thin for the tall layers): use a "
            "larger corner_cell_ratio"
        )
    pm = Path(case_dir) / "constant" / "polyMesh"
    pm.mkdir(parents=True, exist_ok=True)
    for old in pm.iterdir():
        if old.is_file():
            old.unlink()
    n_int = mesh.neighbour.size
    note = (
        f"nPoints:{mesh.points.shape[0]}  nCells:{mesh.n_cells}  "
        f"nFaces:{mesh.faces.shape[0]}  nInternalFaces:{n_int}"
    )
    pts = "\n".join(f"({p[0]:.16g} {p[1]:.16g} {p[2]:.16g})" for p in mesh.points.tolist())
    (pm / "points").write_text(
        f"{_header('vectorField', 'points')}{mesh.points.shape[0]}\n(\n{pts}\n)\n"
    )
    fc = "\n".join(f"4({f[0]} {f[1]} {f[2]} {f[3]})" for f in mesh.faces.tolist())
    (pm / "faces").write_text(f"{_header('faceList', 'faces')}{mesh.faces.shape[0]}\n(\n{fc}\n)\n")
    _write_labels(pm / "owner", _header("labelList", "owner", note), mesh.owner)
    _write_labels(pm / "neighbour", _header("labelList", "neighbour", note), mesh.neighbour)
    entries = []
    start = n_int
    for (name, kind), size in zip(PATCHES, mesh.patch_sizes, strict=True):
        group = {"wall": "\n        inGroups        1(wall);",
                 "symmetryPlane": "\n        inGroups        1(symmetryPlane);"}.get(kind, "")
        entries.append(
            f"    {name}\n    {{\n        type            {kind};{group}\n"
            f"        nFaces          {size};\n        startFace       {start};\n    }}"
        )
        start += size
    (pm / "boundary").write_text(
        f"{_header('polyBoundaryMesh', 'boundary')}{len(PATCHES)}\n(\n"
        + "\n".join(entries) + "\n)\n"
    )
    return MeshInfo(
        n_cells=mesh.n_cells,
        n_points=int(mesh.points.shape[0]),
        n_faces=int(mesh.faces.shape[0]),
        n_gap=mesh.n_gap,
        smallest_gap_m=mesh.smallest_gap_m,
        lift_m=mesh.lift_m,
        patches=tuple(name for name, _ in PATCHES),
        commands=(),
        corner_cell_m=None if mesh.counts.corner is None else mesh.counts.corner.extremes_m(),
        max_aspect_ratio=worst,
    )
