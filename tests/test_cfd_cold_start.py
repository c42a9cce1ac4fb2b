"""The LTS Courant number of a start from rest (``cold_start_max_co``).

The 3D case of the 3.8 mm valve at 0.02 mm (corner ratio 0.25, 158,048 cells) diverges
from rest at maxCo 0.5 in its 9th LTS iteration (the density predictor drains a cell of
the thin layer over the bore to rho < 0, tools/lts_density_check.py; the viscosity mu /
rho then raises a floating-point exception) and runs at 0.2; runs continued from a
solution keep the case's maxCo.  The real run is
marked openfoam + slow; the rest checks the setting and where the runner applies it.
"""

from __future__ import annotations

import asyncio
import shutil
from dataclasses import replace
from pathlib import Path

import pytest
from cfd_fakes import fake_runner_steps

import rom.cfd.run as cfd_run
from rom.cfd.axisymmetric import AxisymmetricCase
from rom.cfd.batch.factory import case_factory, load_case
from rom.cfd.settings import COLD_START_ITERATIONS
from rom.scene import load_scene


def _axi(**kw: object) -> AxisymmetricCase:
    args: dict[str, object] = {"lift_m": 2e-4, "dp_pa": 3e4, "max_iter": 10, **kw}
    return AxisymmetricCase(**args)  # type: ignore[arg-type]


def test_setting_is_checked_and_recorded_only_when_set(tmp_path: Path) -> None:
    """None keeps every earlier batch's provenance; a value above max_co, zero or NaN is
    refused naming the field; the value survives the case record."""
    assert "coldStartMaxCo" not in _axi().provenance()
    assert "maxCo=0.5 " in _axi(cold_start_max_co=0.2).provenance()
    assert (f"coldStartMaxCo=0.2 for {COLD_START_ITERATIONS} iterations"
            in _axi(cold_start_max_co=0.2).provenance())
    with pytest.raises(ValueError, match=r"cold_start_max_co must be in \(0, max_co=0.5\]"):
        _axi(cold_start_max_co=0.6)
    for bad in (0.0, float("nan")):
        with pytest.raises(ValueError, match="cold_start_max_co"):
            _axi(cold_start_max_co=bad)
    case = _axi(cold_start_max_co=0.2)
    d = case.render(tmp_path / "c")
    assert load_case(d) == case
    assert cfd_run.cold_start_max_co(d) == pytest.approx(0.2)
    assert cfd_run.cold_start_max_co(_axi().render(tmp_path / "plain")) is None


def test_factory_passes_it_to_both_case_kinds() -> None:
    scene = load_scene("discharge-60bar")
    for kind in ("axisymmetric", "flapper3d"):
        case = case_factory(kind, scene, cold_start_max_co=0.2)(2e-4, 3e4)  # type: ignore[arg-type]
        assert case.cold_start_max_co == pytest.approx(0.2)
        assert case_factory(kind, scene)(2e-4, 3e4).cold_start_max_co is None  # type: ignore[arg-type]


def _solver_courant(case_dir: Path, initial_from: Path | None, iterations: int,
                    monkeypatch: pytest.MonkeyPatch) -> list[float]:
    """maxCo in fvSolution when the solver starts and when it ends, the fake solver
    having written ``iterations`` rows of its inlet monitor (OpenFOAM steps faked)."""
    seen: list[float] = []

    async def solver(foam, cmd, **kw):  # noqa: ANN001
        start = float(foam.fv_solution["PIMPLE", "maxCo"])
        seen.append(start)
        mon = Path(foam.path) / "postProcessing" / "mdotIn" / "0"
        mon.mkdir(parents=True)
        rows = "".join(f"{i}\t-7.6e-4\n" for i in range(1, iterations + 1))
        (mon / "surfaceFieldValue.dat").write_text("# Time\tsum(phi)\n" + rows)
        for _ in range(50):  # a few of the runner's polls
            await asyncio.sleep(0.01)
            if float(foam.fv_solution["PIMPLE", "maxCo"]) != start:
                break
        seen.append(float(foam.fv_solution["PIMPLE", "maxCo"]))
        return 0

    fake_runner_steps(monkeypatch, solver)
    run = asyncio.run(cfd_run.run_case_async(case_dir, initial_from=initial_from,
                                             timeout_s=60, stop_when_converged=False))
    assert run.solver_returncode == 0 and len(seen) == 2
    return seen


