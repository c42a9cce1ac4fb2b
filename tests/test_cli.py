"""The flapper CLI end to end on short runs (same code path as the API)."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from rom.cli import main
from rom.results.result_file import read_result

DATA = Path(__file__).resolve().parent / "data"  # test tables (superseded, not shipped)

SUMMARY_KEYS = {"max_lift_m", "time_of_max_lift_s", "max_retainer_deflection_m",
                "open_duration_s", "impacts", "interval_frequencies_hz", "interval_times_s",
                "peak_mdot_kg_s", "mass_kg", "wall_time_s", "n_steps", "phases"}
MODES_KEYS = {"reed_free_hz", "reed_mounted_hz", "retainer_hz"}


def test_run_writes_result_summary_and_plots(tmp_path, capsys):
    out = tmp_path / "run"
    sj = tmp_path / "s.json"
    rc = main(["run", "--set", "run.duration_s=0.02", "--out", str(out), "--summary-json",
               str(sj)])
    assert rc == 0
    s = json.loads(sj.read_text())
    assert SUMMARY_KEYS <= set(s)
    assert json.loads((out / "summary.json").read_text()) == s
    for png in ("lift_pressure.png", "mass_flow.png", "frequency.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    back = read_result(out / "result.h5")
    assert np.isclose(back.lift_m.max(), s["max_lift_m"], rtol=0, atol=0)
    with h5py.File(out / "result.h5") as f:
        scene = json.loads(f.attrs["scene_json"])
        assert scene["run"]["duration_s"] == 0.02
        assert len(f.attrs["table_sha256"]) == 64
    printed = capsys.readouterr().out
    assert "max lift at bore axis" in printed
    # 20 ms of the 60 bar surge: no pressure peak inside the run, so no phase (iii) or
    # (iv), and no return to the seat; the line is printed either way
    assert all(set(p) == {"name", "start_s", "end_s"} for p in s["phases"])
    assert "surge phases" in printed


@pytest.mark.calibration
def test_modes_json(tmp_path):
    """Calibration check: reed modes calibrated to the published measured 366 Hz free (with
    the compliant clamp), and with a rigid clamp to the FEA's 400 Hz free, 829 Hz mounted."""
    js = tmp_path / "m.json"
    assert main(["modes", "--json", str(js)]) == 0
    m = json.loads(js.read_text())
    assert MODES_KEYS <= set(m)
    # Calibration targets of the reference valve (valve_facts.md), 0.5 % as the issue asks.
    assert m["reed_free_hz"][0] == pytest.approx(366.0, rel=5e-3)
    assert m["clamp_free_n_m_rad"] > 0.0
    rigid = tmp_path / "rigid.json"
    assert main(["modes", "--json", str(rigid), "--set", "reed.clamp_effective_length_m=0"]) == 0
    m = json.loads(rigid.read_text())
    assert m["reed_free_hz"][0] == pytest.approx(400.0, rel=5e-3)
    assert m["reed_mounted_hz"][0] == pytest.approx(829.0, rel=5e-3)
    assert m["clamp_free_n_m_rad"] is None and m["clamp_mounted_n_m_rad"] is None


def test_scenes_lists_default(capsys):
    assert main(["scenes"]) == 0
    assert "discharge-60bar" in capsys.readouterr().out


def test_bad_set_is_a_clear_error(capsys):
    assert main(["run", "--set", "reed.thickness_m=-1"]) == 2
    err = capsys.readouterr().err
    assert "reed.thickness_m" in err and "-1" in err and "allowed" in err


def test_an_error_after_the_input_checks_exits_1_not_2(capsys, monkeypatch, tmp_path):
    """Exit code 2 says 'bad input, nothing was run': an OSError or ValueError raised once
    the run has started (here: the result file cannot be written) is no input error."""
    from rom import api

    def fails(*a, **k):
        raise OSError(28, "No space left on device", str(tmp_path / "result.h5"))

    monkeypatch.setattr(api, "run", fails)
    rc = main(["run", "--set", "run.duration_s=0.001", "--no-plots", "--out",
               str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 1
    assert "error during the run (its input checks had passed)" in err
    assert "No space left on device" in err


def test_unknown_scene_lists_shipped(capsys):
    assert main(["modes", "no-such-scene"]) == 2
    assert "discharge-60bar" in capsys.readouterr().err


def test_tables_show_prints_summary_and_png(tmp_path, capsys):

    png = tmp_path / "t.png"
    assert main(["tables", "show", str(DATA / "reference_discharge.h5"),
                 "--png", str(png)]) == 0
    out = capsys.readouterr().out
    assert "PROVISIONAL" in out and "converged points: 75 of 75" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_tables_show_refuses_malformed(tmp_path, capsys):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"not hdf5")
    assert main(["tables", "show", str(bad)]) == 2
    assert "bad.h5" in capsys.readouterr().err


def test_tables_build_without_openfoam_is_a_clear_error(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PATH", str(tmp_path))  # no blockMesh anywhere
    rc = main(["tables", "build", "--lifts", "1e-4", "--dp", "3e4", "--work",
               str(tmp_path / "w"), "--out", str(tmp_path / "t.h5")])
    assert rc == 2
    assert "blockMesh" in capsys.readouterr().err
    assert not (tmp_path / "t.h5").exists()


@pytest.mark.parametrize(("args", "msg"), [
    (["--lifts", "2e-4,1e-4", "--dp", "3e4"], "increase strictly"),
    (["--lifts", "0,1e-4", "--dp", "3e4"], "> 0"),
    (["--lifts", "1e-4", "--dp", "3e4", "--np", "0"], "--np 0"),
    (["--lifts", "1e-4", "--dp", "3e4", "--jobs", "0"], "--jobs 0"),
])
def test_tables_build_bad_requests(args, msg, capsys):
    assert main(["tables", "build", *args]) == 2
    assert msg in capsys.readouterr().err
