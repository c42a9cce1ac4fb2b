"""Corner refinement of the flapper3d mesh (rom.cfd.flapper3d.corner, grading, plan_mesh,
extrude): corner cells R x the local gap on both sides of the bore and seat edges, growth
bounded, counts, the unrefined mesh kept exactly, the case's record; checkMesh (marked).

The ``openfoam``-marked tests need OpenFOAM v1912 (Debian package ``openfoam``); without
it they FAIL with a clear message.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rom.cfd.axisymmetric_mesh import CORNER_GROWTH
from rom.cfd.batch.factory import case_factory, load_case
from rom.cfd.checkmesh import check_mesh
from rom.cfd.flapper3d.case import Flapper3DCase
from rom.cfd.flapper3d.corner import corner_grading, refined_counts
from rom.cfd.flapper3d.extrude import PolyMesh, build_mesh, predicted_n_cells
from rom.cfd.flapper3d.geometry import Flapper3DGeometry, reed_lower_z
from rom.cfd.flapper3d.grading import RECESS_TOP_CELL_M, tent_count, tent_sizes
from rom.cfd.flapper3d.plan_mesh import LAND, MeshCounts, mesh_counts, plan_mesh
from rom.cfd.flapper3d.polymesh import aspect_ratio, write_mesh
from rom.scene import load_scene

# the bending shape of tests/test_cfd_flapper3d_mesh.py (w / lift along the reed)
SHAPE_S_M = np.array([6.359, 8.6, 10.0, 12.1, 14.0, 16.593, 19.0, 21.093]) * 1e-3
SHAPE_W = np.array([0.0, 0.067, 0.169, 0.388, 0.635, 1.0, 1.343, 1.642])
GEOM = Flapper3DGeometry()
R = 0.25
LAND_CELL_M = (GEOM.seat_radius_m - GEOM.bore_radius_m) / 8  # uniform land, resolution 1


def _mesh(lift_m: float, ratio: float | None = R, resolution: int = 1) -> PolyMesh:
    return build_mesh(GEOM, SHAPE_S_M, SHAPE_W * lift_m, gap_cells=6,
                      corner_cell_ratio=ratio, resolution=resolution)


def _counts(lift_m: float, resolution: int = 1) -> MeshCounts:
    """Refined block counts at R (no extrusion: the plan is enough for the ring tests)."""
    grading = corner_grading(GEOM, SHAPE_S_M, SHAPE_W * lift_m, R, resolution)
    return refined_counts(resolution, 6, grading)


def _radial_lines(counts: MeshCounts) -> dict[int, np.ndarray]:
    """Plan radii [m] of the nodes on each radial line of the rings (up to R_h), keyed by
    angle in nrad."""
    plan = plan_mesh(GEOM, counts)
    d = plan.points - [GEOM.bore_axis_s_m, 0.0]
    r = np.hypot(d[:, 0], d[:, 1])
    th = np.arctan2(d[:, 1], d[:, 0])
    on_land = np.unique(plan.quads[plan.region == LAND])
    lines: dict[int, np.ndarray] = {}
    for t in np.unique(np.round(th[on_land], 9)):
        sel = np.isclose(th, t, rtol=0, atol=1e-9) & (r <= GEOM.head_radius_m * (1 + 1e-12))
        lines[int(round(t * 1e9))] = np.sort(r[sel])
    return lines


def _expected_corner(r_m: float, theta: float, resolution: int = 1) -> float:
    """R x the local gap w(x_b + r cos theta), capped at the land cell (independent of
    rom.cfd.flapper3d.corner)."""
    gap = float(reed_lower_z(GEOM.bore_axis_s_m + r_m * np.cos(theta), GEOM, SHAPE_S_M,
                             SHAPE_W * LIFT))
    return min(LAND_CELL_M, R * gap) / resolution


LIFT = 0.02e-3


# ---------------------------------------------------------------- edge grading


def test_tent_sizes_ends_sum_and_growth() -> None:
    sizes = tent_sizes(40, 2e-6, 7e-6, 1e-3)
    assert sizes.sum() == pytest.approx(1e-3, rel=1e-12)
    assert sizes[0] == pytest.approx(2e-6, rel=1e-9) and sizes[-1] == pytest.approx(7e-6,
                                                                                   rel=1e-9)
    ratio = sizes[1:] / sizes[:-1]
    assert np.all(np.maximum(ratio, 1 / ratio) <= ratio.max() + 1e-12)
    one_sided = tent_sizes(20, 5e-6, np.inf, 0.5e-3)
    assert one_sided[0] == pytest.approx(5e-6, rel=1e-9)
    assert np.allclose(one_sided[1:] / one_sided[:-1], one_sided[1] / one_sided[0], rtol=1e-9)
    # more cells than the end size needs: uniform, no cell above the end size
    assert np.allclose(tent_sizes(10, 0.2e-3, 0.2e-3, 1e-3), 0.1e-3, rtol=1e-12)


@pytest.mark.parametrize(("a", "b", "length"), [(2e-6, 7e-6, 1e-3), (3e-6, np.inf, 1.65e-3),
                                                 (0.1e-3, 0.1e-3, 1e-3)])
def test_tent_count_is_the_fewest_within_the_growth(a: float, b: float, length: float) -> None:
    n = tent_count(a, b, length, CORNER_GROWTH)

    def growth(k: int) -> float:
        s = tent_sizes(k, a, b, length)
        r = s[1:] / s[:-1]
        return float(np.max(np.maximum(r, 1 / r))) if k > 1 else 1.0

    assert growth(n) <= CORNER_GROWTH * (1 + 1e-9)
    if n > 1:
        assert growth(n - 1) > CORNER_GROWTH or tent_sizes(n - 1, a, b, length)[0] > a * (
            1 + 1e-9)


# ---------------------------------------------------------------- the refined plan


@pytest.fixture(scope="module")
def refined() -> PolyMesh:
    return _mesh(LIFT)


def test_corner_cells_are_r_times_the_local_gap() -> None:
    """On every radial line: the bore ring's cell next to r_b, the land's cells next to
    r_b and r_s and the overhang's next to r_s are R x the gap there (capped)."""
    r_b, r_s = GEOM.bore_radius_m, GEOM.seat_radius_m
    counts = _counts(LIFT)
    lines = _radial_lines(counts)
    assert len(lines) == sum(counts.n_sector) + 1
    for key, radii in lines.items():
        theta = key * 1e-9
        ib = int(np.argmin(np.abs(radii - r_b)))
        i_s = int(np.argmin(np.abs(radii - r_s)))
        assert radii[ib] == pytest.approx(r_b, rel=1e-12)
        assert radii[i_s] == pytest.approx(r_s, rel=1e-12)
        cb, cs = _expected_corner(r_b, theta), _expected_corner(r_s, theta)
        for got, want in ((radii[ib] - radii[ib - 1], cb), (radii[ib + 1] - radii[ib], cb),
                          (radii[i_s] - radii[i_s - 1], cs), (radii[i_s + 1] - radii[i_s], cs)):
            assert got == pytest.approx(want, rel=1e-6)


