"""CFD batch logic: level parsing, resume, failure recording, table assembly.

The OpenFOAM steps are replaced by a stand-in here so the resume logic is
tested in isolation; the real solver path is tested in test_cfd_case.py
(marked openfoam).
"""

from __future__ import annotations

import asyncio
import os
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from rom.cfd.batch.levels import parse_levels
from rom.cfd.batch.records import BatchError, CaseResult, CaseStatus, read_result
from rom.cfd.batch.scheduler import run_batch
from rom.cfd.batch.table import assemble_table
from rom.tables.table_file import read_table, write_table

DATA = Path(__file__).resolve().parent / "data"  # test tables (superseded, not shipped)


def test_parse_levels():
    np.testing.assert_allclose(parse_levels("1e-4,2e-4", "lifts"), [1e-4, 2e-4])
    assert parse_levels("geom:2e-5:7e-4:12", "lifts").size == 12
    for bad, msg in (("", "no values"), ("1e-4,1e-4", "increase"), ("-1", "> 0"),
                     ("a,b", "SI units"), ("nan", "finite")):
        with pytest.raises(BatchError, match=msg):
            parse_levels(bad, "lifts")


class FakeFoam:
    """Stands in for render/run/post: records calls, fails where told to."""

    def __init__(self, fail: set[tuple[float, float]] = frozenset()):
        self.calls: list[tuple[float, float, Path | None]] = []
        self.fail = fail

    def install(self, monkeypatch):
        import rom.cfd.post as cp
        import rom.cfd.run as cr

        async def run_case(d, *, initial_from, timeout_s, n_procs, slurm, **kw):
            self.calls.append((d.name, initial_from))
            (d / "log.rhoPimpleFoam").write_text("iteration 1\nFOAM FATAL ERROR\n")
            if self._ok(d):
                (d / "100").mkdir(exist_ok=True)  # a solution time: the case is a start
            return SimpleNamespace(ok=self._ok(d), timed_out=False, solver_returncode=1,
                                   wall_time_s=0.1, n_cells=1776)

        def post(d, case):
            return SimpleNamespace(converged=True, reason="ok", mdot_in_kg_s=3e-4,
                                   mdot_out_kg_s=3e-4, force_n=case.dp_pa * 3e-5,
                                   pressure_star=np.linspace(1, 0, 51))

        monkeypatch.setattr(cr, "run_case_async", run_case)
        monkeypatch.setattr(cp, "post_process", post)

    def _ok(self, d: Path) -> bool:
        return d.name not in self.fail


def _case(lift, dp):
    return SimpleNamespace(lift_m=lift, dp_pa=dp, n_pressure_samples=51,
                           render=lambda d: d.mkdir(parents=True))


def test_resume_never_reruns_finished_and_continues_in_dp(tmp_path, monkeypatch):
    fake = FakeFoam(fail={"L01_dp01"})
    fake.install(monkeypatch)
    lifts, dps = [1e-4, 2e-4], [3e4, 6e4, 1e5]
    res = run_batch(_case, lifts, dps, tmp_path, jobs=2, progress=False)
    assert len(fake.calls) == 6
    # dp continuation: level j starts from the converged level j-1 of the same lift;
    # after the failed L01_dp01, L01_dp02 starts from L01_dp00.
    starts = {name: (p.name if p else None) for name, p in fake.calls}
    assert starts["L00_dp00"] is None and starts["L00_dp01"] == "L00_dp00"
    assert starts["L01_dp02"] == "L01_dp00"
    assert not res[1][1].converged and "crashed" in res[1][1].reason
    assert "FOAM FATAL ERROR" in res[1][1].log_tail
    # A killed batch: one case lost its result (it never finished); rerun does only it.
    (tmp_path / "L00_dp02" / "result.json").unlink()
    fake.calls.clear()
    run_batch(_case, lifts, dps, tmp_path, jobs=1, progress=False)
    assert [c[0] for c in fake.calls] == ["L00_dp02"]


def test_a_chain_can_start_from_a_middle_dp_level(tmp_path, monkeypatch):
    # chain_start = 1: each lift runs dp01 from rest, dp02 from dp01, then dp00 from dp01
    # (continuation downwards); with dp01 failed, dp00 starts from dp02, the nearest
    # converged level above
    fake = FakeFoam(fail={"L01_dp01"})
    fake.install(monkeypatch)
    lifts, dps = [1e-4, 2e-4], [3e4, 6e4, 1e5]
    res = run_batch(_case, lifts, dps, tmp_path, jobs=1, progress=False, chain_start=1)
    order = [name for name, _ in fake.calls]
    # depth-first, largest lift first
    assert order == ["L01_dp01", "L01_dp02", "L01_dp00", "L00_dp01", "L00_dp02", "L00_dp00"]
    starts = {name: (p.name if p else None) for name, p in fake.calls}
    assert starts["L00_dp01"] is None and starts["L00_dp02"] == "L00_dp01"
    assert starts["L00_dp00"] == "L00_dp01"
    assert starts["L01_dp01"] is None and starts["L01_dp02"] is None
    assert starts["L01_dp00"] == "L01_dp02"
    assert res[0][0].converged and not res[1][1].converged
    for bad in (-1, 3):
        with pytest.raises(BatchError, match="--chain-start-dp"):
            run_batch(_case, lifts, dps, tmp_path, progress=False, chain_start=bad)


def test_assembled_table_marks_failed_points(tmp_path, monkeypatch):
    fake = FakeFoam(fail={"L00_dp01"})
    fake.install(monkeypatch)
    res = run_batch(_case, [1e-4, 2e-4], [3e4, 6e4], tmp_path, progress=False)
    geom = {"bore_diameter_m": 6e-3, "seat_outer_diameter_m": 8e-3}
    table = assemble_table(res, geometry=geom, gas="Nitrogen", T0_K=293.15, p1_pa=101325.0,
                           solver="fake", openfoam_version="none", provenance="test")
    assert table.converged.tolist() == [[True, False], [True, True]]
    np.testing.assert_allclose(table.c_pv[1], 3e-5 / (np.pi / 4 * 6e-3**2))
    path = write_table(tmp_path / "t.h5", table)
    with pytest.raises(ValueError, match="unconverged"):
        read_table(path)
    assert read_table(path, allow_unconverged=True).converged.sum() == 3



