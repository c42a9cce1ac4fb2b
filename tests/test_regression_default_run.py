"""Regression pin of the default run: refactoring must not move the physics.

Not evidence of accuracy (the physics tests are): it holds the figures of the default
scene to the digits ``flapper run`` prints. Set at 72848f2, before the package layout
changed; moved since only by commits meant to change the model, each saying why: the
squeeze film over the bore as two lands (n_steps 71345 -> 71347, the printed figures
unchanged); the compliant clamp of the reed (issue 13 item 8: mounted first mode 829 ->
729 Hz; max lift 0.6598 -> 0.6602 mm at 26.92 -> 26.95 ms, retainer 0.0253 -> 0.0258 mm,
max dp 3.368 -> 3.367 bar, peak mass flow 11.750 -> 11.751 g/s, mass 0.6609 -> 0.6630 g,
open 153.56 -> 153.57 ms, n_steps 71347 -> 64923); the rig refitted for it (at 60 bar:
26.95 -> 26.93 ms, max dp 3.367 -> 3.369 bar, peak mass flow 11.751 -> 11.758 g/s,
mass 0.6630 -> 0.6707 g, n_steps 64923 -> 64761).
"""

from __future__ import annotations

import pytest

from rom import load_scene, simulate, summary


@pytest.mark.slow
def test_default_run_figures_are_unchanged() -> None:
    s = summary(simulate(load_scene("discharge-60bar")))
    # half a unit of the last printed digit
    assert s["max_lift_m"] == pytest.approx(0.6602e-3, abs=0.5e-7)
    assert s["time_of_max_lift_s"] == pytest.approx(26.93e-3, abs=0.5e-5)
    assert s["max_retainer_deflection_m"] == pytest.approx(0.0258e-3, abs=0.5e-7)
    assert s["max_dp_pa"] == pytest.approx(3.369e5, abs=50.0)
    assert s["peak_mdot_kg_s"] == pytest.approx(11.758e-3, abs=0.5e-6)
    assert s["mass_kg"] == pytest.approx(0.6707e-3, abs=0.5e-7)
    assert s["open_duration_s"] == pytest.approx(153.57e-3, abs=0.5e-5)
    assert s["n_steps"] == 64761
