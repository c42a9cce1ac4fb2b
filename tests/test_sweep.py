"""``flapper sweep`` / ``rom.sweep``: rows, validation, the table, failures, resume, jobs.

The runs are the default scene cut to 12 ms (lift-off and the first retainer contact),
so that a row costs a fraction of a second; a process's first sweep still warms up for
several seconds (kernel, gas tables), so every test that runs scenes is marked slow.
The throughput of the full default scene is measured by hand, not here (no timed
assertions).
"""

from __future__ import annotations

import json
import math

import h5py
import pytest

import rom
from rom.cli import main
from rom.scene import SceneError
from rom.sweeps.plan import SweepError, expand, parse_grid, plan_fingerprint, read_list_file
from rom.sweeps.runner import plan_sweep
from rom.sweeps.table import SweepTable, journal_path, read_table_rows
from rom.sweeps.worker import FIGURES

SHORT = "run.duration_s=0.012"
#: the columns that depend on the machine and its load, not on the scene
TIMING = {"core_s", "setup_s", "summary_s", "wall_s", "cpu_s", "compile_s", "warm_s",
          "worker"}


def _equal(x: object, y: object) -> bool:
    """Equality with NaN equal to NaN (a row's 'no such figure', e.g. no interval)."""
    if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
        return True
    return x == y


def _same_row(a: dict, b: dict) -> None:
    """Two rows agree in every column, NaN where both have no figure."""
    assert a.keys() == b.keys()
    for k in a:
        assert _equal(a[k], b[k]), (k, a[k], b[k])


def _same_figures(a: dict, b: dict) -> None:
    """Two rows of the same scene agree exactly, but for their timing (deterministic run)."""
    for k in a:
        if k in TIMING:
            continue
        x, y = a[k], b[k]
        if isinstance(x, float) and math.isnan(x):
            assert isinstance(y, float) and math.isnan(y), k
        else:
            assert x == y, (k, x, y)


# --- rows ------------------------------------------------------------------------------

def test_grid_is_the_product_of_its_values_in_order() -> None:
    grid = parse_grid(["reed.thickness_m=0.2e-3,0.25e-3", "gas.fluid=Nitrogen,Air,CO2"])
    assert grid == [("reed.thickness_m", [0.2e-3, 0.25e-3]),
                    ("gas.fluid", ["Nitrogen", "Air", "CO2"])]
    specs = expand(grid, None)
    assert [dict(s.overrides) for s in specs] == [
        {"reed.thickness_m": t, "gas.fluid": f}
        for t in (0.2e-3, 0.25e-3) for f in ("Nitrogen", "Air", "CO2")]
    assert all(s.scene is None for s in specs)


def test_grid_values_are_toml_and_a_mapping_works_too() -> None:
    assert parse_grid(["contact.seat=true,false", "reed.elements=40"]) == [
        ("contact.seat", [True, False]), ("reed.elements", [40])]
    assert parse_grid({"run.rtol": [1e-5, 1e-6], "reed.elements": 40}) == [
        ("run.rtol", [1e-5, 1e-6]), ("reed.elements", [40])]


@pytest.mark.parametrize("item, words", [
    ("reed.thickness_m", "expected KEY=V1,V2"),
    ("reed.thickness_m=", "one or more comma-separated values"),
    # an empty value was dropped: 30,,60, ran 30 and 60 (review finding)
    ("source.test_pressure_bar=30,,60", "an empty value between commas"),
    ("source.test_pressure_bar=30,60,", "an empty value between commas"),
])
def test_a_bad_grid_item_is_refused(item: str, words: str) -> None:
    with pytest.raises(SweepError, match=words):
        parse_grid([item])


def test_a_grid_key_given_twice_is_refused() -> None:
    with pytest.raises(SweepError, match="given twice"):
        parse_grid(["run.rtol=1e-5", "run.rtol=1e-6"])