def test_shipped_cfd_table_is_physical():
    """tables/reference_valve_axisymmetric.h5: the corner-refined CFD batch of the 3.8 mm valve.

    Every point converged (the reader refuses a table with unconverged points), and they
    must be physical: a flow coefficient of a choked or subsonic radial gap between 0.4
    and 1.0, force coefficient 0.7..2, p* = 1 on the axis (stagnation under the bore).
    """
    from rom.resources import tables_dir

    t = read_table(tables_dir() / "reference_valve_axisymmetric.h5")
    # the shipped table is the batch's converged sub-grid (tables trim prefixes that)
    assert "CFD batch 'axisymmetric'" in t.attrs["provenance"]
    # lifts from 0.02 mm to above the retainer's 0.642 mm plus its deflection, dp above
    # the largest any shipped scene reaches (120 bar: 7.27 bar)
    assert t.lift_m[0] <= 2e-5 and t.lift_m[-1] >= 0.7e-3
    assert t.lift_m.size >= 12 and t.dp_pa[0] <= 3e4 and t.dp_pa[-1] >= 7.6e5
    ok = t.converged
    assert ok.all()
    # Above 0.1 mm the gap behaves as an orifice (alpha 0.4..1). Below it, the flow over
    # the 0.63 mm seat land is friction-dominated (gap Reynolds number ~60; a Poiseuille
    # estimate bounds alpha near 0.3 at 0.02 mm), so only 0.2..1 is required there.
    # Below 0.3 bar the land's viscous flow scales as dp, so its alpha (mdot over
    # sqrt(dp)) as sqrt(dp): the 0.2 scales by sqrt(dp / 0.3 bar) there (0.082 at 0.05 bar).
    big = ok & (t.lift_m[:, None] >= 1e-4)
    assert np.all((t.alpha[big] > 0.4) & (t.alpha[big] < 1.0))
    floor = 0.2 * np.sqrt(np.minimum(t.dp_pa / 3e4, 1.0))[None, :]
    assert np.all((t.alpha > floor)[ok] & (t.alpha[ok] < 1.0))
    assert np.all((t.c_pv[ok] > 0.7) & (t.c_pv[ok] < 2.0))
    np.testing.assert_allclose(t.pressure_star[ok][:, 0], 1.0, atol=0.02)


def test_compressible_takeover_validated_on_converged_levels():
    """Above a table's highest dp the ROM holds the nozzle-form coefficient
    cd = mdot / (A_flow G_nozzle(p0, p1)) and uses the real-gas isentropic flux
    (rom.transient.kernel: coefficients held at the table edge).  Validated here by predicting the
    top level (9 bar) from the one below (5.5 bar) as if it were missing: within 1.5 %
    where lift >= 0.1 mm (the choked orifice regime; measured 0.01-0.56 %), 5 % from
    0.035 mm (measured 0.7-2.4 % at 0.037-0.093 mm) and 12 % below: in the narrowest gaps
    friction over the seat land still changes with the gap Reynolds number, so cd keeps
    rising with dp. (The 6 mm valve's table, 7.6 from 3.4 bar: 0.2-1.1 %, 4.1 % and
    10.2 %.)
    """
    from rom.flow.gas_tables import build_gas_tables
    from rom.resources import tables_dir

    t = read_table(tables_dir() / "reference_valve_axisymmetric.h5")
    gas = build_gas_tables("Nitrogen", t.T0_K, 0.9 * t.p1_pa, 1.2 * (t.p1_pa + t.dp_pa[-1]))
    p0 = t.p1_pa + t.dp_pa
    g = gas.flux(p0[None, :], np.full((1, p0.size), t.p1_pa), form="nozzle")[0]
    a_flow = np.minimum(np.pi * t.bore_diameter_m * t.lift_m, np.pi / 4 * t.bore_diameter_m**2)
    cd = t.mdot_kg_s / (a_flow[:, None] * g[None, :])
    j = t.dp_pa.size - 1
    predicted = cd[:, j - 1] * a_flow * g[j]
    err = np.abs(predicted / t.mdot_kg_s[:, j] - 1.0)
    assert np.all(err[t.lift_m >= 1e-4] < 0.015), err
    assert np.all(err[t.lift_m >= 3.5e-5] < 0.05), err
    assert np.all(err < 0.12), err


def test_failing_case_is_recorded_and_batch_goes_on(tmp_path, monkeypatch):
    fake = FakeFoam()
    fake.install(monkeypatch)

    def make(lift, dp):
        case = _case(lift, dp)
        if (lift, dp) == (2e-4, 3e4):
            def broken(d):
                raise RuntimeError("blockMesh failed (code 1)")
            case.render = broken
        return case

    res = run_batch(make, [1e-4, 2e-4], [3e4, 6e4], tmp_path, jobs=2, progress=False)
    assert res[1][0].reason.startswith("failed: RuntimeError: blockMesh failed")
    assert not res[1][0].converged and res[0][0].converged and res[1][1].converged
    # the failure is recorded: a resume does not run it again
    fake.calls.clear()
    run_batch(make, [1e-4, 2e-4], [3e4, 6e4], tmp_path, jobs=1, progress=False)
    assert fake.calls == []
    # ... unless asked to: with the cause gone, --rerun-errors runs it from scratch (from
    # the same start a first run would take) and leaves every solved case alone
    res = run_batch(_case, [1e-4, 2e-4], [3e4, 6e4], tmp_path, jobs=1, progress=False,
                    rerun_errors=True)
    assert fake.calls == [("L01_dp00", None)]
    assert res[1][0].converged and res[1][0].reason == "ok"


def test_rerun_errors_reruns_timeouts_but_keeps_crashes(tmp_path, monkeypatch):
    from dataclasses import replace

    from rom.cfd.batch.records import is_error, read_result, write_result

    fake = FakeFoam(fail={"L00_dp00", "L00_dp01"})  # solver exit code 1: crashed
    fake.install(monkeypatch)
    run_batch(_case, [1e-4], [3e4, 6e4], tmp_path, progress=False)
    d = tmp_path / "L00_dp01"
    write_result(d, replace(read_result(d), status=CaseStatus.TIMED_OUT,
                            reason="crashed: timed out"))
    assert not is_error(read_result(tmp_path / "L00_dp00"))
    fake.fail, fake.calls = set(), []
    run_batch(_case, [1e-4], [3e4, 6e4], tmp_path, progress=False, rerun_errors=True)
    assert [c[0] for c in fake.calls] == ["L00_dp01"]


def test_resumed_progress_counts_finished_cases_as_done(tmp_path, monkeypatch, capsys):
    """The bar starts at the cases a resumed batch finds finished, so its rate and time
    left are those of the cases run now."""
    fake = FakeFoam()
    fake.install(monkeypatch)
    run_batch(_case, [1e-4], [3e4, 6e4], tmp_path, progress=False)
    capsys.readouterr()
    run_batch(_case, [1e-4, 2e-4, 3e-4], [3e4, 6e4], tmp_path, progress=True)
    err = capsys.readouterr().err
    first = err.split("\r")[1] if err.startswith("\r") else err.split("\r")[0]
    assert "2/6" in first, err
    assert "L01_dp00 running" in err  # the cases in progress are named
    assert "6/6" in err


def test_resume_refuses_a_different_batch(tmp_path, monkeypatch):
    fake = FakeFoam()
    fake.install(monkeypatch)
    run_batch(_case, [1e-4], [3e4], tmp_path, progress=False)
    with pytest.raises(BatchError, match="belongs to a different batch.*lift"):
        run_batch(_case, [1.5e-4], [3e4], tmp_path, progress=False)


def test_rerun_errors_refuses_a_different_batch_before_clearing(tmp_path, monkeypatch):
    fake = FakeFoam(fail={"L00_dp00"})
    fake.install(monkeypatch)

    def broken(lift, dp):
        case = _case(lift, dp)
        case.render = lambda d: (_ for _ in ()).throw(RuntimeError("blockMesh failed"))
        return case

    run_batch(broken, [1e-4], [3e4], tmp_path, progress=False)
    with pytest.raises(BatchError, match="belongs to a different batch"):
        run_batch(_case, [1.5e-4], [3e4], tmp_path, progress=False, rerun_errors=True)
    assert (tmp_path / "L00_dp00" / "result.json").is_file()  # left as it was


