r"""Plan (x, y) quad mesh of the 3D half model, pure numpy.

Geometry (SI, metres; x along the reed from its clamp edge, y across, z normal to the
valve plate; half model y >= 0 with a symmetry plane at y = 0)::

  plan (x, y >= 0); * = neck junction (theta_n), blocks outside the head circle R_h:

  y_max +--------+-----------+---------+--------+
        |  L2     \    L1    |   R1     \  Rc   |
        |          \   .-----+-----.    \      |
        |           \ /   head       \   +-----+ Kx
      h +------------*   O-grid:      \  R0   |
        |  N (under  |   rings r_b,    |       |
        |  the neck) |   r_s, R_h      |       |
      0 +------------+--------+--------+-------+
      x_min      x_b - R_h   x_b   x_b + R_h   x_max

Mesh: a conforming 2D quad mesh of the plan half-plane (an O-grid about the bore axis:
square-ish core, rings bounded by the exact circles r_b, r_s, R_h, sector corners at
0, 45, 90, theta_n, 180 deg where theta_n = 180 - asin(h / R_h) is where the neck edge
y = h meets the head circle; six blocks from the head circle to the box: R0, the corner
block Rc, R1, L1, L2 and the neck block N, see the sketch).  Every quad belongs to one
plan region (:data:`BORE`, :data:`LAND`, :data:`OVER`, :data:`NECK`, :data:`OUT`), which
:mod:`rom.cfd.flapper3d.extrude` extrudes through its layer groups.  The rings are
uniform, or with ``MeshCounts.corner`` graded to the corner cells of
:mod:`rom.cfd.flapper3d.corner` at r_b and r_s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rom.cfd.flapper3d.geometry import Flapper3DGeometry
from rom.cfd.flapper3d.grading import graded, hermite_nodes, ring_grid
from rom.cfd.settings import MIN_RESOLUTION, scaled_count

if TYPE_CHECKING:
    from rom.cfd.flapper3d.corner import CornerGrading

__all__ = [
    "BORE",
    "CORE_FRACTION",
    "LAND",
    "REFINED_CORE_FRACTION",
    "NECK",
    "OUT",
    "OVER",
    "MeshCounts",
    "PlanMesh",
    "mesh_counts",
    "plan_mesh",
    "predicted_plan",
    "region_quads",
]

CORE_FRACTION: float = 0.45
"""Half side of the O-grid's square core, as a fraction of the bore radius."""
REFINED_CORE_FRACTION: float = 0.25
"""The same with corner refinement (``MeshCounts.corner``).  Then every bore-ring line has
the many cells of the longest (0, 90, 180 deg, r_b (1 - f)); the lines to the core's
corners (45 deg, r_b (1 - f sqrt 2)) are the shortest, and with f = 0.45 their innermost
cells were a third of the core cells beside them: face skewness 1.5-2.35 at 0.02-0.7 mm
(uniform mesh 0.72).  With f = 0.25 it is at most 0.83."""

BORE, LAND, OVER, NECK, OUT = range(5)
"""Plan regions of the quads: bore and seat land (under the head), head overhang
r_s..R_h, under the neck, outside the reed outline."""


@dataclass(frozen=True)
class MeshCounts:
    """Cell counts of the mesh blocks (all scaled by ``resolution``).

    Attributes
    ----------
    n_sector : tuple of int
        Angular cells in the sectors 0-45, 45-90, 90-theta_n, theta_n-180 deg (the first
        and last are equal: O-grid core constraint).
    n_core_ring, n_land, n_over : int
        Radial cells core -> r_b, r_b -> r_s (seat land), r_s -> R_h (overhang).
    n_out : int
        Cells from the head circle to the box faces.
    n_neck : int
        Cells along the neck edge (x_min .. head).
    n_layers : dict of str to int
        Cells across the layer groups ``bore``, ``recess``, ``gap``, ``reed``, ``top``.
    corner : CornerGrading or None
        Corner refinement of the rings and recess layers
        (:func:`rom.cfd.flapper3d.corner.refined_counts`); None = uniform rings.
    """

    n_sector: tuple[int, int, int, int]
    n_core_ring: int
    n_land: int
    n_over: int
    n_out: int
    n_neck: int
    n_layers: dict[str, int]
    corner: CornerGrading | None = None

    @property
    def n_gap(self) -> int:
        """Cells across the seat-reed gap (at every lift)."""
        return self.n_layers["gap"]