def test_list_file_rows_with_grid(tmp_path) -> None:
    (tmp_path / "mine.toml").write_text('extends = "discharge-60bar"\n[reed]\n'
                                        'thickness_m = 0.3e-3\n')
    lst = tmp_path / "runs.txt"
    lst.write_text("# scenes of the study\n"
                   "discharge-60bar source.test_pressure_bar=30\n"
                   "\n"
                   "mine.toml\n"
                   "run.rtol=1e-6 'description=a b'\n")
    specs = read_list_file(lst)
    assert [s.scene for s in specs] == ["discharge-60bar", str(tmp_path / "mine.toml"), None]
    assert specs[2].overrides == (("run.rtol", 1e-6), ("description", "a b"))
    rows = plan_sweep("discharge-60bar", grid=["contact.restitution=0.5,0.7"], list_file=lst)
    assert len(rows) == 6
    assert rows[2].scene.reed.thickness_m == 0.3e-3  # the file's own key
    assert rows[3].scene.contact.restitution == 0.7
    assert rows[5].scene.run.rtol == 1e-6 and rows[5].scene.description == "a b"
    assert len({r.key for r in rows}) == 6


def test_a_key_set_twice_in_a_row_is_refused(tmp_path) -> None:
    """A list row's key that --grid sets too ran the grid's value; a key twice on one line
    ran the last (review finding): both are refused, naming the line and the key."""
    lst = tmp_path / "runs.txt"
    lst.write_text("reed.thickness_m=2e-4\n")
    with pytest.raises(SweepError, match="runs.txt:1: reed.thickness_m is set by the list "
                                         "row and by --grid"):
        plan_sweep(grid=["reed.thickness_m=3e-4"], list_file=lst)
    lst.write_text("run.rtol=1e-5 run.rtol=1e-6\n")
    with pytest.raises(SweepError, match="runs.txt:1: run.rtol is set twice"):
        read_list_file(lst)


def test_the_same_scene_twice_is_refused() -> None:
    with pytest.raises(SweepError, match="row 1 .* is the same scene as row 0"):
        plan_sweep(grid=["run.rtol=1e-5,1.0e-5"])


@pytest.mark.parametrize("grid, words", [
    (["reed.thickness_mm=1e-3"], ["sweep row 0", "unknown key 'reed.thickness_mm'",
                                  "allowed keys in [reed]"]),
    (["run.rtol=1e-5,0.5"], ["sweep row 1", "run.rtol = 0.5", "allowed <= 0.1"]),
    (["fidelity.model=modal,3d"], ["sweep row 1", "fidelity.model = '3d'", "modal | 1d"]),
    # a resource check (the mesh's modes) past the first row: it ran and failed there
    (["fidelity.reed_modes=4,500"], ["sweep row 1", "fidelity.reed_modes = 500",
                                     "allowed 0 (all) or 1 to"]),
])
def test_a_bad_key_or_value_fails_before_anything_runs(tmp_path, grid, words) -> None:
    out = tmp_path / "s.h5"
    with pytest.raises(SceneError) as exc:
        rom.sweep(grid=grid, out=out, progress=False)
    for w in words:
        assert w in str(exc.value)
    assert not out.exists() and not journal_path(out).exists()


def test_cli_bad_value_is_exit_2_naming_it(tmp_path, capsys) -> None:
    assert main(["sweep", "--grid", "run.rtol=0.5", "--out", str(tmp_path / "s.h5")]) == 2
    err = capsys.readouterr().err
    assert "run.rtol = 0.5" in err and "allowed <= 0.1" in err


@pytest.mark.parametrize("name, words", [("s.csv", "allowed a file ending in .h5"),
                                         ("", "allowed a file ending in .h5")])
def test_a_bad_output_file_is_refused(tmp_path, name, words) -> None:
    with pytest.raises(SweepError, match=words):
        rom.sweep(grid=[SHORT], out=tmp_path / name, progress=False)


def test_jobs_must_be_a_positive_integer(tmp_path) -> None:
    with pytest.raises(SweepError, match="--jobs 0: allowed an integer >= 1"):
        rom.sweep(grid=[SHORT], out=tmp_path / "s.h5", jobs=0, progress=False)


# --- running ---------------------------------------------------------------------------