def test_points_with_missing_pressure_samples_are_not_used(tmp_path, monkeypatch):
    fake = FakeFoam()
    fake.install(monkeypatch)
    res = run_batch(_case, [1e-4, 2e-4], [3e4], tmp_path, progress=False)
    from dataclasses import replace

    res[0][0] = replace(res[0][0], pressure_star=[np.nan] + res[0][0].pressure_star[1:])
    table = assemble_table(res, geometry={"bore_diameter_m": 6e-3,
                                          "seat_outer_diameter_m": 8e-3}, gas="Nitrogen",
                           T0_K=293.15, p1_pa=101325.0, solver="fake",
                           openfoam_version="none", provenance="test")
    assert table.converged.tolist() == [[False], [True]]
    write_table(tmp_path / "t.h5", table)  # still a valid file (unconverged point marked)


def _done(converged: bool, initial_from: str = "", tried_from=()) -> CaseResult:
    return CaseResult(lift_m=1e-4, dp_pa=3e4, converged=converged, reason="r", mdot_kg_s=0.0,
                      mdot_in_kg_s=0.0, mdot_out_kg_s=0.0, force_n=0.0, pressure_star=[],
                      n_cells=1, wall_time_s=0.0, initial_from=initial_from,
                      tried_from=list(tried_from))


def test_retry_source_order_and_no_repeated_start():
    from rom.cfd.batch.scheduler import retry_source

    ok, bad = _done(True), _done(False, "L01_dp00")
    grid = [[ok, ok, ok], [ok, bad, ok], [ok, ok, ok]]
    # nearest higher dp of the same lift first
    assert retry_source(grid, 1, 1, across_lifts=True) == (1, 2)
    # then the nearest lower one, unless the case started from it
    grid[1][1] = _done(False, "L01_dp02/time_average", ["L01_dp00"])
    assert retry_source(grid, 1, 1, across_lifts=False) is None
    # then the same dp at the next larger lift, then the next smaller
    assert retry_source(grid, 1, 1, across_lifts=True) == (2, 1)
    grid[1][1] = _done(False, "L02_dp01", ["L01_dp00", "L01_dp02"])
    assert retry_source(grid, 1, 1, across_lifts=True) == (0, 1)
    grid[1][1] = _done(False, "L00_dp01", ["L01_dp00", "L01_dp02", "L02_dp01"])
    assert retry_source(grid, 1, 1, across_lifts=True) is None
    # the lower level comes before the neighbouring lifts
    grid[1][1] = _done(False, "L01_dp02")
    assert retry_source(grid, 1, 1, across_lifts=True) == (1, 0)
    # only the nearest converged level each way counts; an unfinished one is no start
    grid = [[ok, None, bad, _done(False), ok]]
    grid[0][2] = _done(False, "L00_dp00")
    assert retry_source(grid, 0, 2, across_lifts=True) == (0, 4)
    grid[0][2] = _done(False, "L00_dp04", ["L00_dp00"])
    assert retry_source(grid, 0, 2, across_lifts=True) is None
    grid = [[ok, ok, bad, ok, ok]]
    grid[0][2] = _done(False, "L00_dp03", ["L00_dp01"])
    assert retry_source(grid, 0, 2, across_lifts=True) is None


def test_attempt_history_reads_kept_attempts(tmp_path):
    """Starts recorded in <case>.unconverged* count as tried, also from results written
    before tried_from existed (no such key in their result.json)."""
    import json

    from rom.cfd.batch.records import attempt_history, write_result

    d = tmp_path / "L01_dp01"
    old = _done(False, "L01_dp00")
    write_result(tmp_path / "L01_dp01.unconverged", old)
    record = json.loads((tmp_path / "L01_dp01.unconverged" / "result.json").read_text())
    del record["tried_from"]
    (tmp_path / "L01_dp01.unconverged" / "result.json").write_text(json.dumps(record))
    write_result(tmp_path / "L01_dp01.unconverged.2", _done(False, "L01_dp02/time_average",
                                                           ["L01_dp00"]))
    now = _done(False, "L02_dp01")
    assert attempt_history(d, now) == ["L01_dp00", "L01_dp02"]


def test_retry_failed_starts_from_a_neighbouring_lift(tmp_path, monkeypatch):
    """A point no level of its own lift rescues is rerun from the same dp level of the
    next lift (the case seen at 0.028 mm, 7.6 bar), once, and the rerun is recorded."""
    import rom.cfd.run as cr

    fake = FakeFoam()
    fake.install(monkeypatch)
    good_start = {"on": True}

    finished_when_retried: list[bool] = []

    async def run_case(d, *, initial_from, timeout_s, n_procs, slurm, **kw):
        fake.calls.append((d.name, initial_from))
        await asyncio.sleep(0.01)  # a real run lets the other tasks go on meanwhile
        if initial_from is not None and initial_from.name[:3] != d.name[:3]:
            # a cross-lift retry: every chain has finished, and no other point's result
            # has been moved aside while this one runs
            others = [p for p in tmp_path.glob("L??_dp??") if p.name != d.name]
            finished_when_retried.append(
                len(others) == 5 and all((p / "result.json").is_file() for p in others))
        from_other_lift = initial_from is not None and initial_from.name[:3] != d.name[:3]
        ok = d.name not in ("L00_dp01", "L02_dp01") or (from_other_lift and good_start["on"])
        if ok:
            (d / "100").mkdir(exist_ok=True)
        return SimpleNamespace(ok=ok, timed_out=False, solver_returncode=1,
                               wall_time_s=0.1, n_cells=1776)

    monkeypatch.setattr(cr, "run_case_async", run_case)
    lifts, dps = [1e-4, 2e-4, 3e-4], [3e4, 6e4]
    res = run_batch(_case, lifts, dps, tmp_path, jobs=1, progress=False, retry_failed=True)
    retried = sorted((n, p.name) for n, p in fake.calls if n in ("L00_dp01", "L02_dp01"))
    # forward pass from its own lift's lower level, then (no same-lift start left) from
    # the next larger lift's converged 6e4 level, or the next smaller one at the top
    assert retried == [("L00_dp01", "L00_dp00"), ("L00_dp01", "L01_dp01"),
                       ("L02_dp01", "L01_dp01"), ("L02_dp01", "L02_dp00")]
    assert finished_when_retried == [True, True]
    assert res[0][1].converged and res[0][1].initial_from == "L01_dp01"
    assert res[0][1].tried_from == ["L00_dp00"]
    assert read_result(tmp_path / "L00_dp01").tried_from == ["L00_dp00"]
    fake.calls.clear()
    run_batch(_case, lifts, dps, tmp_path, progress=False, retry_failed=True)
    assert fake.calls == []

    # a start that does not help is not repeated by later reruns, and every attempt is
    # kept (L00_dp01: forward, then from L01_dp01)
    shutil.rmtree(tmp_path)
    tmp_path.mkdir()
    good_start["on"] = False
    run_batch(_case, lifts, dps, tmp_path, progress=False, retry_failed=True)
    assert (tmp_path / "L00_dp01.unconverged" / "result.json").is_file()
    fake.calls.clear()
    res = run_batch(_case, lifts, dps, tmp_path, progress=False, retry_failed=True)
    assert fake.calls == [] and not res[0][1].converged


