"""Tests for the flapper3d mesh (rom.cfd.flapper3d.geometry, plan_mesh, extrude, polymesh):
geometry validation, counts, wall placement, areas.

The ``openfoam``-marked tests need OpenFOAM v1912 (Debian package ``openfoam``, checkMesh
on PATH); without it they FAIL with a clear message (they are not skipped).
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from rom.cfd.checkmesh import check_mesh
from rom.cfd.flapper3d.extrude import PATCHES, PolyMesh, build_mesh, predicted_n_cells
from rom.cfd.flapper3d.geometry import Flapper3DGeometry, reed_lower_z, reed_outline_contains
from rom.cfd.flapper3d.plan_mesh import mesh_counts, plan_mesh, predicted_plan
from rom.cfd.flapper3d.polymesh import write_mesh

# realistic normalised bending shape w / lift (see the module brief)
SHAPE_S_M = np.array([6.359, 8.6, 10.0, 12.1, 14.0, 16.593, 19.0, 21.093]) * 1e-3
SHAPE_W = np.array([0.0, 0.067, 0.169, 0.388, 0.635, 1.0, 1.343, 1.642])
GEOM = Flapper3DGeometry()


def _mesh(lift_m: float, **kw: int) -> PolyMesh:
    return build_mesh(GEOM, SHAPE_S_M, SHAPE_W * lift_m, **kw)


@pytest.fixture(scope="module", params=[0.02e-3, 0.7e-3], ids=["lift0.02mm", "lift0.7mm"])
def mesh(request: pytest.FixtureRequest) -> tuple[float, PolyMesh]:
    return request.param, _mesh(request.param)


def _patch(m: PolyMesh, name: str) -> np.ndarray:
    """Face rows (point labels) of one patch."""
    names = [n for n, _ in PATCHES]
    i = names.index(name)
    start = m.neighbour.size + sum(m.patch_sizes[:i])
    return m.faces[start:start + m.patch_sizes[i]]


def _vector_areas(m: PolyMesh, faces: np.ndarray) -> np.ndarray:
    p = m.points[faces]
    return 0.5 * np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])


# ---------------------------------------------------------------- geometry and inputs


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("bore_diameter_m", 0.0),
        ("bore_diameter_m", math.nan),
        ("seat_outer_diameter_m", 5.0e-3),
        ("seat_outer_diameter_m", 9.5e-3),
        ("head_diameter_m", -1.0),
        ("neck_width_m", 8.5e-3),
        ("neck_width_m", 1.0e-3),
        ("reed_thickness_m", math.inf),
        ("recess_depth_m", 7.0e-3),
        ("upstream_extent_m", 4.0e-3),
        ("upstream_extent_m", 20.0e-3),
        ("downstream_extent_m", 0.1e-3),
        ("half_width_m", 5.0e-3),
        ("top_height_m", 1.2e-3),
        ("bore_axis_s_m", "16mm"),
    ],
)
def test_geometry_validation_names_field_and_value(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field) as info:
        Flapper3DGeometry(**{field: value})  # type: ignore[arg-type]
    assert repr(value) in str(info.value)


def test_geometry_defaults_and_derived() -> None:
    g = GEOM
    assert g.neck_junction_deg == pytest.approx(146.25, abs=0.01)
    assert g.neck_junction_x_m == pytest.approx(16.593e-3 - 3.742e-3, abs=1e-6)
    assert g.x_min_m == pytest.approx(8.593e-3)
    assert g.x_max_m == pytest.approx(27.093e-3)


@pytest.mark.parametrize(("kw", "name"), [({"resolution": 0}, "resolution"),
                                          ({"resolution": 0.2}, "resolution"),
                                          ({"resolution": 5}, "resolution"),
                                          ({"resolution": "1"}, "resolution"),
                                          ({"gap_cells": 2}, "gap_cells")])
def test_mesh_counts_validation(kw: dict[str, object], name: str) -> None:
    with pytest.raises(ValueError, match=name):
        mesh_counts(**kw)  # type: ignore[arg-type]


def test_shape_validation() -> None:
    with pytest.raises(ValueError, match="increase"):
        reed_lower_z(0.01, GEOM, SHAPE_S_M[::-1], SHAPE_W)
    with pytest.raises(ValueError, match=">= 0"):
        reed_lower_z(0.01, GEOM, SHAPE_S_M, -SHAPE_W)
    # reed resting on the seat
    with pytest.raises(ValueError, match="seat"):
        build_mesh(GEOM, SHAPE_S_M, np.zeros_like(SHAPE_W))
    # reed too close to the box top
    with pytest.raises(ValueError, match="top_height_m"):
        build_mesh(GEOM, SHAPE_S_M, SHAPE_W * 3.0e-3)


def test_reed_lower_z_interpolates_monotone_and_extrapolates_linearly() -> None:
    w = SHAPE_W * 0.2e-3
    assert np.allclose(reed_lower_z(SHAPE_S_M, GEOM, SHAPE_S_M, w), w, rtol=0, atol=1e-18)
    x = np.linspace(SHAPE_S_M[0], SHAPE_S_M[-1], 2001)
    assert np.all(np.diff(reed_lower_z(x, GEOM, SHAPE_S_M, w)) >= 0.0)
    beyond = SHAPE_S_M[-1] + np.array([1e-3, 2e-3, 3e-3])
    z = reed_lower_z(beyond, GEOM, SHAPE_S_M, w)
    assert np.diff(z, 2) == pytest.approx([0.0], abs=1e-15)
    assert np.all(np.diff(z) > 0.0)


def test_reed_outline_contains() -> None:
    xb, g = GEOM.bore_axis_s_m, GEOM
    inside = reed_outline_contains(
        np.array([xb, xb + 4.4e-3, 10e-3, 10e-3, xb - 4.0e-3]),
        np.array([0.0, 0.0, 2.4e-3, -2.4e-3, 2.4e-3]), g,
    )
    assert inside.all()
    outside = reed_outline_contains(
        np.array([xb + 4.6e-3, 10e-3, xb, xb - 4.0e-3, -1e-3]),
        np.array([0.0, 2.6e-3, 4.6e-3, 2.7e-3, 0.0]), g,
    )
    assert not outside.any()


# ---------------------------------------------------------------- counts and topology


@pytest.mark.parametrize("resolution", [1, 2])
def test_plan_point_and_quad_count_formula(resolution: int) -> None:
    c = mesh_counts(resolution)
    plan = plan_mesh(GEOM, c)
    assert (plan.quads.shape[0], plan.points.shape[0]) == predicted_plan(c)


def test_cell_count_formula_and_euler_characteristic(mesh: tuple[float, PolyMesh]) -> None:
    _, m = mesh
    assert m.n_cells == predicted_n_cells(mesh_counts(1))
    assert 20_000 <= m.n_cells <= 40_000
    assert m.n_gap == 8
    # V - E + F - C = 1 for the (contractible) fluid domain: no duplicated or missing points
    edges = np.sort(np.stack([m.faces, np.roll(m.faces, -1, axis=1)], axis=-1), axis=-1)
    n_edges = np.unique(edges.reshape(-1, 2), axis=0).shape[0]
    assert m.points.shape[0] - n_edges + m.faces.shape[0] - m.n_cells == 1


def test_cell_count_resolution_2() -> None:
    assert predicted_n_cells(mesh_counts(2)) == 8 * predicted_n_cells(mesh_counts(1))


@pytest.mark.parametrize("resolution", [0.5, 0.707])
def test_fractional_resolution_mesh_is_closed_and_coarser(resolution: float) -> None:
    """A mesh study's coarser meshes: every count is the resolution-1 count times the
    factor rounded half up (so the O-grid's first and last sectors stay equal), the mesh
    is watertight (Euler characteristic 1 as above) and its cells are those predicted."""
    c, one = mesh_counts(resolution), mesh_counts(1)
    assert c.n_sector[0] == c.n_sector[3]
    assert c.n_land == math.floor(one.n_land * resolution + 0.5)
    assert c.n_gap == math.floor(8 * resolution + 0.5)
    m = _mesh(0.1e-3, resolution=resolution)  # type: ignore[arg-type]
    assert m.n_cells == predicted_n_cells(c)
    edges = np.sort(np.stack([m.faces, np.roll(m.faces, -1, axis=1)], axis=-1), axis=-1)
    n_edges = np.unique(edges.reshape(-1, 2), axis=0).shape[0]
    assert m.points.shape[0] - n_edges + m.faces.shape[0] - m.n_cells == 1
    # cells go as resolution**3 up to the rounding of counts of 3 to 12 cells (at most
    # half a cell each: a factor (1 +- 0.5/3)**3 at the very worst)
    ratio = m.n_cells / predicted_n_cells(one) / resolution**3
    assert (1 - 0.5 / 3) ** 3 < ratio < (1 + 0.5 / 3) ** 3


def test_face_order_and_closed_cells(mesh: tuple[float, PolyMesh]) -> None:
    _, m = mesh
    ni = m.neighbour.size
    own, nei = m.owner[:ni], m.neighbour
    assert np.all(own < nei)
    key = own.astype(np.int64) * m.n_cells + nei
    assert np.all(np.diff(key) > 0)  # upper-triangular order, no duplicate faces
    s = _vector_areas(m, m.faces)
    total = np.zeros((m.n_cells, 3))
    np.add.at(total, m.owner, s)
    np.add.at(total, nei, -s[:ni])
    mag = np.zeros(m.n_cells)
    np.add.at(mag, m.owner, np.linalg.norm(s, axis=1))
    np.add.at(mag, nei, np.linalg.norm(s[:ni], axis=1))
    assert np.max(np.linalg.norm(total, axis=1) / mag) < 1e-9  # outward normals, closed


# ---------------------------------------------------------------- walls


def test_reed_surfaces_follow_the_shape(mesh: tuple[float, PolyMesh]) -> None:
    lift, m = mesh
    w = SHAPE_W * lift
    t = GEOM.reed_thickness_m
    lower = m.points[np.unique(_patch(m, "reedLower"))]
    assert np.max(np.abs(lower[:, 2] - reed_lower_z(lower[:, 0], GEOM, SHAPE_S_M, w))) < 1e-12
    shrunk = GEOM.bore_axis_s_m + (lower[:, 0] - GEOM.bore_axis_s_m) * (1 - 1e-9)
    assert reed_outline_contains(shrunk, lower[:, 1] * (1 - 1e-9), GEOM).all()
    upper = m.points[np.unique(_patch(m, "reedUpper"))]
    assert np.max(np.abs(upper[:, 2] - t - reed_lower_z(upper[:, 0], GEOM, SHAPE_S_M, w))) < 1e-12
    rim = m.points[np.unique(_patch(m, "reedRim"))]
    zl = reed_lower_z(rim[:, 0], GEOM, SHAPE_S_M, w)
    assert np.all((rim[:, 2] >= zl - 1e-12) & (rim[:, 2] <= zl + t + 1e-12))
    assert m.lift_m == pytest.approx(lift, rel=1e-12)


def test_plate_walls_and_openings(mesh: tuple[float, PolyMesh]) -> None:
    _, m = mesh
    g = GEOM
    r_of = lambda p: np.hypot(p[:, 0] - g.bore_axis_s_m, p[:, 1])  # noqa: E731
    seat = m.points[np.unique(_patch(m, "seat"))]
    assert np.all(seat[:, 2] == 0.0)
    r = r_of(seat)
    assert np.all((r > g.bore_radius_m * (1 - 1e-12)) & (r < g.seat_radius_m * (1 + 1e-12)))
    inlet = m.points[np.unique(_patch(m, "inlet"))]
    assert np.all(inlet[:, 2] == -g.bore_length_m)
    assert np.all(r_of(inlet) <= g.bore_radius_m * (1 + 1e-12))
    bore = m.points[np.unique(_patch(m, "boreWall"))]
    assert np.allclose(r_of(bore), g.bore_radius_m, rtol=1e-12)
    plate = m.points[np.unique(_patch(m, "plate"))]
    on_floor = plate[:, 2] == -g.recess_depth_m
    assert np.allclose(r_of(plate[~on_floor]), g.seat_radius_m, rtol=1e-12)
    sym = m.points[np.unique(_patch(m, "symmetry"))]
    assert np.all(sym[:, 1] == 0.0)
    out = m.points[np.unique(_patch(m, "outlet"))]
    on_box = (
        np.isclose(out[:, 0], g.x_min_m, rtol=0, atol=1e-15)
        | np.isclose(out[:, 0], g.x_max_m, rtol=0, atol=1e-15)
        | np.isclose(out[:, 1], g.half_width_m, rtol=0, atol=1e-15)
        | (out[:, 2] == g.top_height_m)
    )
    assert on_box.all()


def test_reed_lower_area_is_the_half_outline(mesh: tuple[float, PolyMesh]) -> None:
    """Projected reedLower area = half head disk + neck strip to the head, minus facets.

    The plan mesh inscribes the head arc 0 .. theta_n (the reed's free edge) with chords
    of angle d_theta (uniform per sector), so its area is short of the exact outline by
    the circular segments R^2 / 2 (d_theta - sin d_theta); everything else (neck edge,
    y = 0, x = x_min) is straight.  With that deficit the areas agree to round-off; the
    deficit itself is ~1e-3 of the area, the bound that a faceting error must stay within.
    """
    _, m = mesh
    g = GEOM
    area = _vector_areas(m, _patch(m, "reedLower"))
    assert np.all(area[:, 2] > 0.0)  # normals out of the fluid: up, into the reed
    projected = float(area[:, 2].sum())
    n1, n2, n3, _ = mesh_counts(1).n_sector
    sectors = np.radians([45.0, 45.0, g.neck_junction_deg - 90.0])
    dth = np.repeat(sectors / np.array([n1, n2, n3]), [n1, n2, n3])
    deficit = float(np.sum(0.5 * g.head_radius_m**2 * (dth - np.sin(dth))))
    exact = g.half_outline_area_m2()
    assert 0.0 < deficit < 2e-3 * exact
    assert projected == pytest.approx(exact - deficit, rel=1e-10)
    # the same area via the reed top and through its planform on the rim
    assert float(_vector_areas(m, _patch(m, "reedUpper"))[:, 2].sum()) == pytest.approx(
        -projected, rel=1e-10
    )


def test_gap_resolution_at_small_lift() -> None:
    m = _mesh(0.02e-3, gap_cells=6)
    assert m.n_gap == 6
    # land edge upstream: w(x_b - r_s)
    w_edge = float(reed_lower_z(GEOM.bore_axis_s_m - GEOM.seat_radius_m, GEOM, SHAPE_S_M,
                                SHAPE_W * 0.02e-3))
    assert m.smallest_gap_m == pytest.approx(w_edge, rel=1e-9)


def test_write_mesh_files(tmp_path: Path) -> None:
    info = write_mesh(GEOM, SHAPE_S_M, SHAPE_W * 0.2e-3, tmp_path / "case")
    pm = tmp_path / "case" / "constant" / "polyMesh"
    for name in ("points", "faces", "owner", "neighbour", "boundary"):
        assert (pm / name).is_file()
    text = (pm / "boundary").read_text()
    sizes = [int(s) for s in __import__("re").findall(r"nFaces\s+(\d+);", text)]
    n_internal = int((pm / "neighbour").read_text().split("\n\n", 1)[1].split("\n", 1)[0])
    assert n_internal + sum(sizes) == info.n_faces
    assert info.patches == tuple(n for n, _ in PATCHES)
    assert "symmetryPlane" in text
    assert info.commands == ()
    assert info.n_cells == predicted_n_cells(mesh_counts(1))
    assert info.smallest_gap_cell_m == pytest.approx(info.smallest_gap_m / 8)


# ---------------------------------------------------------------- OpenFOAM


def _need_checkmesh() -> None:
    if shutil.which("checkMesh") is None:
        pytest.fail(
            "checkMesh is not on PATH: install OpenFOAM v1912 (Debian package 'openfoam') "
            "to run the openfoam-marked tests"
        )


@pytest.mark.openfoam
@pytest.mark.parametrize(("lift_m", "resolution"), [(0.02e-3, 1), (0.7e-3, 1), (0.02e-3, 0.5),
                                                    (0.7e-3, 0.707)])
def test_checkmesh_ok(tmp_path: Path, lift_m: float, resolution: float) -> None:
    _need_checkmesh()
    case = tmp_path / "case"
    info = write_mesh(GEOM, SHAPE_S_M, SHAPE_W * lift_m, case,
                      resolution=resolution)  # type: ignore[arg-type]
    result = check_mesh(case)  # as the runner runs it (foamlib), minimal system/ written
    assert result.ok, result.log[-3000:]
    assert result.n_cells == info.n_cells
    assert result.max_non_orthogonality_deg is not None
    assert result.max_non_orthogonality_deg < 50.0
    assert result.max_skewness is not None and result.max_skewness < 2.0
