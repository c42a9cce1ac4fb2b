r"""Hexahedral mesh of the 3D half-model flapper-valve case (``flapper3d``), pure numpy.

The mesh is written directly as an OpenFOAM ``constant/polyMesh`` (points, faces, owner,
neighbour, boundary; upper-triangular face order), so no OpenFOAM command is needed after
:func:`write_mesh` (``MeshInfo.commands`` is empty).  :func:`check_mesh` is the only
function that calls OpenFOAM (``checkMesh``).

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

  side view on y = 0:

  z_top +-------------------------------------------+ outlet
        |   top layers                              |
        |      =========== reed w .. w + t ======   |   reed layer (fluid outside)
        |   gap layers z0 .. w (n_gap)   : fan      |
      0 +- - - - - - - +#land#+   +#land#+ - - - - -+
        | recess       |      |   |      |  recess  |
 -recess+--------------+      |   |      +----------+
                              |bore|
                              +----+ -bore_length: inlet

* bore r < r_b (inlet at z = -bore_length), seat land r_b < r < r_s with its top at
  z = 0, recessed plate z = -recess_depth outside r_s (the land's side wall r = r_s is
  part of ``plate``); r measured from the bore axis (x_b, 0), x_b = bore_axis_s_m;
* reed outline = neck strip |y| <= neck_width / 2 from the clamp to the head, union the
  head disk r <= R_h; the reed is the slab w(x) <= z <= w(x) + t over the outline, w the
  bending shape given as samples (s, w) (:func:`reed_lower_z`); the neck leaves the
  domain through the x_min plane (its cross-section is solid, not a patch);
* box plenum x_min..x_max, 0..y_max, up to z_top; the retainer is not modelled.

Mesh: a conforming 2D quad mesh of the plan half-plane (an O-grid about the bore axis:
square-ish core, rings bounded by the exact circles r_b, r_s, R_h, sector corners at
0, 45, 90, theta_n, 180 deg where theta_n = 180 - asin(h / R_h) is where the neck edge
y = h meets the head circle; six blocks from the head circle to the box: R0, the corner
block Rc, R1, L1, L2 and the neck block N, see the sketch)
is extruded through the layer groups ``bore`` (-L .. -recess, only r < r_b), ``recess``
(-recess .. z0, not over the land), ``gap`` (z0 .. zw, n_gap cells everywhere),
``reed`` (zw .. zt, only outside the reed outline) and ``top`` (zt .. z_top).  The group
interfaces are functions of the plan point only, so the mesh is conforming:

* z0 = 0 for r <= r_s (seat land, bore); outside the land it fans down smoothly (C1
  smoothstep of r - r_s over ``_FAN_SEAT_LENGTH_FACTOR * R_h``) to ``-_FAN_SEAT_DEPTH *
  recess``, so under the reed overhang and the neck (one open channel from the recess
  floor to the reed) and in the plenum the thin gap rows spread out;
* zw = w(x) and zt = w(x) + t exactly on and inside the reed outline; outside they rise
  smoothly with the distance from the outline (+ t/2 and + t far away), so the thin
  rows of the reed rim do not run flat through the plenum.

Cells are hexahedra (quad x layer); curved edges are faceted by the plan mesh nodes, which
lie exactly on the circles and lines (no staircase).
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

__all__ = [
    "PATCHES",
    "CheckMeshResult",
    "Flapper3DGeometry",
    "PolyMesh",
    "build_mesh",
    "MeshCounts",
    "MeshInfo",
    "check_mesh",
    "mesh_counts",
    "predicted_n_cells",
    "reed_lower_z",
    "reed_outline_contains",
    "write_mesh",
    "write_minimal_system",
]

OPENFOAM_PROJECT_DIR: str = "/usr/share/openfoam"
"""``WM_PROJECT_DIR`` of the Debian OpenFOAM v1912 package."""

PATCHES: tuple[tuple[str, str], ...] = (
    ("inlet", "patch"),
    ("outlet", "patch"),
    ("boreWall", "wall"),
    ("seat", "wall"),
    ("plate", "wall"),
    ("reedLower", "wall"),
    ("reedRim", "wall"),
    ("reedUpper", "wall"),
    ("symmetry", "symmetryPlane"),
)
"""Boundary patches (name, OpenFOAM type) in the order they are written."""

# z fans (see the module docstring)
_FAN_SEAT_DEPTH: float = 0.5
"""Far-field depth of the recess/gap interface z0, as a fraction of recess_depth_m."""
_FAN_SEAT_LENGTH_FACTOR: float = 0.55
"""Length of the z0 fan beyond the land edge, as a fraction of the head radius."""
_FAN_RIM_LENGTH_FACTOR: float = 0.66
"""Length of the zw / zt fans beyond the reed outline, as a fraction of the head radius."""
_FAN_RIM_GAP: float = 0.5
"""Far-field rise of zw above w(x), as a fraction of the reed thickness."""
_FAN_RIM_TOP: float = 1.0
"""Far-field rise of zt above w(x) + t, as a fraction of the reed thickness."""

# plan regions of the quads
_BORE, _LAND, _OVER, _NECK, _OUT = range(5)
# layer groups
_G_BORE, _G_REC, _G_GAP, _G_REED, _G_TOP = range(5)
# active[region, group]: the cell (quad of region, layer of group) is fluid
_ACTIVE = np.array(
    [
        # bore  recess gap   reed   top
        [True, True, True, False, True],  # bore (under the head)
        [False, False, True, False, True],  # seat land (under the head)
        [False, True, True, False, True],  # head overhang r_s..R_h
        [False, True, True, False, True],  # under the neck
        [False, True, True, True, True],  # outside the reed outline
    ]
)


def _check_real(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return float(value)


@dataclass(frozen=True, kw_only=True)
class Flapper3DGeometry:
    """Geometry of the 3D half model (SI units, metres).

    Parameters
    ----------
    bore_diameter_m : float
        Bore (inlet port) diameter 2 r_b.
    seat_outer_diameter_m : float
        Outer diameter 2 r_s of the seat land (raised ring, top face at z = 0).
    head_diameter_m : float
        Reed head disk diameter 2 R_h (centred on the bore axis).
    neck_width_m : float
        Reed neck width 2 h (constant from the clamp to the head).
    bore_axis_s_m : float
        Arc length x_b from the clamp edge to the bore axis.
    reed_thickness_m : float
        Reed thickness t.
    bore_length_m : float
        Bore length below the plate face (inlet at z = -bore_length_m).
    recess_depth_m : float
        Depth of the plate recess outside the seat land.
    upstream_extent_m : float
        x_b - x_min, the box extent upstream (towards the clamp) of the bore axis.
    downstream_extent_m : float
        x_max - (x_b + R_h), the box extent beyond the reed tip.
    half_width_m : float
        y_max, the box half width.
    top_height_m : float
        z_top, the box top above the plate face.
    """

    bore_diameter_m: float = 6.0e-3
    seat_outer_diameter_m: float = 8.0e-3
    head_diameter_m: float = 9.0e-3
    neck_width_m: float = 5.0e-3
    bore_axis_s_m: float = 16.593e-3
    reed_thickness_m: float = 0.25e-3
    bore_length_m: float = 6.0e-3
    recess_depth_m: float = 1.0e-3
    upstream_extent_m: float = 8.0e-3
    downstream_extent_m: float = 6.0e-3
    half_width_m: float = 9.0e-3
    top_height_m: float = 7.0e-3

    def __post_init__(self) -> None:
        for f in fields(self):
            _check_real(f.name, getattr(self, f.name))
        if not self.bore_diameter_m < self.seat_outer_diameter_m < self.head_diameter_m:
            raise ValueError(
                "need bore_diameter_m < seat_outer_diameter_m < head_diameter_m, got "
                f"seat_outer_diameter_m={self.seat_outer_diameter_m!r} with bore "
                f"{self.bore_diameter_m!r} and head {self.head_diameter_m!r}"
            )
        lo, hi = 0.35 * self.head_diameter_m, 0.85 * self.head_diameter_m
        if not lo <= self.neck_width_m <= hi:
            raise ValueError(
                f"neck_width_m must be in [{lo!r}, {hi!r}] m (0.35 .. 0.85 head diameter), "
                f"got {self.neck_width_m!r}"
            )
        if self.seat_outer_diameter_m > 0.98 * self.head_diameter_m:
            raise ValueError(
                "seat_outer_diameter_m must be <= 0.98 head_diameter_m "
                f"({0.98 * self.head_diameter_m!r} m), got {self.seat_outer_diameter_m!r}"
            )
        if self.reed_thickness_m > 0.5 * self.head_diameter_m:
            raise ValueError(
                f"reed_thickness_m must be <= half the head diameter, got "
                f"{self.reed_thickness_m!r}"
            )
        if not self.recess_depth_m < self.bore_length_m:
            raise ValueError(
                f"recess_depth_m must be < bore_length_m ({self.bore_length_m!r} m), got "
                f"{self.recess_depth_m!r}"
            )
        r_h = self.head_radius_m
        lo = 1.3 * r_h
        if not lo <= self.upstream_extent_m <= self.bore_axis_s_m:
            raise ValueError(
                f"upstream_extent_m must be in [{lo!r}, bore_axis_s_m={self.bore_axis_s_m!r}]"
                f" m (x_min between the clamp and 0.3 R_h upstream of the head), got "
                f"{self.upstream_extent_m!r}"
            )
        if self.downstream_extent_m < 0.2 * r_h:
            raise ValueError(
                f"downstream_extent_m must be >= 0.2 R_h ({0.2 * r_h!r} m), got "
                f"{self.downstream_extent_m!r}"
            )
        if self.half_width_m < 1.2 * r_h:
            raise ValueError(
                f"half_width_m must be >= 1.2 R_h ({1.2 * r_h!r} m), got {self.half_width_m!r}"
            )
        top_min = 2.0 * self.reed_thickness_m + 1.0e-3
        if self.top_height_m <= top_min:
            raise ValueError(
                f"top_height_m must exceed 2 t + 1 mm ({top_min!r} m), got {self.top_height_m!r}"
            )

    @property
    def bore_radius_m(self) -> float:
        """r_b [m]."""
        return 0.5 * self.bore_diameter_m

    @property
    def seat_radius_m(self) -> float:
        """r_s [m]."""
        return 0.5 * self.seat_outer_diameter_m

    @property
    def head_radius_m(self) -> float:
        """R_h [m]."""
        return 0.5 * self.head_diameter_m

    @property
    def neck_half_width_m(self) -> float:
        """h = neck_width_m / 2 [m]."""
        return 0.5 * self.neck_width_m

    @property
    def x_min_m(self) -> float:
        """Upstream box face x_min [m]."""
        return self.bore_axis_s_m - self.upstream_extent_m

    @property
    def x_max_m(self) -> float:
        """Downstream box face x_max [m]."""
        return self.bore_axis_s_m + self.head_radius_m + self.downstream_extent_m

    @property
    def neck_junction_deg(self) -> float:
        """Angle theta_n [deg from +x about the bore axis] where the neck edge meets the head."""
        return 180.0 - math.degrees(math.asin(self.neck_half_width_m / self.head_radius_m))

    @property
    def neck_junction_x_m(self) -> float:
        """x where the neck edge y = h meets the head circle [m]."""
        r, h = self.head_radius_m, self.neck_half_width_m
        return self.bore_axis_s_m - math.sqrt(r * r - h * h)

    def half_outline_area_m2(self) -> float:
        """Area of the half reed outline (y >= 0) inside the box, exact [m^2].

        Half the head disk plus the neck strip from x_min to the head circle.
        """
        r, h = self.head_radius_m, self.neck_half_width_m
        a = math.sqrt(r * r - h * h)
        strip = h * (self.neck_junction_x_m - self.x_min_m)
        # part of that strip inside the head disk (x_b - R_h .. x_b - a, below the circle)
        overlap = math.pi * r * r / 4.0 - 0.5 * a * h - 0.5 * r * r * math.asin(a / r)
        return 0.5 * math.pi * r * r + strip - overlap


def reed_outline_contains(
    x_m: np.ndarray | float, y_m: np.ndarray | float, geometry: Flapper3DGeometry
) -> np.ndarray:
    """Whether plan points lie on or inside the reed outline (neck strip union head disk).

    Parameters
    ----------
    x_m, y_m : array_like
        Plan coordinates [m] (x from the clamp edge; y across, either sign).
    geometry : Flapper3DGeometry
        Geometry.

    Returns
    -------
    np.ndarray of bool
        True on or inside the outline (the neck runs from the clamp x = 0 to the head).
    """
    x = np.asarray(x_m, dtype=float)
    y = np.abs(np.asarray(y_m, dtype=float))
    g = geometry
    head = np.hypot(x - g.bore_axis_s_m, y) <= g.head_radius_m
    neck = (x >= 0.0) & (x <= g.bore_axis_s_m) & (y <= g.neck_half_width_m)
    return head | neck


def _pchip_slopes(s: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Fritsch-Carlson (PCHIP) node slopes, scipy's end conditions."""
    h = np.diff(s)
    m = np.diff(w) / h
    n = s.size
    if n == 2:
        return np.array([m[0], m[0]])
    d = np.zeros(n)
    w1 = 2.0 * h[1:] + h[:-1]
    w2 = h[1:] + 2.0 * h[:-1]
    same = (np.sign(m[1:]) * np.sign(m[:-1])) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        hm = (w1 + w2) / (w1 / m[:-1] + w2 / m[1:])
    d[1:-1] = np.where(same, hm, 0.0)

    def edge(h0: float, h1: float, m0: float, m1: float) -> float:
        e = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
        if np.sign(e) != np.sign(m0):
            return 0.0
        if np.sign(m0) != np.sign(m1) and abs(e) > abs(3.0 * m0):
            return 3.0 * m0
        return float(e)

    d[0] = edge(h[0], h[1], m[0], m[1])
    d[-1] = edge(h[-1], h[-2], m[-1], m[-2])
    return d


