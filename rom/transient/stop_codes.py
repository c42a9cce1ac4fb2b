"""Why the transient integrator (:mod:`rom.transient.expint`) stopped before its end time.

The code is in ``stats[ly.S_FAIL]`` (0: the run reached t1); ``stats[ly.S_HFAIL]`` holds
the step size that fell below ``expint.H_FLOOR_S`` (FAIL_GAVE_UP, FAIL_NONFINITE), the
steps taken (FAIL_BUDGET) or the bore lift reached (FAIL_DIVERGED).
:func:`rom.transient.simulate.simulate_modal` turns each into its error message.
"""

from __future__ import annotations

__all__ = ["FAIL_BUDGET", "FAIL_DIVERGED", "FAIL_GAVE_UP", "FAIL_NONFINITE"]

FAIL_GAVE_UP = 1.0
"""Rejected steps shrank below ``expint.H_FLOOR_S`` on finite error estimates."""
FAIL_BUDGET = 2.0
"""Accepted plus rejected steps reached ``max_steps``."""
FAIL_DIVERGED = 3.0
"""An accepted step's bore lift left ``[-lift_bound_m, lift_bound_m]`` (or is NaN)."""
FAIL_NONFINITE = 4.0
"""As FAIL_GAVE_UP, but the last error estimate was not finite (NaN or inf loads)."""

