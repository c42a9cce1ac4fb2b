"""Tests for rom.cfd.axisymmetric / rom.cfd.post: validation, rendering, and one OpenFOAM run.

The ``openfoam``-marked test needs OpenFOAM v1912 (Debian package ``openfoam``); without
it the test FAILS with a clear message (it is not skipped): ``.ci/run`` installs it.
"""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path

import pytest
from CoolProp.CoolProp import PropsSI

from rom.cfd.axisymmetric import AxisymmetricCase, render_case
from rom.cfd.axisymmetric_mesh import mesh_layout
from rom.cfd.foam import OpenFoamMissing, openfoam_env
from rom.cfd.post import post_process
from rom.cfd.run import run_case


def _case(**kw: object) -> AxisymmetricCase:
    args: dict[str, object] = {"lift_m": 0.2e-3, "dp_pa": 0.3e5}
    args.update(kw)
    return AxisymmetricCase(**args)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("lift_m", 0.0),
        ("lift_m", -1e-4),
        ("lift_m", math.nan),
        ("lift_m", 5e-3),
        ("dp_pa", 0.0),
        ("dp_pa", math.inf),
        ("p1_pa", -1.0),
        ("T0_K", math.nan),
        ("wedge_deg", 10.0),
        ("resolution", 0),
        ("resolution", 0.2),
        ("resolution", 9),
        ("resolution", math.nan),
        ("resolution", True),
        ("gap_cells", 2),
        ("reed_thickness_m", 0.0),
        ("rdt_smoothing", 0.0),
        ("transonic", "yes"),
        ("scheme", "QUICK"),
        ("turbulence", "kEpsilon"),
        ("land_cells", 2),
        ("n_outer_correctors", 0),
        ("corner_cell_ratio", 0.0),
        ("corner_cell_ratio", 10.0),
        ("corner_cell_ratio", math.nan),
        ("wall_function", "nutLowRe"),
    ],
)
def test_validation_names_field_and_value(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field) as info:
        _case(**{field: value})
    assert repr(value) in str(info.value) or str(value) in str(info.value)


def test_validation_geometry_order() -> None:
    with pytest.raises(ValueError, match="seat_outer_diameter_m"):
        _case(seat_outer_diameter_m=5e-3)


def test_gap_cells_fixed_at_every_lift() -> None:
    for lift in (0.02e-3, 0.1e-3, 0.7e-3):
        for res in (1, 2):
            layout = mesh_layout(_case(lift_m=lift, resolution=res))
            assert layout.n_gap == 8 * res
            assert layout.z_m[3] == pytest.approx(lift)
    coarse = mesh_layout(_case()).n_cells
    assert 1000 < coarse < 5000
    assert mesh_layout(_case(resolution=2)).n_cells == pytest.approx(4 * coarse, rel=0.1)


def _corner_cells_m(layout) -> tuple[float, float, float]:  # noqa: ANN001
    """Sizes of the bore column's last radial cell, the land's first and last cells."""
    def first_last(length: float, n: int, grading: float) -> tuple[float, float]:
        q = grading ** (1.0 / (n - 1)) if n > 1 else 1.0
        first = length * (q - 1.0) / (q**n - 1.0) if q != 1.0 else length / n
        return first, first * q ** (n - 1)

    r = layout.r_m
    _, bore_last = first_last(r[1] - r[0], layout.n_r[0], layout.grading_r[0])
    land = layout.grading_r[1]
    half = layout.n_r[1] // 2
    land_first, _ = first_last(0.5 * (r[2] - r[1]), half, land[0][2])
    _, land_last = first_last(0.5 * (r[2] - r[1]), half, land[1][2])
    return bore_last, land_first, land_last


