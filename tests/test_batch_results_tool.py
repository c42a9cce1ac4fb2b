"""tools/batch_results.py: a batch's results saved under tables/batches and restored."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rom.cfd.batch.records import read_result
from tests.tool_modules import load_tool

RESULT = {"lift_m": 1e-4, "dp_pa": 6e4, "converged": True, "reason": "converged",
          "mdot_kg_s": 1e-3, "mdot_in_kg_s": 1e-3, "mdot_out_kg_s": 1e-3, "force_n": 0.4,
          "pressure_star": [1.0, 0.5], "n_cells": 100, "wall_time_s": 1.0,
          "status": "converged"}


def test_save_then_restore_by_the_work_folders_name(tmp_path: Path, monkeypatch, capsys):
    tool = load_tool("batch_results")
    monkeypatch.setattr(tool, "SAVED", tmp_path / "saved")
    work = tmp_path / "run1" / "my_batch"
    (work / "L00_dp01").mkdir(parents=True)
    (work / "L00_dp01" / "result.json").write_text(json.dumps(RESULT))
    (work / "L00_dp02").mkdir()  # a case still running: no result, nothing saved
    assert tool.main(["save", str(work)]) == 0
    assert "saved 1 changed" in capsys.readouterr().out
    assert (tmp_path / "saved" / "my_batch" / "L00_dp01" / "result.json").is_file()
    new = tmp_path / "run2" / "my_batch"
    assert tool.main(["restore", str(new)]) == 0
    assert read_result(new / "L00_dp01") == read_result(work / "L00_dp01")
    assert not (new / "L00_dp02").exists()
    with pytest.raises(FileNotFoundError, match="not a folder"):
        tool.main(["restore", str(new), "--name", "other"])