def mesh_counts(resolution: float = 1, gap_cells: int = 8) -> MeshCounts:
    """Block cell counts at a resolution (pure function).

    Parameters
    ----------
    resolution : float
        In [0.25, 4]; every count is multiplied by it (rounded half up at a fractional
        factor, :func:`rom.cfd.settings.scaled_count`; exact at an integer one).
    gap_cells : int
        Cells across the gap at resolution 1, 4..40 (``n_gap = gap_cells * resolution``).

    Returns
    -------
    MeshCounts
        The counts.

    Raises
    ------
    ValueError
        If an argument is out of range.
    """
    if (isinstance(resolution, bool) or not isinstance(resolution, int | float)
            or not MIN_RESOLUTION <= resolution <= 4):
        raise ValueError(f"resolution must be a number in [{MIN_RESOLUTION:g}, 4], got "
                         f"{resolution!r}")
    if isinstance(gap_cells, bool) or not isinstance(gap_cells, int) or not 4 <= gap_cells <= 40:
        raise ValueError(f"gap_cells must be an int in 4..40, got {gap_cells!r}")

    def n(n1: int) -> int:
        return scaled_count(n1, resolution)

    return MeshCounts(
        n_sector=(n(7), n(7), n(9), n(7)),
        n_core_ring=n(6),
        n_land=n(8),
        n_over=n(4),
        n_out=n(10),
        n_neck=n(10),
        n_layers={"bore": n(8), "recess": n(6), "gap": n(gap_cells), "reed": n(3),
                  "top": n(12)},
    )


def region_quads(c: MeshCounts) -> dict[int, int]:
    """Plan quads per region."""
    n1, n2, n3, _ = c.n_sector
    n_ang = sum(c.n_sector)
    return {
        BORE: n1 * n2 + n1 * n3 + n_ang * c.n_core_ring,
        LAND: n_ang * c.n_land,
        OVER: n_ang * c.n_over,
        NECK: n1 * c.n_neck,
        OUT: (n1 + n2 + n3 + c.n_neck + c.n_out) * c.n_out,
    }


def predicted_plan(counts: MeshCounts) -> tuple[int, int]:
    """(quads, points) of the plan mesh: Euler V = F + 1 + E_boundary / 2 (a disk)."""
    n1, n2, n3, _ = counts.n_sector
    f = sum(region_quads(counts).values())
    n_rad = counts.n_core_ring + counts.n_land + counts.n_over
    # y = 0: core (n2 + n3), two rays of the rings, R0 and N bottoms
    e_sym = n2 + n3 + 2 * n_rad + counts.n_out + counts.n_neck
    # x_max (n1 + n_out), top (n_out + n2 + n3 + n_neck), x_min (n_out + n1)
    e_box = n1 + n2 + n3 + counts.n_neck + 3 * counts.n_out + n1
    return f, f + 1 + (e_sym + e_box) // 2


def _line(a: np.ndarray, b: np.ndarray, frac: np.ndarray) -> np.ndarray:
    """Points a + f (b - a) (exact at the ends; constant coordinates stay exact)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    out = a[None, :] + frac[:, None] * (b - a)[None, :]
    out[0], out[-1] = a, b
    return out


def _tfi(bottom: np.ndarray, top: np.ndarray, left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Transfinite (Coons) interpolation of a block from its 4 node curves.

    ``bottom``/``top`` run from the left to the right side (nu + 1 nodes), ``left``/``right``
    from the bottom to the top (nv + 1 nodes).  Returns (nu + 1, nv + 1, 2); the boundary
    nodes are the given ones exactly.
    """
    def frac(c: np.ndarray) -> np.ndarray:
        s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))))
        return s / s[-1]

    for p, q in ((bottom[0], left[0]), (bottom[-1], right[0]), (top[0], left[-1]),
                 (top[-1], right[-1])):
        if np.linalg.norm(p - q) > 1e-12:
            raise AssertionError("TFI block corners do not match")
    ub, ut = frac(bottom)[:, None], frac(top)[:, None]
    vl, vr = frac(left)[None, :], frac(right)[None, :]
    u = (ub + vl * (ut - ub)) / (1.0 - (ut - ub) * (vr - vl))
    v = vl + u * (vr - vl)
    u, v = u[..., None], v[..., None]
    p00, p10, p01, p11 = bottom[0], bottom[-1], top[0], top[-1]
    x = (
        (1.0 - v) * bottom[:, None, :] + v * top[:, None, :]
        + (1.0 - u) * left[None, :, :] + u * right[None, :, :]
        - ((1.0 - u) * (1.0 - v) * p00 + u * (1.0 - v) * p10 + (1.0 - u) * v * p01
           + u * v * p11)
    )
    x[:, 0], x[:, -1], x[0, :], x[-1, :] = bottom, top, left, right
    return x


@dataclass(frozen=True)
class PlanMesh:
    """Conforming quad mesh of the plan half-plane (:func:`plan_mesh`).

    Attributes
    ----------
    points : np.ndarray
        (n_points, 2) plan coordinates [m].
    quads : np.ndarray
        (n_quads, 4) point labels, counter-clockwise seen from +z.
    region : np.ndarray
        (n_quads,) plan region of every quad (:data:`BORE` .. :data:`OUT`).
    """

    points: np.ndarray
    quads: np.ndarray
    region: np.ndarray


