"""A drifting time average continued to a longer window on ``--retry-failed``
(rom.cfd.averaging.extended_end_s, rom.cfd.batch.extension, rom.cfd.time_average_extension).

The decision logic and the batch's handling are tested with OpenFOAM replaced by
stand-ins (as in test_cfd_batch_average.py); the restart itself on a small mesh case
(marked ``openfoam``).
"""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import pytest
from cfd_fakes import FakeSteadyRuns, fake_case, time_average

from rom.cfd.averaging import (
    AVERAGE_FILE,
    DRIFT_TOL,
    MAX_WINDOW_FACTOR,
    TimeAverage,
    TimeAveraging,
    defects,
    extended_end_s,
    read_average,
)
from rom.cfd.batch.records import CaseStatus, legacy_window, read_result
from rom.cfd.batch.scheduler import run_batch
from rom.cfd.batch.table import assemble_table
from rom.cfd.time_average import merged_series

AVG = TimeAveraging(duration_s=3e-4, discard_s=1e-4)
DRIFTING = 1.7 * DRIFT_TOL  # the 1.7 % of the shipped table's 0.05 mm, 9 bar point


_average = time_average


# -- the decision ---------------------------------------------------------------------

def test_only_a_drifting_window_is_extended_and_it_doubles_up_to_the_maximum() -> None:
    # 0.2 ms window [0.1, 0.3] ms drifting: continued to [0.1, 0.5] ms, then [0.1, 0.9]
    assert extended_end_s(_average(mdot_in_rel_drift=DRIFTING), AVG) == pytest.approx(5e-4)
    assert extended_end_s(_average(mdot_in_rel_drift=DRIFTING, duration_s=5e-4),
                          AVG) == pytest.approx(9e-4)
    # the force drifting alone, or both: the same
    assert extended_end_s(_average(force_rel_drift=-DRIFTING), AVG) == pytest.approx(5e-4)
    # the longest window (4 x 0.2 ms) is not extended again
    assert MAX_WINDOW_FACTOR == 4.0
    assert extended_end_s(_average(mdot_in_rel_drift=DRIFTING, duration_s=9e-4), AVG) is None
    # a maximum that is not a power of two: the last step is cut to it
    three = TimeAveraging(3e-4, 1e-4, max_window_factor=3.0)
    assert extended_end_s(_average(mdot_in_rel_drift=DRIFTING, duration_s=5e-4),
                          three) == pytest.approx(7e-4)
    # factor 1: never extended
    assert extended_end_s(_average(mdot_in_rel_drift=DRIFTING),
                          TimeAveraging(3e-4, 1e-4, max_window_factor=1.0)) is None


@pytest.mark.parametrize("kw", [
    {},  # accepted: nothing to extend
    {"storage_kg_s": 0.0},  # unbalanced
    {"completed": False, "stop_reason": "timed out after 7200 s"},
    {"n_steps": 20},
    {"storage_kg_s": float("nan")},
    {"mdot_in_kg_s": float("nan")},
])
def test_any_other_defect_is_not_cured_by_a_longer_window(kw: dict) -> None:
    avg = _average(**{"mdot_in_rel_drift": DRIFTING, **kw}) if kw else _average()
    assert extended_end_s(avg, AVG) is None


def test_acceptance_itself_is_unchanged_by_the_window() -> None:
    """The limit is the same for every window: a long window that drifts by the same
    amount is rejected for the same reason."""
    short = defects(_average(mdot_in_rel_drift=DRIFTING))
    long = defects(_average(mdot_in_rel_drift=DRIFTING, duration_s=9e-4))
    assert short == long == {"mdot_in drift": f"mdot_in drifts by {DRIFTING:+.2e} over the "
                                              f"window (|drift| >= {DRIFT_TOL:.0e})"}
    # another batch's discard is not this batch's window to extend
    assert extended_end_s(_average(mdot_in_rel_drift=DRIFTING, discard_s=5e-5), AVG) is None


@pytest.mark.parametrize("factor", [0.5, float("inf"), True, "2"])
def test_max_window_factor_is_validated(factor: object) -> None:
    with pytest.raises(ValueError, match=f"max_window_factor {factor!r}: allowed a finite "
                                         "number >= 1"):
        TimeAveraging(3e-4, 1e-4, max_window_factor=factor)  # type: ignore[arg-type]


def test_the_label_does_not_change_so_earlier_batches_resume() -> None:
    assert AVG.label() == "time average 0.0001-0.0003 s, Euler, maxCo 1"
    assert TimeAveraging(3e-4, 1e-4, max_window_factor=2.0).label() == AVG.label()