def test_levels_must_increase(tmp_path):
    # the dp chains and the retries' "next larger lift" rely on increasing levels
    with pytest.raises(BatchError, match="--lifts .*strictly increasing"):
        run_batch(_case, [2e-4, 1e-4], [3e4], tmp_path, progress=False)
    with pytest.raises(BatchError, match="--dp .*strictly increasing"):
        run_batch(_case, [1e-4], [6e4, 6e4], tmp_path, progress=False)
    assert not any(tmp_path.iterdir())


def test_retry_folder_numbering(tmp_path):
    from rom.cfd.batch.records import keep_dir, keep_dirs

    d = tmp_path / "L00_dp01"
    assert keep_dir(d).name == "L00_dp01.unconverged"
    for _ in range(3):
        keep_dir(d).mkdir()
    assert [p.name for p in keep_dirs(d)] == [
        "L00_dp01.unconverged", "L00_dp01.unconverged.2", "L00_dp01.unconverged.3"]


def test_retry_failed_restarts_from_a_converged_sibling(tmp_path, monkeypatch):
    fake = FakeFoam(fail={"L00_dp00"})
    fake.install(monkeypatch)
    res = run_batch(_case, [1e-4], [3e4, 6e4, 1e5], tmp_path, progress=False)
    assert [r.converged for r in res[0]] == [False, True, True]
    fake.fail = set()
    fake.calls.clear()
    res = run_batch(_case, [1e-4], [3e4, 6e4, 1e5], tmp_path, progress=False,
                    retry_failed=True)
    # only the unconverged level reruns, from the nearest converged one (higher dp here)
    assert [(n, p.name) for n, p in fake.calls] == [("L00_dp00", "L00_dp01")]
    assert res[0][0].converged and res[0][0].initial_from == "L00_dp01"
    assert (tmp_path / "L00_dp00.unconverged" / "result.json").is_file()


def test_pressure_distribution_integrates_to_the_cfd_force():
    """Force consistency: the table's p*(r) on the reed's lower face, integrated over the
    head disk (r <= 4.5 mm), gives the CFD force coefficient c_pv (forces function object
    on all reed faces) within 1 %.  Measured -0.43 .. +0.10 %: the rest is the rim and
    upper faces (near ambient) and the 0.1 mm sampling of p* with the trapezoid rule.
    """
    from rom.resources import tables_dir

    t = read_table(tables_dir() / "reference_valve_axisymmetric.h5")
    r_head = 0.5 * t.geometry["reed_head_diameter_m"]
    a_bore = np.pi / 4 * t.bore_diameter_m**2
    inside = t.s_m <= r_head
    r = np.append(t.s_m[inside], r_head)
    for i in range(t.lift_m.size):
        for j in range(t.dp_pa.size):
            p = t.pressure_star[i, j]
            p_r = np.append(p[inside], np.interp(r_head, t.s_m, p))
            c_from_p = np.trapezoid(p_r * 2 * np.pi * r, r) / a_bore
            assert c_from_p == pytest.approx(t.c_pv[i, j], rel=0.01), (i, j)


def test_assemble_only_runs_nothing(tmp_path, monkeypatch):
    fake = FakeFoam()
    fake.install(monkeypatch)
    run_batch(_case, [1e-4], [3e4], tmp_path, progress=False)
    fake.calls.clear()
    res = run_batch(_case, [1e-4, 2e-4], [3e4], tmp_path, progress=False, assemble_only=True)
    assert fake.calls == []
    assert res[0][0].converged and not res[1][0].converged
    assert res[1][0].reason == "not run"
    assert not (tmp_path / "L01_dp00").exists()


def test_reevaluate_judges_finished_cases_again(tmp_path, monkeypatch):
    import json

    fake = FakeFoam()
    fake.install(monkeypatch)
    run_batch(_case, [1e-4], [3e4], tmp_path, progress=False)
    f = tmp_path / "L00_dp00" / "result.json"
    record = json.loads(f.read_text())
    record.update(converged=False, reason="residual h 1.11e-04 >= 1e-04", status="unconverged")
    f.write_text(json.dumps(record))
    fake.calls.clear()
    res = run_batch(_case, [1e-4], [3e4], tmp_path, progress=False, assemble_only=True,
                    reevaluate=True)
    assert fake.calls == []  # nothing rerun, only post-processed again
    assert res[0][0].converged
    assert res[0][0].reason.startswith("re-evaluated: ok (was: residual h")
    assert json.loads(f.read_text())["converged"] is True


def test_3d_pressure_distribution_integrates_to_the_cfd_force():
    """Force consistency of the 3D table: p*(s, y) under the reed, interpolated bilinearly
    and integrated over the reed outline (both halves), gives the CFD force on the reed
    (forces function object on all reed faces) within 1 % at every converged point.
    Measured -0.7 .. -0.1 % (p* from the reed faces, 81 x 19 stations): the rim and upper
    faces carry about 0.03 %, the rest is the linear interpolation between face centres
    and the bilinear grid.
    """
    from scipy.interpolate import RegularGridInterpolator

    from rom.cfd.flapper3d.geometry import Flapper3DGeometry, reed_outline_contains

    t = read_table(DATA / "reference_discharge_flapper3d.h5",
                   allow_unconverged=True)
    g = Flapper3DGeometry(bore_axis_s_m=t.geometry["bore_axis_s_m"])
    xs = np.linspace(t.s_m[0], t.s_m[-1], 900)
    ys = np.linspace(0.0, t.y_m[-1], 300)
    xx, yy = np.meshgrid(xs, ys, indexing="ij")
    inside = reed_outline_contains(xx, yy, g)
    d_area = (xs[1] - xs[0]) * (ys[1] - ys[0])
    assert t.converged.sum() >= 1
    for i, j in zip(*np.nonzero(t.converged), strict=True):
        f = RegularGridInterpolator((t.s_m, t.y_m), t.pressure_star[i, j])
        p = f(np.column_stack([xx.ravel(), yy.ravel()])).reshape(xx.shape)
        force = 2.0 * float(np.sum(p * inside)) * d_area * t.dp_pa[j]
        assert force == pytest.approx(t.force_n[i, j], rel=0.01), (i, j)


