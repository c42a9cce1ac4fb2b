"""The output sample times of the scipy-integrated models (1D model, rigid disk).

The same rule as the modal kernel's (``rom.transient.expint.integrate``): samples at
``k * interval`` up to the duration, the last one kept where ``duration / interval`` is
an integer up to round-off (``np.arange`` alone can step past it by one ulp, and a filter
``t <= duration`` then drops the final sample).
"""

from __future__ import annotations

import numpy as np


def output_times(duration_s: float, interval_s: float) -> np.ndarray:
    """Sample times ``0, interval, ...`` up to ``duration_s`` (1e-9 of a sample's slack).

    Parameters
    ----------
    duration_s : float
        End of the run [s], > 0.
    interval_s : float
        Output interval [s], > 0 and <= ``duration_s`` (the scene checks both).

    Returns
    -------
    numpy.ndarray
        ``interval_s * arange(n)`` with ``n = floor(duration_s / interval_s + 1e-9) + 1``;
        its last element exceeds ``duration_s`` by at most round-off, so it is set to
        ``duration_s`` where it is within 1e-9 of an interval of it.
    """
    n = int(np.floor(duration_s / interval_s + 1e-9)) + 1
    t = interval_s * np.arange(n)
    if abs(t[-1] - duration_s) <= 1e-9 * interval_s:
        t[-1] = duration_s  # the integrators' t_eval must lie within (0, duration)
    return t