def test_window_of_a_label() -> None:
    assert legacy_window(AVG.label()) == [1e-4, 3e-4]
    assert legacy_window(TimeAveraging(4e-5, 1e-5).label()) == [1e-5, 4e-5]
    assert legacy_window("") == []


def test_pieces_of_a_restarted_run_are_joined(tmp_path: Path) -> None:
    """Each piece cuts the earlier ones at its start: rows the stopped piece wrote after
    its last write time (0.3 here) are replaced by those of the piece restarted there."""
    for start, rows in (("0", [(0.1, 1.0), (0.2, 2.0), (0.3, 3.0), (0.35, 9.0)]),
                        ("0.3", [(0.35, 3.5), (0.4, 4.0)])):
        f = tmp_path / start / "surfaceFieldValue.dat"
        f.parent.mkdir()
        f.write_text("# Time sum(phi)\n" + "".join(f"{t} {v}\n" for t, v in rows))
    (tmp_path / "notatime").mkdir()
    got = merged_series(tmp_path, "surfaceFieldValue.dat")
    np.testing.assert_array_equal(got, [[0.1, 1.0], [0.2, 2.0], [0.3, 3.0], [0.35, 3.5],
                                        [0.4, 4.0]])
    assert merged_series(tmp_path / "missing", "x.dat").shape == (0, 2)


# -- the batch --------------------------------------------------------------------------

class FakeRuns(FakeSteadyRuns):
    """Steady runs unconverged for ``steady_bad``; a first time average returning
    ``self.first``, continuations returning ``self.longer[end]`` (calls recorded)."""

    def __init__(self, steady_bad: set[str]):
        super().__init__(steady_bad)
        self.first = _average(mdot_in_rel_drift=DRIFTING)
        self.longer: dict[float, TimeAverage] = {}
        self.extensions: list[tuple[str, float]] = []

    def install(self, monkeypatch: pytest.MonkeyPatch) -> None:
        import rom.cfd.post as cp
        import rom.cfd.time_average as cta
        import rom.cfd.time_average_extension as cte

        self.install_steady(monkeypatch)

        def store(dest: Path, avg: TimeAverage) -> TimeAverage:
            dest.mkdir(parents=True, exist_ok=True)
            avg = replace(avg, case_dir=str(dest))
            (dest / AVERAGE_FILE).write_text(json.dumps(asdict(avg)))
            return avg

        async def average(steady_dir, dest, **kw):  # noqa: ANN001, ANN003
            return store(Path(dest), self.first)

        async def extend(dest, *, end_s, **kw):  # noqa: ANN001, ANN003
            old = read_average(dest)
            assert old is not None
            self.extensions.append((Path(dest).parent.name, end_s))
            new = replace(self.longer[round(end_s, 12)], duration_s=end_s,
                          wall_time_s=old.wall_time_s + 40.0,
                          continued_from_s=[*old.continued_from_s, old.duration_s])
            return store(Path(dest), new)

        def p_star(d, case, s_m=None, *, field="p"):  # noqa: ANN001
            return np.linspace(1.0, 0.0, 51) * 0.9

        monkeypatch.setattr(cp, "reed_pressure_star", p_star)
        monkeypatch.setattr(cta, "run_time_averaged_async", average)
        monkeypatch.setattr(cte, "extend_time_averaged_async", extend)


_case = fake_case


def _table(results: list) -> object:
    return assemble_table(results, geometry={"bore_diameter_m": 6e-3,
                                             "seat_outer_diameter_m": 8e-3}, gas="Nitrogen",
                          T0_K=293.15, p1_pa=101325.0, solver="fake",
                          openfoam_version="none", provenance="test")


