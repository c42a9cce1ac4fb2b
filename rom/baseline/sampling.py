"""The output sample times of the scipy-integrated models (1D model, rigid disk).

The same rule as the modal kernel's (``rom.transient.expint.integrate``): samples at
``k * interval`` up to the duration, the last one kept where ``duration / interval`` is
an integer up to round-off (``np.arange`` alone can step past it by one ulp, and a filter
``t <= duration`` then drops the final sample).
"""

from __future__ import annotations

import numpy as np

from rom.scene.intervals import whole_intervals


def output_times(duration_s: float, interval_s: float) -> np.ndarray:
    """Sample times ``0, interval, ...`` up to ``duration_s``, the last at ``duration_s``.

    Parameters
    ----------
    duration_s : float
        End of the run [s], > 0.
    interval_s : float
        Output interval [s], > 0, dividing ``duration_s``
        (:func:`rom.scene.intervals.whole_intervals`; the
        scene checks it). One that does not divide it gives the samples up to the last
        whole interval (``floor``).

    Returns
    -------
    numpy.ndarray
        ``interval_s * arange(n + 1)`` for ``n`` whole intervals, its last element set
        to ``duration_s`` (it differs by round-off only).
    """
    n = whole_intervals(duration_s, interval_s)
    if n is None:
        return interval_s * np.arange(int(np.floor(duration_s / interval_s)) + 1)
    t = interval_s * np.arange(n + 1)
    t[-1] = duration_s  # the integrators' t_eval must lie within (0, duration)
    return t