GRID = [SHORT, "contact.restitution=0.5,0.7", "reed.damping_ratio=0.01,0.02"]


@pytest.fixture(scope="module")
def done(tmp_path_factory):
    """A four-row sweep in this process (jobs = 1)."""
    out = tmp_path_factory.mktemp("sweep") / "s.h5"
    return rom.sweep(grid=GRID, out=out, jobs=1, progress=False)


@pytest.mark.slow
def test_output_table_has_a_row_per_scene_with_inputs_figures_and_status(done) -> None:
    assert done.n_planned == done.n_ran == 4 and done.n_failed == 0 and done.n_resumed == 0
    assert not journal_path(done.out).exists()  # removed once the table is complete
    attrs, rows = read_table_rows(done.out)
    assert attrs["n_rows_planned"] == 4
    assert list(rows[0]) == ["index", "key", "scene", "overrides", "run.duration_s",
                             "contact.restitution", "reed.damping_ratio", *FIGURES,
                             "status", "error", "worker"]
    assert [r["index"] for r in rows] == [0, 1, 2, 3]
    assert [(r["contact.restitution"], r["reed.damping_ratio"]) for r in rows] == [
        (0.5, 0.01), (0.5, 0.02), (0.7, 0.01), (0.7, 0.02)]
    assert all(r["status"] == "ok" and r["error"] == "" for r in rows)
    assert json.loads(rows[1]["overrides"]) == {"run.duration_s": 0.012,
                                                "contact.restitution": 0.5,
                                                "reed.damping_ratio": 0.02}
    with h5py.File(done.out) as f:  # typed columns, readable without rom
        assert f["rows/max_lift_m"].dtype.kind == "f"
        assert f["rows/n_steps"].dtype.kind == "i"
        assert f["rows/status"][0] == b"ok"


@pytest.mark.slow
def test_rows_are_what_a_single_run_of_the_scene_gives(done) -> None:
    # the worker's setup cache gives the same figures as rom.simulate's own assembly
    plan = plan_sweep(grid=GRID)
    for i in (0, 3):
        s = rom.summary(rom.simulate(plan[i].scene))
        r = done.rows[i]
        assert r["key"] == plan[i].key
        for k in ("max_lift_m", "max_dp_pa", "peak_mdot_kg_s", "mass_kg", "impacts",
                  "n_steps", "time_of_max_lift_s", "energy_residual_rel"):
            assert r[k] == s[k], k
        f = s["interval_frequencies_hz"] or [math.nan]
        assert _equal(r["first_interval_frequency_hz"], f[0])
        assert _equal(r["last_interval_frequency_hz"], f[-1])
        assert r["phases"] == ",".join(p["name"] for p in s["phases"])
        assert r["open_at_end"] == int(s["open_at_end"])


@pytest.mark.slow
def test_rerun_of_a_finished_sweep_runs_nothing(done) -> None:
    again = rom.sweep(grid=GRID, out=done.out, jobs=1, progress=False)
    assert again.n_ran == 0 and again.n_resumed == 4
    for a, b in zip(done.rows, again.rows, strict=True):
        _same_row(a, b)


@pytest.mark.slow
def test_resume_after_a_partial_file_runs_only_the_rest(done, tmp_path) -> None:
    plan = plan_sweep(grid=GRID)
    out = tmp_path / "s.h5"
    # a killed run: row 0 in the table (its last rewrite), row 2 only in the journal,
    # and the journal's last line torn mid-write
    part = SweepTable(out, plan, plan_fingerprint(plan))
    part.rows = {0: done.rows[0]}
    part.write()
    part.add(done.rows[2])
    part.close()
    with open(journal_path(out), "a") as fh:
        fh.write(json.dumps(done.rows[3])[:40])
    # resumed and interrupted again after its first row: the torn line was cut, the new
    # row is readable, and the table of what is done was written on the way out
    with pytest.MonkeyPatch.context() as monkey:
        monkey.setattr(SweepTable, "add", _add_then_interrupt(SweepTable.add))
        with pytest.raises(KeyboardInterrupt):
            rom.sweep(grid=GRID, out=out, jobs=1, progress=False)
    assert [r["index"] for r in read_table_rows(out)[1]] == [0, 1, 2]
    lines = journal_path(out).read_text().splitlines()
    assert [json.loads(x)["index"] for x in lines[1:]] == [2, 1]
    again = rom.sweep(grid=GRID, out=out, jobs=1, progress=False)
    assert again.n_resumed == 3 and again.n_ran == 1
    _same_row(again.rows[0], done.rows[0])  # not rerun
    _same_row(again.rows[2], done.rows[2])
    for a, b in zip(done.rows, again.rows, strict=True):
        _same_figures(a, b)
    assert not journal_path(out).exists()