def test_retry_continues_a_drifting_average_and_records_its_window(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    fake = FakeRuns(steady_bad={"L00_dp00"})
    fake.install(monkeypatch)
    res = run_batch(_case, [1e-4], [3e4, 6e4], tmp_path, progress=False, averaging=AVG)
    assert res[0][0].case_status is CaseStatus.AVERAGE_REJECTED
    assert res[0][0].window_s == [1e-4, 3e-4] and fake.extensions == []
    # the 0.4 ms window still drifts (1.2 %), the 0.8 ms one does not
    fake.longer = {5e-4: _average(mdot_in_rel_drift=1.2 * DRIFT_TOL, n_steps=3000),
                   9e-4: _average(mdot_in_rel_drift=0.3 * DRIFT_TOL, n_steps=6000,
                                  mdot_in_kg_s=1.03e-3, mdot_out_kg_s=1.01e-3)}
    fake.steady_calls.clear()
    res = run_batch(_case, [1e-4], [3e4, 6e4], tmp_path, progress=False, averaging=AVG,
                    retry_failed=True)
    point = res[0][0]
    # continued, not rerun: no steady run, no new start, no kept attempt
    assert fake.steady_calls == []
    assert fake.extensions == [("L00_dp00", pytest.approx(5e-4)),
                               ("L00_dp00", pytest.approx(9e-4))]
    assert not (tmp_path / "L00_dp00.unconverged").exists()
    assert point.converged and point.case_status is CaseStatus.TIME_AVERAGED
    assert point.window_s == pytest.approx([1e-4, 9e-4])
    assert point.averaging == AVG.label()  # the batch's setting: a resume is not refused
    assert point.reason.startswith("time-averaged: window 0.0001-0.0009 s, continued from "
                                   "0.0005 s, 6000 steps")
    assert point.reason.endswith(" (steady run: residual h 8.5e-03 >= 1e-04)")
    assert point.mdot_kg_s == 1.03e-3
    assert point.wall_time_s == pytest.approx(10.0 + 50.0 + 2 * 40.0)
    stored = read_result(tmp_path / "L00_dp00")
    assert stored is not None and stored.window_s == pytest.approx([1e-4, 9e-4])
    table = _table(res)
    assert json.loads(table.attrs["time_average_windows"]) == [[0, 0, 1e-4, 9e-4]]
    assert "longer one (drift alone failed the first): [0, 0] 0.0001-0.0009 s" in (
        table.attrs["time_averaging"])
    # a resume of the batch keeps it as it is
    fake.extensions.clear()
    again = run_batch(_case, [1e-4], [3e4, 6e4], tmp_path, progress=False, averaging=AVG,
                      retry_failed=True)
    assert fake.extensions == [] and again[0][0] == point


def test_a_window_drifting_at_the_longest_stays_rejected(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    fake = FakeRuns(steady_bad={"L00_dp00"})
    fake.install(monkeypatch)
    run_batch(_case, [1e-4], [3e4], tmp_path, progress=False, averaging=AVG)
    fake.longer = {5e-4: _average(mdot_in_rel_drift=DRIFTING),
                   9e-4: _average(mdot_in_rel_drift=DRIFTING)}
    res = run_batch(_case, [1e-4], [3e4], tmp_path, progress=False, averaging=AVG,
                    retry_failed=True)
    point = res[0][0]
    assert len(fake.extensions) == 2
    assert point.case_status is CaseStatus.AVERAGE_REJECTED
    assert point.window_s == pytest.approx([1e-4, 9e-4])
    assert point.reason.startswith("time average not accepted: mdot_in drifts by +1.70e-02")
    assert point.reason.endswith("; steady run: residual h 8.5e-03 >= 1e-04)")


def test_an_unbalanced_average_is_retried_from_another_start_not_extended(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    fake = FakeRuns(steady_bad={"L00_dp00"})
    fake.install(monkeypatch)
    fake.first = _average(mdot_in_rel_drift=DRIFTING, storage_kg_s=0.0)
    run_batch(_case, [1e-4], [3e4, 6e4], tmp_path, progress=False, averaging=AVG)
    fake.steady_calls.clear()
    run_batch(_case, [1e-4], [3e4, 6e4], tmp_path, progress=False, averaging=AVG,
              retry_failed=True)
    assert fake.extensions == []
    assert [(n, Path(s).name) for n, s in fake.steady_calls] == [("L00_dp00", "L00_dp01")]


def _failed_after_two_drifting_attempts(tmp_path: Path, fake: FakeRuns) -> None:
    """The shipped table's 0.05 mm points: drifting averages kept as ``.unconverged``
    (1.76 %) and ``.unconverged.2`` (1.67 %), and a last attempt that failed in
    mapFields."""
    run_batch(_case, [1e-4], [3e4], tmp_path, progress=False, averaging=AVG)
    d = tmp_path / "L00_dp00"
    first = read_result(d)
    assert first is not None
    d.rename(tmp_path / "L00_dp00.unconverged")
    shutil.copytree(tmp_path / "L00_dp00.unconverged", tmp_path / "L00_dp00.unconverged.2")
    for name, drift, start in (("L00_dp00.unconverged", 1.76e-2, "L00_dp01"),
                               ("L00_dp00.unconverged.2", 1.67e-2, "L01_dp00")):
        (tmp_path / name / "result.json").write_text(json.dumps(asdict(
            replace(first, initial_from=start))))
        ta = tmp_path / name / "time_average" / AVERAGE_FILE
        ta.write_text(json.dumps(asdict(_average(mdot_in_rel_drift=drift))))
    d.mkdir()
    failed = replace(first, status=CaseStatus.FAILED, converged=False, averaging="", window_s=[],
                     reason="failed: RuntimeError: mapFields failed (code -11)",
                     initial_from="L02_dp00/time_average", tried_from=["L00_dp01", "L01_dp00"])
    (d / "result.json").write_text(json.dumps(asdict(failed)))


def test_a_drifting_earlier_attempt_is_continued_when_the_last_one_failed(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The attempt with the smaller drift is copied back and continued; the failed one
    is kept; no start is repeated."""
    fake = FakeRuns(steady_bad={"L00_dp00"})
    fake.install(monkeypatch)
    _failed_after_two_drifting_attempts(tmp_path, fake)
    fake.longer = {5e-4: _average(mdot_in_rel_drift=0.4 * DRIFT_TOL)}
    res = run_batch(_case, [1e-4], [3e4], tmp_path, progress=False, averaging=AVG,
                    retry_failed=True)
    point = res[0][0]
    assert fake.steady_calls == [("L00_dp00", "")]  # the first batch's steady run only
    assert fake.extensions == [("L00_dp00", pytest.approx(5e-4))]
    assert point.converged and point.window_s == pytest.approx([1e-4, 5e-4])
    assert ", continues the average of L00_dp00.unconverged.2" in point.reason
    assert point.continues == "L00_dp00.unconverged.2"
    assert point.initial_from == "L01_dp00"
    assert set(point.tried_from) == {"L00_dp01", "L01_dp00", "L02_dp00"}
    # the failed attempt is kept, the earlier ones are unchanged
    kept = read_result(tmp_path / "L00_dp00.unconverged.3")
    assert kept is not None and kept.case_status is CaseStatus.FAILED
    assert read_average(tmp_path / "L00_dp00.unconverged.2" / "time_average").duration_s == (
        3e-4)


def test_an_earlier_attempt_is_continued_once(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Continued to the longest window and still drifting, the copy stays rejected; the
    kept original (unchanged, so still qualifying) is not continued again, neither by the
    batch's second retry pass nor by a later batch, and the other kept attempt is not
    taken up instead."""
    fake = FakeRuns(steady_bad={"L00_dp00"})
    fake.install(monkeypatch)
    _failed_after_two_drifting_attempts(tmp_path, fake)
    fake.longer = {5e-4: _average(mdot_in_rel_drift=DRIFTING),
                   9e-4: _average(mdot_in_rel_drift=DRIFTING)}
    for _ in range(2):
        res = run_batch(_case, [1e-4], [3e4], tmp_path, progress=False, averaging=AVG,
                        retry_failed=True)
    assert fake.extensions == [("L00_dp00", pytest.approx(5e-4)),
                               ("L00_dp00", pytest.approx(9e-4))]
    assert res[0][0].case_status is CaseStatus.AVERAGE_REJECTED
    assert res[0][0].window_s == pytest.approx([1e-4, 9e-4])
    assert not (tmp_path / "L00_dp00.unconverged.4").exists()


def test_a_failing_continuation_is_an_error_not_a_result(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import rom.cfd.time_average_extension as cte
    from rom.cfd.batch.records import is_error

    fake = FakeRuns(steady_bad={"L00_dp00"})
    fake.install(monkeypatch)
    run_batch(_case, [1e-4], [3e4], tmp_path, progress=False, averaging=AVG)

    async def broken(dest, **kw):  # noqa: ANN001, ANN003
        raise RuntimeError("solver exit code 1")

    monkeypatch.setattr(cte, "extend_time_averaged_async", broken)
    res = run_batch(_case, [1e-4], [3e4], tmp_path, progress=False, averaging=AVG,
                    retry_failed=True)
    point = res[0][0]
    assert point.case_status is CaseStatus.AVERAGE_FAILED and is_error(point)
    assert point.reason.startswith("time average failed: continuation to 0.0005 s: "
                                   "RuntimeError: solver exit code 1")


# -- the restart in OpenFOAM ---------------------------------------------------------------

def _fo_total_time(case_dir: Path, time: str) -> float:
    """The averaging time fieldAverage stored for p at ``time``."""
    from foamlib import FoamFile

    props = FoamFile(case_dir / time / "uniform" / "functionObjects"
                     / "functionObjectProperties")
    return float(props["pAverage"]["p"]["totalTime"])  # type: ignore[index]


@pytest.mark.openfoam
@pytest.mark.slow
def test_a_continued_average_restarts_from_its_latest_time(tmp_path: Path) -> None:
    """A window continued from 40 to 70 us equals the window of one run to 70 us from the
    same start: the restart takes up the last time step and the running mean of p."""
    import asyncio

    from rom.cfd.axisymmetric import AxisymmetricCase, render_case
    from rom.cfd.foam import latest_time
    from rom.cfd.monitors import read_series
    from rom.cfd.post import post_process, reed_pressure_star
    from rom.cfd.run import run_case
    from rom.cfd.time_average import MEAN_FIELD, run_time_averaged
    from rom.cfd.time_average_extension import extend_time_averaged_async

    if shutil.which("rhoPimpleFoam") is None:
        pytest.fail("OpenFOAM v1912 is not installed (rhoPimpleFoam not on PATH): install "
                    "the Debian package 'openfoam' (.ci/run does)")
    case = AxisymmetricCase(lift_m=0.2e-3, dp_pa=0.3e5, max_iter=1000)
    run = run_case(render_case(case, tmp_path / "steady"), timeout_s=900)
    assert post_process(run.case_dir, case).converged
    kw = {"discard_s": 1e-5, "force_component": case.force_component,
          "force_scale": case.force_scale, "timeout_s": 900.0}
    short = run_time_averaged(run.case_dir, tmp_path / "ta", duration_s=4e-5, **kw)
    assert short.completed
    pp = tmp_path / "ta" / "postProcessing" / "mdotIn"
    last_dt = float(np.diff(read_series(pp / "0" / "surfaceFieldValue.dat")[-2:, 0])[0])
    ext = asyncio.run(extend_time_averaged_async(
        tmp_path / "ta", end_s=7e-5, force_component=case.force_component,
        force_scale=case.force_scale, timeout_s=900.0))
    assert ext.completed and ext.window_s == (1e-5, 7e-5)
    assert ext.continued_from_s == [4e-5] and read_average(tmp_path / "ta") == ext
    assert ext.wall_time_s > short.wall_time_s
    # restarted at 40 us, not from scratch (which starts at a 1e-10 s step): the second
    # piece's first step is the first piece's last one, grown by at most the 20 % per
    # step adjustTimeStep allows
    piece = read_series(pp / latest_time(pp) / "surfaceFieldValue.dat")
    assert float(latest_time(pp)) == pytest.approx(4e-5)
    assert last_dt / 1.2 <= piece[0, 0] - 4e-5 <= 1.2 * last_dt
    assert ext.n_steps > short.n_steps
    # the mean of p runs on over the whole window (60 us, to within the last step), so
    # the reed pressure sampled at the end is the longer window's
    assert _fo_total_time(tmp_path / "ta", latest_time(tmp_path / "ta")) == pytest.approx(
        6e-5, abs=2 * last_dt)
    once = run_time_averaged(run.case_dir, tmp_path / "once", duration_s=7e-5, **kw)
    assert once.completed and once.continued_from_s == []
    # the same window of one run: the two differ only where their time steps were
    # placed (write times), a time-discretisation difference of the start transient,
    # which moves the means by 0.35 % in all (test_cfd_time_average.py): 1e-3 is a
    # third of that
    assert ext.mdot_in_kg_s == pytest.approx(once.mdot_in_kg_s, rel=1e-3)
    assert ext.force_n == pytest.approx(once.force_n, rel=1e-3)
    assert ext.storage_balance < 2e-3  # as for one run (test_cfd_time_average.py)
    # p* within 2e-3 of dp: the tolerance of two runs of the same window
    # (test_cfd_time_average.py, serial against parallel)
    np.testing.assert_allclose(reed_pressure_star(tmp_path / "ta", case, field=MEAN_FIELD),
                               reed_pressure_star(tmp_path / "once", case, field=MEAN_FIELD),
                               atol=2e-3)
    # nothing to continue: refused with the reason
    with pytest.raises(ValueError, match="allowed later than the stored window's end"):
        asyncio.run(extend_time_averaged_async(tmp_path / "ta", end_s=7e-5,
                                               force_component=1))
