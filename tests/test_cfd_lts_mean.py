"""The LTS-mean rule of the CFD batch (``flapper tables build --lts-mean-max-spread``).

OpenFOAM is replaced by stand-ins (tests/cfd_fakes.py): the steady run ends unconverged
where told, with the spreads and window means a post-processing would give; the
time-accurate continuation returns given window statistics. The window means themselves
are checked on monitor files written here in OpenFOAM's format (rom.cfd.post).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from cfd_fakes import FakeSteadyRuns, fake_case, time_average

from rom import load_scene
from rom.cfd import lts_mean
from rom.cfd.averaging import AVERAGE_FILE, TimeAveraging
from rom.cfd.axisymmetric import AxisymmetricCase
from rom.cfd.batch.build import build_table
from rom.cfd.batch.records import BatchError, CaseStatus, read_result
from rom.cfd.batch.scheduler import run_batch
from rom.cfd.batch.table import assemble_table
from rom.cfd.post import post_process
from rom.tables.report import table_summary
from rom.tables.table_file import read_table, write_table
from rom.tables.trim import trim_table

RULE = 0.01
AVG = TimeAveraging(duration_s=3e-4, discard_s=1e-4, lts_mean_max_spread=RULE)
FLAT = {"mdot_in": 2e-3, "mdot_out": 3.0, "force": 4e-3}      # within RULE
RINGING = {"mdot_in": 5e-2, "mdot_out": 3.0, "force": 4e-3}   # the inlet is not flat


class FakeRuns(FakeSteadyRuns):
    """Unconverged steady runs for ``spreads`` (case name -> spreads), with window
    means 1.05e-3 kg/s and 0.85 N; a continuation returning an accepted average."""

    def __init__(self, spreads: dict[str, dict[str, float]]):
        super().__init__(set(spreads), solver_log=True)
        self.spreads = spreads
        self.average_calls: list[str] = []

    def install(self, monkeypatch: pytest.MonkeyPatch) -> None:
        import rom.cfd.post as cp
        import rom.cfd.time_average as cta

        self.install_steady(monkeypatch)

        def post(d, case):  # noqa: ANN001
            bad = d.name in self.spreads
            return SimpleNamespace(
                converged=not bad, reason="residual h 8.5e-03 >= 1e-04" if bad else "converged",
                mdot_in_kg_s=1.1e-3, mdot_out_kg_s=1.4e-3, force_n=0.8,
                pressure_star=np.linspace(1, 0, 51), spreads=self.spreads.get(d.name, {}),
                mdot_in_tail_kg_s=1.05e-3, force_tail_n=0.85, mdot_out_tail_kg_s=1.051e-3)

        async def average(steady_dir, dest, **kw):  # noqa: ANN001, ANN003
            self.average_calls.append(Path(steady_dir).name)
            Path(dest).mkdir(parents=True, exist_ok=True)
            avg = replace(time_average(), case_dir=str(dest))
            (Path(dest) / AVERAGE_FILE).write_text(json.dumps(asdict(avg)))
            return avg

        def p_star(d, case, s_m=None, *, field="p"):  # noqa: ANN001
            return np.linspace(1.0, 0.0, 51) * 0.9

        monkeypatch.setattr(cp, "post_process", post)
        monkeypatch.setattr(cp, "reed_pressure_star", p_star)
        monkeypatch.setattr(cta, "run_time_averaged_async", average)


def _table(res):  # noqa: ANN001, ANN202
    return assemble_table(res, geometry={"bore_diameter_m": 6e-3, "seat_outer_diameter_m": 8e-3},
                          gas="Nitrogen", T0_K=293.15, p1_pa=101325.0, solver="fake",
                          openfoam_version="none", provenance="test")


@pytest.mark.parametrize("value", [0.0, -1e-3, lts_mean.MAX_SPREAD_ALLOWED * 1.01, math.nan,
                                   True])
def test_the_rule_is_validated(value: float) -> None:
    with pytest.raises(ValueError, match=r"lts_mean_max_spread .*allowed a relative spread"):
        TimeAveraging(duration_s=3e-4, discard_s=1e-4, lts_mean_max_spread=value)


def test_the_rule_needs_the_time_average(tmp_path: Path) -> None:
    with pytest.raises(BatchError, match="--lts-mean-max-spread 0.01: needs --time-average-s"):
        build_table(load_scene("discharge-60bar"), lifts="2e-4", dp="3e4",
                    lts_mean_max_spread=0.01, work=str(tmp_path / "w"),
                    out=str(tmp_path / "t.h5"))


def test_accepts_only_a_flat_inlet_and_force_with_finite_means() -> None:
    def post(spreads, m=1e-3, f=0.9, m_out=1.001e-3):  # noqa: ANN001, ANN202
        return SimpleNamespace(spreads=spreads, mdot_in_tail_kg_s=m, force_tail_n=f,
                               mdot_out_tail_kg_s=m_out)

    assert lts_mean.accepts(post(FLAT), RULE)
    assert lts_mean.accepts(post({"mdot_in": RULE, "force": RULE}), RULE)  # at the bound
    assert not lts_mean.accepts(post(RINGING), RULE)
    assert not lts_mean.accepts(post({"mdot_in": 1e-3, "force": 2 * RULE}), RULE)
    assert not lts_mean.accepts(post(FLAT, m=math.nan), RULE)
    assert not lts_mean.accepts(post(FLAT, m=0.0), RULE)
    assert not lts_mean.accepts(post({}), RULE)  # no spreads: nothing says it is flat
    # inlet and outlet must balance as a converged run's do (BALANCE_TOL, 0.5 %): a flat
    # inlet with the outlet carrying 490 times as much (seen on the disk) is no solution
    assert lts_mean.accepts(post(FLAT, m_out=1.0049e-3), RULE)
    assert not lts_mean.accepts(post(FLAT, m_out=1.0051e-3), RULE)
    assert not lts_mean.accepts(post(FLAT, m_out=0.49), RULE)
    assert not lts_mean.accepts(post(FLAT, m_out=math.nan), RULE)


def test_a_flat_stalled_run_takes_its_means_and_a_ringing_one_is_averaged(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    fake = FakeRuns({"L00_dp00": FLAT, "L00_dp01": RINGING})
    fake.install(monkeypatch)
    res = run_batch(fake_case, [4e-4], [3e4, 6e4, 1e5], tmp_path, progress=False,
                    averaging=AVG)
    flat, ringing, steady = res[0]
    assert flat.case_status is CaseStatus.LTS_MEAN and flat.converged and flat.lts_mean
    assert not flat.time_averaged and flat.averaging == ""
    # the window means, not the last iteration's values; the valve's flow is the inlet's
    assert flat.mdot_in_kg_s == 1.05e-3 and flat.mdot_kg_s == 1.05e-3
    assert flat.force_n == 0.85
    assert flat.reason == ("LTS mean: inlet flow and force over the last 10 % of iterations, "
                           "spreads 2.0e-03 / 4.0e-03 <= 0.01, in/out 9.5e-04 (steady run: "
                           "residual h 8.5e-03 >= 1e-04)")
    # no time average for it; the ringing one got its own, and the next level continues
    # from the flat one's steady fields
    assert fake.average_calls == ["L00_dp01"]
    assert ringing.case_status is CaseStatus.TIME_AVERAGED and not ringing.lts_mean
    assert fake.steady_calls[0] == ("L00_dp00", "")
    assert fake.steady_calls[1][0] == "L00_dp01"
    assert fake.steady_calls[1][1].endswith("/L00_dp00")  # the case itself, not time_average
    assert steady.case_status is CaseStatus.CONVERGED
    # stored, and read back as it was (a resumed batch does not rerun it)
    assert read_result(tmp_path / "L00_dp00") == flat
    table = _table(res)
    assert table.converged.all()
    assert json.loads(table.attrs["lts_mean_points"]) == [[0, 0]]
    assert json.loads(table.attrs["time_averaged_points"]) == [[0, 1]]
    assert table.mdot_kg_s[0, 0] == 1.05e-3
    back = read_table(write_table(tmp_path / "t.h5", table))
    assert "of which LTS means: 1 (means of the steady run's last 10 %" in table_summary(back)


def test_trim_restates_the_lts_mean_points(tmp_path: Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    fake = FakeRuns({"L01_dp01": FLAT, "L00_dp00": {"mdot_in": 1.0, "force": 1.0}})
    fake.install(monkeypatch)
    res = run_batch(fake_case, [2e-4, 4e-4], [3e4, 6e4], tmp_path, progress=False,
                    averaging=AVG)
    # L00_dp00 unconverged (its average rejected): the trim drops lift row 0
    res[0][0] = replace(res[0][0], converged=False, status=CaseStatus.AVERAGE_REJECTED,
                        time_averaged=False)
    full = read_table(write_table(tmp_path / "full.h5", _table(res)), allow_unconverged=True)
    trimmed = trim_table(full)
    assert trimmed.lift_m.tolist() == [4e-4]
    assert json.loads(trimmed.attrs["lts_mean_points"]) == [[0, 1]]


def _series(path: Path, rows: list[str]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("# Time \tvalue\n" + "".join(rows))


def test_post_processing_gives_the_flatness_windows_means(tmp_path: Path) -> None:
    """Monitor files of 100 iterations: the window is the last max(2, 100 // 10) = 10, so
    the means are those of iterations 91-100, independent of the 90 before."""
    case = AxisymmetricCase(lift_m=0.2e-3, dp_pa=0.3e5, max_iter=1000)
    n = 100
    it = np.arange(1, n + 1)
    phi = np.where(it > 90, -1e-6 * (1 + 1e-3 * np.sin(it)), -5e-6)  # inlet: negative flux
    fy = np.where(it > 90, 0.02 * (1 + 2e-3 * np.cos(it)), 0.5)
    pp = tmp_path / "postProcessing"
    for name, sign in (("mdotIn", 1.0), ("mdotOut", -1.002)):  # the outlet: 0.2 % more
        _series(pp / name / "0" / "surfaceFieldValue.dat",
                [f"{i}\t{float(sign * p)!r}\n" for i, p in zip(it, phi, strict=True)])
    for name in ("reedForces", "reedLowerForces"):
        _series(pp / name / "0" / "force.dat",
                [f"{i}\t(0 {float(f)!r} 0)\t(0 {float(f)!r} 0)\t(0 0 0)\n"
                 for i, f in zip(it, fy, strict=True)])
    (tmp_path / "log.rhoPimpleFoam").write_text("Time = 1\nExecutionTime = 1 s\nEnd\n")
    post = post_process(tmp_path, case)
    scale = case.force_scale
    assert post.mdot_in_tail_kg_s == pytest.approx(-float(np.mean(phi[-10:])) * scale,
                                                   rel=1e-12)
    assert post.force_tail_n == pytest.approx(float(np.mean(fy[-10:])) * scale, rel=1e-12)
    # the outlet's window mean, positive (it leaves), over the same last tenth
    assert post.mdot_out_tail_kg_s == pytest.approx(
        1.002 * float(np.mean(-phi[-10:])) * scale, rel=1e-12)
    assert lts_mean.balance(post) == pytest.approx(2e-3, rel=1e-9)
    assert post.spreads["mdot_in"] < 3e-3 and post.spreads["force"] < 5e-3
    assert not post.converged  # no residuals in the log: the rule is what could accept it


def test_a_resumed_batch_applies_the_rule_to_the_runs_an_earlier_one_left(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A batch without averaging leaves the flat point unconverged; rerun with the rule,
    it is accepted from its stored monitors, neither rerun nor averaged."""
    fake = FakeRuns({"L00_dp00": FLAT})
    fake.install(monkeypatch)
    first = run_batch(fake_case, [4e-4], [3e4], tmp_path, progress=False)
    assert first[0][0].case_status is CaseStatus.UNCONVERGED
    again = run_batch(fake_case, [4e-4], [3e4], tmp_path, progress=False, averaging=AVG)
    assert again[0][0].case_status is CaseStatus.LTS_MEAN
    assert len(fake.steady_calls) == 1 and fake.average_calls == []
    assert read_result(tmp_path / "L00_dp00") == again[0][0]