def _check_shape(shape_s_m: np.ndarray, shape_w_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s = np.asarray(shape_s_m, dtype=float).ravel()
    w = np.asarray(shape_w_m, dtype=float).ravel()
    if s.size < 2 or s.size != w.size:
        raise ValueError(
            f"shape_s_m and shape_w_m must have the same length >= 2, got {s.size} and {w.size}"
        )
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(w))):
        raise ValueError("shape_s_m and shape_w_m must be finite")
    if np.any(np.diff(s) <= 0.0):
        raise ValueError("shape_s_m must increase strictly")
    if np.any(w < 0.0):
        raise ValueError(f"shape_w_m must be >= 0, got min {w.min()!r}")
    return s, w


def reed_lower_z(
    x_m: np.ndarray | float,
    geometry: Flapper3DGeometry,
    shape_s_m: np.ndarray,
    shape_w_m: np.ndarray,
) -> np.ndarray:
    """z of the reed underside, w(x) [m]: monotone cubic (PCHIP) through the samples.

    Beyond the sampled range w is extrapolated linearly with the end slopes of the
    interpolant (C1).  The geometry is accepted for a uniform call signature (the shape
    depends on x only).

    Parameters
    ----------
    x_m : array_like
        Stations x = s along the reed [m].
    geometry : Flapper3DGeometry
        Geometry (not used by the interpolation itself).
    shape_s_m, shape_w_m : array_like
        Bending shape samples: strictly increasing s [m] and deflection w >= 0 [m].

    Returns
    -------
    np.ndarray
        w(x) [m], the shape of ``x_m``.
    """
    del geometry
    s, w = _check_shape(shape_s_m, shape_w_m)
    d = _pchip_slopes(s, w)
    x = np.asarray(x_m, dtype=float)
    xf = x.ravel()
    i = np.clip(np.searchsorted(s, xf, side="right") - 1, 0, s.size - 2)
    h = s[i + 1] - s[i]
    t = (xf - s[i]) / h
    h00 = (1.0 + 2.0 * t) * (1.0 - t) ** 2
    h10 = t * (1.0 - t) ** 2
    h01 = t * t * (3.0 - 2.0 * t)
    h11 = t * t * (t - 1.0)
    out = h00 * w[i] + h10 * h * d[i] + h01 * w[i + 1] + h11 * h * d[i + 1]
    out = np.where(xf < s[0], w[0] + d[0] * (xf - s[0]), out)
    out = np.where(xf > s[-1], w[-1] + d[-1] * (xf - s[-1]), out)
    return out.reshape(x.shape)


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
    """

    n_sector: tuple[int, int, int, int]
    n_core_ring: int
    n_land: int
    n_over: int
    n_out: int
    n_neck: int
    n_layers: dict[str, int]

    @property
    def n_gap(self) -> int:
        """Cells across the seat-reed gap (at every lift)."""
        return self.n_layers["gap"]


def mesh_counts(resolution: int = 1, gap_cells: int = 8) -> MeshCounts:
    """Block cell counts at a resolution (pure function).

    Parameters
    ----------
    resolution : int
        1..4; every count is multiplied by it.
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
    if isinstance(resolution, bool) or not isinstance(resolution, int) or not 1 <= resolution <= 4:
        raise ValueError(f"resolution must be an int in 1..4, got {resolution!r}")
    if isinstance(gap_cells, bool) or not isinstance(gap_cells, int) or not 4 <= gap_cells <= 40:
        raise ValueError(f"gap_cells must be an int in 4..40, got {gap_cells!r}")
    r = resolution
    return MeshCounts(
        n_sector=(7 * r, 7 * r, 9 * r, 7 * r),
        n_core_ring=6 * r,
        n_land=8 * r,
        n_over=4 * r,
        n_out=10 * r,
        n_neck=10 * r,
        n_layers={"bore": 8 * r, "recess": 6 * r, "gap": gap_cells * r, "reed": 3 * r,
                  "top": 12 * r},
    )