def test_case_factory_passes_mesh_and_solver_settings():
    from rom.cfd.batch.factory import case_factory
    from rom.scene import load_scene

    scene = load_scene("discharge-60bar")
    case = case_factory("axisymmetric", scene, corner_cell_ratio=0.5, max_co=0.2,
                        n_outer_correctors=2, max_iter=8000)(3.8e-5, 3e4)
    assert (case.corner_cell_ratio, case.max_co, case.n_outer_correctors, case.max_iter) == (
        0.5, 0.2, 2, 8000)
    assert "maxCo=0.2 nOuter=2" in case.provenance()
    assert "corner_cell_ratio=0.5" in case.provenance()
    # None keeps the case kind's defaults (and so the provenance of earlier batches)
    default = case_factory("axisymmetric", scene)(3.8e-5, 3e4)
    assert (default.corner_cell_ratio, default.max_co, default.n_outer_correctors,
            default.wall_function) == (None, 0.5, 1, "nutk")
    assert case_factory("axisymmetric", scene, wall_function="spalding")(
        3.8e-5, 3e4).wall_function == "spalding"


@pytest.mark.parametrize(("converged", "averaged", "reason", "status", "error"), [
    (True, False, "converged", CaseStatus.CONVERGED, False),
    (True, True, "time-averaged: window 0.0001-0.0003 s", CaseStatus.TIME_AVERAGED, False),
    (False, False, "residual h 1.11e-04 >= 1e-04", CaseStatus.UNCONVERGED, False),
    (False, False, "re-evaluated: mdot_in not flat", CaseStatus.UNCONVERGED, False),
    (False, False, "crashed: solver exit code 1", CaseStatus.CRASHED, False),
    (False, False, "crashed: timed out", CaseStatus.TIMED_OUT, True),
    (False, False, "failed: RuntimeError: blockMesh failed", CaseStatus.FAILED, True),
    (False, False, "time average failed: RuntimeError: x (steady run: residual)",
     CaseStatus.AVERAGE_FAILED, True),
    (False, False, "time average not accepted: time-accurate run did not reach its end "
     "time (timed out after 900 s) (window ...)", CaseStatus.AVERAGE_TIMED_OUT, True),
    (False, False, "time average not accepted: mdot_in drifts by +2.00e-02",
     CaseStatus.AVERAGE_REJECTED, False),
])
def test_status_of_results_written_before_statuses_were_recorded(
        tmp_path, converged, averaged, reason, status, error):
    """A result.json of an earlier version (no ``status``) gets its status from its
    reason, and keeps it when rewritten."""
    import json
    from dataclasses import asdict

    from rom.cfd.batch.records import is_error, write_result

    record = asdict(_done(converged))
    record.update(reason=reason, time_averaged=averaged)
    del record["status"]
    d = tmp_path / "L00_dp00"
    d.mkdir()
    (d / "result.json").write_text(json.dumps(record))
    res = read_result(d)
    assert res.status is status and is_error(res) is error
    write_result(d, res)
    assert json.loads((d / "result.json").read_text())["status"] == status.value
    assert read_result(d).status is status


def test_status_is_recorded_and_an_unknown_one_refused(tmp_path, monkeypatch):
    import json

    fake = FakeFoam(fail={"L00_dp01"})
    fake.install(monkeypatch)
    res = run_batch(_case, [1e-4], [3e4, 6e4], tmp_path, progress=False)
    assert [r.status for r in res[0]] == [CaseStatus.CONVERGED, CaseStatus.CRASHED]
    stored = json.loads((tmp_path / "L00_dp01" / "result.json").read_text())
    assert stored["status"] == "crashed"
    with pytest.raises(ValueError, match="status 'exploded': allowed converged"):
        CaseResult(**{**stored, "status": "exploded"})


@pytest.mark.parametrize(("kw", "match"), [
    ({"n_procs": 0}, r"--np 0: allowed an integer >= 1"),
    ({"jobs": 0}, r"--jobs 0: allowed an integer >= 1"),
    ({"lifts": "2e-4,1e-4"}, r"--lifts '2e-4,1e-4': values must increase strictly"),
    ({"dp": [3e4, -1.0]}, r"--dp \[30000.0, -1.0\]: every value must be finite and > 0"),
    ({"case": "wedge"}, r"--case 'wedge': allowed axisymmetric, flapper3d"),
    ({"discard_s": 1e-4}, r"--discard-s 0.0001: needs --time-average-s"),
    ({"time_average_s": 3e-4, "discard_s": 3e-4}, r"--time-average-s 0.0003.*discard_s"),
    ({"resolution": 0}, r"resolution must be in \[0.25, 8\], got 0"),
])
def test_build_table_refuses_bad_options_before_running(tmp_path, kw, match):
    from rom.cfd.batch.build import build_table
    from rom.scene import load_scene

    args = {"lifts": "1e-4", "dp": "3e4", "out": tmp_path / "t.h5", "work": tmp_path / "w",
            "progress": False, **kw}
    with pytest.raises(ValueError, match=match):
        build_table(load_scene("discharge-60bar"), **args)
    assert not (tmp_path / "w").exists()


def test_build_table_refuses_a_gas_it_cannot_model(tmp_path):
    from rom.cfd.batch.build import build_table
    from rom.scene import load_scene

    scene = load_scene("discharge-60bar").with_changes({"gas.fluid": "R134a"})
    with pytest.raises(BatchError, match=r"gas\.fluid 'R134a'.*allowed Air, Argon"):
        build_table(scene, lifts="1e-4", dp="3e4", work=tmp_path / "w")


def test_build_table_assembles_what_a_batch_has_done(tmp_path):
    from rom.cfd.batch.build import build_table
    from rom.scene import load_scene

    built = build_table(load_scene("discharge-60bar"), lifts=[1e-4, 2e-4], dp="3e4,6e4",
                        assemble_only=True, out=tmp_path / "t.h5", work=tmp_path / "w",
                        name="t", progress=False)
    assert (built.table_path, built.work_dir, built.name) == (
        tmp_path / "t.h5", tmp_path / "w", "t")
    assert (built.n_converged, built.n_points, built.all_converged) == (0, 4, False)
    assert read_table(built.table_path, allow_unconverged=True).converged.shape == (2, 2)


def _no_work_allowed(monkeypatch):
    """build_table's collaborators that must not be reached by a refused option."""
    from rom.cfd.batch import build

    def looked_for():
        raise AssertionError("OpenFOAM was looked for before the options were checked")

    def built(*args, **kw):
        raise AssertionError("a case factory was made before the options were checked")

    monkeypatch.setattr(build, "openfoam_env", looked_for)
    monkeypatch.setattr(build, "case_factory", built)
    monkeypatch.setattr(build, "run_batch", built)


@pytest.mark.parametrize(("timeout", "match"), [
    (-1.0, r"--timeout -1.0: allowed a finite number of seconds > 0"),
    (0, r"--timeout 0: allowed"),
    (float("inf"), r"--timeout inf: allowed"),
    (float("nan"), r"--timeout nan: allowed"),
    ("60", r"--timeout '60': allowed"),
])
def test_build_table_refuses_a_bad_timeout_before_anything(tmp_path, monkeypatch, timeout,
                                                          match):
    """``--timeout -1 --out /tmp`` used to render and run a case (a FAILED result.json
    that persisted) before the table path was found to be a folder."""
    from rom.cfd.batch.build import build_table
    from rom.scene import load_scene

    _no_work_allowed(monkeypatch)
    with pytest.raises(BatchError, match=match):
        build_table(load_scene("discharge-60bar"), lifts="1e-4", dp="3e4", timeout_s=timeout,
                    out=tmp_path, work=tmp_path / "w", progress=False)
    assert not (tmp_path / "w").exists()


