"""Oscillation of the reed lift: frequency per interval between successive lift maxima.

An interval is the time between two successive maxima of the bore-axis lift; its
frequency is ``1 / interval``. Only oscillations count: the trough between the two
maxima must lie at least :data:`MIN_OSCILLATION_AMPLITUDE_M` below the straight line
joining them, and inside the middle of the interval (:data:`TROUGH_POSITION_RANGE`).
Without these tests the slow rise from the last opening oscillation to the maximum
lift is an "interval" too (a 73 Hz one at 20 ms in the default run).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rom.results.signal_tools import prominent_peaks
from rom.scene import Scene

# Lift maxima closer than this (in lift) to their neighbouring minima are ripple,
# not oscillation: 1 um is ~0.15 % of the maximum lift, above integrator noise.
PEAK_PROMINENCE_M = 1e-6

# Smallest peak-to-trough amplitude of an oscillation whose period is reported.
# The amplitude is the depth of the trough below the chord joining the two maxima,
# so a linear trend (the lift still rising or already falling) neither adds to it
# nor hides it. 2 um is twice the prominence that makes a maximum at all (the
# interval must be a clear oscillation, not two ripples), 50x the integrator's error
# estimate of the default run (0.04 um) and 0.3 % of the maximum mechanical lift of
# the reference valve (0.642 mm): smaller oscillations do not change the flow area.
# In the default run the slow 73 Hz "interval" has a chord depth of 1.3 um, the
# smallest opening oscillation (at 13 ms) 2.2 um: a thin margin, hence also the
# trough-position test below.
MIN_OSCILLATION_AMPLITUDE_M = 2e-6

# Where the trough may lie in its interval (fraction of the interval from the first
# maximum). For an oscillation A cos(w t) on a trend of slope s the trough lies at
# 0.5 - asin(s / (A w)) / pi (rising trend; mirrored for a falling one): outside
# 0.1..0.9 only when the trend exceeds 95 % of the oscillation's own largest slope,
# when its peak-to-trough amplitude has shrunk to 0.31 of 2 A. A trough that close to
# one maximum is the last trough of an oscillation followed by a slow excursion to a
# maximum that is no oscillation's (the default run: 0.01 for its 73 Hz interval;
# its opening oscillations 0.27..0.44). The amplitude test alone misses such an
# interval when the oscillation before it is still large.
TROUGH_POSITION_RANGE = (0.1, 0.9)


@dataclass(frozen=True)
class Intervals:
    """Oscillation intervals of a lift series.

    Attributes
    ----------
    t_s : ndarray
        Mid-time of each interval (between the refined times of its two maxima).
    freq_hz : ndarray
        ``1 / interval`` per interval.
    amplitude_m : ndarray
        Peak-to-trough amplitude per interval (trough depth below the chord of the maxima).
    """

    t_s: np.ndarray
    freq_hz: np.ndarray
    amplitude_m: np.ndarray

    def before(self, t_split_s: float) -> Intervals:
        """The intervals whose mid-time lies before ``t_split_s``."""
        return self._select(self.t_s < t_split_s)

    def after(self, t_split_s: float) -> Intervals:
        """The intervals whose mid-time lies at or after ``t_split_s``."""
        return self._select(self.t_s >= t_split_s)

    def _select(self, keep: np.ndarray) -> Intervals:
        return Intervals(self.t_s[keep], self.freq_hz[keep], self.amplitude_m[keep])


def _empty() -> Intervals:
    return Intervals(np.zeros(0), np.zeros(0), np.zeros(0))


def open_threshold_m(scene: Scene) -> float:
    """Lift above which the valve counts as open: 1 % of the maximum lift."""
    return 0.01 * scene.retainer.lift_at_bore_m


def _refined_peak_times(t_s: np.ndarray, y: np.ndarray, peaks: np.ndarray) -> np.ndarray:
    """Parabolic refinement of each sampled maximum: removes the output-interval quantisation.

    Needs uniform sampling (the kernel's output grid); ``peaks`` are interior indices.
    """
    ym, y0, yp = y[peaks - 1], y[peaks], y[peaks + 1]
    den = ym - 2 * y0 + yp
    off = np.where(den < 0, 0.5 * (ym - yp) / np.where(den == 0, 1, den), 0.0)
    return t_s[peaks] + np.clip(off, -0.5, 0.5) * (t_s[1] - t_s[0])


def oscillation_intervals(t_s: np.ndarray, lift_m: np.ndarray, threshold_m: float,
                          min_amplitude_m: float = MIN_OSCILLATION_AMPLITUDE_M,
                          prominence_m: float = PEAK_PROMINENCE_M) -> Intervals:
    """Intervals between successive lift maxima that belong to an oscillation.

    Parameters
    ----------
    t_s, lift_m : ndarray
        Uniformly sampled time and lift.
    threshold_m : float
        Only maxima above this lift count (the open valve, :func:`open_threshold_m`).
    min_amplitude_m : float, optional
        Smallest peak-to-trough amplitude (trough depth below the chord of the two
        maxima) of an interval that is kept; default :data:`MIN_OSCILLATION_AMPLITUDE_M`.
    prominence_m : float, optional
        Smallest prominence of a lift maximum; default :data:`PEAK_PROMINENCE_M`. A
        noisy series needs a prominence above its noise, or noise maxima split intervals.

    Returns
    -------
    Intervals
        In time order; empty when fewer than two maxima qualify.
    """
    if len(lift_m) < 3:
        return _empty()
    peaks = prominent_peaks(lift_m, prominence_m)
    peaks = peaks[lift_m[peaks] > threshold_m]  # never the end samples
    if len(peaks) < 2:
        return _empty()
    tp = _refined_peak_times(t_s, lift_m, peaks)
    a, b = peaks[:-1], peaks[1:]
    depth = np.empty(len(a))
    where = np.empty(len(a))  # trough position as a fraction of the interval
    for k, (i, j) in enumerate(zip(a, b, strict=True)):
        m = i + int(np.argmin(lift_m[i:j + 1]))
        where[k] = (t_s[m] - t_s[i]) / (t_s[j] - t_s[i])
        depth[k] = lift_m[i] + (lift_m[j] - lift_m[i]) * where[k] - lift_m[m]
    lo, hi = TROUGH_POSITION_RANGE
    keep = (depth >= min_amplitude_m) & (where >= lo) & (where <= hi)
    t_mid = 0.5 * (tp[1:] + tp[:-1])
    freq = 1.0 / np.diff(tp)
    return Intervals(t_mid[keep], freq[keep], depth[keep])


@dataclass(frozen=True)
class DampedOscillation:
    """A decaying oscillation measured from its extrema (:func:`damped_oscillation`).

    Attributes
    ----------
    frequency_hz : float
        Damped frequency, from the mean spacing of the extrema (half periods).
    damping_ratio : float
        zeta from the logarithmic decrement of the swings between successive extrema.
    first_swing_m : float
        The first swing (extremum to next extremum): twice the first amplitude.
    n_extrema : int
        Extrema used; frequency and damping are NaN below 3.
    """

    frequency_hz: float
    damping_ratio: float
    first_swing_m: float
    n_extrema: int


def turning_points(x: np.ndarray, hysteresis: float) -> np.ndarray:
    """Indices of the interior extrema of ``x``, ignoring reversals smaller than
    ``hysteresis`` (so that ripple on a swing is no extremum)."""
    out: list[int] = []
    i_ext, direction = 0, 0
    for i in range(1, x.size):
        if direction >= 0 and x[i] >= x[i_ext] or direction <= 0 and x[i] <= x[i_ext]:
            if direction == 0 and x[i] != x[i_ext]:
                direction = 1 if x[i] > x[i_ext] else -1
            i_ext = i
        elif abs(x[i] - x[i_ext]) > hysteresis:
            out.append(i_ext)
            direction, i_ext = -direction, i
    return np.array(out, dtype=int)


def damped_oscillation(t_s: np.ndarray, x: np.ndarray, *,
                       hysteresis_rel: float = 0.01) -> DampedOscillation:
    """Frequency and damping ratio of a decaying oscillation, from its extrema.

    For ``x = c + A exp(-sigma t) cos(omega_d t + phi)`` successive extrema are half a
    damped period apart and their swings ``|x_k - x_(k+1)|`` shrink by
    ``q = exp(-sigma pi / omega_d)`` each, whatever the offset ``c``: the
    logarithmic decrement per period is ``delta = -2 ln q`` (fitted by least squares
    over all swings) and ``zeta = delta / sqrt(4 pi^2 + delta^2)``.

    Parameters
    ----------
    t_s, x : numpy.ndarray
        Times and signal.
    hysteresis_rel : float
        Reversals smaller than this fraction of the signal's range are ripple.

    Returns
    -------
    DampedOscillation
    """
    x = np.asarray(x, dtype=float)
    idx = turning_points(x, hysteresis_rel * float(np.ptp(x)))
    nan = float("nan")
    if idx.size < 3:
        swing = float(abs(x[idx[1]] - x[idx[0]])) if idx.size == 2 else nan
        return DampedOscillation(nan, nan, swing, int(idx.size))
    te, xe = np.asarray(t_s, dtype=float)[idx], x[idx]
    swings = np.abs(np.diff(xe))
    freq = 1.0 / (2.0 * float(np.mean(np.diff(te))))
    slope = float(np.polyfit(np.arange(swings.size), np.log(swings), 1)[0])
    delta = -2.0 * slope
    zeta = delta / float(np.sqrt(4.0 * np.pi**2 + delta**2))
    return DampedOscillation(freq, zeta, float(swings[0]), int(idx.size))