def _region_quads(c: MeshCounts) -> dict[int, int]:
    """Plan quads per region."""
    n1, n2, n3, _ = c.n_sector
    n_ang = sum(c.n_sector)
    return {
        _BORE: n1 * n2 + n1 * n3 + n_ang * c.n_core_ring,
        _LAND: n_ang * c.n_land,
        _OVER: n_ang * c.n_over,
        _NECK: n1 * c.n_neck,
        _OUT: (n1 + n2 + n3 + c.n_neck + c.n_out) * c.n_out,
    }


def predicted_n_cells(counts: MeshCounts) -> int:
    """Number of cells of the mesh with these counts (analytic)."""
    layers = np.array([counts.n_layers[k] for k in ("bore", "recess", "gap", "reed", "top")])
    return int(sum(n * int(layers[_ACTIVE[reg]].sum()) for reg, n in _region_quads(counts).items()))


def _predicted_plan(counts: MeshCounts) -> tuple[int, int]:
    """(quads, points) of the plan mesh: Euler V = F + 1 + E_boundary / 2 (a disk)."""
    n1, n2, n3, _ = counts.n_sector
    f = sum(_region_quads(counts).values())
    n_rad = counts.n_core_ring + counts.n_land + counts.n_over
    # y = 0: core (n2 + n3), two rays of the rings, R0 and N bottoms
    e_sym = n2 + n3 + 2 * n_rad + counts.n_out + counts.n_neck
    # x_max (n1 + n_out), top (n_out + n2 + n3 + n_neck), x_min (n_out + n1)
    e_box = n1 + n2 + n3 + counts.n_neck + 3 * counts.n_out + n1
    return f, f + 1 + (e_sym + e_box) // 2