def test_a_sweep_resumed_after_its_table_changed_is_refused(tmp_path) -> None:
    """A row's key held the table's path, not its content: after the table was rebuilt
    in place, a resumed sweep kept the old table's rows and exited 0 (review finding).
    The key holds the files' content, so the plan is another sweep's and is refused."""
    import shutil

    from rom.resources import tables_dir

    table = tmp_path / "t.h5"
    shutil.copy(tables_dir() / "reference_valve_axisymmetric.h5", table)
    grid = [SHORT, f"tables.file={table}"]
    out = tmp_path / "s.h5"
    rom.sweep(grid=grid, out=out, jobs=1, progress=False)
    assert rom.sweep(grid=grid, out=out, jobs=1, progress=False).n_ran == 0
    with h5py.File(table, "r+") as f:  # the same file, rebuilt: other values
        f.attrs["provenance"] = str(f.attrs.get("provenance", "")) + " (rebuilt)"
    with pytest.raises(SweepError, match="another plan .*a file a scene reads, its table"):
        rom.sweep(grid=grid, out=out, jobs=1, progress=False)


def _add_then_interrupt(add):
    def wrapped(self, row):
        add(self, row)
        raise KeyboardInterrupt  # a Ctrl-C right after the row reached the journal
    return wrapped


@pytest.mark.slow
def test_a_changed_grid_with_the_same_out_is_refused(done) -> None:
    with pytest.raises(SweepError, match="holds a sweep of another plan"):
        rom.sweep(grid=[SHORT, "contact.restitution=0.5,0.6"], out=done.out, jobs=1,
                  progress=False)


@pytest.mark.slow
def test_a_failing_scene_is_a_failed_row_and_exit_1(tmp_path, capsys) -> None:
    # the second row runs out of its step budget (the first 12 ms take about 4300 steps):
    # a failure no check before the run can see, so a failed row (a row whose resources
    # are wrong is refused before anything runs: test_a_bad_key_or_value_fails_before...)
    out = tmp_path / "s.h5"
    rc = main(["sweep", "--grid", SHORT, "--grid", "run.max_steps=0,800",
               "--jobs", "1", "--out", str(out), "--no-progress"])
    assert rc == 1
    text = capsys.readouterr().out
    assert "1 of 2 scenes failed" in text
    _, rows = read_table_rows(out)
    good, bad = rows
    assert bad["status"] == "failed" and "step budget" in bad["error"]
    assert "run.max_steps" in bad["error"]
    assert math.isnan(bad["max_lift_m"]) and bad["n_steps"] == -1
    assert good["status"] == "ok" and good["max_lift_m"] > 0.3e-3


