"""Pressure sources upstream of the reed: the nitrogen test rig, a prescribed p0(t), an analytic
surge, or none (free oscillation)."""
