"""A run that finds its set-up in the disk cache imports none of the packages only that
set-up needs (issue 15: CoolProp, scipy.signal, scipy.stats, scipy.optimize; scipy.special,
for the summary's trend test, only at a critical t), and a run without plots no
matplotlib; one with plots no pyplot (the figures are drawn without it). Structural,
not timed: it checks sys.modules."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOT_ON_A_WARM_RUN = ("CoolProp", "scipy.signal", "scipy.stats", "scipy.optimize",
                     "scipy.special", "fluids", "matplotlib")


def _run(cache: Path, out: Path, plots: bool = False) -> list[str]:
    code = (f"import json, sys, rom; rom.run('discharge-60bar', out=sys.argv[1], plots={plots}, "
            "overwrite=True); print(json.dumps(sorted(sys.modules)))")
    env = {**os.environ, "FLAPPER_CACHE_DIR": str(cache),
           "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-c", code, str(out)], capture_output=True,
                          text=True, env=env, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_a_warm_run_imports_no_set_up_package(tmp_path: Path) -> None:
    cold = _run(tmp_path / "cache", tmp_path / "out")
    assert "CoolProp" in cold  # the empty cache made the tables (the check can fail)
    warm = _run(tmp_path / "cache", tmp_path / "out")
    loaded = [m for m in NOT_ON_A_WARM_RUN if m in warm]
    assert loaded == [], loaded


@pytest.mark.slow
def test_a_run_with_plots_draws_them_without_pyplot(tmp_path: Path) -> None:
    mods = _run(tmp_path / "cache", tmp_path / "out", plots=True)
    assert "matplotlib.figure" in mods  # it did plot (the check can fail)
    assert "matplotlib.pyplot" not in mods
    assert sorted(p.name for p in (tmp_path / "out").glob("*.png")) == [
        "frequency.png", "lift_pressure.png", "mass_flow.png"]