@pytest.mark.parametrize("ratio", [0.5, 0.25])
def test_corner_cells_scale_with_lift_and_resolution(ratio: float) -> None:
    # rel 1e-6: the expansion ratio is found by bisection to ~1e-12 of the edge length
    for lift in (0.02e-3, 0.038e-3, 0.1e-3):
        for res in (1, 2, 3):
            layout = mesh_layout(_case(lift_m=lift, resolution=res, corner_cell_ratio=ratio))
            want = ratio * lift / res
            for size in _corner_cells_m(layout):
                assert size == pytest.approx(want, rel=1e-6)
            assert layout.n_gap == 8 * res
    # a resolution series refines the same distribution: counts scale with the factor
    one = mesh_layout(_case(lift_m=0.038e-3, corner_cell_ratio=ratio))
    two = mesh_layout(_case(lift_m=0.038e-3, corner_cell_ratio=ratio, resolution=2))
    assert two.n_r == tuple(2 * n for n in one.n_r)
    assert two.n_z == {k: 2 * n for k, n in one.n_z.items()}
    # the growth from the corner stays within CORNER_GROWTH (1.15 per cell)
    land_q = one.grading_r[1][0][2] ** (1.0 / (one.n_r[1] // 2 - 1))
    assert 1.0 < land_q <= 1.15 + 1e-9


@pytest.mark.parametrize("res", [0.5, 0.707])
def test_fractional_resolution_coarsens_every_block(res: float) -> None:
    """A mesh study's coarser meshes: every count is the resolution-1 count times the
    factor rounded half up, the corner cells are exactly ``ratio * lift / res``, and the
    slab's cells go as res**2 up to that rounding (half a cell on blocks of 2 to 20
    cells; measured 0.98-1.07 of res**2 at 0.02-0.8 mm, default and 3.8 mm bores)."""
    for lift in (0.02e-3, 0.1e-3, 0.7e-3):
        one = mesh_layout(_case(lift_m=lift, corner_cell_ratio=0.25))
        c = mesh_layout(_case(lift_m=lift, corner_cell_ratio=0.25, resolution=res))
        assert c.n_z == {k: math.floor(n * res + 0.5) for k, n in one.n_z.items()}
        assert c.corner_cell_m == pytest.approx(one.corner_cell_m / res, rel=1e-12)
        assert 0.85 < c.n_cells / (one.n_cells * res**2) < 1.15
    # an integer resolution is the earlier batches' mesh, and its provenance text too
    assert mesh_layout(_case(resolution=2.0)) == mesh_layout(_case(resolution=2))
    assert "resolution=1 " in _case(resolution=1.0).provenance()
    assert "resolution=0.707 " in _case(resolution=0.707).provenance()


@pytest.mark.openfoam
@pytest.mark.parametrize(("lift_m", "res"), [(0.02e-3, 0.5), (0.7e-3, 0.707)])
def test_fractional_resolution_meshes_with_openfoam(tmp_path: Path, lift_m: float,
                                                    res: float) -> None:
    """blockMesh, extrudeMesh and checkMesh accept the coarser meshes of a mesh study."""
    import subprocess

    from rom.cfd.checkmesh import parse_check_mesh
    from rom.cfd.foam import openfoam_env

    case = _case(lift_m=lift_m, corner_cell_ratio=0.25, resolution=res, scheme="upwind")
    d = render_case(case, tmp_path / "case")
    env = openfoam_env()
    for cmd in (["blockMesh"], ["extrudeMesh"]):
        done = subprocess.run(cmd, cwd=d, env=env, capture_output=True, text=True, check=False)
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    done = subprocess.run(["checkMesh", "-constant"], cwd=d, env=env, capture_output=True,
                          text=True, check=False)
    result = parse_check_mesh(done.stdout, done.returncode)
    assert result.ok, done.stdout[-3000:]
    assert result.n_cells == mesh_layout(case).n_cells


def test_corner_refinement_capped_at_the_land_cell() -> None:
    # 0.5 * 0.7 mm > 0.1 mm land cell: the unrefined mesh, cell for cell
    for lift in (0.2e-3, 0.7e-3):
        assert mesh_layout(_case(lift_m=lift, corner_cell_ratio=0.5)) == mesh_layout(
            _case(lift_m=lift))
    # provenance only names the ratio when set (resume checks compare provenance)
    assert "corner" not in _case().provenance()
    assert "corner_cell_ratio=0.5" in _case(corner_cell_ratio=0.5).provenance()


def test_corner_refinement_renders_multigrading(tmp_path: Path) -> None:
    dest = render_case(_case(lift_m=0.038e-3, corner_cell_ratio=0.5), tmp_path / "case")
    text = (dest / "system" / "blockMeshDict").read_text()
    assert re.search(r"simpleGrading \(\(\(0\.5 0\.5 [0-9.]+\) \(0\.5 0\.5 [0-9.]+\)\)", text)


def test_gap_row_fans_out_in_the_plenum(tmp_path: Path) -> None:
    case = _case(lift_m=0.02e-3)
    layout = mesh_layout(case)
    z_rim, z_out = layout.z_m, layout.z_out_m
    assert len(z_out) == len(z_rim) and z_out[1] == z_rim[1] and z_out[5] == z_rim[5]
    assert all(a < b for a, b in zip(z_out, z_out[1:], strict=False))
    # the thin gap row at the rim is coarse at the outlet radius
    assert (z_out[3] - z_out[2]) > 20.0 * (z_rim[3] - z_rim[2])
    assert z_out[2] > z_rim[1] and z_out[4] < z_rim[5]
    bmd = (render_case(case, tmp_path / "case") / "system" / "blockMeshDict").read_text()
    assert f"{case.plenum_radius_m:.9e} {z_out[3]:.9e}" in bmd


def test_geometry_matches_provisional_table() -> None:
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "tools" / "make_provisional_table.py"
    spec = importlib.util.spec_from_file_location("make_provisional_table", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    geo = _case().geometry()
    for key in ("bore_diameter_m", "seat_outer_diameter_m", "reed_head_diameter_m"):
        assert geo[key] == pytest.approx(float(module.GEOMETRY[key]))


def test_render_substitutes_everything(tmp_path: Path) -> None:
    case = _case(lift_m=0.0371e-3)
    dest = render_case(case, tmp_path / "case")
    for rel in (
        "system/blockMeshDict", "system/extrudeMeshDict", "system/controlDict",
        "system/fvSchemes", "system/fvSolution", "constant/thermophysicalProperties",
        "constant/turbulenceProperties", "0/p", "0/U", "0/T", "0/k", "0/omega", "0/nut",
        "0/alphat", "case.json",
    ):
        assert (dest / rel).is_file(), rel
    for f in dest.rglob("*"):
        if f.is_file():
            assert not re.search(r"\$\{?[A-Za-z_]", f.read_text()), f"placeholder left in {f}"
    bmd = (dest / "system" / "blockMeshDict").read_text()
    assert "3.710000000e-05" in bmd
    assert "101325.0" in (dest / "0" / "p").read_text()
    fv = (dest / "system" / "fvSolution").read_text()
    assert f"pMax              {2.0 * case.p0_pa!r};" in fv  # absolute, not pMaxFactor
    assert not re.search(r"^\s*pMaxFactor", fv, flags=re.M) and "GAMG" in fv  # 0.3 bar
    assert "runTimeModifiable true;" in (dest / "system" / "controlDict").read_text()
    assert str(case.p0_pa) in (dest / "0" / "p").read_text()
    thermo = (dest / "constant" / "thermophysicalProperties").read_text()
    assert "28.0134" in thermo
    with pytest.raises(FileExistsError):
        render_case(case, dest)


def test_transonic_uses_asymmetric_p_solver(tmp_path: Path) -> None:
    case = _case(dp_pa=2.0e5)
    assert case.is_transonic
    fv = (render_case(case, tmp_path / "case") / "system" / "fvSolution").read_text()
    assert "transonic         yes;" in fv
    assert "PBiCGStab" in fv.split("pFinal")[1].split("}")[0]


def test_scheme_and_turbulence_are_rendered_and_recorded(tmp_path: Path) -> None:
    import json

    case = _case(scheme="upwind", turbulence="laminar", n_outer_correctors=3, land_cells=40)
    assert not case.second_order
    dest = render_case(case, tmp_path / "case")
    schemes = (dest / "system" / "fvSchemes").read_text()
    assert re.search(r"div\(phi,U\)\s+Gauss upwind;", schemes)
    assert re.search(r"div\(phi,h\)\s+Gauss upwind;", schemes)
    assert "nOuterCorrectors  3;" in (dest / "system" / "fvSolution").read_text()
    turb = (dest / "constant" / "turbulenceProperties").read_text()
    assert re.search(r"^simulationType\s+laminar;", turb, flags=re.M)
    record = json.loads((dest / "case.json").read_text())
    assert record["scheme"] == "upwind" and record["turbulence"] == "laminar"
    assert "scheme=upwind" in record["provenance"]
    assert mesh_layout(case).n_r[1] == 40
    default = _case()
    assert default.second_order and "linearUpwind" in default.provenance()
    assert mesh_layout(default).n_r[1] == 10


def test_wall_function_is_rendered_and_recorded(tmp_path: Path) -> None:
    import json

    nut = (render_case(_case(), tmp_path / "default") / "0" / "nut").read_text()
    assert re.search(r"\(boreWall\|seat\|plate\|reed\.\*\)\"\s*\{\s*type\s+nutkWallFunction;", nut)
    # the default leaves the provenance as earlier batches recorded it (resume checks)
    assert "wall_function" not in _case().provenance()
    dest = render_case(_case(wall_function="spalding"), tmp_path / "spalding")
    nut = (dest / "0" / "nut").read_text()
    assert "nutUSpaldingWallFunction;" in nut and "nutkWallFunction" not in nut
    record = json.loads((dest / "case.json").read_text())
    assert record["wall_function"] == "spalding"
    assert record["provenance"].endswith("wall_function=spalding")


def test_template_is_read_once(tmp_path: Path) -> None:
    """A batch renders the templates it loaded with its code, not an edited working tree."""
    from rom.cfd.template import read_template, write_template

    (tmp_path / "t" / "0").mkdir(parents=True)
    (tmp_path / "t" / "0" / "nut").write_text("type $nut_wall;\n")
    files = read_template(tmp_path / "t")
    (tmp_path / "t" / "0" / "nut").write_text("type $new_placeholder;\n")
    write_template(files, {"nut_wall": "nutkWallFunction"}, tmp_path / "case")
    assert (tmp_path / "case" / "0" / "nut").read_text() == "type nutkWallFunction;\n"


def test_openfoam_missing_is_clear(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PATH", "/nonexistent")
    with pytest.raises(OpenFoamMissing, match="blockMesh"):
        openfoam_env()


def _isentropic_mass_flux(p0: float, p1: float, t0: float) -> float:
    """Isentropic nozzle mass flux from (p0, t0) to max(p1, critical) (CoolProp)."""
    s0 = PropsSI("S", "P", p0, "T", t0, "Nitrogen")
    h0 = PropsSI("H", "P", p0, "T", t0, "Nitrogen")
    best = 0.0
    for i in range(201):
        pt = p1 + (p0 - p1) * i / 200
        h = PropsSI("H", "P", pt, "S", s0, "Nitrogen")
        rho = PropsSI("D", "P", pt, "S", s0, "Nitrogen")
        best = max(best, rho * math.sqrt(max(2.0 * (h0 - h), 0.0)))
    return best


@pytest.mark.openfoam
@pytest.mark.slow
def test_coarse_case_end_to_end(tmp_path: Path) -> None:
    if shutil.which("blockMesh") is None:
        pytest.fail(
            "OpenFOAM v1912 is not installed (blockMesh not on PATH): install the Debian "
            "package 'openfoam' (.ci/run does) to run the openfoam-marked tests"
        )
    case = _case(lift_m=0.2e-3, dp_pa=0.3e5, max_iter=1000)
    run = run_case(render_case(case, tmp_path / "case"), timeout_s=600)
    assert run.ok, f"solver failed, see {run.logs['solver']}"
    assert run.n_cells == mesh_layout(case).n_cells
    post = post_process(run.case_dir, case)
    assert post.converged, post.reason
    assert post.mdot_out_kg_s == pytest.approx(post.mdot_in_kg_s, rel=5e-3)
    a_curtain = math.pi * case.bore_diameter_m * case.lift_m
    g = _isentropic_mass_flux(case.p0_pa, case.p1_pa, case.T0_K)
    assert 0.4 <= post.mdot_in_kg_s / (a_curtain * g) <= 1.0
    c_pv = post.force_n / (math.pi / 4.0 * case.bore_diameter_m**2 * case.dp_pa)
    assert 0.8 <= c_pv <= 2.0
    p_star = post.pressure_star
    assert p_star.shape == (51,)
    assert p_star[0] == pytest.approx(1.0, abs=0.05)  # stagnation on the axis
    assert abs(p_star[-1]) < 0.05  # ambient beyond the disk rim
    # stopped early (runTimeModifiable, stopAt writeNow) once the criteria held
    assert run.stopped_early
    assert 200 <= post.iterations < 1000

    # A neighbouring lift started from these fields (tables build --retry-failed across
    # lifts): mapFields interpolates between the two meshes, and the run converges to the
    # solution a start from rest gives, within twice the flatness criterion of the mass
    # flow (1e-3; measured 5e-5 in mass flow, 1.7e-4 in force), in fewer iterations
    # (measured 678 against 931).
    near = _case(lift_m=0.15e-3, dp_pa=0.3e5, max_iter=2000)  # cold start: 931 measured
    run2 = run_case(render_case(near, tmp_path / "near"), initial_from=run.case_dir,
                    timeout_s=600)
    assert run2.ok, f"solver failed, see {run2.logs['solver']}"
    assert "mapFields" in (run2.case_dir / "log.mapFields").read_text()
    mapped = post_process(run2.case_dir, near)
    cold = post_process(run_case(render_case(near, tmp_path / "cold"), timeout_s=600).case_dir,
                        near)
    assert mapped.converged and cold.converged, (mapped.reason, cold.reason)
    assert mapped.mdot_in_kg_s == pytest.approx(cold.mdot_in_kg_s, rel=2e-3)
    assert mapped.force_n == pytest.approx(cold.force_n, rel=2e-3)
    assert mapped.iterations < cold.iterations


def test_render_is_atomic_at_the_folder_level(tmp_path: Path, monkeypatch) -> None:
    """A render that fails half-way leaves no case folder (and no temporary one); an
    empty destination is filled, a non-empty one refused."""
    import rom.cfd.axisymmetric as axi

    def broken(case: AxisymmetricCase) -> str:
        raise RuntimeError("interrupted after the template files")

    with monkeypatch.context() as m:
        m.setattr(axi, "_case_json", broken)
        with pytest.raises(RuntimeError, match="interrupted"):
            render_case(_case(), tmp_path / "case")
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "empty").mkdir()
    dest = render_case(_case(), tmp_path / "empty")
    assert (dest / "case.json").is_file() and (dest / "system" / "controlDict").is_file()
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine\n")
    with pytest.raises(FileExistsError, match="not an empty folder"):
        render_case(_case(), tmp_path / "other")
    assert [p.name for p in (tmp_path / "other").iterdir()] == ["notes.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty", "other"]


def test_case_defaults_are_the_settings_constants() -> None:
    """Each default scheme is defined once (rom.cfd.settings); behaviour unchanged:
    axisymmetric cases built directly are second order, batches and flapper3d first."""
    import inspect
    from dataclasses import fields

    from rom.cfd.batch.build import build_table
    from rom.cfd.batch.factory import case_factory
    from rom.cfd.flapper3d.case import Flapper3DCase
    from rom.cfd.settings import (
        DEFAULT_SCHEME,
        DEFAULT_TURBULENCE,
        SECOND_ORDER_SCHEME,
        SolverSettings,
    )

    assert (SECOND_ORDER_SCHEME, DEFAULT_SCHEME) == ("linearUpwind", "upwind")
    assert _case().scheme == SolverSettings.scheme == SECOND_ORDER_SCHEME
    defaults = {f.name: f.default for f in fields(Flapper3DCase)}
    assert defaults["scheme"] == DEFAULT_SCHEME
    for fn in (case_factory, build_table):
        params = inspect.signature(fn).parameters
        assert params["scheme"].default == DEFAULT_SCHEME, fn
        assert params["turbulence"].default == DEFAULT_TURBULENCE, fn
    assert _case().turbulence == DEFAULT_TURBULENCE