# ---------------------------------------------------------------------------- plan mesh


def _graded(n: int, first: float) -> np.ndarray:
    """Node fractions 0..1 of ``n`` geometric cells whose first cell is ``first`` (fraction)."""
    if n * first >= 1.0 or n == 1:
        return np.linspace(0.0, 1.0, n + 1)
    lo, hi = 1.0, 2.0
    while first * (hi**n - 1.0) / (hi - 1.0) < 1.0:
        hi *= 2.0
    for _ in range(200):
        q = 0.5 * (lo + hi)
        if first * (q**n - 1.0) / (q - 1.0) < 1.0:
            lo = q
        else:
            hi = q
    q = 0.5 * (lo + hi)
    sizes = first * q ** np.arange(n)
    f = np.concatenate(([0.0], np.cumsum(sizes)))
    f /= f[-1]
    f[-1] = 1.0
    return f


def _line(a: np.ndarray, b: np.ndarray, frac: np.ndarray) -> np.ndarray:
    """Points a + f (b - a) (exact at the ends; constant coordinates stay exact)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    out = a[None, :] + frac[:, None] * (b - a)[None, :]
    out[0], out[-1] = a, b
    return out


def _hermite(
    a: np.ndarray, b: np.ndarray, ta: float, tb: float, n: int, first: float
) -> np.ndarray:
    """``n`` geometric cells (first cell ``first`` [m] at a) along a cubic Hermite curve.

    The curve leaves ``a`` at angle ``ta`` and arrives at ``b`` at angle ``tb`` [rad]."""
    chord = float(np.linalg.norm(b - a))
    da = chord * np.array([math.cos(ta), math.sin(ta)])
    db = chord * np.array([math.cos(tb), math.sin(tb)])
    t = np.linspace(0.0, 1.0, 2001)[:, None]
    curve = (
        (2 * t**3 - 3 * t**2 + 1) * a + (t**3 - 2 * t**2 + t) * da
        + (-2 * t**3 + 3 * t**2) * b + (t**3 - t**2) * db
    )
    arc = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(curve, axis=0), axis=1))))
    target = _graded(n, first / arc[-1]) * arc[-1]
    out = np.stack([np.interp(target, arc, curve[:, 0]), np.interp(target, arc, curve[:, 1])], 1)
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
class _Plan:
    points: np.ndarray  # (np, 2)
    quads: np.ndarray  # (nq, 4), counter-clockwise seen from +z
    region: np.ndarray  # (nq,)


def _plan_mesh(g: Flapper3DGeometry, c: MeshCounts) -> _Plan:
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
    a_core = 0.45 * r_b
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
    blocks += [(core_a, _BORE), (core_b, _BORE)]
    # rings
    f_core = 1.0 - _graded(c.n_core_ring, dx_land / (r_b - a_core * math.sqrt(2.0)))[::-1]
    for k, n in enumerate(c.n_sector):
        inner, outer = chords[k], arc(r_b, k, n)
        ring = inner[:, None, :] + f_core[None, :, None] * (outer - inner)[:, None, :]
        ring[:, -1] = outer
        blocks.append((ring, _BORE))
        for r0, r1, nr, reg in ((r_b, r_s, c.n_land, _LAND), (r_s, r_h, c.n_over, _OVER)):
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
    dx_over = (r_h - r_s) / c.n_over

    def ray(
        a: np.ndarray, b: np.ndarray, n: int, ta: float | None = None, tb: float | None = None
    ) -> np.ndarray:
        """Graded nodes a -> b (fine at a): straight, or a Hermite curve leaving a at angle
        ``ta`` and arriving at b at angle ``tb`` [rad]."""
        length = float(np.linalg.norm(b - a))
        if ta is None or tb is None:
            return _line(a, b, _graded(n, 1.2 * dx_over / length))
        return _hermite(a, b, ta, tb, n, 1.2 * dx_over)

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
        (_tfi(r_p0, r_p45x, arc(r_h, 0, n1), _line(e0, kx, uni(0.0, 1.0, n1 + 1))), _OUT),
        (_tfi(r_p45x, ray(kt, k_c, c.n_out), r_p45t, ray(kx, k_c, c.n_out)), _OUT),
        (_tfi(r_p45t, r_p90, arc(r_h, 1, n2), _line(kt, t90, uni(0.0, 1.0, n2 + 1))), _OUT),
        (_tfi(r_p90, r_p146, arc(r_h, 2, n3), _line(t90, t146, uni(0.0, 1.0, n3 + 1))), _OUT),
        (_tfi(r_p146, r_a, neck_edge, _line(t146, d_c, f_neck)), _OUT),
        (_tfi(neck_axis, neck_edge, arc(r_h, 3, n4)[::-1], _line(b0, a_c, uni(0.0, 1.0, n4 + 1))),
         _NECK),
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
    return _Plan(points, quads_a, region_a)


def _quad_areas(points: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """Signed (shoelace) areas of plan quads."""
    x, y = points[quads, 0], points[quads, 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)


# ---------------------------------------------------------------------------- 3D mesh


def _smoothstep(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def _layer_fractions(c: MeshCounts, g: Flapper3DGeometry, lift_m: float, res: int) -> list:
    """Node fractions (0 bottom .. 1 top) of the five layer groups."""
    nl = c.n_layers
    fine_bore = 0.125e-3 / res / (g.bore_length_m - g.recess_depth_m)
    fine_rec = 0.06e-3 / res / g.recess_depth_m
    top_len = g.top_height_m - lift_m - g.reed_thickness_m
    fine_top = 0.1e-3 / res / top_len
    return [
        1.0 - _graded(nl["bore"], fine_bore)[::-1],
        1.0 - _graded(nl["recess"], fine_rec)[::-1],
        np.linspace(0.0, 1.0, nl["gap"] + 1),
        np.linspace(0.0, 1.0, nl["reed"] + 1),
        _graded(nl["top"], fine_top),
    ]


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

    @property
    def smallest_gap_cell_m(self) -> float:
        """Smallest cell size across the gap [m]."""
        return self.smallest_gap_m / self.n_gap


@dataclass(frozen=True)
class PolyMesh:
    """polyMesh arrays (OpenFOAM upper-triangular face order) built by :func:`build_mesh`.

    Attributes
    ----------
    points : np.ndarray
        (n_points, 3) coordinates [m].
    faces : np.ndarray
        (n_faces, 4) point labels; internal faces first (sorted by owner, neighbour), then
        the patches in :data:`PATCHES` order; normals point out of the owner.
    owner, neighbour : np.ndarray
        Owner of every face, neighbour of the internal faces.
    patch_sizes : tuple of int
        Faces per patch (:data:`PATCHES` order).
    n_cells, n_gap : int
        Cells; cells across the gap.
    smallest_gap_m, lift_m : float
        Smallest gap-layer height under the reed; w(x_b) [m].
    """

    points: np.ndarray  # (n, 3)
    faces: np.ndarray  # (nf, 4)
    owner: np.ndarray
    neighbour: np.ndarray  # internal faces only
    patch_sizes: tuple[int, ...]  # per PATCHES entry
    n_cells: int
    n_gap: int
    smallest_gap_m: float
    lift_m: float


def build_mesh(
    geometry: Flapper3DGeometry,
    shape_s_m: np.ndarray,
    shape_w_m: np.ndarray,
    *,
    resolution: int = 1,
    gap_cells: int = 8,
) -> PolyMesh:
    """Build the polyMesh arrays (no file output); see :func:`write_mesh`."""
    g = geometry
    c = mesh_counts(resolution, gap_cells)
    plan = _plan_mesh(g, c)
    pts2, quads, region = plan.points, plan.quads, plan.region
    n2, nq = pts2.shape[0], quads.shape[0]
    x, y = pts2[:, 0], pts2[:, 1]
    t = g.reed_thickness_m
    lift = float(reed_lower_z(g.bore_axis_s_m, g, shape_s_m, shape_w_m))

    # point flags from the regions of the quads that use them
    def used_by(regs: tuple[int, ...]) -> np.ndarray:
        flag = np.zeros(n2, dtype=bool)
        flag[quads[np.isin(region, regs)].ravel()] = True
        return flag

    on_land = used_by((_BORE, _LAND))
    in_reed = used_by((_BORE, _LAND, _OVER, _NECK))

    # group interfaces
    r = np.hypot(x - g.bore_axis_s_m, y)
    z0 = -_FAN_SEAT_DEPTH * g.recess_depth_m * _smoothstep(
        (r - g.seat_radius_m) / (_FAN_SEAT_LENGTH_FACTOR * g.head_radius_m)
    )
    z0[on_land] = 0.0
    d_head = np.maximum(r - g.head_radius_m, 0.0)
    d_neck = np.hypot(
        np.maximum(x - g.neck_junction_x_m, 0.0), np.maximum(y - g.neck_half_width_m, 0.0)
    )
    with np.errstate(divide="ignore"):
        d_out = np.where(
            (d_head > 0.0) & (d_neck > 0.0),
            (np.maximum(d_head, 1e-30) ** -4 + np.maximum(d_neck, 1e-30) ** -4) ** -0.25,
            0.0,
        )
    d_out[in_reed] = 0.0
    fan = _smoothstep(d_out / (_FAN_RIM_LENGTH_FACTOR * g.head_radius_m))
    w = reed_lower_z(x, g, shape_s_m, shape_w_m)
    zw = w + _FAN_RIM_GAP * t * fan
    zt = w + t + _FAN_RIM_TOP * t * fan
    if np.any(zw[in_reed] - z0[in_reed] <= 0.0):
        raise ValueError(
            "the reed touches the seat (w(x) <= 0 over the seat land): the shape must give "
            "w > 0 over the seat land"
        )
    if np.any(zt >= g.top_height_m - 1.0e-3):
        raise ValueError(
            f"top_height_m={g.top_height_m!r} must exceed the reed top + 1 mm "
            f"(max {float(zt.max()) + 1e-3!r} m at this shape)"
        )
    if np.any(zw - z0 <= 0.0):
        raise ValueError("shape gives w(x) < 0 somewhere in the domain")
    fr = _layer_fractions(c, g, lift, resolution)
    bounds = [
        (np.full(n2, -g.bore_length_m), np.full(n2, -g.recess_depth_m)),
        (np.full(n2, -g.recess_depth_m), z0),
        (z0, zw),
        (zw, zt),
        (zt, np.full(n2, g.top_height_m)),
    ]
    z_levels = [bounds[0][0]]
    group_of_layer = []
    for gi, (f, (lo, hi)) in enumerate(zip(fr, bounds, strict=True)):
        for k in range(1, f.size):
            z_levels.append(hi if k == f.size - 1 else lo + f[k] * (hi - lo))
            group_of_layer.append(gi)
    z = np.stack(z_levels)  # (K + 1, n2)
    group = np.array(group_of_layer)
    n_layer = group.size
    starts = np.cumsum([0] + [f.size - 1 for f in fr])  # first level of each group

    # cells (quad-major numbering)
    active = _ACTIVE[region[:, None], group[None, :]]  # (nq, K)
    cid = np.full(active.shape, -1, dtype=np.int64)
    cid[active] = np.arange(int(active.sum()))
    n_cells = int(active.sum())

    def pid(p: np.ndarray, level: np.ndarray | int) -> np.ndarray:
        return np.asarray(level) * n2 + p

    int_faces, int_own, int_nei = [], [], []
    bnd: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {name: [] for name, _ in PATCHES}

    # horizontal faces at each level l (between layers l - 1 and l), normal +z as built
    level_patch = {
        0: "inlet", n_layer: "outlet", int(starts[1]): "plate", int(starts[2]): "seat",
        int(starts[3]): "reedLower", int(starts[4]): "reedUpper",
    }
    for lev in range(n_layer + 1):
        below = cid[:, lev - 1] if lev > 0 else np.full(nq, -1)
        above = cid[:, lev] if lev < n_layer else np.full(nq, -1)
        up = pid(quads, lev)
        both = (below >= 0) & (above >= 0)
        if np.any(both):
            int_faces.append(up[both])
            int_own.append(below[both])
            int_nei.append(above[both])
        only_b, only_a = (below >= 0) & (above < 0), (above >= 0) & (below < 0)
        if np.any(only_b | only_a):
            name = level_patch.get(lev)
            if name is None:
                raise AssertionError(f"unexpected boundary at level {lev}")
            bnd[name].append((up[only_b], below[only_b]))
            bnd[name].append((up[only_a][:, ::-1], above[only_a]))

    # vertical faces on the plan edges; quad on the left of a -> b (counter-clockwise)
    ea = quads.reshape(-1)
    eb = np.roll(quads, -1, axis=1).reshape(-1)
    eq = np.repeat(np.arange(nq), 4)
    key = np.minimum(ea, eb) * n2 + np.maximum(ea, eb)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    first = np.ones(ks.size, dtype=bool)
    first[1:] = ks[1:] != ks[:-1]
    starts_e = np.flatnonzero(first)
    counts_e = np.diff(np.append(starts_e, ks.size))
    if np.any(counts_e > 2):
        raise AssertionError("non-manifold plan mesh")
    e1 = order[starts_e]
    pair = counts_e == 2
    e2 = np.full(starts_e.size, -1)
    e2[pair] = order[starts_e[pair] + 1]
    a, b, qa = ea[e1], eb[e1], eq[e1]
    qb = np.where(pair, eq[np.maximum(e2, 0)], -1)
    regpair_bore = pair & (np.minimum(region[qa], region[np.maximum(qb, 0)]) == _BORE) & (
        np.maximum(region[qa], region[np.maximum(qb, 0)]) == _LAND)
    regpair_land = pair & (np.minimum(region[qa], region[np.maximum(qb, 0)]) == _LAND) & (
        np.maximum(region[qa], region[np.maximum(qb, 0)]) == _OVER)
    on_sym = (~pair) & (y[a] == 0.0) & (y[b] == 0.0)
    for k in range(n_layer):
        face = np.stack([pid(a, k), pid(b, k), pid(b, k + 1), pid(a, k + 1)], axis=1)
        ca = cid[qa, k]
        cb = np.where(pair, cid[np.maximum(qb, 0), k], -1)
        both = (ca >= 0) & (cb >= 0)
        if np.any(both):
            fa, ca2, cb2 = face[both], ca[both], cb[both]
            flip = ca2 > cb2
            fa[flip] = fa[flip][:, ::-1]
            int_faces.append(fa)
            int_own.append(np.minimum(ca2, cb2))
            int_nei.append(np.maximum(ca2, cb2))
        only_a = (ca >= 0) & (cb < 0)
        only_b = (cb >= 0) & (ca < 0)
        gk = group[k]
        for sel, flipped, cell in ((only_a, False, ca), (only_b, True, cb)):
            if not np.any(sel):
                continue
            f = face[sel][:, ::-1] if flipped else face[sel]
            cs = cell[sel]
            names = np.full(cs.size, "", dtype=object)
            inner = pair[sel]
            names[~inner & on_sym[sel]] = "symmetry"
            names[~inner & ~on_sym[sel]] = "outlet"
            if gk in (_G_BORE, _G_REC):
                names[inner & regpair_bore[sel]] = "boreWall"
                names[inner & regpair_land[sel]] = "plate"
            elif gk == _G_REED:
                names[inner] = "reedRim"
            if np.any(names == ""):
                raise AssertionError(f"unclassified side face in layer {k}")
            for name in set(names):
                m = names == name
                bnd[name].append((f[m], cs[m]))

    faces_i = np.concatenate(int_faces)
    own_i = np.concatenate(int_own)
    nei_i = np.concatenate(int_nei)
    o = np.lexsort((nei_i, own_i))
    faces_list = [faces_i[o]]
    owner_list = [own_i[o]]
    sizes = []
    for name, _ in PATCHES:
        if not bnd[name]:
            raise AssertionError(f"patch {name} has no faces")
        fb = np.concatenate([f for f, _ in bnd[name]])
        cb = np.concatenate([cc for _, cc in bnd[name]])
        ob = np.argsort(cb, kind="stable")
        faces_list.append(fb[ob])
        owner_list.append(cb[ob])
        sizes.append(int(cb.size))
    faces = np.concatenate(faces_list)
    owner = np.concatenate(owner_list)
    # compact the points
    used = np.unique(faces)
    remap = np.full(z.size, -1, dtype=np.int64)
    remap[used] = np.arange(used.size)
    lev_u, p_u = np.divmod(used, n2)
    points = np.stack([x[p_u], y[p_u], z[lev_u, p_u]], axis=1)
    gap = (zw - z0)[in_reed]
    return PolyMesh(
        points=points,
        faces=remap[faces],
        owner=owner,
        neighbour=nei_i[o],
        patch_sizes=tuple(sizes),
        n_cells=n_cells,
        n_gap=c.n_gap,
        smallest_gap_m=float(gap.min()),
        lift_m=lift,
    )


def _header(cls: str, obj: str, note: str | None = None) -> str:
    note_line = f'    note        "{note}";\n' if note else ""
    return (
        "FoamFile\n{\n    version     2.0;\n    format      ascii;\n"
        f"    class       {cls};\n{note_line}    location    \"constant/polyMesh\";\n"
        f"    object      {obj};\n}}\n"
        "// written by rom/cfd_flapper3d_mesh.py (flapper3d half model)\n\n"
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
    resolution: int = 1,
    gap_cells: int = 8,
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
    resolution : int
        1..4, scales the cell counts in every direction (32 138 cells at 1, 8x at 2).
    gap_cells : int
        Cells across the gap at resolution 1; ``n_gap = gap_cells * resolution``.

    Returns
    -------
    MeshInfo
        Sizes, n_gap, smallest gap, patches and (no) follow-up commands.

    Raises
    ------
    ValueError
        If an argument is invalid, the shape makes the reed touch the seat or reach within
        1 mm of the box top.
    """
    mesh = build_mesh(
        geometry, shape_s_m, shape_w_m, resolution=resolution, gap_cells=gap_cells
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
    )