@pytest.mark.parametrize("resolution", [1, 2])
def test_ring_growth_is_bounded(resolution: int) -> None:
    """Neighbouring cells along the ring lines differ by <= CORNER_GROWTH ** (1 / res)
    (the counts are found at resolution 1 and multiplied; 1e-9 for round-off)."""
    bound = CORNER_GROWTH ** (1.0 / resolution) * (1 + 1e-9)
    r_b, r_h = GEOM.bore_radius_m, GEOM.head_radius_m
    for radii in _radial_lines(_counts(LIFT, resolution)).values():
        ring = radii[radii >= 0.36 * r_b]  # bore ring (past the core square) .. head rim
        ring = ring[ring <= r_h * (1 + 1e-12)]
        h = np.diff(ring)
        q = h[1:] / h[:-1]
        assert np.max(np.maximum(q, 1 / q)) <= bound


def test_resolution_2_halves_the_corner_cells() -> None:
    lines = _radial_lines(_counts(LIFT, 2))
    theta = np.pi  # upstream: the smallest gap
    radii = lines[int(round(theta * 1e9))]
    ib = int(np.argmin(np.abs(radii - GEOM.bore_radius_m)))
    assert radii[ib + 1] - radii[ib] == pytest.approx(
        _expected_corner(GEOM.bore_radius_m, theta, 2), rel=1e-6)