def plan_mesh(g: Flapper3DGeometry, c: MeshCounts) -> PlanMesh:
    """Conforming quad mesh of the plan half-plane (see the module docstring)."""
    xb = g.bore_axis_s_m
    r_b, r_s, r_h, h = g.bore_radius_m, g.seat_radius_m, g.head_radius_m, g.neck_half_width_m
    x_min, x_max, y_max = g.x_min_m, g.x_max_m, g.half_width_m
    theta = np.radians([0.0, 45.0, 90.0, g.neck_junction_deg, 180.0])
    n1, n2, n3, n4 = c.n_sector

    def circ(r: float, th: np.ndarray) -> np.ndarray:
        p = np.stack([xb + r * np.cos(th), r * np.sin(th)], axis=-1)
        p[np.abs(p[:, 1]) < 1e-15 * r, 1] = 0.0
        return p

    def arc(r: float, k: int, n: int) -> np.ndarray:
        """Nodes on circle r over sector k, uniform in angle."""
        p = circ(r, np.linspace(theta[k], theta[k + 1], n + 1))
        if r == r_h and k in (2, 3):  # the neck junction exactly on y = h
            p[-1 if k == 2 else 0] = (g.neck_junction_x_m, h)
        return p

    blocks: list[tuple[np.ndarray, int]] = []  # (grid (ni+1, nj+1, 2), region)
    # O-grid core: a square [-a, a] x [0, a] about the bore axis whose upper-left corner
    # is moved down the side x = -a onto the neck-junction ray; the core edges are split
    # where the sector node rays cross them, so the bore-ring lines are radial
    a_core = (CORE_FRACTION if c.corner is None else REFINED_CORE_FRACTION) * r_b
    centre = np.array([xb, 0.0])
    cc = np.array([
        [a_core, 0.0], [a_core, a_core], [0.0, a_core],
        [-a_core, a_core * math.tan(math.pi - theta[3])], [-a_core, 0.0],
    ]) + centre
    dx_land = (r_s - r_b) / c.n_land

    def chord(k: int, n: int) -> np.ndarray:
        th = np.linspace(theta[k], theta[k + 1], n + 1)
        u = np.stack([np.cos(th), np.sin(th)], axis=-1)
        p, q = cc[k] - centre, cc[k + 1] - centre
        d = q - p
        t_ray = (d[0] * p[1] - d[1] * p[0]) / (d[0] * u[:, 1] - d[1] * u[:, 0])
        out = centre + t_ray[:, None] * u
        out[0], out[-1] = cc[k], cc[k + 1]
        out[np.abs(out[:, 1]) < 1e-15 * r_b, 1] = 0.0
        return out

    chords = [chord(k, n) for k, n in enumerate(c.n_sector)]
    core_a = _tfi(
        bottom=_line(centre, cc[0], np.linspace(0.0, 1.0, n2 + 1)),
        top=chords[1][::-1],
        left=_line(centre, cc[2], np.linspace(0.0, 1.0, n1 + 1)),
        right=chords[0],
    )
    core_b = _tfi(
        bottom=_line(cc[4], centre, np.linspace(0.0, 1.0, n3 + 1)),
        top=chords[2][::-1],
        left=chords[3][::-1],
        right=_line(centre, cc[2], np.linspace(0.0, 1.0, n1 + 1)),
    )
    blocks += [(core_a, BORE), (core_b, BORE)]
    # rings
    f_core = 1.0 - graded(c.n_core_ring, dx_land / (r_b - a_core * math.sqrt(2.0)))[::-1]
    for k, n in enumerate(c.n_sector):
        inner, outer = chords[k], arc(r_b, k, n)
        if c.corner is not None:  # each radial line graded to its own corner cells
            th = np.linspace(theta[k], theta[k + 1], n + 1)
            cb, cs = c.corner.cell_m(r_b, th), c.corner.cell_m(r_s, th)
            blocks += [(ring_grid(inner, outer, None, cb, c.n_core_ring), BORE),
                       (ring_grid(outer, arc(r_s, k, n), cb, cs, c.n_land), LAND),
                       (ring_grid(arc(r_s, k, n), arc(r_h, k, n), cs, None, c.n_over), OVER)]
            continue
        ring = inner[:, None, :] + f_core[None, :, None] * (outer - inner)[:, None, :]
        ring[:, -1] = outer
        blocks.append((ring, BORE))
        for r0, r1, nr, reg in ((r_b, r_s, c.n_land, LAND), (r_s, r_h, c.n_over, OVER)):
            radii = np.linspace(r0, r1, nr + 1)
            grid = np.stack([arc(r, k, n) for r in radii], axis=1)
            blocks.append((grid, reg))
    # outer blocks: head circle -> box
    p0, p45, p90 = circ(r_h, theta[:3])
    p146 = np.array([g.neck_junction_x_m, h])
    p180 = np.array([xb - r_h, 0.0])
    e0, k_c = np.array([x_max, 0.0]), np.array([x_max, y_max])
    # corner block (P45, Kx, K, Kt): the box corner K is a corner of one block only
    kx = np.array([x_max, 0.5 * y_max])
    kt = np.array([xb + 0.5 * (x_max - xb), y_max])
    t90 = np.array([xb, y_max])
    t146 = np.array([g.neck_junction_x_m - 0.45 * (g.neck_junction_x_m - x_min), y_max])
    a_c, d_c, b0 = np.array([x_min, h]), np.array([x_min, y_max]), np.array([x_min, 0.0])
    # the outer blocks start at the unrefined overhang cell, refined or not
    n_over0 = c.n_over if c.corner is None else mesh_counts(c.corner.resolution).n_over
    dx_over = (r_h - r_s) / n_over0

    def ray(
        a: np.ndarray, b: np.ndarray, n: int, ta: float | None = None, tb: float | None = None
    ) -> np.ndarray:
        """Graded nodes a -> b (fine at a): straight, or a Hermite curve leaving a at angle
        ``ta`` and arriving at b at angle ``tb`` [rad]."""
        length = float(np.linalg.norm(b - a))
        if ta is None or tb is None:
            return _line(a, b, graded(n, 1.2 * dx_over / length))
        return hermite_nodes(a, b, ta, tb, n, 1.2 * dx_over)

    uni = np.linspace
    r_p0 = ray(p0, e0, c.n_out)
    r_p45x = ray(p45, kx, c.n_out, math.radians(15.0), 0.0)
    r_p45t = ray(p45, kt, c.n_out, math.radians(75.0), math.pi / 2.0)
    r_p90 = ray(p90, t90, c.n_out)
    # leaves the neck junction on the bisector of the head arc and the neck edge
    r_p146 = ray(p146, t146, c.n_out, 0.5 * (theta[3] - math.pi / 2.0 + math.pi), math.pi / 2.0)
    r_a = ray(a_c, d_c, c.n_out)
    neck_edge = ray(p146, a_c, c.n_neck)
    neck_axis = ray(p180, b0, c.n_neck)
    f_neck = np.linalg.norm(neck_edge - p146, axis=1) / np.linalg.norm(a_c - p146)
    blocks += [
        (_tfi(r_p0, r_p45x, arc(r_h, 0, n1), _line(e0, kx, uni(0.0, 1.0, n1 + 1))), OUT),
        (_tfi(r_p45x, ray(kt, k_c, c.n_out), r_p45t, ray(kx, k_c, c.n_out)), OUT),
        (_tfi(r_p45t, r_p90, arc(r_h, 1, n2), _line(kt, t90, uni(0.0, 1.0, n2 + 1))), OUT),
        (_tfi(r_p90, r_p146, arc(r_h, 2, n3), _line(t90, t146, uni(0.0, 1.0, n3 + 1))), OUT),
        (_tfi(r_p146, r_a, neck_edge, _line(t146, d_c, f_neck)), OUT),
        (_tfi(neck_axis, neck_edge, arc(r_h, 3, n4)[::-1], _line(b0, a_c, uni(0.0, 1.0, n4 + 1))),
         NECK),
    ]
    # merge the block nodes (shared nodes are computed identically, up to round-off)
    pts = np.concatenate([b.reshape(-1, 2) for b, _ in blocks])
    key = np.round(pts / 1e-11).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    points = pts[first]
    quads, region = [], []
    offset = 0
    for grid, reg in blocks:
        ni, nj = grid.shape[0] - 1, grid.shape[1] - 1
        ids = inverse[offset:offset + grid.shape[0] * grid.shape[1]].reshape(grid.shape[:2])
        offset += grid.shape[0] * grid.shape[1]
        q = np.stack([ids[:-1, :-1], ids[1:, :-1], ids[1:, 1:], ids[:-1, 1:]], axis=-1)
        quads.append(q.reshape(ni * nj, 4))
        region.append(np.full(ni * nj, reg))
    quads_a = np.concatenate(quads)
    region_a = np.concatenate(region)
    area = _quad_areas(points, quads_a)
    quads_a[area < 0.0] = quads_a[area < 0.0][:, ::-1]
    if np.any(np.abs(area) <= 0.0):
        raise AssertionError("degenerate plan quad")
    return PlanMesh(points, quads_a, region_a)


def _quad_areas(points: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """Signed (shoelace) areas of plan quads."""
    x, y = points[quads, 0], points[quads, 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)
