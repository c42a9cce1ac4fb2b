"""The propagated global error estimate as an option of ``rom.simulate`` and ``flapper run
--global-error`` (the estimate itself: tests/test_full_order.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import rom
from rom import load_scene
from rom.cli import main
from rom.scene import SceneError

# 12 ms of the 60 bar surge: the lift-off through the seat film, where the summed local
# estimates are no bound (tests/test_full_order.py)
SHORT = {"run.duration_s": 0.012}


def test_the_estimate_is_reported_and_leaves_the_solution_unchanged() -> None:
    scene = load_scene("discharge-60bar").with_changes(SHORT)
    plain = rom.simulate(scene)
    est = rom.simulate(scene, global_error=True)
    # the shadow step runs beside the solution: the same floats, step for step
    np.testing.assert_array_equal(est.lift_m, plain.lift_m)
    assert est.stats["n_steps"] == plain.stats["n_steps"]
    assert "integrator_global_error_m" not in plain.stats
    g = est.stats["integrator_global_error_m"]
    assert np.isfinite(g) and g > 0.0
    assert rom.summary(est)["integrator_global_error_m"] == g
    assert "integrator_global_error_m" not in rom.summary(plain)


@pytest.mark.parametrize(("change", "named"), [
    ({"fidelity.model": "1d"}, "fidelity.model = '1d'"),
    ({"fidelity.auto": True}, "fidelity.auto = true"),
])
def test_other_model_levels_refuse_it(change: dict, named: str) -> None:
    scene = load_scene("discharge-60bar").with_changes({**SHORT, **change})
    with pytest.raises(SceneError, match="only the modal ROM") as exc:
        rom.simulate(scene, global_error=True)
    assert named in str(exc.value)


def test_flapper_run_global_error(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    rc = main(["run", "--global-error", "--no-plots", "--set", "run.duration_s=0.012",
               "--out", str(out)])
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["integrator_global_error_m"] > 0.0
    assert "propagated global error" in capsys.readouterr().out
    bad = tmp_path / "bad"
    rc = main(["run", "--global-error", "--no-plots", "--set", "run.duration_s=0.012",
               "--set", "fidelity.model=1d", "--out", str(bad)])
    assert rc != 0 and not bad.exists()
    assert "only the modal ROM" in capsys.readouterr().err