def test_build_table_refuses_a_table_path_it_cannot_write_before_anything(tmp_path,
                                                                         monkeypatch):
    from rom.cfd.batch.build import build_table
    from rom.scene import load_scene

    _no_work_allowed(monkeypatch)
    scene = load_scene("discharge-60bar")
    args = {"lifts": "1e-4", "dp": "3e4", "work": tmp_path / "w", "progress": False}
    with pytest.raises(BatchError, match=r"--out '.*': is a folder; allowed a table file"):
        build_table(scene, out=tmp_path, **args)
    (tmp_path / "file").write_text("x")
    with pytest.raises(BatchError, match=r"--out '.*t\.h5': '.*file' is not a folder"):
        build_table(scene, out=tmp_path / "file" / "sub" / "t.h5", **args)
    assert not (tmp_path / "w").exists()


def test_build_table_refuses_an_unwritable_table_folder(tmp_path, monkeypatch):
    from rom.cfd.batch.build import build_table
    from rom.scene import load_scene

    _no_work_allowed(monkeypatch)
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    # root may write into any folder, so the permission check itself is what is tested:
    # the folder is reported unwritable as it would be for an ordinary user
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: (Path(p) != locked
                                                       and real_access(p, mode)))
    try:
        with pytest.raises(BatchError, match=r"--out .*locked.* is not writable"):
            build_table(load_scene("discharge-60bar"), lifts="1e-4", dp="3e4",
                        out=locked / "t.h5", work=tmp_path / "w", progress=False)
        with pytest.raises(BatchError, match=r"--out .*cannot be created in"):
            build_table(load_scene("discharge-60bar"), lifts="1e-4", dp="3e4",
                        out=locked / "new" / "t.h5", work=tmp_path / "w", progress=False)
    finally:
        locked.chmod(0o700)


def test_flapper3d_records_of_earlier_wordings_are_the_same_batch(tmp_path):
    """Provenance written before (rom.statics...) and after (rom.structure.statics...)
    the package restructure names the same settings as today's module-free text."""
    from rom.cfd.batch.factory import case_factory
    from rom.cfd.batch.records import check_result, current_provenance, no_result
    from rom.cfd.flapper3d.case import REED_SHAPE_NOTE
    from rom.scene import load_scene

    # the shipped 3D table's settings: its batch's cases had max_iter 2500
    case = case_factory("flapper3d", load_scene("discharge-60bar"), max_iter=2500)(2e-4, 3e4)
    table = read_table(DATA / "reference_discharge_flapper3d.h5",
                       allow_unconverged=True)
    shipped = table.attrs["provenance"].split(": ", 1)[1].rsplit("; transonic where", 1)[0]
    assert shipped.endswith("(rom.statics.shape_at_lift)")
    assert "rom." not in case.provenance() and REED_SHAPE_NOTE in case.provenance()
    assert current_provenance(shipped) == case.provenance()
    assert current_provenance(case.provenance()) == case.provenance()
    restructured = shipped.replace("rom.statics.", "rom.structure.statics.")
    for old in (shipped, restructured):
        res = no_result(case, CaseStatus.UNCONVERGED, "unconverged", kind="flapper3d",
                        provenance=old)
        check_result(res, case, tmp_path / "L00_dp00")  # accepted
    other = no_result(case, CaseStatus.UNCONVERGED, "unconverged", kind="flapper3d",
                      provenance=shipped.replace("gap_cells=6", "gap_cells=8"))
    with pytest.raises(BatchError, match="belongs to a different batch.*gap_cells=8"):
        check_result(other, case, tmp_path / "L00_dp00")


def test_chain_start_must_be_one_of_the_dp_levels(tmp_path) -> None:
    from rom.api import build_table

    with pytest.raises(BatchError, match=r"--chain-start-dp 50000.0: allowed one of the dp "
                                         r"levels 30000, 60000 Pa"):
        build_table("discharge-60bar", case="axisymmetric", lifts="1e-4,2e-4", dp="3e4,6e4",
                    chain_start_dp_pa=5e4, work=tmp_path / "w", out=tmp_path / "t.h5")
    assert not (tmp_path / "w").exists()


def test_saved_results_resume_a_batch_elsewhere_from_rest(tmp_path, monkeypatch):
    """A batch resumed in a new work folder from its saved results (no fields) runs only
    the points without one; the first of them starts from rest, not from a restored
    point, and the saved copy is never replaced on restore."""
    from rom.cfd.batch.persist import restore_results, save_results

    fake = FakeFoam()
    fake.install(monkeypatch)
    lifts, dps = [1e-4], [3e4, 6e4, 1e5]
    run_batch(_case, lifts, dps, tmp_path / "a", progress=False)
    shutil.rmtree(tmp_path / "a" / "L00_dp02")  # stopped before the last point finished
    assert save_results(tmp_path / "a", tmp_path / "saved") == 2
    assert save_results(tmp_path / "a", tmp_path / "saved") == 0  # unchanged: not rewritten
    assert restore_results(tmp_path / "saved", tmp_path / "b") == 2
    fake.calls.clear()
    res = run_batch(_case, lifts, dps, tmp_path / "b", progress=False)
    assert fake.calls == [("L00_dp02", None)]
    assert all(r.converged for r in res[0])
    assert read_result(tmp_path / "b" / "L00_dp00") == read_result(tmp_path / "a" / "L00_dp00")
    assert restore_results(tmp_path / "saved", tmp_path / "b") == 0
    # a mesh-study batch inside the work folder is saved and restored with it
    run_batch(_case, lifts, dps[:1], tmp_path / "a" / "mesh_res0.707", progress=False)
    assert save_results(tmp_path / "a", tmp_path / "saved") == 1
    assert (tmp_path / "saved" / "mesh_res0.707" / "L00_dp00" / "result.json").is_file()
    assert restore_results(tmp_path / "saved", tmp_path / "b") == 1
    assert read_result(tmp_path / "b" / "mesh_res0.707" / "L00_dp00").converged
    with pytest.raises(FileNotFoundError, match="not a folder"):
        save_results(tmp_path / "missing", tmp_path / "saved")


def test_a_restored_point_without_fields_is_no_retry_start(tmp_path, monkeypatch):
    """--retry-failed on a resumed batch: the crashed 0.3 bar point's only converged
    neighbour was restored without its fields, so it is not retried (nothing renamed);
    in the batch's own folder the same retry runs from that neighbour."""
    from rom.cfd.batch.persist import restore_results, save_results

    fake = FakeFoam(fail={"L00_dp00"})
    fake.install(monkeypatch)
    lifts, dps = [1e-4], [3e4, 6e4]
    run_batch(_case, lifts, dps, tmp_path / "a", progress=False)
    assert [(n, p) for n, p in fake.calls] == [("L00_dp00", None), ("L00_dp01", None)]
    save_results(tmp_path / "a", tmp_path / "saved")
    restore_results(tmp_path / "saved", tmp_path / "b")
    fake.calls.clear()
    res = run_batch(_case, lifts, dps, tmp_path / "b", progress=False, retry_failed=True)
    assert fake.calls == [] and not res[0][0].converged
    assert not (tmp_path / "b" / "L00_dp00.unconverged").exists()
    run_batch(_case, lifts, dps, tmp_path / "a", progress=False, retry_failed=True)
    assert [(n, p.name) for n, p in fake.calls] == [("L00_dp00", "L00_dp01")]


