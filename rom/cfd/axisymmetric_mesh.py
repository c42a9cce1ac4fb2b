"""Mesh of the axisymmetric case: block layout of the 2D slab and its blockMeshDict text.

In the plenum column (R_h .. plenum radius) the rows at the rim (recess, gap, disk
thickness) fan out linearly to coarse rows at the outlet radius (``MeshLayout.z_out_m``):
the gap row is lift/n_gap tall at the rim and about 70 um at the outlet.  With the gap row
running flat through the plenum (2.5 um x 1 mm cells at small lift) lifts <= 0.14 mm never
converged; with the fan 0.028-0.7 mm converge at 0.3 bar (``scheme="upwind"``, 0.053 mm
along the whole dp chain 0.3 -> 7.6 bar) and alpha/c_pv at lift >= 0.265 mm changed by
< 0.4 %.

The mesh is a blockMesh 2D slab extruded by ``extrudeMesh`` (``extrudeModel wedge``) into
a wedge of ``wedge_deg`` about the y axis.  The gap rows have a fixed number of cells
``n_gap = gap_cells * resolution`` at every lift; other counts scale with ``resolution``
(:func:`rom.cfd.settings.scaled_count`: exact at an integer resolution, rounded at a
fractional one, e.g. the coarser meshes of a mesh study), and the sizes of the graded
edges' first cells go as ``1 / resolution``.  So the slab's cells go as ``resolution**2`` and the
representative cell size ``h = (slab area / cells)**(1/2)`` (Celik et al. 2008, 2D) as
``1 / resolution``, up to the rounding of the counts.

:func:`mesh_layout` is a pure function of the case; :func:`block_mesh_text` gives the
template values of ``system/blockMeshDict``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from rom.cfd.settings import scaled_count

if TYPE_CHECKING:
    from rom.cfd.axisymmetric import AxisymmetricCase

__all__ = ["CORNER_GROWTH", "MeshLayout", "block_mesh_text", "mesh_layout"]

_SLAB_DEPTH_M: float = 1.0e-3


@dataclass(frozen=True)
class MeshLayout:
    """Block structure of the 2D slab (see :func:`mesh_layout`).

    Attributes
    ----------
    r_m : tuple of float
        Radial breakpoints (0, r_b, r_s, R_h, plenum radius) [m].
    z_m : tuple of float
        Axial breakpoints (-bore length, -recess, 0, lift, lift + thickness, top) [m].
    n_r : tuple of int
        Cells in the four radial columns.
    n_z : dict
        Cells in the rows ``bore``, ``recess``, ``gap``, ``thick``, ``top``.
    grading_r : tuple
        blockMesh expansion ratios (last/first cell) of the radial columns; an entry may be
        multi-grading sections ``((length fraction, cell fraction, ratio), ...)``.
    grading_z : dict
        blockMesh expansion ratios of the rows.
    n_cells : int
        Cells of the slab (= cells of the wedge).
    corner_cell_m : float
        Size of the cells at the bore and seat edges [m] (the uniform land cell unless
        ``corner_cell_ratio`` refines them).
    z_out_m : tuple of float
        Axial breakpoints at the plenum radius (outlet); empty = ``z_m``.  The rows of the
        plenum column fan out from ``z_m`` at the reed rim to ``z_out_m`` at the outlet, so
        the thin gap row does not run through the plenum at small lift.
    """

    r_m: tuple[float, ...]
    z_m: tuple[float, ...]
    n_r: tuple[int, ...]
    n_z: dict[str, int]
    grading_r: tuple[float | tuple[tuple[float, float, float], ...], ...]
    grading_z: dict[str, float]
    n_cells: int = field(default=0)
    z_out_m: tuple[float, ...] = field(default=())
    corner_cell_m: float = field(default=0.0)

    @property
    def n_gap(self) -> int:
        """Cells across the seat-disk gap."""
        return self.n_z["gap"]


def _expansion(first: float, length: float, n: int) -> float:
    """blockMesh expansion ratio (last/first) for ``n`` geometric cells of size ``first``.

    Parameters
    ----------
    first : float
        Wanted size of the first cell [m].
    length : float
        Edge length [m].
    n : int
        Number of cells.

    Returns
    -------
    float
        Ratio of last to first cell size; 1 if ``first * n >= length``.
    """
    if n <= 1 or first * n >= length:
        return 1.0
    lo, hi = 1.0, 10.0
    while first * (hi**n - 1.0) / (hi - 1.0) < length:
        hi *= 2.0
    for _ in range(200):
        q = 0.5 * (lo + hi)
        total = first * (q**n - 1.0) / (q - 1.0) if q > 1.0 else first * n
        lo, hi = (q, hi) if total < length else (lo, q)
    q = 0.5 * (lo + hi)
    return q ** (n - 1)


CORNER_GROWTH: float = 1.15
"""Largest cell-to-cell growth of the corner refinement at resolution 1 (``1.15**(1/res)``
at resolution ``res``, so that refining halves every cell)."""


def _graded_count(first: float, length: float, growth: float) -> int:
    """Fewest cells of geometric growth <= ``growth`` from ``first`` that span ``length``."""
    if first >= length:
        return 1
    return math.ceil(math.log1p(length * (growth - 1.0) / first) / math.log(growth))


def _mesh_graded(first1: float, length: float, base: int, res: float) -> tuple[int, float]:
    """(cells, expansion ratio) of an edge with first cell ``first1 / res``.

    The count is found at resolution 1 (at least ``base``, growth <= CORNER_GROWTH) and
    scaled by ``res`` (:func:`rom.cfd.settings.scaled_count`), so a resolution series
    refines the same distribution."""
    n = scaled_count(max(base, _graded_count(first1, length, CORNER_GROWTH)), res)
    return n, _expansion(first1 / res, length, n)


def mesh_layout(case: AxisymmetricCase) -> MeshLayout:
    """Breakpoints, cell counts and gradings of the slab mesh (pure function).

    Parameters
    ----------
    case : AxisymmetricCase
        The case.

    Returns
    -------
    MeshLayout
        Block layout; the near-gap cell size is
        ``(r_s - r_b) / (land_cells * resolution)``, or with ``corner_cell_ratio`` set,
        ``corner_cell_ratio * lift / resolution`` at the bore and seat edges, or with
        ``corner_cell_m`` set, ``corner_cell_m`` there at every lift.
    """
    res = case.resolution
    r_b = case.bore_diameter_m / 2.0
    r_s = case.seat_outer_diameter_m / 2.0
    r_h = case.head_diameter_m / 2.0
    top = case.lift_m + case.reed_thickness_m
    r_m = (0.0, r_b, r_s, r_h, case.plenum_radius_m)
    z_m = (-case.bore_length_m, -case.recess_depth_m, 0.0, case.lift_m, top, case.plenum_height_m)
    n_land = scaled_count(case.land_cells, res)
    dx = (r_s - r_b) / n_land
    n_out = scaled_count(20, res)
    dx1 = (r_s - r_b) / case.land_cells  # uniform land cell at resolution 1
    if case.corner_cell_m is not None:
        # a fixed size at this resolution (checked <= the land cell): the same layout as
        # the ratio that gives this size at this lift
        corner1 = case.corner_cell_m * res
    elif case.corner_cell_ratio is not None:
        corner1 = min(dx1, case.corner_cell_ratio * case.lift_m)
    else:
        corner1 = dx1
    grading_land: float | tuple[tuple[float, float, float], ...] = 1.0
    if corner1 < dx1:
        # entry and exit corners at corner size, both ends of the land graded towards them
        # (blockMesh multi-grading: two halves of equal length and cell count)
        half, q_half = _mesh_graded(corner1, 0.5 * (r_s - r_b), case.land_cells // 2, res)
        n_land = 2 * half
        grading_land = ((0.5, 0.5, q_half), (0.5, 0.5, 1.0 / q_half))
        n_bore_r, q_bore_r = _mesh_graded(corner1, r_b, 12, res)
        n_over, q_over = _mesh_graded(corner1, r_h - r_s, max(2, round((r_h - r_s) / dx1)),
                                      res)
        n_bore_z, q_bore_z = _mesh_graded(corner1, case.bore_length_m, 15, res)
        n_recess, q_recess = _mesh_graded(0.5 * corner1, case.recess_depth_m, 8, res)
    else:
        n_bore_r = scaled_count(12, res)
        q_bore_r = _expansion(dx, r_b, n_bore_r)
        n_over, q_over = max(2, round((r_h - r_s) / dx)), 1.0
        n_bore_z = scaled_count(15, res)
        q_bore_z = _expansion(dx, case.bore_length_m, n_bore_z)
        n_recess = scaled_count(8, res)
        q_recess = _expansion(0.5 * dx, case.recess_depth_m, n_recess)
    n_r = (n_bore_r, n_land, n_over, n_out)
    n_z = {
        "bore": n_bore_z,
        "recess": n_recess,
        "gap": scaled_count(case.gap_cells, res),
        "thick": scaled_count(4, res),
        "top": scaled_count(20, res),
    }
    # fine cells (about dx) next to the gap entry/exit, coarse far away
    grading_r = (
        1.0 / q_bore_r,
        grading_land,
        q_over,
        _expansion(dx, case.plenum_radius_m - r_h, n_out),
    )
    grading_z = {
        "bore": 1.0 / q_bore_z,
        "recess": 1.0 / q_recess,
        "gap": 1.0,
        "thick": 1.0,
        "top": _expansion(dx, case.plenum_height_m - top, n_z["top"]),
    }
    n_cells = (
        n_bore_r * n_z["bore"]
        + (n_over + n_out) * n_z["recess"]
        + sum(n_r) * n_z["gap"]
        + n_out * n_z["thick"]
        + sum(n_r) * n_z["top"]
    )
    # plenum column: the gap and disk-thickness rows fan out from the rim (z_m) to
    # coarse rows at the outlet radius, so the jet's thin gap row spreads with it instead
    # of running 2.5 um tall through the whole plenum (unsteady at lift <= 0.14 mm)
    t = case.reed_thickness_m
    z_out = (
        z_m[0], z_m[1], -0.4 * case.recess_depth_m, case.lift_m + 0.5 * t,
        top + min(t, 0.25 * (case.plenum_height_m - top)), z_m[5],
    )
    return MeshLayout(r_m, z_m, n_r, n_z, grading_r, grading_z, n_cells, z_out,
                      corner1 / res)


def _grading_text(g: float | tuple[tuple[float, float, float], ...]) -> str:
    """blockMesh grading of one direction: a ratio, or multi-grading sections
    ``((length fraction, cell fraction, ratio) ...)``."""
    if isinstance(g, tuple):
        return "(" + " ".join(f"({a:.6g} {b:.6g} {q:.6g})" for a, b, q in g) + ")"
    return f"{g:.6g}"


def _vid(i: int, j: int, front: int) -> int:
    """Vertex index of lattice point (radial i, axial j) on the back (0) or front (1) plane."""
    return front * 30 + j * 5 + i


def block_mesh_text(layout: MeshLayout, *, merge_reed: bool = False) -> dict[str, str]:
    """Vertices, blocks and boundary text of the slab blockMeshDict (template values
    ``vertices``, ``blocks``, ``boundary``).

    ``merge_reed``: one wall patch ``reed`` for the whole disk instead of ``reedLower``,
    ``reedRim`` and ``reedUpper`` (a moving rigid body needs all its faces in one patch:
    OpenFOAM's ``sixDoFRigidBodyDisplacement`` makes a separate body of each patch)."""
    verts = []
    for front, zc in ((0, -_SLAB_DEPTH_M), (1, 0.0)):
        for j, z in enumerate(layout.z_m):
            for i, x in enumerate(layout.r_m):
                last = i == len(layout.r_m) - 1
                y = layout.z_out_m[j] if last and layout.z_out_m else z
                verts.append(f"    ({x:.9e} {y:.9e} {zc:.3e})  // {_vid(i, j, front)}")
    rows = {"bore": (0, 2), "recess": (1, 2), "gap": (2, 3), "thick": (3, 4), "top": (4, 5)}
    cols_in_row = {
        "bore": (0,),
        "recess": (2, 3),
        "gap": (0, 1, 2, 3),
        "thick": (3,),
        "top": (0, 1, 2, 3),
    }
    blocks = []
    for row, (j0, j1) in rows.items():
        for i in cols_in_row[row]:
            v = [
                _vid(i, j0, 0), _vid(i + 1, j0, 0), _vid(i + 1, j1, 0), _vid(i, j1, 0),
                _vid(i, j0, 1), _vid(i + 1, j0, 1), _vid(i + 1, j1, 1), _vid(i, j1, 1),
            ]
            blocks.append(
                f"    hex ({' '.join(map(str, v))}) ({layout.n_r[i]} {layout.n_z[row]} 1) "
                f"simpleGrading ({_grading_text(layout.grading_r[i])} "
                f"{_grading_text(layout.grading_z[row])} 1)"
                f"  // {row} column {i}"
            )

    def side(edges: list[tuple[tuple[int, int], tuple[int, int]]]) -> str:
        out = []
        for (ia, ja), (ib, jb) in edges:
            out.append(
                f"            ({_vid(ia, ja, 0)} {_vid(ib, jb, 0)} "
                f"{_vid(ib, jb, 1)} {_vid(ia, ja, 1)})"
            )
        return "\n".join(out)

    def planes(front: int) -> str:
        out = []
        for row, (j0, j1) in rows.items():
            for i in cols_in_row[row]:
                out.append(
                    f"            ({_vid(i, j0, front)} {_vid(i + 1, j0, front)} "
                    f"{_vid(i + 1, j1, front)} {_vid(i, j1, front)})"
                )
        return "\n".join(out)

    patches: list[tuple[str, str, str]] = [
        ("inlet", "patch", side([((0, 0), (1, 0))])),
        (
            "outlet",
            "patch",
            side(
                [((4, 1), (4, 2)), ((4, 2), (4, 3)), ((4, 3), (4, 4)), ((4, 4), (4, 5))]
                + [((i, 5), (i + 1, 5)) for i in range(4)]
            ),
        ),
        ("boreWall", "wall", side([((1, 0), (1, 2))])),
        ("seat", "wall", side([((1, 2), (2, 2))])),
        ("plate", "wall", side([((2, 1), (2, 2)), ((2, 1), (3, 1)), ((3, 1), (4, 1))])),
        ("reedLower", "wall", side([((i, 3), (i + 1, 3)) for i in range(3)])),
        ("reedRim", "wall", side([((3, 3), (3, 4))])),
        ("reedUpper", "wall", side([((i, 4), (i + 1, 4)) for i in range(3)])),
    ]
    if merge_reed:
        reed = [p for p in patches if p[0].startswith("reed")]
        patches = [p for p in patches if not p[0].startswith("reed")]
        patches.append(("reed", "wall", "\n".join(p[2] for p in reed)))
    patches += [
        ("axis", "empty", side([((0, 0), (0, 2)), ((0, 2), (0, 3)), ((0, 4), (0, 5))])),
        ("front", "patch", planes(1)),
        ("back", "patch", planes(0)),
    ]
    boundary = "\n".join(
        f"    {name}\n    {{\n        type {kind};\n        faces\n        (\n{faces}\n"
        "        );\n    }"
        for name, kind, faces in patches
    )
    return {"vertices": "\n".join(verts), "blocks": "\n".join(blocks), "boundary": boundary}
