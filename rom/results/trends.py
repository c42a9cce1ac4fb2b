"""Signal tools of the surge-phase analysis (:mod:`rom.results.phases`).

Low-pass filtering, spans of a condition with short breaks bridged, the time of a
peak, oscillation intervals with the mean lift over each, runs of intervals without a
missing one, fitted trends with a significance test, and the leading part of a run
over which the amplitude changes. Every threshold is an argument: the phase module
states where each comes from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rom.results.oscillation import oscillation_intervals
from rom.results.signal_tools import butter_lowpass_sos, slope_is_significant, sosfiltfilt


@dataclass(frozen=True)
class IntervalSet:
    """Oscillation intervals: start and end (the refined times of their two maxima) [s],
    frequency [Hz], peak-to-trough amplitude [m] and the mean lift over each [m]."""

    start: np.ndarray
    end: np.ndarray
    freq: np.ndarray
    amp: np.ndarray
    lift: np.ndarray


def lowpass(t_s: np.ndarray, y: np.ndarray, cutoff_hz: float) -> np.ndarray:
    """Zero-phase 4th-order Butterworth low pass (run forward and back) of a uniformly
    sampled ``y``; unchanged if the cut-off is at or above the Nyquist frequency or the
    series is too short to filter."""
    fs = 1.0 / (t_s[1] - t_s[0])
    if cutoff_hz >= 0.5 * fs:
        return np.asarray(y, dtype=float)
    sos, zi = butter_lowpass_sos(4, cutoff_hz, fs)
    if y.size <= 3 * (2 * len(sos) + 1):  # sosfiltfilt's default padding
        return np.asarray(y, dtype=float)
    return sosfiltfilt(sos, zi, y)


def spans(t_s: np.ndarray, mask: np.ndarray, max_break_s: float, min_length_s: float
          ) -> list[tuple[int, int]]:
    """Index ranges ``[a, b)`` where ``mask`` holds, breaks of at most ``max_break_s``
    (from the last sample that holds to the next) bridged, lasting at least
    ``min_length_s`` (from first to last sample)."""
    on = np.flatnonzero(mask)
    if on.size == 0:
        return []
    cut = np.flatnonzero(t_s[on[1:]] - t_s[on[:-1]] > max_break_s)
    starts = np.concatenate(([on[0]], on[cut + 1]))
    ends = np.concatenate((on[cut], [on[-1]]))
    return [(int(a), int(b) + 1) for a, b in zip(starts, ends, strict=True)
            if t_s[b] - t_s[a] >= min_length_s]


def peak_time(t_s: np.ndarray, y: np.ndarray, band: float) -> float:
    """Time of the maximum of ``y``: the vertex of a parabola fitted to the contiguous
    samples around the largest one that lie within ``band`` of it (the sample's time if
    fewer than 3 do, or the fit is not concave)."""
    k = int(np.argmax(y))
    thr = y[k] - band
    a, b = k, k + 1
    while a > 0 and y[a - 1] >= thr:
        a -= 1
    while b < y.size and y[b] >= thr:
        b += 1
    if b - a < 3:
        return float(t_s[k])
    tt = t_s[a:b] - t_s[k]
    p2, p1, _ = np.polyfit(tt, y[a:b], 2)
    if p2 >= 0:
        return float(t_s[k])
    return float(t_s[k] + np.clip(-p1 / (2 * p2), tt[0], tt[-1]))


def measure_intervals(t_s: np.ndarray, lift_m: np.ndarray, min_amplitude_m: float
                      ) -> IntervalSet:
    """Oscillation intervals of ``lift_m``
    (:func:`rom.results.oscillation.oscillation_intervals` with maxima above, prominence
    and amplitude at least ``min_amplitude_m``) and the mean lift over each."""
    a = min_amplitude_m
    iv = oscillation_intervals(t_s, lift_m, a, min_amplitude_m=a, prominence_m=a)
    half = 0.5 / iv.freq_hz
    start, end = iv.t_s - half, iv.t_s + half
    ia, ib = np.searchsorted(t_s, start), np.searchsorted(t_s, end, side="right")
    mean = np.array([lift_m[i:j].mean() for i, j in zip(ia, ib, strict=True)], dtype=float)
    return IntervalSet(start, end, iv.freq_hz, iv.amplitude_m, mean)


def interval_runs(iv: IntervalSet, idx: np.ndarray) -> list[np.ndarray]:
    """The intervals ``idx`` (in time order) split where one is missing: a break of half
    a period or more between one's end and the next one's start."""
    if idx.size == 0:
        return []
    gap = iv.start[idx[1:]] - iv.end[idx[:-1]]
    brk = np.flatnonzero(gap >= 0.5 / np.maximum(iv.freq[idx[1:]], iv.freq[idx[:-1]]))
    return np.split(idx, brk + 1)


def fitted_trend(t_s: np.ndarray, y: np.ndarray, sign: float, min_change: float,
                 min_points: int, significance: float) -> bool:
    """Whether a least-squares line through ``(t_s, y)`` has a slope of sign ``sign`` at
    one-sided ``significance`` (t test of the slope), fitted over at least
    ``min_points``, and changes by at least ``min_change`` from first to last time."""
    if t_s.size < min_points or np.ptp(y) == 0:
        return False
    slope, significant = slope_is_significant(t_s, y, significance)
    s = sign * slope
    return bool(s > 0 and s * (t_s[-1] - t_s[0]) >= min_change and significant)


def leading_change(iv: IntervalSet, run: np.ndarray, sign: float, min_change: float,
                   window_s: float) -> np.ndarray:
    """The leading part of ``run`` over which the amplitude changes with sign ``sign``.

    It ends at the first interval from which no line fitted to the amplitudes over a
    window of ``window_s`` (at least 2 intervals), starting within the next
    ``window_s``, changes that way by ``min_change`` in ``window_s``. Whether the
    leading part is a trend is for :func:`fitted_trend` to say.
    """
    st = iv.start[run]
    goes_on = np.zeros(run.size, dtype=bool)
    for k in range(run.size):
        w = run[(st >= st[k]) & (st <= iv.end[run[k]] + window_s)]
        if w.size >= 2:
            slope = np.polyfit(iv.end[w] - iv.end[w[0]], iv.amp[w], 1)[0]
            goes_on[k] = sign * slope * window_s >= min_change
    for k in range(run.size):
        if not np.any(goes_on[(st >= st[k]) & (st <= st[k] + window_s)]):
            return run[:k + 1]
    return run
