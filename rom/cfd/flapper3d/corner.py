"""Corner refinement of the flapper3d mesh (``corner_cell_ratio``).

The counterpart of the axisymmetric case's refinement
(:func:`rom.cfd.axisymmetric_mesh.mesh_layout`): the flow separates at the gap's entry
corner (bore edge, r = r_b) and exit corner (seat land's outer edge, r = r_s), and the
table's alpha and c_pv depend on how finely those corners are resolved.  As there, the
cells on both sides of each corner are ``corner_cell_ratio`` times the gap in size, at
most the uniform land cell, growing by at most
:data:`rom.cfd.axisymmetric_mesh.CORNER_GROWTH` per cell at resolution 1
(``CORNER_GROWTH ** (1 / resolution)`` and half the size at resolution 2, since counts
found at resolution 1 are multiplied by the resolution):

* radially in the plan rings: the bore ring's cell next to r_b, the land's cells next to
  r_b and r_s, the overhang ring's cell next to r_s;
* axially in the recess layers (downwards from z0, which is 0 over the bore and at the
  land's edge): the top cell is half the corner cell of the local gap-layer height
  z0 .. zw (the axisymmetric mesh's recess rows start at half its corner cell; its bore
  rows at the whole, so the bore is finer here), at most the unrefined top cell
  :data:`rom.cfd.flapper3d.grading.RECESS_TOP_CELL_M`, which the fans reach away from
  the seat (:mod:`rom.cfd.flapper3d.extrude`).

The gap is the axisymmetric case's lift; here the reed is bent and the gap at a corner
is the local one, ``w(x_b + r cos theta)`` at r = r_b or r_s and angle theta about the
bore axis (the seat land's top is z = 0): from about 0.45 x the bore-axis lift upstream
(towards the clamp) to 1.6 x downstream.  Each radial line of the rings is graded for
its own two corners (:func:`rom.cfd.flapper3d.grading.ring_grid`), so every corner cell
is ``corner_cell_ratio`` x its own gap, as on the disk.  Cell counts are one per ring
and one for the recess layers (the mesh is an extrusion): they follow from the smallest
corner cells; without any corner cell below the uniform land cell the mesh is the
unrefined one, exactly.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from rom.cfd.axisymmetric_mesh import CORNER_GROWTH
from rom.cfd.flapper3d.geometry import Flapper3DGeometry, reed_lower_z
from rom.cfd.flapper3d.grading import RECESS_TOP_CELL_M, tent_count
from rom.cfd.flapper3d.plan_mesh import REFINED_CORE_FRACTION, MeshCounts, mesh_counts
from rom.cfd.settings import scaled_count

__all__ = ["CORNER_RATIO_RANGE", "CornerGrading", "check_corner_ratio", "corner_grading",
           "refined_counts"]

CORNER_RATIO_RANGE: tuple[float, float] = (0.05, 4.0)
"""Allowed ``corner_cell_ratio`` (as the axisymmetric case's)."""

_THETA = np.linspace(0.0, math.pi, 361)
"""Angles about the bore axis [rad] at which the counts are sized (0.5 deg apart, so the
extremes at 0 and 180 deg, where a monotone bending shape has them, are included)."""


def check_corner_ratio(value: object) -> float | None:
    """``value`` as a corner ratio, or None; ValueError naming ``corner_cell_ratio``."""
    if value is None:
        return None
    lo, hi = CORNER_RATIO_RANGE
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not math.isfinite(value) or not lo <= value <= hi):
        raise ValueError(f"corner_cell_ratio must be None or in [{lo:g}, {hi:g}], got {value!r}")
    return float(value)


@dataclass(frozen=True)
class CornerGrading:
    """Corner cell sizes of one mesh (see the module docstring); :func:`corner_grading`.

    Attributes
    ----------
    ratio : float
        ``corner_cell_ratio``: corner cell / local gap.
    resolution : float
        Mesh resolution (cell sizes below are at this resolution).
    geometry : Flapper3DGeometry
        Geometry.
    shape_s_m, shape_w_m : tuple of float
        Reed bending shape samples (:func:`rom.cfd.flapper3d.geometry.reed_lower_z`).
    land_cell_m : float
        The cap: the uniform land cell at resolution 1, (r_s - r_b) / n_land [m].
    recess_top_cell_m : float
        Smallest top cell of the recess layers at this resolution [m]: half the smallest
        corner cell (or the unrefined top cell); the counts are sized for it.
    """

    ratio: float
    resolution: float
    geometry: Flapper3DGeometry
    shape_s_m: tuple[float, ...]
    shape_w_m: tuple[float, ...]
    land_cell_m: float
    recess_top_cell_m: float

    def gap_m(self, r_m: float, theta_rad: np.ndarray) -> np.ndarray:
        """Seat-reed gap w(x_b + r cos theta) on the circle of radius ``r_m`` [m]."""
        x = self.geometry.bore_axis_s_m + r_m * np.cos(np.asarray(theta_rad, float))
        return reed_lower_z(x, self.geometry, np.asarray(self.shape_s_m),
                            np.asarray(self.shape_w_m))

    def cell1_m(self, r_m: float, theta_rad: np.ndarray) -> np.ndarray:
        """Corner cell at resolution 1: ``min(land cell, ratio x gap)`` [m]."""
        return np.minimum(self.land_cell_m, self.ratio * self.gap_m(r_m, theta_rad))

    def cell_m(self, r_m: float, theta_rad: np.ndarray) -> np.ndarray:
        """Corner cell at this resolution [m] (:meth:`cell1_m` / resolution)."""
        return self.cell1_m(r_m, theta_rad) / self.resolution

    def extremes_m(self) -> tuple[float, float]:
        """Smallest and largest corner cell at r_b and r_s, this resolution [m]."""
        g = self.geometry
        cells = np.concatenate([self.cell_m(g.bore_radius_m, _THETA),
                                self.cell_m(g.seat_radius_m, _THETA)])
        return float(cells.min()), float(cells.max())

    @property
    def active(self) -> bool:
        """Whether any corner cell is below the uniform land cell."""
        g = self.geometry
        return bool(min(self.cell1_m(g.bore_radius_m, _THETA).min(),
                        self.cell1_m(g.seat_radius_m, _THETA).min()) < self.land_cell_m)