def test_a_retry_passes_over_a_restored_neighbour_to_one_with_fields(tmp_path, monkeypatch):
    """The cross-lift retry's first candidate (the next larger lift) was restored without
    fields: the retry starts from the next candidate, the smaller lift run here."""
    from rom.cfd.batch.persist import restore_results, save_results

    fake = FakeFoam(fail={"L01_dp01"})
    fake.install(monkeypatch)
    lifts, dps = [1e-4, 2e-4, 3e-4], [3e4, 6e4]
    run_batch(_case, lifts, dps, tmp_path / "a", progress=False)
    save_results(tmp_path / "a", tmp_path / "saved")
    restore_results(tmp_path / "saved", tmp_path / "b")
    shutil.rmtree(tmp_path / "b" / "L00_dp01")  # this point runs again here: with fields
    fake.calls.clear()
    run_batch(_case, lifts, dps, tmp_path / "b", progress=False, retry_failed=True)
    assert [(n, p.name if p else None) for n, p in fake.calls] == [
        ("L00_dp01", None), ("L01_dp01", "L00_dp01")]


def test_build_table_saves_each_result_and_resumes_from_the_saved_ones(tmp_path, monkeypatch):
    """``save_results``: every finished case is saved as it ends; a build in a new work
    folder restores them and runs nothing more (``--save-results``)."""
    import rom.cfd.run as cr
    from rom.cfd.batch.build import build_table
    from rom.scene import load_scene

    fake = FakeFoam()
    fake.install(monkeypatch)
    run_fake = cr.run_case_async
    saved_before: list[int] = []  # results saved when each case starts

    async def counting(d, **kw):
        saved_before.append(len(list((tmp_path / "saved").glob("*/result.json"))))
        return await run_fake(d, **kw)

    monkeypatch.setattr(cr, "run_case_async", counting)
    kw = dict(lifts=[1e-4, 2e-4], dp="3e4,6e4", name="t", progress=False,
              save_results=tmp_path / "saved")
    built = build_table(load_scene("discharge-60bar"), out=tmp_path / "a.h5",
                        work=tmp_path / "w1", **kw)
    assert built.n_converged == 4 and len(fake.calls) == 4
    assert saved_before == [0, 1, 2, 3]  # each result saved as its case ended
    assert sorted(p.parent.name for p in (tmp_path / "saved").glob("*/result.json")) == [
        "L00_dp00", "L00_dp01", "L01_dp00", "L01_dp01"]
    fake.calls.clear()
    again = build_table(load_scene("discharge-60bar"), out=tmp_path / "b.h5",
                        work=tmp_path / "w2", **kw)
    assert fake.calls == [] and again.n_converged == 4
    np.testing.assert_array_equal(read_table(again.table_path).alpha,
                                  read_table(built.table_path).alpha)


def test_reevaluate_leaves_a_restored_result_alone(tmp_path, monkeypatch):
    """--reevaluate on a batch resumed from saved results: a point without its case's
    outputs here is not post-processed again (that would record NaN over its values),
    and the saved copy is not touched."""
    import json

    from rom.cfd.batch.persist import restore_results, save_results

    fake = FakeFoam()
    fake.install(monkeypatch)
    run_batch(_case, [1e-4], [3e4], tmp_path / "a", progress=False)
    f = tmp_path / "a" / "L00_dp00" / "result.json"
    record = json.loads(f.read_text())
    record.update(converged=False, reason="residual h 1.11e-04 >= 1e-04", status="unconverged")
    f.write_text(json.dumps(record))
    save_results(tmp_path / "a", tmp_path / "saved")
    restore_results(tmp_path / "saved", tmp_path / "b")
    saved = (tmp_path / "saved" / "L00_dp00" / "result.json").read_text()
    res = run_batch(_case, [1e-4], [3e4], tmp_path / "b", progress=False, reevaluate=True,
                    on_result=lambda: save_results(tmp_path / "b", tmp_path / "saved"))
    assert res[0][0].reason == "residual h 1.11e-04 >= 1e-04"
    assert (tmp_path / "saved" / "L00_dp00" / "result.json").read_text() == saved


def test_a_failing_save_warns_and_the_batch_goes_on(tmp_path, monkeypatch, capsys):
    import rom.cfd.batch.build as build_mod
    from rom.scene import load_scene

    FakeFoam().install(monkeypatch)

    def broken(work_dir, dest):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(build_mod, "persist_results", broken)
    built = build_mod.build_table(load_scene("discharge-60bar"), lifts=[1e-4], dp="3e4,6e4",
                                  name="t", progress=False, out=tmp_path / "t.h5",
                                  work=tmp_path / "w", save_results=tmp_path / "saved")
    assert built.n_converged == 2
    err = capsys.readouterr().err
    assert err.count("warning: --save-results") == 2 and "No space left on device" in err
    assert built.save_error.startswith("OSError") and "No space left" in built.save_error


def test_the_cli_exits_1_when_the_last_save_failed(tmp_path, monkeypatch, capsys):
    """The table is written, but a batch whose saved results are not up to date did not
    succeed: exit 1 and say so (it exited 0 with a warning per case before)."""
    import rom.cfd.batch.build as build_mod
    from rom.cli import main

    FakeFoam().install(monkeypatch)

    def broken(work_dir, dest):
        raise OSError(30, "Read-only file system")

    monkeypatch.setattr(build_mod, "persist_results", broken)
    rc = main(["tables", "build", "--lifts", "1e-4", "--dp", "3e4", "--work", str(tmp_path / "w"),
               "--out", str(tmp_path / "t.h5"), "--save-results", str(tmp_path / "saved")])
    assert rc == 1 and (tmp_path / "t.h5").is_file()
    err = capsys.readouterr().err
    assert "the last save failed" in err and "Read-only file system" in err


def test_restore_leaves_a_case_folder_without_a_result_alone(tmp_path, monkeypatch):
    """A case folder here without a result (a run killed, or a retry's new attempt) holds
    that run's fields: the saved record of an earlier run is not put beside them (it
    was, and the point then counted as finished on fields it never had); the case runs
    again, and kept_here names it."""
    from rom.cfd.batch.persist import kept_here, restore_results, save_results

    fake = FakeFoam()
    fake.install(monkeypatch)
    lifts, dps = [1e-4], [3e4, 6e4]
    run_batch(_case, lifts, dps, tmp_path / "a", progress=False)
    save_results(tmp_path / "a", tmp_path / "saved")
    (tmp_path / "b" / "L00_dp01" / "100").mkdir(parents=True)  # a killed run's fields
    assert kept_here(tmp_path / "saved", tmp_path / "b") == ["L00_dp01"]
    assert restore_results(tmp_path / "saved", tmp_path / "b") == 1
    assert read_result(tmp_path / "b" / "L00_dp00") is not None
    assert not (tmp_path / "b" / "L00_dp01" / "result.json").exists()
    fake.calls.clear()
    run_batch(_case, lifts, dps, tmp_path / "b", progress=False)
    assert [n for n, _ in fake.calls] == ["L00_dp01"]


