"""The FSI case's corner-refined mesh option (levels ``corner``, ``corner-half``,
``corner-fine``): the steady tables' corner grading reaches the moving-disk case's
blockMeshDict, with the cells the layout counts, and the case record reads back."""

from __future__ import annotations

import json
import math
import re
from dataclasses import replace
from pathlib import Path

import pytest

from rom.cfd.axisymmetric import AxisymmetricCase
from rom.cfd.axisymmetric_mesh import CORNER_GROWTH, mesh_layout
from rom.cfd.fsi.case import render_case
from rom.cfd.fsi.levels import LEVELS, fsi_case
from rom.scene import load_scene

_HEX = re.compile(r"hex \(([\d ]+)\) \((\d+) (\d+) 1\) simpleGrading \((.+) 1\)"
                  r"  // (\w+) column (\d)")


@pytest.fixture(scope="module")
def scene():
    return load_scene("fsi-disk")


def _first_cell(length: float, n: int, ratio: float) -> float:
    """First cell of ``n`` geometric cells over ``length`` with last/first ``ratio``."""
    if n == 1 or ratio == 1.0:
        return length / n
    q = ratio ** (1.0 / (n - 1))
    return length * (q - 1.0) / (q**n - 1.0)


def _blocks(bm: str) -> list[tuple[int, int, str, str, int]]:
    return [(int(nx), int(ny), grading, row, int(col))
            for _, nx, ny, grading, row, col in _HEX.findall(bm)]


@pytest.mark.parametrize("level", ["corner", "corner-half", "corner-fine"])
def test_corner_levels_refine_the_gap_corners(tmp_path: Path, scene, level: str) -> None:
    lvl = LEVELS[level]
    case = fsi_case(scene, level)
    assert case.base.corner_cell_ratio == lvl.corner_cell_ratio
    assert case.base.resolution == lvl.resolution
    # the reference's other settings are kept: only the mesh changes
    ref = fsi_case(scene, "base")
    assert case.base.scheme == ref.base.scheme and case.n_outer_correctors == 2
    assert case.max_co == ref.max_co
    layout = mesh_layout(case.base)
    corner_m = lvl.corner_cell_ratio * case.base.lift_m / lvl.resolution
    assert layout.corner_cell_m == pytest.approx(corner_m, rel=1e-12)
    # the gap keeps its uniform layers (the moving mesh stretches them evenly)
    assert layout.n_gap == mesh_layout(replace(case.base, corner_cell_ratio=None)).n_gap
    assert layout.grading_z["gap"] == 1.0

    bm = (render_case(case, tmp_path / level) / "system" / "blockMeshDict").read_text()
    blocks = _blocks(bm)
    assert len(blocks) == 12  # bore 1, recess 2, gap 4, thick 1, top 4
    # the blockMeshDict holds the cells the layout (and case.json) counts
    assert sum(nx * ny for nx, ny, *_ in blocks) == layout.n_cells
    record = json.loads((tmp_path / level / "case.json").read_text())
    assert record["n_cells"] == layout.n_cells

    # the land block of the gap row: two multi-graded halves whose cells at both ends
    # (the bore edge, the seat edge) are the corner size; blockMesh's geometric series
    # from the text's ratio and count gives them back to the text's 6 digits
    b = case.base
    land = (b.seat_outer_diameter_m - b.bore_diameter_m) / 2.0
    (nx, _, grading, _, _), = [blk for blk in blocks if blk[3] == "gap" and blk[4] == 1]
    radial, axial = grading.rsplit(" ", 1)
    assert axial == "1"  # uniform gap layers
    sections = re.findall(r"\(([\d.e+-]+) ([\d.e+-]+) ([\d.e+-]+)\)", radial)
    assert len(sections) == 2, grading
    (f1, c1, q1), (f2, c2, q2) = [tuple(map(float, s)) for s in sections]
    assert (f1, c1, f2, c2) == (0.5, 0.5, 0.5, 0.5)
    half = nx // 2
    assert _first_cell(0.5 * land, half, q1) == pytest.approx(corner_m, rel=1e-5)
    assert _first_cell(0.5 * land, half, 1.0 / q2) == pytest.approx(corner_m, rel=1e-5)
    # the growth away from the corners stays within the corner refinement's limit
    growth = q1 ** (1.0 / (half - 1))
    assert growth <= CORNER_GROWTH ** (1.0 / lvl.resolution) * (1.0 + 1e-6)
    # the bore column's radial cells and the bore's axial cells end at the corner size
    # at the bore edge (ratio last/first < 1: the fine cell at r_b, at z = 0)
    (nb, nbz, g_bore, _, _), = [blk for blk in blocks if blk[3] == "bore"]
    q_r, q_z = (float(v) for v in g_bore.split())
    last_r = _first_cell(b.bore_diameter_m / 2.0, nb, q_r) * q_r
    last_z = _first_cell(b.bore_length_m, nbz, q_z) * q_z
    assert last_r == pytest.approx(corner_m, rel=1e-5)
    assert last_z == pytest.approx(corner_m, rel=1e-5)


def test_corner_mesh_is_finer_than_the_unrefined_one(scene) -> None:
    """Counts of the shipped levels at the initial lift 0.15 mm (resolution 1: 1776 cells
    without corner refinement; corner 0.25: 37.5 um corner cells, 2748 cells)."""
    plain = mesh_layout(fsi_case(scene, "base").base)
    corner = mesh_layout(fsi_case(scene, "corner").base)
    half = mesh_layout(fsi_case(scene, "corner-half").base)
    assert plain.n_cells == 1776 and plain.corner_cell_m == pytest.approx(1e-4)
    assert corner.n_cells == 2748 and corner.corner_cell_m == pytest.approx(3.75e-5)
    assert half.n_cells > corner.n_cells > plain.n_cells
    assert half.corner_cell_m == pytest.approx(0.5 * corner.corner_cell_m)
    # the counts grow with the corner's refinement as a graded edge does: about
    # log(L / corner) / log(growth) cells per graded edge, not L / corner
    n_uniform = (4.0e-3 - 3.0e-3) / half.corner_cell_m
    assert half.n_r[1] < 0.5 * n_uniform


def test_case_record_round_trip(tmp_path: Path, scene) -> None:
    """case.json's ``base`` rebuilds the very case (with its corner ratio), so a history
    read from a run folder knows its mesh."""
    case = fsi_case(scene, "corner")
    render_case(case, tmp_path / "c")
    record = json.loads((tmp_path / "c" / "case.json").read_text())
    assert record["base"]["corner_cell_ratio"] == 0.25
    rebuilt = AxisymmetricCase(**record["base"])
    assert rebuilt == case.base
    assert mesh_layout(rebuilt) == mesh_layout(case.base)
    # and the unrefined reference keeps None (its mesh is unchanged by the option)
    plain = fsi_case(scene, "base")
    assert json.loads(json.dumps(plain.record()))["base"]["corner_cell_ratio"] is None
    assert mesh_layout(replace(plain.base, corner_cell_ratio=None)).n_cells == 1776


def test_corner_ratio_checked(scene) -> None:
    base = fsi_case(scene, "base").base
    with pytest.raises(ValueError, match=r"corner_cell_ratio must be None or in \[0.05, 4\]"):
        replace(base, corner_cell_ratio=0.01)
    assert math.isfinite(mesh_layout(replace(base, corner_cell_ratio=4.0)).corner_cell_m)