def test_a_row_of_another_valve_is_refused_before_anything_runs(tmp_path, capsys) -> None:
    """Its table was built for another bore: only row 0's resources were checked, so it
    ran and became a failed row (review finding); now the sweep is refused, exit 2."""
    out = tmp_path / "s.h5"
    rc = main(["sweep", "--grid", SHORT, "--grid", "valve.bore_diameter_m=3.8e-3,3.5e-3",
               "--jobs", "1", "--out", str(out), "--no-progress"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "sweep row 1" in err and "valve.bore_diameter_m = 0.0035" in err
    assert "accept_mismatch" in err and not out.exists()


@pytest.mark.slow
def test_parquet_table_holds_the_same_rows(done, tmp_path) -> None:
    pytest.importorskip("pyarrow")
    out = tmp_path / "s.parquet"
    # the plan's rows copied in (a finished journal), so that nothing has to run again
    plan = plan_sweep(grid=GRID)
    t = SweepTable(out, plan, plan_fingerprint(plan))
    t.rows = {r["index"]: r for r in done.rows}
    t.write(final=True)
    _, a = read_table_rows(done.out)
    _, b = read_table_rows(out)
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        _same_row(x, y)


@pytest.mark.slow
def test_two_jobs_give_the_same_rows_as_one(done, tmp_path) -> None:
    two = rom.sweep(grid=GRID, out=tmp_path / "s.h5", jobs=2, progress=False)
    assert two.n_ran == 4 and two.n_failed == 0
    for a, b in zip(done.rows, two.rows, strict=True):
        _same_figures(a, b)


@pytest.mark.slow
def test_pool_workers_take_the_environment_of_the_pools_start(monkeypatch) -> None:
    # the forkserver keeps the environment it started with; a worker must see the
    # parent's of the moment (FLAPPER_CACHE_DIR may change between sweeps), as a spawned
    # one did. Two pools in one process: the second's worker is forked from the server
    # the first started (or an earlier test did), so without adopt_environment it
    # would see "first" (or nothing)
    import os
    from concurrent.futures import ProcessPoolExecutor

    from rom.sweeps.runner import pool_context
    from rom.sweeps.worker import adopt_environment

    for value in ("first", "second"):
        monkeypatch.setenv("FLAPPER_SWEEP_TEST_VALUE", value)
        with ProcessPoolExecutor(max_workers=1, mp_context=pool_context(),
                                 initializer=adopt_environment,
                                 initargs=(dict(os.environ),)) as ex:
            assert ex.submit(os.getenv, "FLAPPER_SWEEP_TEST_VALUE").result() == value
            assert ex.submit(os.getpid).result() != os.getpid()


@pytest.mark.slow
def test_a_killed_sweep_loses_only_its_running_scenes(tmp_path) -> None:
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "k.h5"
    grid = [SHORT, "contact.restitution=0.4,0.5,0.6,0.7,0.8,0.9"]
    argv = [sys.executable, "-m", "rom.cli", "sweep", *(a for g in grid for a in ("--grid", g)),
            "--jobs", "2", "--out", str(out), "--no-progress"]
    # its own process group: the kill takes the pool's workers with it, as a Ctrl-\\ or
    # the batch system's kill would
    proc = subprocess.Popen(argv, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    journal = journal_path(out)
    t0 = time.monotonic()
    try:
        while time.monotonic() - t0 < 300:
            if journal.exists() and len(journal.read_text().splitlines()) >= 3:
                break  # the header and two finished rows
            assert proc.poll() is None, "the sweep ended before it could be killed"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    lines = journal.read_text().splitlines()
    before = {json.loads(x)["index"]: json.loads(x) for x in lines[1:] if x.endswith("}")}
    assert 2 <= len(before) < 6
    again = rom.sweep(grid=grid, out=out, jobs=1, progress=False)
    assert again.n_resumed == len(before) and again.n_ran == 6 - len(before)
    assert [r["status"] for r in again.rows] == ["ok"] * 6
    for i, row in before.items():
        assert again.rows[i]["wall_s"] == row["wall_s"]  # kept, not run again


@pytest.mark.slow
def test_a_rigid_disk_scene_runs_its_own_model(tmp_path) -> None:
    # the worker picks the model as rom.api.simulate does: the rigid disk's max lift,
    # not a modal run of a reed the scene does not describe
    from rom.scene import load_scene

    out = tmp_path / "d.h5"
    rc = main(["sweep", "fsi-disk", "--grid", "rigid_disk.stiffness_n_m=2.0e4", "--jobs", "1",
               "--out", str(out), "--no-progress"])
    assert rc == 0
    _, rows = read_table_rows(out)
    direct = rom.summary(rom.simulate(load_scene("fsi-disk")))
    assert rows[0]["status"] == "ok"
    assert rows[0]["max_lift_m"] == pytest.approx(direct["max_lift_m"], rel=1e-12)