# ---------------------------------------------------------------------------- OpenFOAM

_MINIMAL_SYSTEM: dict[str, str] = {
    "controlDict": (
        "application     rhoPimpleFoam;\nstartFrom       startTime;\nstartTime       0;\n"
        "stopAt          endTime;\nendTime         1;\ndeltaT          1;\n"
        "writeControl    timeStep;\nwriteInterval   1;\n"
    ),
    "fvSchemes": (
        "ddtSchemes { default steadyState; }\ngradSchemes { default Gauss linear; }\n"
        "divSchemes { default none; }\nlaplacianSchemes { default Gauss linear corrected; }\n"
        "interpolationSchemes { default linear; }\nsnGradSchemes { default corrected; }\n"
    ),
    "fvSolution": "solvers {}\n",
}


def write_minimal_system(case_dir: Path) -> None:
    """Write a minimal ``system/`` (controlDict, fvSchemes, fvSolution) where missing.

    Enough for checkMesh; files that exist are left alone.
    """
    sysdir = Path(case_dir) / "system"
    sysdir.mkdir(parents=True, exist_ok=True)
    for name, body in _MINIMAL_SYSTEM.items():
        path = sysdir / name
        if not path.exists():
            path.write_text(
                "FoamFile\n{\n    version     2.0;\n    format      ascii;\n"
                f"    class       dictionary;\n    object      {name};\n}}\n\n{body}"
            )


