"""The FSI case's renderer (pure: dictionaries only, no OpenFOAM) and its scene checks."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from rom.cfd.fsi.case import FsiDiskCase, reed_probe_points, render_case
from rom.cfd.fsi.levels import LEVELS, fsi_case
from rom.scene import SceneError, load_scene


@pytest.fixture(scope="module")
def scene():
    return load_scene("fsi-disk")


def test_case_from_scene(scene) -> None:
    case = fsi_case(scene, "base")
    assert case.base.lift_m == scene.initial.bore_lift_m == scene.rigid_disk.rest_lift_m
    assert case.base.dp_pa == pytest.approx(151325.0 - scene.gas.ambient_pressure_pa)
    assert case.disk_mass_kg == scene.rigid_disk.mass_kg
    assert case.end_time_s == scene.run.duration_s
    # the steady tables' mesh settings at resolution 1, so the tables and the FSI agree
    assert case.base.resolution == 1 and case.base.gap_cells == 8 and case.base.land_cells == 10
    assert not case.base.is_transonic
    assert fsi_case(scene, "dt").max_co == LEVELS["dt"].max_co


def test_rendered_dictionaries(tmp_path: Path, scene) -> None:
    case = fsi_case(scene, "base")
    d = render_case(case, tmp_path / "c")
    for f in d.rglob("*"):
        if f.is_file() and f.name != "case.json":
            # every placeholder filled ('$' only in comments or OpenFOAM's own syntax)
            assert not re.search(r"\$[a-z_]+", f.read_text()), f
    pd = (d / "0" / "pointDisplacement").read_text()
    frac = 5.0 / 360.0
    mass = float(re.search(r"\n\s+mass\s+(\S+);", pd).group(1))
    k = float(re.search(r"stiffness\s+(\S+);", pd).group(1))
    assert mass == pytest.approx(scene.rigid_disk.mass_kg * frac, rel=1e-12)
    assert k == pytest.approx(scene.rigid_disk.stiffness_n_m * frac, rel=1e-12)
    # the spring is unloaded at the start: anchor one rest length below the centre
    cy = float(re.search(r"centreOfMass\s+\(0 (\S+) 0\)", pd).group(1))
    anchor = float(re.search(r"anchor\s+\(0 (\S+) 0\)", pd).group(1))
    rest = float(re.search(r"restLength\s+(\S+);", pd).group(1))
    assert cy == pytest.approx(case.base.lift_m + 0.5 * case.base.reed_thickness_m)
    assert cy - anchor == pytest.approx(rest, rel=1e-12)
    assert "sixDoFRigidBodyMotionConstraint line" in pd and "direction       (0 1 0)" in pd
    bm = (d / "system" / "blockMeshDict").read_text()
    assert re.search(r"\n    reed\n", bm) and "reedLower" not in bm  # one body, one patch
    dyn = (d / "constant" / "dynamicMeshDict").read_text()
    assert "displacementLaplacian" in dyn and "diffusivity uniform" in dyn
    cd = (d / "system" / "controlDict").read_text()
    assert re.search(r"endTime\s+0.002;", cd) and re.search(r"maxCo\s+2.0;", cd)
    assert "adjustTimeStep  yes" in cd and "patches         (reed);" in cd
    schemes = (d / "system" / "fvSchemes").read_text()
    assert "default         Euler;" in schemes
    # the reference's settings: second-order convection, the disk's step iterated (two
    # outer correctors that move the mesh: no one-step lag of the spring)
    assert "div(phi,U)      Gauss linearUpwind grad(U);" in schemes
    sol = (d / "system" / "fvSolution").read_text()
    assert "nOuterCorrectors  2;" in sol and "moveMeshOuterCorrectors yes;" in sol
    assert cd.count(f" {case.base.lift_m!r} 0)") == len(reed_probe_points(case)) // 2
    p = (d / "0" / "p").read_text()
    assert "p0              uniform 151325.0;" in p and "uniform 101325.0;" in p


def test_case_checks(scene) -> None:
    base = fsi_case(scene).base
    with pytest.raises(ValueError, match="max_co"):
        FsiDiskCase(base=base, disk_mass_kg=1e-4, spring_stiffness_n_m=1e4, max_co=0.0)
    with pytest.raises(ValueError, match="end_time_s"):
        FsiDiskCase(base=base, disk_mass_kg=1e-4, spring_stiffness_n_m=1e4, end_time_s=1.0)
    with pytest.raises(SceneError, match="rigid_disk.rest_lift_m"):
        fsi_case(scene.with_changes({"initial.bore_lift_m": 0.2e-3}))
    with pytest.raises(SceneError, match="prescribed"):
        fsi_case(scene.with_changes({"source.kind": "free"}))


def test_scene_keys_checked() -> None:
    sc = load_scene("fsi-disk")
    with pytest.raises(SceneError, match=r"rigid_disk.mass_kg = -1.0 .*allowed > 0"):
        sc.with_changes({"rigid_disk.mass_kg": -1.0})
    with pytest.raises(SceneError, match="rigid_disk.stiffness_n_m"):
        sc.with_changes({"rigid_disk.stiffness_n_m": 0.0})