def test_recess_top_cell_over_the_bore(refined: PolyMesh) -> None:
    """Over the bore (z0 = 0) the recess layers' top cell is half the corner cell of the
    local gap, 0.5 R w(x), at most the unrefined cell and at least the smallest."""
    p = refined.points
    r = np.hypot(p[:, 0] - GEOM.bore_axis_s_m, p[:, 1])
    top = p[(p[:, 2] == 0.0) & (r < 0.95 * GEOM.bore_radius_m)]
    below = {(round(x / 1e-12), round(y / 1e-12)): [] for x, y, _ in top}
    for x, y, z in p[(p[:, 2] < 0.0) & (r < 0.95 * GEOM.bore_radius_m)]:
        k = (round(x / 1e-12), round(y / 1e-12))
        if k in below:
            below[k].append(z)
    floor = 0.5 * R * float(reed_lower_z(GEOM.bore_axis_s_m - GEOM.seat_radius_m, GEOM,
                                         SHAPE_S_M, SHAPE_W * LIFT))
    for (kx, _ky), zs in below.items():
        w = float(reed_lower_z(kx * 1e-12, GEOM, SHAPE_S_M, SHAPE_W * LIFT))
        want = min(RECESS_TOP_CELL_M, max(floor, 0.5 * R * w))
        assert -max(zs) == pytest.approx(want, rel=1e-6)


@pytest.mark.parametrize("lift_m", [0.1e-3, 0.7e-3])
def test_counts_and_closed_cells(lift_m: float) -> None:
    m = _mesh(lift_m, 0.5)
    assert m.n_cells == predicted_n_cells(m.counts)
    edges = np.sort(np.stack([m.faces, np.roll(m.faces, -1, axis=1)], axis=-1), axis=-1)
    n_edges = np.unique(edges.reshape(-1, 2), axis=0).shape[0]
    assert m.points.shape[0] - n_edges + m.faces.shape[0] - m.n_cells == 1
    ni = m.neighbour.size
    p = m.points[m.faces]
    s = 0.5 * np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])
    total = np.zeros((m.n_cells, 3))
    np.add.at(total, m.owner, s)
    np.add.at(total, m.neighbour, -s[:ni])
    mag = np.zeros(m.n_cells)
    np.add.at(mag, m.owner, np.linalg.norm(s, axis=1))
    np.add.at(mag, m.neighbour, np.linalg.norm(s[:ni], axis=1))
    assert np.max(np.linalg.norm(total, axis=1) / mag) < 1e-9


def test_no_corner_below_the_land_cell_gives_the_unrefined_mesh() -> None:
    """R x the smallest gap above the land cell: nothing to refine, the same mesh."""
    lift = 0.7e-3
    smallest_gap = float(reed_lower_z(GEOM.bore_axis_s_m - GEOM.seat_radius_m, GEOM,
                                      SHAPE_S_M, SHAPE_W * lift))
    ratio = 1.01 * LAND_CELL_M / smallest_gap
    a, b = _mesh(lift, ratio), _mesh(lift, None)
    assert a.counts.corner is None
    assert np.array_equal(a.points, b.points) and np.array_equal(a.faces, b.faces)


def test_aspect_ratio_of_a_flat_box() -> None:
    """A 1 x 1 x 0.001 box: face-area sums 2 (z) over 0.002 (x, y) give 1000, checkMesh's
    definition; the hydraulic ratio (2.004 / 6 / 0.001^(2/3) = 33.4) is smaller."""
    x = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    pts = np.vstack([x, x + [0, 0, 1e-3]])
    faces = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6],
                      [3, 0, 4, 7]])
    box = PolyMesh(points=pts, faces=faces, owner=np.zeros(6, int),
                   neighbour=np.zeros(0, int), patch_sizes=(6,), n_cells=1, n_gap=1,
                   smallest_gap_m=1e-3, lift_m=1e-3, counts=mesh_counts(1))
    assert aspect_ratio(box) == pytest.approx([1000.0], rel=1e-12)


def test_a_mesh_checkmesh_would_fail_is_refused(tmp_path: Path, monkeypatch) -> None:
    """Above checkMesh's aspect ratio limit write_mesh raises (the limit lowered below the
    uniform 0.02 mm mesh's 195 here, to keep the test small)."""
    import rom.cfd.flapper3d.polymesh as pm

    monkeypatch.setattr(pm, "MAX_ASPECT_RATIO", 150.0)
    with pytest.raises(ValueError, match=r"aspect ratio 19\d > 150, which checkMesh fails"):
        write_mesh(GEOM, SHAPE_S_M, SHAPE_W * LIFT, tmp_path / "c", gap_cells=6)
    monkeypatch.setattr(pm, "MAX_ASPECT_RATIO", 1000.0)
    info = write_mesh(GEOM, SHAPE_S_M, SHAPE_W * LIFT, tmp_path / "d", gap_cells=6)
    assert 150.0 < info.max_aspect_ratio < 1000.0


# ---------------------------------------------------------------- the case