@dataclass(frozen=True)
class CheckMeshResult:
    """Parsed ``checkMesh`` output.

    Attributes
    ----------
    ok : bool
        checkMesh printed ``Mesh OK.`` and returned 0.
    n_cells : int or None
        Cells.
    max_non_orthogonality_deg, max_skewness, max_aspect_ratio : float or None
        The reported maxima.
    log : str
        Full output.
    """

    ok: bool
    n_cells: int | None
    max_non_orthogonality_deg: float | None
    max_skewness: float | None
    max_aspect_ratio: float | None
    log: str


def check_mesh(case_dir: Path, *, timeout_s: float = 600.0) -> CheckMeshResult:
    """Run OpenFOAM ``checkMesh`` in ``case_dir`` (the only OpenFOAM call of this module).

    A minimal ``system/`` is written first where missing (:func:`write_minimal_system`).

    Parameters
    ----------
    case_dir : Path
        Case with ``constant/polyMesh``.
    timeout_s : float
        Time limit [s].

    Returns
    -------
    CheckMeshResult
        Verdict and figures.

    Raises
    ------
    FileNotFoundError
        If ``checkMesh`` is not on PATH.
    """
    case_dir = Path(case_dir).resolve()
    if shutil.which("checkMesh") is None:
        raise FileNotFoundError("checkMesh not on PATH (install OpenFOAM v1912: apt openfoam)")
    write_minimal_system(case_dir)
    env = dict(os.environ)
    env.setdefault("WM_PROJECT_DIR", OPENFOAM_PROJECT_DIR)
    env["PWD"] = str(case_dir)
    proc = subprocess.run(
        ["checkMesh", "-constant"], cwd=case_dir, env=env, capture_output=True, text=True,
        timeout=timeout_s, check=False,
    )
    log = proc.stdout + proc.stderr
    (case_dir / "log.checkMesh").write_text(log)

    def grab(pattern: str) -> float | None:
        m = re.search(pattern, log, flags=re.M)
        return float(m.group(1)) if m else None

    cells = grab(r"^\s*cells:\s+(\d+)")
    return CheckMeshResult(
        ok=proc.returncode == 0 and "Mesh OK." in log,
        n_cells=None if cells is None else int(cells),
        max_non_orthogonality_deg=grab(r"Mesh non-orthogonality Max:\s*([-+0-9.eE]+)"),
        max_skewness=grab(r"Max skewness\s*=\s*([-+0-9.eE]+)"),
        max_aspect_ratio=grab(r"Max aspect ratio\s*=\s*([-+0-9.eE]+)"),
        log=log,
    )
