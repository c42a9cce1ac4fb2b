"""Regression pin of the default run: refactoring must not move the physics.

Not evidence of accuracy (the physics tests are): it holds the figures of the default
scene to the digits ``flapper run`` prints. Set at 72848f2, before the package layout
changed; moved since only by commits meant to change the model, each saying why: the
squeeze film over the bore as two lands (n_steps 71345 -> 71347, the printed figures
unchanged); since then, for issue 13: the rig's energy balance with physical orifices
and a 10 cm^3 chamber, refitted on the 60 bar surge only; the compliant clamp; the impact
law with the scene's restitution at every speed (max lift 0.6598 -> 0.6609 mm at 26.60 ms,
max dp 3.368 -> 3.400 bar, peak mass flow 11.750 -> 12.120 g/s, mass 0.6609 -> 1.1739 g:
the adiabatic chamber is colder and the reed returns to the seat; n_steps 59086); the
compressible squeeze film per strip growing down to the contact tolerance (10 um, was
held below 50 um), merged onto that rig: time of max lift 26.60 -> 26.75 ms, open
duration 153.66 -> 153.54 ms, n_steps 59086 -> 59270, the other printed figures
unchanged; 48 contact points (were 24) and the rig refitted with them (solenoid area
8.614e-7 -> 8.616e-7 m^2): max lift 0.6609 -> 0.6610 mm at 26.75 -> 26.74 ms, peak mass
flow 12.120 -> 12.123 g/s, mass 1.1739 -> 1.1742 g, open 153.54 -> 153.52 ms, n_steps
59270 -> 59087 (retainer deflection 0.0262 mm, max dp 3.400 bar unchanged). For issue 15
the exponential integrator (rom.transient.expint) replaced DP5: n_steps 59087 -> 59053,
the printed figures unchanged (on the 24-point scene before the film: 59086 -> 41116,
lift RMS error against the converged 24/6/128-point reference 1.027e-3 of max lift
before and after); the film forces' relaxation -1/tau integrated exactly as their linear
part: n_steps 59053 -> 37846, the printed figures unchanged; the linearised contact
(tangent stiffness and damping of the touching points) in the integrator's linear part
(rom.transient.contact_basis): n_steps 37846 -> 11760 (resting on the retainer, 31-107
ms: 22472 -> 3882), the printed figures unchanged. Issue 13's reference valve with the
published force area (3.8 mm bore, 5.067 mm seat, its own CFD table, retainer profile
exponent 1.5, the rig refitted: solenoid area 8.616e-7 -> 5.525e-7 m^2, line volume
2.019e-4 -> 3.464e-5 m^3) and 180 ms (was 160) so that the reed's return to the seat is
in the run: max lift 0.6610 -> 0.6417 mm at 26.74 -> 26.92 ms, retainer deflection 0.0262
-> 0.0059 mm, max dp 3.400 bar (fitted), peak mass flow 12.123 -> 7.131 g/s, mass 1.1742
-> 0.6526 g, open 153.52 -> 173.12 ms, n_steps 11760 -> 10653. For issue 14, the contact
points' widths as their strips' means (rom.structure.strips: contact-point convergence,
the lift RMS error against the full-order reference 1.43e-3 -> 4.8e-4): retainer
deflection 0.0059 -> 0.0061 mm, open 173.12 -> 173.11 ms, n_steps 10653 -> 10748. The
integrator's error estimate also takes the solution less its stage at c = 1 (the film
forces' local error at the seat lift-off, 4-6 times the embedded estimate, is seen;
rom.transient.expint): n_steps 10748 -> 12031, the printed figures unchanged (error
estimate 0.017 -> 0.068 um). The table's 0.0503 mm row, complete since its 9 bar time
average was accepted on a longer window (13 lifts, 104 points): n_steps 12031 -> 11835,
the printed figures unchanged. The seat contact and squeeze film on the seat land only
(the plate is recessed outside the seat circle, as in the CFD cases behind the tables;
before, the whole plate seated the reed): time of max lift 26.92 -> 26.98 ms, retainer
deflection 0.0061 -> 0.0040 mm, max dp 3.400 -> 3.399 bar (the rig's fit target 3.4 bar
held to 0.03 %, not refitted), peak mass flow 7.131 -> 7.129 g/s, open 173.11 -> 173.53
ms, n_steps 11835 -> 10808; the two opening intervals (912-2287 Hz) are gone: the reed
reaches the retainer in one swing. The seat film as one annular film on the land (it was
a long strip across the reed per strip, about 7 times too strong): open 173.53 -> 173.55
ms, n_steps 10808 -> 10758, the other printed figures unchanged. The table's 0.05, 0.1
and 0.2 bar levels (a second batch merged in; below 0.3 bar the coefficients were held) and
the run 220 ms (was 180) for the slower drain: mass 0.6526 -> 0.6527 g, open duration
173.55 -> 213.55 ms (the run's end: still open), phase vi 171.2 -> 196.3 ms, n_steps
10758 -> 12726, the other printed figures unchanged.
"""

from __future__ import annotations

import pytest

from rom import load_scene, simulate, summary


@pytest.mark.slow
def test_default_run_figures_are_unchanged() -> None:
    s = summary(simulate(load_scene("discharge-60bar")))
    # half a unit of the last printed digit
    assert s["max_lift_m"] == pytest.approx(0.6417e-3, abs=0.5e-7)
    assert s["time_of_max_lift_s"] == pytest.approx(26.98e-3, abs=0.5e-5)
    assert s["max_retainer_deflection_m"] == pytest.approx(0.0040e-3, abs=0.5e-7)
    assert s["max_dp_pa"] == pytest.approx(3.399e5, abs=50.0)
    assert s["peak_mdot_kg_s"] == pytest.approx(7.129e-3, abs=0.5e-6)
    assert s["mass_kg"] == pytest.approx(0.6527e-3, abs=0.5e-7)
    assert s["open_duration_s"] == pytest.approx(213.55e-3, abs=0.5e-5)
    # the 220 ms run ends with the reed above the open threshold (6.4 um):
    # the duration is the time open within the run, and the summary says so
    assert s["open_at_end"]
    assert s["n_steps"] == 12726
