"""The steady cases' fixed corner cell size (``corner_cell_m``, ``--corner-cell-m``): a
table's cases meshed as an FSI corner level, whose moving mesh keeps its initial lift's
corner cells at every lift."""

from __future__ import annotations

import argparse
import re
from dataclasses import replace
from pathlib import Path

import pytest

from rom.cfd.axisymmetric import AxisymmetricCase
from rom.cfd.axisymmetric_mesh import mesh_layout
from rom.cfd.batch.factory import case_factory
from rom.cfd.batch.records import BatchError
from rom.cfd.fsi.levels import LEVELS, fsi_case
from rom.cli_tables import add_tables_commands
from rom.scene import load_scene

_LAND_GAP = re.compile(r"hex \([\d ]+\) \((\d+) \d+ 1\) simpleGrading \(\(\(0\.5 0\.5 "
                       r"([\d.e+-]+)\).*  // gap column 1")

# corner-fine: a quarter of the 0.15 mm initial lift at resolution 1.4
_SIZE_M = 0.25 * 0.15e-3 / 1.4


def _first_cell(length: float, n: int, ratio: float) -> float:
    """First cell of ``n`` geometric cells over ``length`` with last/first ``ratio``."""
    q = ratio ** (1.0 / (n - 1))
    return length * (q - 1.0) / (q**n - 1.0)


@pytest.fixture(scope="module")
def scene():
    return load_scene("fsi-disk")


def _case(scene, lift_m: float, **kw) -> AxisymmetricCase:
    make = case_factory("axisymmetric", scene, resolution=1.4, scheme="linearUpwind", **kw)
    case = make(lift_m, 5.0e4)
    assert isinstance(case, AxisymmetricCase)
    return case


@pytest.mark.parametrize("lift_m", [6.0e-5, 4.5e-4])
def test_corner_cells_are_the_given_size_at_every_lift(tmp_path: Path, scene,
                                                        lift_m: float) -> None:
    """At the table's smallest and largest lift the corner cells are the given size, in
    the layout and in the rendered blockMeshDict (blockMesh's geometric series from the
    text's ratio and count gives the first cell back to the text's 6 digits)."""
    case = _case(scene, lift_m, corner_cell_m=_SIZE_M)
    layout = mesh_layout(case)
    assert layout.corner_cell_m == pytest.approx(_SIZE_M, rel=1e-12)
    bm = (case.render(tmp_path / "c") / "system" / "blockMeshDict").read_text()
    (nx, q), = _LAND_GAP.findall(bm)
    land_m = (case.seat_outer_diameter_m - case.bore_diameter_m) / 2.0
    assert _first_cell(0.5 * land_m, int(nx) // 2, float(q)) == pytest.approx(_SIZE_M,
                                                                              rel=1e-5)
    # a lift-scaled ratio would give a different corner at these lifts
    ratio = mesh_layout(_case(scene, lift_m, corner_cell_ratio=0.25)).corner_cell_m
    assert abs(ratio / _SIZE_M - 1.0) > 0.5


def test_steady_case_at_the_initial_lift_is_the_fsi_level_mesh(scene) -> None:
    """At the FSI case's initial lift the fixed size reproduces the corner-fine level's
    mesh block for block (the point of the option)."""
    fsi = fsi_case(scene, "corner-fine").base
    lvl = LEVELS["corner-fine"]
    assert lvl.corner_cell_ratio is not None
    size = lvl.corner_cell_ratio * fsi.lift_m / lvl.resolution
    steady = _case(scene, fsi.lift_m, corner_cell_m=size)
    assert mesh_layout(steady) == mesh_layout(fsi)
    assert mesh_layout(steady).n_cells == 5376


def test_recorded_in_the_provenance(scene) -> None:
    case = _case(scene, 1.0e-4, corner_cell_m=_SIZE_M)
    assert f"corner_cell_m={_SIZE_M:.6g}" in case.provenance()
    assert "corner_cell_m" not in _case(scene, 1.0e-4).provenance()


@pytest.mark.parametrize("bad", [0.0, -1.0e-5, float("nan"), 5.0e-7, 1.0e-4])
def test_bad_size_refused(scene, bad: float) -> None:
    """Zero, negative, NaN, below 1 um and above the land cell (1 mm / 14 = 71 um at
    resolution 1.4) are refused, naming the field and the allowed range."""
    with pytest.raises(ValueError, match="corner_cell_m"):
        _case(scene, 1.0e-4, corner_cell_m=bad)


def test_exclusive_with_the_ratio(scene) -> None:
    with pytest.raises(BatchError, match="--corner-cell-m .* --corner-cell-ratio"):
        case_factory("axisymmetric", scene, corner_cell_ratio=0.25, corner_cell_m=_SIZE_M)
    base = _case(scene, 1.0e-4, corner_cell_ratio=0.25)
    with pytest.raises(ValueError, match="not both"):
        replace(base, corner_cell_m=_SIZE_M)
    with pytest.raises(BatchError, match="only for --case axisymmetric"):
        case_factory("flapper3d", scene, corner_cell_m=_SIZE_M)


def test_cli_options_exclusive(capsys) -> None:
    parser = argparse.ArgumentParser(prog="flapper")
    add_tables_commands(parser.add_subparsers())
    args = parser.parse_args(["tables", "build", "--lifts", "1e-4", "--dp", "3e4",
                              "--corner-cell-m", "2.5e-5"])
    assert args.corner_cell_m == 2.5e-5 and args.corner_cell_ratio is None
    with pytest.raises(SystemExit):
        parser.parse_args(["tables", "build", "--lifts", "1e-4", "--dp", "3e4",
                           "--corner-cell-m", "2.5e-5", "--corner-cell-ratio", "0.25"])
    assert "not allowed with argument" in capsys.readouterr().err
