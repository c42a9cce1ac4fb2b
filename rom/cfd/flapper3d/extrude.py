"""Extrusion of the plan mesh into the hexahedral polyMesh arrays of the 3D half model.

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

The plan mesh (:mod:`rom.cfd.flapper3d.plan_mesh`) is extruded through the layer groups
``bore`` (-L .. -recess, only r < r_b), ``recess`` (-recess .. z0, not over the land),
``gap`` (z0 .. zw, n_gap cells everywhere), ``reed`` (zw .. zt, only outside the reed
outline) and ``top`` (zt .. z_top).  The group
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

from dataclasses import dataclass

import numpy as np

from rom.cfd.flapper3d.corner import corner_grading, refined_counts
from rom.cfd.flapper3d.geometry import Flapper3DGeometry, reed_lower_z
from rom.cfd.flapper3d.grading import RECESS_TOP_CELL_M, graded, graded_rows
from rom.cfd.flapper3d.plan_mesh import (
    BORE,
    LAND,
    NECK,
    OVER,
    MeshCounts,
    plan_mesh,
    region_quads,
)

__all__ = ["PATCHES", "PolyMesh", "build_mesh", "predicted_n_cells"]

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


def predicted_n_cells(counts: MeshCounts) -> int:
    """Number of cells of the mesh with these counts (analytic)."""
    layers = np.array([counts.n_layers[k] for k in ("bore", "recess", "gap", "reed", "top")])
    return int(sum(n * int(layers[_ACTIVE[reg]].sum()) for reg, n in region_quads(counts).items()))


def _smoothstep(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def _layer_fractions(c: MeshCounts, g: Flapper3DGeometry, lift_m: float, res: float,
                     gap_height_m: np.ndarray, depth_m: np.ndarray) -> list:
    """Node fractions (0 bottom .. 1 top) of the five layer groups: one row for all plan
    points, or (the corner-refined recess group) one row per point."""
    nl = c.n_layers
    fine_bore = 0.125e-3 / res / (g.bore_length_m - g.recess_depth_m)
    top_len = g.top_height_m - lift_m - g.reed_thickness_m
    fine_top = 0.1e-3 / res / top_len
    if c.corner is None:
        recess = 1.0 - graded(nl["recess"], RECESS_TOP_CELL_M / res / g.recess_depth_m)[::-1]
    else:
        # the top cell is half the corner cell of the local gap height (z0 .. zw), so it
        # varies with the gap cells above it: with one top cell for all points, the gap
        # cells' centroids (shifted where the tilted reed makes their height vary along
        # a cell) sat beside the recess cells' and the faces between them reached 58 deg
        # of non-orthogonality at 0.02 mm; far from the seat (the fans) it is the
        # unrefined cell
        top = np.clip(0.5 * c.corner.ratio * gap_height_m / res, c.corner.recess_top_cell_m,
                      RECESS_TOP_CELL_M / res)
        recess = 1.0 - graded_rows(nl["recess"], top / depth_m)[:, ::-1]
    return [
        1.0 - graded(nl["bore"], fine_bore)[::-1],
        recess,
        np.linspace(0.0, 1.0, nl["gap"] + 1),
        np.linspace(0.0, 1.0, nl["reed"] + 1),
        graded(nl["top"], fine_top),
    ]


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
    counts : MeshCounts
        The block counts (``counts.corner``: the corner refinement, None if unrefined).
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
    counts: MeshCounts


def build_mesh(
    geometry: Flapper3DGeometry,
    shape_s_m: np.ndarray,
    shape_w_m: np.ndarray,
    *,
    resolution: float = 1,
    gap_cells: int = 8,
    corner_cell_ratio: float | None = None,
) -> PolyMesh:
    """Build the polyMesh arrays (no file output); see :func:`write_mesh`."""
    g = geometry
    grading = None if corner_cell_ratio is None else corner_grading(
        g, shape_s_m, shape_w_m, corner_cell_ratio, resolution)
    c = refined_counts(resolution, gap_cells, grading)
    plan = plan_mesh(g, c)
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

    on_land = used_by((BORE, LAND))
    in_reed = used_by((BORE, LAND, OVER, NECK))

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
    fr = _layer_fractions(c, g, lift, resolution, zw - z0, z0 + g.recess_depth_m)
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
        nk = f.shape[-1]
        for k in range(1, nk):
            z_levels.append(hi if k == nk - 1 else lo + f[..., k] * (hi - lo))
            group_of_layer.append(gi)
    z = np.stack(z_levels)  # (K + 1, n2)
    group = np.array(group_of_layer)
    n_layer = group.size
    starts = np.cumsum([0] + [f.shape[-1] - 1 for f in fr])  # first level of each group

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
    regpair_bore = pair & (np.minimum(region[qa], region[np.maximum(qb, 0)]) == BORE) & (
        np.maximum(region[qa], region[np.maximum(qb, 0)]) == LAND)
    regpair_land = pair & (np.minimum(region[qa], region[np.maximum(qb, 0)]) == LAND) & (
        np.maximum(region[qa], region[np.maximum(qb, 0)]) == OVER)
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
        counts=c,
    )
