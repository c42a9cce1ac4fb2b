"""Flow areas of the valve: the bore and the curtain between seat and reed.

Plain numpy expressions, so the same function serves arrays in post-processing
and, compiled by numba (:mod:`rom.transient.kernel` wraps it in ``njit``), scalars
in the transient kernel: one formula, bit-identical in both.
"""

from __future__ import annotations

import numpy as np


def bore_area_m2(bore_diameter_m: float) -> float:
    """Cross-section of the bore ``pi/4 d^2`` [m^2] (the published force area).

    Parameters
    ----------
    bore_diameter_m : float
        Bore (port) diameter [m].
    """
    return float(np.pi / 4 * bore_diameter_m**2)


def flow_area_m2(lift_m: float | np.ndarray, bore_diameter_m: float,
                 a_bore_m2: float) -> float | np.ndarray:
    """Smallest flow area between seat and reed [m^2]: curtain, capped by the bore.

    ``min(pi d x, A_bore)`` with ``x = max(lift, 0)``: a reed pressed into its
    seat (negative lift, contact penetration) leaves no gap.

    Parameters
    ----------
    lift_m : float or numpy.ndarray
        Reed lift at the bore axis [m].
    bore_diameter_m : float
        Bore diameter d [m].
    a_bore_m2 : float
        Bore cross-section, :func:`bore_area_m2` of the same diameter [m^2]; passed
        in rather than recomputed so the kernel gets it once per run.

    Returns
    -------
    float or numpy.ndarray
        Flow area, same shape as ``lift_m``.
    """
    return np.minimum(np.pi * bore_diameter_m * np.maximum(lift_m, 0.0), a_bore_m2)
