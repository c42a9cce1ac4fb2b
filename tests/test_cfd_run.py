"""Running cases through foamlib (rom.cfd.run): MPI decomposition, Slurm, input errors.

The ``openfoam``-marked tests run the real OpenFOAM v1912 binaries on the coarse
axisymmetric case (about 1.8k cells); they FAIL, not skip, without OpenFOAM.
"""

from __future__ import annotations

import os
import shutil
import stat
from pathlib import Path

import pytest

from rom.cfd.axisymmetric import AxisymmetricCase, render_case
from rom.cfd.batch.scheduler import run_batch
from rom.cfd.commands import SlurmMissing
from rom.cfd.post import post_process
from rom.cfd.run import run_case


def _need_openfoam() -> None:
    if shutil.which("blockMesh") is None:
        pytest.fail("OpenFOAM v1912 is not installed (blockMesh not on PATH): install the "
                    "Debian package 'openfoam' (.ci/run does) to run the openfoam-marked tests")


def test_bad_n_procs_and_timeout(tmp_path: Path) -> None:
    case = render_case(AxisymmetricCase(lift_m=2e-4, dp_pa=3e4), tmp_path / "c")
    with pytest.raises(ValueError, match="n_procs must be an int >= 1, got 0"):
        run_case(case, timeout_s=10, n_procs=0)
    with pytest.raises(ValueError, match="timeout_s must be > 0"):
        run_case(case, timeout_s=0)


def test_slurm_without_slurm_is_clear(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # no Slurm, also where tools/test.sh installed it (OpenFOAM, beside it in /usr/bin,
    # stays visible: it is checked first)
    which = shutil.which
    monkeypatch.setattr(shutil, "which", lambda cmd, *a, **k: None if cmd == "salloc"
                        else which(cmd, *a, **k))
    case = render_case(AxisymmetricCase(lift_m=2e-4, dp_pa=3e4), tmp_path / "c")
    with pytest.raises(SlurmMissing, match="salloc is not on PATH"):
        run_case(case, timeout_s=10, slurm=True)


@pytest.mark.openfoam
@pytest.mark.slow
def test_mpi_run_matches_serial(tmp_path: Path) -> None:
    """--np 2: decomposePar + mpiexec + reconstructPar give the serial answer."""
    _need_openfoam()
    case = AxisymmetricCase(lift_m=2e-4, dp_pa=3e4, scheme="upwind", max_iter=1500)
    serial = run_case(render_case(case, tmp_path / "serial"), timeout_s=600)
    mpi = run_case(render_case(case, tmp_path / "mpi"), timeout_s=600, n_procs=2)
    assert serial.ok and mpi.ok, (serial, mpi)
    assert mpi.n_procs == 2
    assert "nProcs : 2" in mpi.logs["solver"].read_text()
    assert not list((tmp_path / "mpi").glob("processor*"))  # reconstructed and cleaned
    p_s, p_m = post_process(serial.case_dir, case), post_process(mpi.case_dir, case)
    assert p_s.converged and p_m.converged, (p_s.reason, p_m.reason)
    # both are converged to the same discrete solution; the decomposition changes only
    # the linear solvers' round-off path, so the outputs agree far inside the 0.1 %
    # flatness criterion
    assert p_m.mdot_in_kg_s == pytest.approx(p_s.mdot_in_kg_s, rel=2e-3)
    assert p_m.force_n == pytest.approx(p_s.force_n, rel=2e-3)


_FAKE_SALLOC = """#!/bin/sh
# stand-in for Slurm's salloc/srun on a machine without Slurm: log, drop options, run
echo "$(basename "$0") $*" >> "{log}"
while [ $# -gt 0 ]; do
  case "$1" in
    -n|--job-name|-N|-p|-t) shift 2 ;;
    -*) shift ;;
    *) break ;;
  esac
done
exec "$@"
"""


@pytest.mark.openfoam
@pytest.mark.slow
def test_slurm_batch_goes_through_salloc(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                         ) -> None:
    """--slurm: every OpenFOAM command of a batch is launched with salloc (and srun)."""
    _need_openfoam()
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    log = tmp_path / "slurm.log"
    for name in ("salloc", "srun"):
        f = bin_dir / name
        f.write_text(_FAKE_SALLOC.format(log=log))
        f.chmod(f.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")

    def make(lift: float, dp: float) -> AxisymmetricCase:
        return AxisymmetricCase(lift_m=lift, dp_pa=dp, scheme="upwind", max_iter=1500)

    res = run_batch(make, [2e-4], [3e4], tmp_path / "work", jobs=1, slurm=True,
                    timeout_s=600, progress=False)
    assert res[0][0].converged, res[0][0].reason
    calls = log.read_text().splitlines()
    assert any(c.startswith("salloc -n 1 --job-name foamlib srun blockMesh") for c in calls)
    assert any("rhoPimpleFoam" in c for c in calls if c.startswith("salloc"))