def test_runner_uses_it_from_rest_for_the_first_iterations_only(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """From rest the solver starts at cold_start_max_co and gets the case's max_co back
    once COLD_START_ITERATIONS iterations are written, not before; continued from another
    case's fields (mapFields), or without the setting, it runs at max_co throughout."""
    case = _axi(cold_start_max_co=0.2)
    n = COLD_START_ITERATIONS
    assert _solver_courant(case.render(tmp_path / "cold"), None, n, monkeypatch) == [0.2, 0.5]
    assert _solver_courant(case.render(tmp_path / "early"), None, n - 1, monkeypatch) == [
        0.2, 0.2]
    src = tmp_path / "src"
    (src / "0").mkdir(parents=True)
    assert _solver_courant(case.render(tmp_path / "cont"), src, n, monkeypatch) == [0.5, 0.5]
    assert _solver_courant(_axi().render(tmp_path / "plain"), None, n, monkeypatch) == [
        0.5, 0.5]


@pytest.mark.openfoam
@pytest.mark.slow
def test_3d_small_lift_starts_from_rest_at_the_cold_courant(tmp_path: Path) -> None:
    """The 0.02 mm, 0.3 bar case of the 3.8 mm valve's 3D batch (corner ratio 0.25) runs
    30 LTS iterations from rest at cold_start_max_co 0.2 without a solver error (at 0.5
    it stops with a floating-point exception in iteration 9; the switch back to 0.5 after
    COLD_START_ITERATIONS is not reached here)."""
    if shutil.which("checkMesh") is None:
        pytest.fail("OpenFOAM v1912 is not installed (checkMesh not on PATH): install the "
                    "Debian package 'openfoam' (.ci/run does)")
    make = case_factory("flapper3d", load_scene("discharge-60bar"), corner_cell_ratio=0.25,
                        cold_start_max_co=0.2)
    case = replace(make(2e-5, 3e4), max_iter=30)
    run = cfd_run.run_case(case.render(tmp_path / "c"), timeout_s=1800,
                           stop_when_converged=False)
    log = run.logs["solver"].read_text()
    assert run.ok, log[-2000:]
    assert log.count("\nTime = ") == 30
    assert "maxCo 0.2;" in (run.case_dir / "system" / "fvSolution").read_text()


@pytest.mark.openfoam
@pytest.mark.slow
def test_solver_takes_the_case_courant_back_after_the_cold_start(tmp_path: Path) -> None:
    """rhoPimpleFoam re-reads fvSolution: the LTS flow time scale (1 / rDeltaT, which is
    proportional to maxCo) jumps by max_co / cold_start_max_co = 2.5 within one iteration
    once the runner writes maxCo back, after COLD_START_ITERATIONS iterations, and by no
    more than 1.5 per iteration in the 50 iterations before (a small axisymmetric case)."""
    if shutil.which("checkMesh") is None:
        pytest.fail("OpenFOAM v1912 is not installed (checkMesh not on PATH): install the "
                    "Debian package 'openfoam' (.ci/run does)")
    import re

    import numpy as np

    case = _axi(cold_start_max_co=0.2, max_iter=COLD_START_ITERATIONS + 150)
    run = cfd_run.run_case(case.render(tmp_path / "c"), timeout_s=900,
                           stop_when_converged=False)
    log = run.logs["solver"].read_text()
    assert run.ok, log[-2000:]
    scale = np.array([float(m) for m in
                      re.findall(r"^Flow time scale min/max = ([0-9.e+-]+),", log, re.M)])
    step = scale[1:] / scale[:-1]  # step[k]: from iteration k+1 to k+2
    n = COLD_START_ITERATIONS
    assert step[n - 51:n - 1].max() < 1.5
    jumps = np.flatnonzero(step > 1.5) + 2  # iteration whose scale jumped
    assert jumps.size >= 1 and jumps.min() > n, jumps
    assert step[jumps.min() - 2] == pytest.approx(2.5, rel=0.2)
    assert "maxCo 0.5;" in (run.case_dir / "system" / "fvSolution").read_text()