@pytest.fixture(scope="module")
def make_refined():
    return case_factory("flapper3d", load_scene("discharge-60bar"), corner_cell_ratio=R)


def test_case_ratio_is_checked() -> None:
    good = case_factory("flapper3d", load_scene("discharge-60bar"))(2e-4, 3e4)
    for bad in (0.0, 5.0, float("nan"), "0.25", True):
        with pytest.raises(ValueError, match="corner_cell_ratio") as info:
            replace(good, corner_cell_ratio=bad)
        assert repr(bad) in str(info.value)


def test_provenance_and_record(tmp_path: Path, make_refined) -> None:
    unrefined = case_factory("flapper3d", load_scene("discharge-60bar"))(2e-4, 3e4)
    case = make_refined(2e-4, 3e4)
    assert isinstance(case, Flapper3DCase) and case.corner_cell_ratio == R
    assert "corner_cell_ratio" not in unrefined.provenance()  # earlier batches still resume
    assert case.provenance() == unrefined.provenance().replace(
        f"max_iter={case.max_iter};", f"max_iter={case.max_iter} corner_cell_ratio=0.25;")
    d = case.render(tmp_path / "c")
    record = json.loads((d / "case.json").read_text())
    assert record["corner_cell_ratio"] == R
    lo, hi = record["corner_cell_m"]
    assert 0 < lo < hi <= LAND_CELL_M
    assert record["n_cells"] > predicted_n_cells(mesh_counts(1, case.gap_cells))
    again = load_case(d)
    assert again == case
    u = unrefined.render(tmp_path / "u")
    assert json.loads((u / "case.json").read_text())["corner_cell_m"] is None


# ---------------------------------------------------------------- OpenFOAM


@pytest.mark.openfoam
@pytest.mark.slow
@pytest.mark.parametrize("lift_m", [0.02e-3, 0.7e-3])
def test_checkmesh_refined(tmp_path: Path, make_refined, lift_m: float) -> None:
    """checkMesh passes on the refined mesh of the structural shape, with non-orthogonality
    and skewness within a budget of the uniform mesh's (measured uniform / refined at
    0.02 mm: 38.8 / 40.8 deg, 0.72 / 0.79; at 0.7 mm 39.7 / 39.7 deg, 0.72 / 0.81): 45
    deg keeps the non-orthogonal correction of the 'corrected' Laplacian far from the
    70 deg where OpenFOAM asks for limiting, and 1.0 is a quarter of its skewness limit."""
    if shutil.which("checkMesh") is None:
        pytest.fail("checkMesh is not on PATH: install OpenFOAM v1912 (Debian package "
                    "'openfoam') to run the openfoam-marked tests")
    case = make_refined(lift_m, 3e4)
    info = write_mesh(case.geometry, np.asarray(case.shape_s_m), np.asarray(case.shape_w_m),
                      tmp_path / "c", gap_cells=case.gap_cells, corner_cell_ratio=R)
    result = check_mesh(tmp_path / "c")
    assert result.ok, result.log[-3000:]
    assert result.n_cells == info.n_cells
    assert result.max_non_orthogonality_deg is not None
    assert result.max_non_orthogonality_deg < 45.0
    assert result.max_skewness is not None and result.max_skewness < 1.0


def test_uniform_results_are_not_taken_for_refined_ones(tmp_path: Path, make_refined) -> None:
    """A finished uniform case (the shipped table's batch) resumes an unrefined batch and
    is refused by a refined one, and the other way round."""
    from rom.cfd.batch.records import BatchError, CaseStatus, check_result, no_result

    scene = load_scene("discharge-60bar")
    uniform = case_factory("flapper3d", scene, max_iter=2500)(2e-4, 3e4)
    refined_case = case_factory("flapper3d", scene, max_iter=2500,
                                corner_cell_ratio=R)(2e-4, 3e4)
    done_uniform = no_result(uniform, CaseStatus.UNCONVERGED, "unconverged", kind="flapper3d",
                             provenance=uniform.provenance())
    done_refined = no_result(refined_case, CaseStatus.UNCONVERGED, "unconverged",
                             kind="flapper3d", provenance=refined_case.provenance())
    check_result(done_uniform, uniform, tmp_path / "L00_dp00")
    check_result(done_refined, refined_case, tmp_path / "L00_dp00")
    with pytest.raises(BatchError, match="different batch.*corner_cell_ratio=0.25"):
        check_result(done_uniform, refined_case, tmp_path / "L00_dp00")
    with pytest.raises(BatchError, match="different batch"):
        check_result(done_refined, uniform, tmp_path / "L00_dp00")
