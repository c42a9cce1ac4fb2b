"""The batch runner's time-averaged points (``flapper tables build --time-average-s``).

OpenFOAM is replaced by stand-ins (as in test_cfd_batch.py): the steady run ends
unconverged where told, and the time-accurate continuation returns given window
statistics.  The real continuation is tested in test_cfd_time_average.py (openfoam).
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

from rom.cfd.averaging import (
    AVERAGE_FILE,
    BALANCE_TOL,
    DRIFT_TOL,
    TimeAveraging,
    acceptance,
)
from rom.cfd.batch.records import BatchError
from rom.cfd.batch.scheduler import run_batch
from rom.cfd.batch.table import assemble_table
from rom.tables.report import plot_table, table_summary
from rom.tables.table_file import read_table, write_table

AVG = TimeAveraging(duration_s=3e-4, discard_s=1e-4)


_average = time_average


class FakeRuns(FakeSteadyRuns):
    """Steady runs that end unconverged for the names in ``steady_bad``, and a
    time-accurate continuation returning ``self.average`` (recording its calls)."""

    def __init__(self, steady_bad: set[str]):
        super().__init__(steady_bad, solver_log=True)
        self.average_calls: list[str] = []
        self.average = _average()

    def install(self, monkeypatch: pytest.MonkeyPatch) -> None:
        import rom.cfd.post as cp
        import rom.cfd.time_average as cta

        self.install_steady(monkeypatch)

        async def average(steady_dir, dest, **kw):  # noqa: ANN001, ANN003
            self.average_calls.append(Path(steady_dir).name)
            self.average_kw = kw
            (Path(dest) / "1e-4").mkdir(parents=True, exist_ok=True)  # a solution time
            avg = replace(self.average, case_dir=str(dest))
            (Path(dest) / AVERAGE_FILE).write_text(json.dumps(asdict(avg)))
            return avg

        def p_star(d, case, s_m=None, *, field="p"):  # noqa: ANN001
            assert field == "pMean" and Path(d).name == "time_average"
            return np.linspace(1.0, 0.0, 51) * 0.9

        monkeypatch.setattr(cp, "reed_pressure_star", p_star)
        monkeypatch.setattr(cta, "run_time_averaged_async", average)


_case = fake_case


def test_acceptance_criteria() -> None:
    assert acceptance(_average()) == []
    # raw means differ by 2 %, the stored mass accounts for it: accepted
    assert _average().balance > 3 * BALANCE_TOL
    bad = acceptance(_average(storage_kg_s=0.0))
    assert len(bad) == 1 and "inlet - outlet - storage" in bad[0]
    bad = acceptance(_average(mdot_in_rel_drift=2 * DRIFT_TOL))
    assert len(bad) == 1 and f"mdot_in drifts by {2 * DRIFT_TOL:+.2e}" in bad[0]
    bad = acceptance(_average(force_rel_drift=-2 * DRIFT_TOL))
    assert len(bad) == 1 and "force drifts" in bad[0]
    bad = acceptance(_average(completed=False, stop_reason="time step collapsed to 1e-17 s"))
    assert bad == ["time-accurate run did not reach its end time (time step collapsed to "
                   "1e-17 s)"]
    assert "storage term unknown" in acceptance(_average(storage_kg_s=math.nan))[0]
    assert "only 20 steps" in acceptance(_average(n_steps=20))[0]


@pytest.mark.parametrize(("kw", "match"), [
    ({"duration_s": 0.0}, "duration_s 0.0: allowed > 0"),
    ({"discard_s": 3e-4}, "discard_s 0.0003: allowed 0 <= discard_s < duration_s"),
    ({"max_co": 1.5}, r"max_co 1.5: allowed \(0, 1\]"),
])
def test_time_averaging_settings_are_validated(kw: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        TimeAveraging(**{"duration_s": 3e-4, "discard_s": 1e-4, **kw})


def test_unconverged_steady_case_is_rescued_by_an_accepted_average(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    fake = FakeRuns(steady_bad={"L00_dp00"})
    fake.install(monkeypatch)
    res = run_batch(_case, [4e-4], [3e4, 6e4], tmp_path, progress=False, averaging=AVG)
    first, second = res[0]
    assert first.converged and first.time_averaged and first.averaging == AVG.label()
    assert first.reason.startswith("time-averaged: window 0.0001-0.0003 s, 1500 steps")
    assert "steady run: residual h 8.5e-03" in first.reason
    # the point takes the window means, not the steady run's last values
    assert first.mdot_in_kg_s == 1.02e-3 and first.force_n == 0.9
    # the valve's flow is the inlet's mean (the plenum stores 2e-5 kg/s of it)
    assert first.mdot_kg_s == 1.02e-3
    np.testing.assert_allclose(first.pressure_star, np.linspace(0.9, 0.0, 51))
    assert first.wall_time_s == pytest.approx(60.0)
    # the next level continues from the time-accurate fields; it converged by itself
    assert fake.steady_calls == [("L00_dp00", ""), ("L00_dp01", "L00_dp00/time_average")]
    assert second.converged and not second.time_averaged and second.averaging == ""
    assert second.initial_from == "L00_dp00/time_average"
    assert fake.average_calls == ["L00_dp00"]
    stored = json.loads((tmp_path / "L00_dp00" / "result.json").read_text())
    assert stored["time_averaged"] is True and stored["converged"] is True
    table = assemble_table(res, geometry={"bore_diameter_m": 6e-3,
                                          "seat_outer_diameter_m": 8e-3}, gas="Nitrogen",
                           T0_K=293.15, p1_pa=101325.0, solver="fake",
                           openfoam_version="none", provenance="test")
    assert table.converged.all()
    assert json.loads(table.attrs["time_averaged_points"]) == [[0, 0]]
    assert table.attrs["time_averaging"].startswith(AVG.label())
    # an older result holding the mean of inlet and outlet is assembled from the inlet
    old = [[replace(res[0][0], mdot_kg_s=1.01e-3), res[0][1]]]
    old_table = assemble_table(old, geometry={"bore_diameter_m": 6e-3,
                                              "seat_outer_diameter_m": 8e-3}, gas="Nitrogen",
                               T0_K=293.15, p1_pa=101325.0, solver="fake",
                               openfoam_version="none", provenance="test")
    assert old_table.mdot_kg_s[0, 0] == 1.02e-3
    # the marks survive the file round trip and are shown
    back = read_table(write_table(tmp_path / "t.h5", table))
    assert json.loads(back.attrs["time_averaged_points"]) == [[0, 0]]
    assert f"of which time-averaged: 1 ({AVG.label()};" in table_summary(back)
    assert plot_table(back, tmp_path / "t.png").stat().st_size > 10_000


def test_rejected_average_leaves_the_point_unconverged(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    fake = FakeRuns(steady_bad={"L00_dp00"})
    fake.install(monkeypatch)
    fake.average = _average(mdot_in_rel_drift=0.02)
    res = run_batch(_case, [1e-4], [3e4, 6e4], tmp_path, progress=False, averaging=AVG)
    first = res[0][0]
    assert not first.converged and not first.time_averaged
    assert first.reason.startswith("time average not accepted: mdot_in drifts by +2.00e-02")
    assert first.averaging == AVG.label()
    # no converged start: the next level starts cold, and it is not averaged again
    assert fake.steady_calls[1] == ("L00_dp01", "")
    fake.average_calls.clear()
    run_batch(_case, [1e-4], [3e4, 6e4], tmp_path, progress=False, averaging=AVG)
    assert fake.average_calls == []


def test_reevaluate_judges_a_rejected_average_again_without_running_it(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import rom.cfd.averaging as ca

    fake = FakeRuns(steady_bad={"L00_dp00", "L00_dp01"})
    fake.install(monkeypatch)
    fake.average = _average(mdot_in_rel_drift=0.02)
    res = run_batch(_case, [1e-4], [3e4, 6e4], tmp_path, progress=False, averaging=AVG)
    assert [r.converged for r in res[0]] == [False, False]
    # the second level's window timed out: it lacks the end of its window
    timed_out = _average(mdot_in_rel_drift=0.02, completed=False,
                         stop_reason="timed out after 1800 s")
    (tmp_path / "L00_dp01" / "time_average" / AVERAGE_FILE).write_text(
        json.dumps(asdict(replace(timed_out, case_dir="x"))))
    second = json.loads((tmp_path / "L00_dp01" / "result.json").read_text())
    second["status"] = "time average timed out"
    (tmp_path / "L00_dp01" / "result.json").write_text(json.dumps(second))
    fake.steady_calls.clear()
    fake.average_calls.clear()
    # a criterion that now admits a 2 % drift (a change of the criteria)
    monkeypatch.setattr(ca, "DRIFT_TOL", 0.03)
    res = run_batch(_case, [1e-4], [3e4, 6e4], tmp_path, progress=False, averaging=AVG,
                    reevaluate=True)
    first, second_res = res[0]
    assert fake.steady_calls == [] and fake.average_calls == []  # nothing ran
    assert first.converged and first.time_averaged
    assert first.reason.startswith("time-averaged: window 0.0001-0.0003 s, 1500 steps, "
                                   "drift mdot_in +2.0e-02")
    assert first.reason.endswith("(steady run: residual h 8.5e-03 >= 1e-04)")
    assert first.mdot_kg_s == 1.02e-3 and first.force_n == 0.9
    assert first.wall_time_s == pytest.approx(60.0)  # steady 10 s + window 50 s, once
    assert json.loads((tmp_path / "L00_dp00" / "result.json").read_text())["converged"]
    assert not second_res.converged  # a timed-out window is not judged again


def test_resume_averages_what_an_earlier_batch_left_unconverged(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    fake = FakeRuns(steady_bad={"L00_dp00", "L01_dp00"})
    fake.install(monkeypatch)
    res = run_batch(_case, [1e-4, 2e-4], [3e4], tmp_path, progress=False)
    assert not res[0][0].converged and fake.average_calls == []
    fake.steady_calls.clear()
    res = run_batch(_case, [1e-4, 2e-4], [3e4], tmp_path, progress=False, averaging=AVG)
    assert fake.steady_calls == []  # the steady runs are kept
    assert sorted(fake.average_calls) == ["L00_dp00", "L01_dp00"]
    assert all(r.converged and r.time_averaged for row in res for r in row)
    # a third run with other averaging settings would mix two batches: refused
    with pytest.raises(BatchError, match="belongs to a different batch.*time average"):
        run_batch(_case, [1e-4, 2e-4], [3e4], tmp_path, progress=False,
                  averaging=TimeAveraging(6e-4, 2e-4))
    with pytest.raises(BatchError, match="no time average"):
        run_batch(_case, [1e-4, 2e-4], [3e4], tmp_path, progress=False)


def test_crashed_steady_case_is_not_averaged(tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    fake = FakeRuns(steady_bad=set())
    fake.install(monkeypatch)

    def make(lift: float, dp: float) -> SimpleNamespace:
        case = _case(lift, dp)

        def broken(d: Path) -> None:
            raise RuntimeError("blockMesh failed (code 1)")
        case.render = broken
        return case

    res = run_batch(make, [1e-4], [3e4], tmp_path, progress=False, averaging=AVG)
    assert res[0][0].reason.startswith("failed:") and fake.average_calls == []


def test_average_runs_where_the_batch_runs(tmp_path: Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """With --slurm the continuation is a Slurm job too, on the batch's --np ranks and
    with its timeout."""
    fake = FakeRuns(steady_bad={"L00_dp00"})
    fake.install(monkeypatch)
    run_batch(_case, [1e-4], [3e4], tmp_path, progress=False, averaging=AVG, slurm=True,
              timeout_s=900.0, n_procs=2)
    assert fake.average_kw["slurm"] is True and fake.average_kw["timeout_s"] == 900.0
    assert fake.average_kw["n_procs"] == 2
    assert fake.average_kw["duration_s"] == 3e-4 and fake.average_kw["discard_s"] == 1e-4


def test_timed_out_average_is_an_error_a_rerun_repeats(tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch,
                                                       capsys: pytest.CaptureFixture) -> None:
    """A time average cut by the timeout is an error, not a verdict on the point:
    --rerun-errors repeats the case (steady run, then the average); the progress bar
    counts the rerun once and ends at the number of cases."""
    from rom.cfd.batch.records import is_error

    fake = FakeRuns(steady_bad={"L00_dp00"})
    fake.install(monkeypatch)
    fake.average = _average(completed=False, stop_reason="timed out after 900 s")
    res = run_batch(_case, [1e-4], [3e4], tmp_path, progress=False, averaging=AVG)
    assert not res[0][0].converged and is_error(res[0][0]), res[0][0].reason
    fake.average = _average()
    res = run_batch(_case, [1e-4], [3e4], tmp_path, progress=True, averaging=AVG,
                    rerun_errors=True, reevaluate=True)
    assert res[0][0].converged and res[0][0].time_averaged
    assert [c[0] for c in fake.steady_calls] == ["L00_dp00", "L00_dp00"]
    err = capsys.readouterr().err
    assert "0/1" in err and "1/1" in err and "2/1" not in err


def test_reevaluated_case_is_counted_once(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                          capsys: pytest.CaptureFixture) -> None:
    """--reevaluate with averaging: a stored unconverged case is not counted as done
    up front, and is counted once when its new verdict is in (the bar ends at 1/1)."""
    import rom.cfd.post as cp

    fake = FakeRuns(steady_bad={"L00_dp00"})
    fake.install(monkeypatch)
    run_batch(_case, [1e-4], [3e4], tmp_path, progress=False)  # no averaging: unconverged
    monkeypatch.setattr(cp, "post_process", lambda d, case: SimpleNamespace(
        converged=True, reason="converged", mdot_in_kg_s=1.1e-3, mdot_out_kg_s=1.1e-3,
        force_n=0.8, pressure_star=np.linspace(1, 0, 51)))
    capsys.readouterr()
    res = run_batch(_case, [1e-4], [3e4], tmp_path, progress=True, averaging=AVG,
                    reevaluate=True)
    assert res[0][0].converged and fake.average_calls == []
    err = capsys.readouterr().err
    assert "0/1" in err and "1/1" in err


def test_a_restored_point_still_waiting_for_its_average_runs_again(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A result saved between a case's steady run and its time average (the batch writes
    the unconverged steady result first) and restored on another machine, without the
    fields, is not kept as final: the case runs again, steady run and average; a
    restored finished point is kept, and --reevaluate leaves restored results alone."""
    from rom.cfd.batch.persist import restore_results, save_results

    fake = FakeRuns(steady_bad={"L00_dp00"})
    fake.install(monkeypatch)
    run_batch(_case, [4e-4], [3e4, 6e4], tmp_path / "a", progress=False)  # no average yet
    save_results(tmp_path / "a", tmp_path / "saved")
    restore_results(tmp_path / "saved", tmp_path / "b")
    saved_text = (tmp_path / "saved" / "L00_dp01" / "result.json").read_text()
    res = run_batch(_case, [4e-4], [3e4, 6e4], tmp_path / "b", progress=False,
                    averaging=AVG, reevaluate=True)
    assert fake.steady_calls[-1] == ("L00_dp00", "")
    assert fake.average_calls == ["L00_dp00"]
    assert res[0][0].time_averaged and res[0][1].converged
    assert (tmp_path / "b" / "L00_dp01" / "result.json").read_text() == saved_text