def corner_grading(geometry: Flapper3DGeometry, shape_s_m: np.ndarray, shape_w_m: np.ndarray,
                   ratio: float, resolution: float) -> CornerGrading:
    """The corner refinement of a mesh of this geometry, shape and resolution.

    Parameters
    ----------
    geometry : Flapper3DGeometry
        Geometry.
    shape_s_m, shape_w_m : array_like
        Reed bending shape samples.
    ratio : float
        ``corner_cell_ratio``, in :data:`CORNER_RATIO_RANGE`.
    resolution : float
        Mesh resolution (fractional for a mesh study's coarser meshes).

    Returns
    -------
    CornerGrading
        The sizes (:attr:`CornerGrading.active` False: nothing to refine).
    """
    ratio_f = check_corner_ratio(ratio)
    if ratio_f is None:
        raise ValueError("corner_cell_ratio must be a number here, got None")
    g = geometry
    base = mesh_counts(1)
    land1 = (g.seat_radius_m - g.bore_radius_m) / base.n_land
    cg = CornerGrading(ratio_f, resolution, g, tuple(float(v) for v in np.ravel(shape_s_m)),
                       tuple(float(v) for v in np.ravel(shape_w_m)), land1, 0.0)
    top1 = min(RECESS_TOP_CELL_M, 0.5 * float(cg.cell1_m(g.bore_radius_m, _THETA).min()),
               0.5 * float(cg.cell1_m(g.seat_radius_m, _THETA).min()))
    return dataclasses.replace(cg, recess_top_cell_m=top1 / resolution)


def refined_counts(resolution: float, gap_cells: int, grading: CornerGrading | None
                   ) -> MeshCounts:
    """Block counts with the corner refinement (``grading``), or the unrefined ones.

    The ring and recess counts are the fewest at resolution 1 with growth <=
    :data:`~rom.cfd.axisymmetric_mesh.CORNER_GROWTH` from the corner cells at every angle
    (and at least the unrefined counts), times ``resolution``.

    Parameters
    ----------
    resolution, gap_cells : int
        As :func:`rom.cfd.flapper3d.plan_mesh.mesh_counts`.
    grading : CornerGrading or None
        The refinement; None or inactive = :func:`~rom.cfd.flapper3d.plan_mesh.mesh_counts`.

    Returns
    -------
    MeshCounts
        The counts, carrying ``grading`` when it refines.
    """
    counts = mesh_counts(resolution, gap_cells)
    if grading is None or not grading.active:
        return counts
    if grading.resolution != resolution:
        raise ValueError(f"grading is for resolution {grading.resolution}, counts for "
                         f"{resolution}")
    g, base, gr = grading.geometry, mesh_counts(1, gap_cells), CORNER_GROWTH
    r_b, r_s, r_h = g.bore_radius_m, g.seat_radius_m, g.head_radius_m
    cb = grading.cell1_m(r_b, _THETA)
    cs = grading.cell1_m(r_s, _THETA)
    # the longest bore-ring line: from the core square's side (REFINED_CORE_FRACTION r_b
    # from the axis)
    n_core = max([base.n_core_ring] + [tent_count(
        a, math.inf, r_b * (1.0 - REFINED_CORE_FRACTION), gr) for a in cb])
    n_land = max([base.n_land] + [tent_count(a, b, r_s - r_b, gr)
                                  for a, b in zip(cb, cs, strict=True)])
    n_over = max([base.n_over] + [tent_count(a, math.inf, r_h - r_s, gr) for a in cs])
    top1 = grading.recess_top_cell_m * resolution
    n_rec = max(base.n_layers["recess"], tent_count(top1, math.inf, g.recess_depth_m, gr))
    layers = dict(counts.n_layers, recess=scaled_count(n_rec, resolution))
    return dataclasses.replace(counts, n_core_ring=scaled_count(n_core, resolution),
                               n_land=scaled_count(n_land, resolution),
                               n_over=scaled_count(n_over, resolution),
                               n_layers=layers, corner=grading)
