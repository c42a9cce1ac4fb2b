"""flapper3d case: validation, rendering and one short real OpenFOAM run (marked)."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from rom.cfd.batch.factory import case_factory
from rom.cfd.flapper3d.case import N_SAMPLE_S, N_SAMPLE_Y, Flapper3DCase, sample_grid
from rom.cfd.post import post_process
from rom.cfd.run import run_case
from rom.scene import load_scene


@pytest.fixture(scope="module")
def make_case():
    return case_factory("flapper3d", load_scene("discharge-60bar"))


def test_case_takes_the_structural_shape(make_case) -> None:
    case = make_case(2e-4, 3e4)
    s, w = np.asarray(case.shape_s_m), np.asarray(case.shape_w_m)
    x_b = case.geometry.bore_axis_s_m
    assert np.interp(x_b, s, w) == pytest.approx(2e-4, rel=1e-3)
    assert np.all(w[s <= 6.359e-3] == 0.0)  # clamped over the retainer land
    assert np.all(np.diff(w) >= -1e-15)
    assert case.force_scale == 2.0 and case.force_component == 2


def test_bad_cases_are_refused(make_case) -> None:
    good = make_case(2e-4, 3e4)
    with pytest.raises(ValueError, match="it must equal lift_m"):
        Flapper3DCase(lift_m=3e-4, dp_pa=3e4, shape_s_m=good.shape_s_m,
                      shape_w_m=good.shape_w_m)
    with pytest.raises(ValueError, match="dp_pa must be a finite number > 0"):
        Flapper3DCase(lift_m=2e-4, dp_pa=-1.0, shape_s_m=good.shape_s_m,
                      shape_w_m=good.shape_w_m)
    with pytest.raises(ValueError, match="scheme must be one of"):
        Flapper3DCase(lift_m=2e-4, dp_pa=3e4, shape_s_m=good.shape_s_m,
                      shape_w_m=good.shape_w_m, scheme="QUICK")
    with pytest.raises(ValueError, match="wall_function must be one of .* got 'x'"):
        Flapper3DCase(lift_m=2e-4, dp_pa=3e4, shape_s_m=good.shape_s_m,
                      shape_w_m=good.shape_w_m, wall_function="x")


def test_render_writes_mesh_and_record(tmp_path: Path, make_case) -> None:
    case = make_case(2e-4, 3e4)
    d = case.render(tmp_path / "c")
    record = json.loads((d / "case.json").read_text())
    assert record["kind"] == "flapper3d" and record["mesh_commands"] == []
    assert (d / "constant" / "polyMesh" / "owner").is_file()
    faces = (d / "system" / "reedFaces").read_text()
    assert "patches     (reedLower)" in faces and "surfaceFormat   foam" in faces
    s, y = sample_grid(case.geometry)
    assert s.size == N_SAMPLE_S and y.size == N_SAMPLE_Y
    assert "symmetryPlane" in (d / "0" / "p").read_text()
    assert "nutkWallFunction;" in (d / "0" / "nut").read_text()


@pytest.mark.openfoam
@pytest.mark.slow
def test_short_real_run(tmp_path: Path, make_case) -> None:
    """300 LTS iterations at 0.2 mm, 0.3 bar: the whole 3D path runs and is physical."""
    if shutil.which("checkMesh") is None:
        pytest.fail("OpenFOAM v1912 is not installed (checkMesh not on PATH): install the "
                    "Debian package 'openfoam' (.ci/run does)")
    from dataclasses import replace

    case = replace(make_case(2e-4, 3e4), max_iter=300)
    run = run_case(case.render(tmp_path / "c"), timeout_s=900, stop_when_converged=False)
    assert run.ok, run.logs["solver"].read_text()[-2000:]
    post = post_process(run.case_dir, case)
    # 300 iterations is not converged; only the plumbing and the physics' sign are checked
    assert post.iterations == 300
    assert post.mdot_in_kg_s > 0 and post.force_n > 0
    c_pv = post.force_n / (math.pi / 4 * case.bore_diameter_m**2 * case.dp_pa)
    assert 0.5 < c_pv < 2.0
    p = np.asarray(post.pressure_star).reshape(N_SAMPLE_S, N_SAMPLE_Y)
    assert np.isfinite(p).all()
    s, _ = sample_grid(case.geometry)
    k = int(np.argmin(np.abs(s - case.geometry.bore_axis_s_m)))
    assert p[k, 0] == pytest.approx(1.0, abs=0.1)  # stagnation under the bore axis
    assert abs(p[0, -1]) < 0.05  # ambient far upstream beside the neck


def test_interrupted_render_leaves_no_case_folder(tmp_path: Path, make_case,
                                                  monkeypatch) -> None:
    """The polyMesh writer failing after the dictionaries: no half-rendered folder."""
    import rom.cfd.flapper3d.case as f3d

    def broken(*args: object, **kw: object) -> None:
        raise RuntimeError("interrupted while writing the mesh")

    monkeypatch.setattr(f3d, "write_mesh", broken)
    with pytest.raises(RuntimeError, match="interrupted"):
        make_case(2e-4, 3e4).render(tmp_path / "c")
    assert list(tmp_path.iterdir()) == []
