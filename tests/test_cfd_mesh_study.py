"""``flapper tables build --mesh-study``: the coarser meshes as resumable batches in the
table's work folder, and the per-point uncertainty they give.

The OpenFOAM steps are replaced by a stand-in whose mass flow and force follow known
power laws of the cell size, so the uncertainty the build stores can be checked exactly.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from rom.cfd.axisymmetric_mesh import mesh_layout
from rom.cfd.batch.factory import load_case
from rom.cfd.batch.mesh_study import mesh_study_dir, parse_mesh_study
from rom.cfd.batch.records import BatchError
from rom.scene import load_scene
from rom.tables.table_file import read_table
from rom.tables.uncertainty_schema import UncertaintyMethod

P_ALPHA, C_ALPHA = 0.8, 0.05  # mdot = m0 (1 + C h^p): alpha's order and amplitude
C_FORCE = 0.03  # force = F0 (1 - C + C h): first order


class PowerLawFoam:
    """Stands in for run and post: cells from the case's mesh layout, mass flow and force
    as power laws of the cell size h = (N_fine / N)^(1/2) relative to the resolution-1
    mesh of the same lift."""

    def __init__(self) -> None:
        self.ran: list[str] = []

    def install(self, monkeypatch: pytest.MonkeyPatch) -> None:
        import rom.cfd.batch.build as build
        import rom.cfd.post as cp
        import rom.cfd.run as cr

        async def run_case(d, *, initial_from, timeout_s, n_procs, slurm, **kw):
            self.ran.append(str(Path(d).relative_to(self.root)))
            (d / "log.rhoPimpleFoam").write_text("ok\n")
            return SimpleNamespace(ok=True, timed_out=False, solver_returncode=0,
                                   wall_time_s=36.0, n_cells=mesh_layout(load_case(d)).n_cells)

        def post(d, case):
            fine = mesh_layout(replace(case, resolution=1)).n_cells
            h = math.sqrt(fine / mesh_layout(case).n_cells)
            mdot = 3e-4 * case.lift_m / 1e-4 * (1.0 + C_ALPHA * h**P_ALPHA)
            force = 2e-5 * case.dp_pa * (1.0 - C_FORCE + C_FORCE * h)
            return SimpleNamespace(converged=True, reason="ok", mdot_in_kg_s=mdot,
                                   mdot_out_kg_s=mdot, force_n=force,
                                   pressure_star=np.linspace(1, 0, 51))

        monkeypatch.setattr(cr, "run_case_async", run_case)
        monkeypatch.setattr(cp, "post_process", post)
        monkeypatch.setattr(build, "openfoam_env", lambda: {})
        monkeypatch.setattr(build, "openfoam_version", lambda env: "v1912 (test)")


def _build(tmp_path: Path, study: str | None):
    from rom.cfd.batch.build import build_table

    return build_table(load_scene("discharge-60bar"), lifts=[1e-4, 3e-4], dp="3e4,6e4",
                       corner_cell_ratio=0.25, mesh_study=study, out=tmp_path / "t.h5",
                       work=tmp_path / "w", name="t", progress=False)


def test_mesh_study_stores_the_gci_of_known_power_laws(tmp_path, monkeypatch) -> None:
    fake = PowerLawFoam()
    fake.root = tmp_path / "w"
    fake.install(monkeypatch)
    built = _build(tmp_path, "0.707,0.5")
    assert built.mesh_study == (0.707, 0.5) and built.study_converged == (4, 4)
    assert built.n_with_uncertainty == 4
    assert built.core_hours == pytest.approx(4 * 36.0 / 3600)
    # the table's cases at the top, each study mesh in its own folder, same case names
    assert sorted(fake.ran) == sorted(
        [f"L0{i}_dp0{j}" for i in range(2) for j in range(2)]
        + [f"mesh_res{r}/L0{i}_dp0{j}" for r in ("0.5", "0.707")
           for i in range(2) for j in range(2)])
    t = read_table(built.table_path)
    u = t.uncertainty
    assert u is not None and u.resolutions == (1.0, 0.707, 0.5)
    assert (u.method["alpha"] == UncertaintyMethod.GCI).all()
    assert (u.method["c_pv"] == UncertaintyMethod.GCI).all()
    # h from the cell counts the runs reported (Celik eq. 1), not the nominal factor
    np.testing.assert_allclose(u.h_rel[..., 1] ** 2, u.n_cells[..., 0] / u.n_cells[..., 1])
    # order 0.8 recovered; the GCI is 1.25 x the exact error of the table's value:
    # alpha = a0 (1 + C h^p) at h = 1 is a0 (1 + C), its limit a0 (rel. error C / (1 + C))
    np.testing.assert_allclose(u.order["alpha"], P_ALPHA, rtol=1e-6)
    np.testing.assert_allclose(u.u["alpha"] / t.alpha, 1.25 * C_ALPHA / (1 + C_ALPHA),
                               rtol=1e-6)
    # c_pv is first order, the formal order: 1.25 x its exact error C F0
    np.testing.assert_allclose(u.order["c_pv"], 1.0, rtol=1e-6)
    np.testing.assert_allclose(u.u["c_pv"] / t.c_pv, 1.25 * C_FORCE, rtol=1e-6)
    # each study mesh left its own table
    coarse = read_table(mesh_study_dir(tmp_path / "w", 0.5) / "table.h5")
    np.testing.assert_array_equal(coarse.alpha, u.values["alpha"][..., 2])


def test_a_rerun_resumes_and_a_larger_study_reuses_finished_cases(tmp_path,
                                                                  monkeypatch) -> None:
    fake = PowerLawFoam()
    fake.root = tmp_path / "w"
    fake.install(monkeypatch)
    _build(tmp_path, None)  # the table alone, as the batch running now
    assert len(fake.ran) == 4 and read_table(tmp_path / "t.h5").uncertainty is None
    fake.ran.clear()
    _build(tmp_path, "0.707")  # adding a study later runs only the study's cases
    assert sorted(fake.ran) == [f"mesh_res0.707/L0{i}_dp0{j}" for i in range(2)
                                for j in range(2)]
    u = read_table(tmp_path / "t.h5").uncertainty
    assert u is not None and (u.method["alpha"] == UncertaintyMethod.TWO_MESH).all()
    fake.ran.clear()
    built = _build(tmp_path, "0.707,0.5")
    assert sorted(fake.ran) == [f"mesh_res0.5/L0{i}_dp0{j}" for i in range(2)
                                for j in range(2)]
    fake.ran.clear()
    _build(tmp_path, "0.707,0.5")
    assert fake.ran == []  # everything finished: nothing reruns
    u = read_table(built.table_path).uncertainty
    assert u is not None and (u.method["alpha"] == UncertaintyMethod.GCI).all()
    record = json.loads((mesh_study_dir(tmp_path / "w", 0.5) / "L00_dp00" /
                         "result.json").read_text())
    assert " resolution=0.5 " in record["provenance"]


@pytest.mark.parametrize(("value", "match"), [
    ("1", r"--mesh-study '1': 1.0 is not coarser than the table's --resolution 1"),
    ("0.5,0.5", "distinct"),
    ("0.1", r"allowed factors in \[0.25, 1\)"),
    ("a", "comma-separated"),
    ("", "distinct"),
])
def test_bad_mesh_study_is_refused(value: str, match: str) -> None:
    with pytest.raises(BatchError, match=match):
        parse_mesh_study(value, 1.0)


def test_bad_mesh_study_is_refused_before_anything_runs(tmp_path, monkeypatch) -> None:
    fake = PowerLawFoam()
    fake.root = tmp_path / "w"
    fake.install(monkeypatch)
    with pytest.raises(BatchError, match="--mesh-study"):
        _build(tmp_path, "2")
    assert fake.ran == [] and not (tmp_path / "w").exists()
    assert parse_mesh_study([0.5, 0.707], 1.0) == (0.707, 0.5)  # finest first


def test_logged_cpu_hours_sums_the_last_execution_time_of_every_kept_log(tmp_path) -> None:
    """Steady and time-averaged logs of each case and of its kept attempts, the last
    ExecutionTime of each (OpenFOAM writes it every iteration), times the ranks; the mesh
    study's folders are not this batch's."""
    from rom.cfd.batch.mesh_study import logged_cpu_hours

    def log(path, times) -> None:  # noqa: ANN001
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("".join(f"Time = {i}\nExecutionTime = {t} s  ClockTime = {2 * t} s\n"
                                for i, t in enumerate(times, 1)) + "End\n")

    log(tmp_path / "L00_dp00" / "log.rhoPimpleFoam", [1.5, 1800.0])
    log(tmp_path / "L00_dp00" / "time_average" / "log.rhoPimpleFoam", [3.0, 1800.0])
    log(tmp_path / "L00_dp01.unconverged" / "log.rhoPimpleFoam", [3600.0])
    log(tmp_path / "L01_dp00" / "log.blockMesh", [99999.0])  # not the solver's
    log(tmp_path / "mesh_res0.707" / "L00_dp00" / "log.rhoPimpleFoam", [99999.0])
    assert logged_cpu_hours(tmp_path) == pytest.approx(2.0, rel=1e-12)
    assert logged_cpu_hours(tmp_path, n_procs=2) == pytest.approx(4.0, rel=1e-12)
    assert logged_cpu_hours(tmp_path / "missing") == 0.0
