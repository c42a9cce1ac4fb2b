"""Regression pin of the default run: refactoring must not move the physics.

Not evidence of accuracy (the physics tests are): it holds the figures of the default
scene to the digits ``flapper run`` prints. Set at 72848f2, before the package layout
changed; moved since only by commits meant to change the model, each saying why: the
squeeze film over the bore as two lands (n_steps 71345 -> 71347, the printed figures
unchanged); the impact law with the scene's restitution at every impact speed (its
damping scaled by each contact's approach speed, floored for resting contact: n_steps
71347 -> 65491, the printed figures unchanged); the compressible squeeze film growing
down to the contact tolerance (10 um, was held below 50 um): max lift 0.6598 -> 0.6599 mm
at 26.92 -> 27.00 ms, max dp 3.368 -> 3.369 bar, peak mass flow 11.750 -> 11.752 g/s,
open duration 153.56 -> 153.36 ms, n_steps 65491 -> 65843.
"""

from __future__ import annotations

import pytest

from rom import load_scene, simulate, summary


@pytest.mark.slow
def test_default_run_figures_are_unchanged() -> None:
    s = summary(simulate(load_scene("discharge-60bar")))
    # half a unit of the last printed digit
    assert s["max_lift_m"] == pytest.approx(0.6599e-3, abs=0.5e-7)
    assert s["time_of_max_lift_s"] == pytest.approx(27.00e-3, abs=0.5e-5)
    assert s["max_retainer_deflection_m"] == pytest.approx(0.0253e-3, abs=0.5e-7)
    assert s["max_dp_pa"] == pytest.approx(3.369e5, abs=50.0)
    assert s["peak_mdot_kg_s"] == pytest.approx(11.752e-3, abs=0.5e-6)
    assert s["mass_kg"] == pytest.approx(0.6609e-3, abs=0.5e-7)
    assert s["open_duration_s"] == pytest.approx(153.36e-3, abs=0.5e-5)
    assert s["n_steps"] == 65843