def test_an_unreadable_result_is_named_and_the_others_are_copied(tmp_path, monkeypatch):
    """A result.json that is not JSON (a merge conflict in the saved folder) stopped every
    save and restore with a bare JSONDecodeError naming no file; now the others are
    copied, then a BatchError names the file."""
    from rom.cfd.batch.persist import restore_results, save_results

    FakeFoam().install(monkeypatch)
    run_batch(_case, [1e-4], [3e4, 6e4], tmp_path / "a", progress=False)
    save_results(tmp_path / "a", tmp_path / "saved")
    bad = tmp_path / "saved" / "L00_dp01" / "result.json"
    bad.write_text("<<<<<<< HEAD\n{}\n=======\n")
    with pytest.raises(BatchError, match=r"restored 1 result.*L00_dp01/result.json: not a "
                                         r"readable result"):
        restore_results(tmp_path / "saved", tmp_path / "b")
    assert read_result(tmp_path / "b" / "L00_dp00") is not None
    (tmp_path / "a" / "L00_dp00" / "result.json").write_text("{")
    # the good L00_dp01 replaces the damaged saved copy; the damaged work result is named
    with pytest.raises(BatchError, match=r"saved 1 changed.*L00_dp00/result.json"):
        save_results(tmp_path / "a", tmp_path / "saved")
    assert read_result(bad.parent) == read_result(tmp_path / "a" / "L00_dp01")
    with pytest.raises(BatchError, match="L00_dp00/result.json: not a readable result"):
        read_result(tmp_path / "a" / "L00_dp00")


def test_a_resumed_batch_refuses_results_of_another_geometry_or_gas(tmp_path, monkeypatch):
    """The provenance holds the numerical settings only: the same command with another bore
    (the default work folder is named after the scene, which the override does not change)
    reused the other valve's results (review finding). The identity of geometry and gas is
    recorded and compared; a result recorded before it existed is reused as before."""
    import json

    FakeFoam().install(monkeypatch)

    def valve(bore_m, p1_pa=101325.0):
        def mk(lift, dp):
            return SimpleNamespace(lift_m=lift, dp_pa=dp, n_pressure_samples=51,
                                   render=lambda d: d.mkdir(parents=True), fluid="Nitrogen",
                                   T0_K=293.15, p1_pa=p1_pa,
                                   geometry=lambda: {"bore_diameter_m": bore_m})
        return mk

    run_batch(valve(3.8e-3), [1e-4], [3e4], tmp_path, progress=False)
    assert read_result(tmp_path / "L00_dp00").identity
    run_batch(valve(3.8e-3), [1e-4], [3e4], tmp_path, progress=False)  # the same: reused
    for other in (valve(6e-3), valve(3.8e-3, p1_pa=2e5)):
        with pytest.raises(BatchError, match="geometry or gas"):
            run_batch(other, [1e-4], [3e4], tmp_path, progress=False)
    f = tmp_path / "L00_dp00" / "result.json"
    record = json.loads(f.read_text())
    del record["identity"]  # as written before the field existed
    f.write_text(json.dumps(record))
    run_batch(valve(6e-3), [1e-4], [3e4], tmp_path, progress=False)


def test_a_result_renamed_away_during_a_save_is_left_to_the_next_save(tmp_path, monkeypatch):
    """The table's save also copies the mesh-study folders while their batches run: a
    study retry renaming its case between the listing and the copy aborted the whole save
    round with FileNotFoundError (review finding); that one file is left out now, and a
    save that cannot write still fails."""
    import rom.cfd.batch.persist as persist

    FakeFoam().install(monkeypatch)
    run_batch(_case, [1e-4], [3e4, 6e4], tmp_path / "a", progress=False)
    listed = persist._result_files

    def listing_then_rename(folder):
        ok, bad = listed(folder)
        shutil.move(tmp_path / "a" / "L00_dp01", tmp_path / "a" / "L00_dp01.unconverged")
        return ok, bad

    monkeypatch.setattr(persist, "_result_files", listing_then_rename)
    assert persist.save_results(tmp_path / "a", tmp_path / "saved") == 1
    monkeypatch.setattr(persist, "_result_files", listed)
    (tmp_path / "full").write_text("a file where the saved folder should be")
    with pytest.raises(OSError):
        persist.save_results(tmp_path / "a", tmp_path / "full")


def test_an_lts_mean_of_another_rule_is_not_reused(monkeypatch) -> None:
    """A point the LTS-mean rule accepted at spread 0.01 was reused by a batch at 0.001 or
    without the rule (review finding): the rule is recorded and compared; a point
    recorded before it is reused as before."""
    import dataclasses

    import rom.cfd.lts_mean as lm
    from rom.cfd.batch.case_run import lts_mean_result
    from rom.cfd.batch.records import check_result

    case = _case(1e-4, 3e4)
    res = CaseResult(lift_m=1e-4, dp_pa=3e4, converged=False, reason="force not flat",
                     mdot_kg_s=1e-3, mdot_in_kg_s=1e-3, mdot_out_kg_s=1e-3, force_n=1.0,
                     pressure_star=[], n_cells=1, wall_time_s=1.0)
    post = SimpleNamespace(mdot_in_tail_kg_s=1.1e-3, force_tail_n=1.2)
    monkeypatch.setattr(lm, "reason", lambda post, rule, why: f"LTS mean (rule {rule:g})")
    kept = lts_mean_result(res, post, 0.01)
    assert kept.lts_rule == "spread <= 0.01"
    check_result(kept, case, Path("L00_dp00"), "", 0.01)
    for other in (0.001, None):
        with pytest.raises(BatchError, match="an LTS mean at spread <= 0.01, this batch"):
            check_result(kept, case, Path("L00_dp00"), "", other)
    check_result(dataclasses.replace(kept, lts_rule=""), case, Path("L00_dp00"), "", 0.001)


def test_the_identity_holds_the_3d_reeds_shape_to_a_tenth_of_a_nanometre() -> None:
    """The 3D reed's bent shape depends on the retainer and the reed's structure, which
    the geometry does not hold: a retainer change kept the identity (a final-read
    finding). Round-off far below 0.1 nm leaves it unchanged (another machine)."""
    from rom.cfd.batch.identity import case_identity
    from rom.cfd.flapper3d.case import Flapper3DCase
    from rom.cfd.flapper3d.geometry import Flapper3DGeometry

    xb = Flapper3DGeometry().bore_axis_s_m
    s = (0.0, 0.5 * xb, xb, 2 * xb)

    def case(w):
        return Flapper3DCase(lift_m=1e-4, dp_pa=3e4, shape_s_m=s, shape_w_m=w)

    base = case((0.0, 0.5e-4, 1e-4, 2e-4))
    assert case_identity(base) == case_identity(case((0.0, 0.5e-4 + 1e-16, 1e-4, 2e-4)))
    assert case_identity(base) != case_identity(case((0.0, 0.5e-4 + 2.9e-6, 1e-4, 2e-4)))
