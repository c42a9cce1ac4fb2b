"""The three signal-processing steps of a summary, without importing scipy.signal or scipy.stats.

A run's summary needs maxima with a prominence (``scipy.signal.find_peaks``), a
zero-phase Butterworth low pass (``butter`` + ``sosfiltfilt``) and the p-value of a
fitted slope (``scipy.stats.linregress``); importing those two subpackages took about
as long as the rest of the summary and the transient core together. Each function here
computes what the scipy one computes, in the same floating-point operations in the same
order, so the results are the same bit for bit (``tests/test_results_signal_tools.py``
compares them with scipy's on random and real series):

* :func:`prominent_peaks` is ``find_peaks(x, prominence=p)[0]`` (flat maxima at their
  middle sample, rounded down; prominence with the whole series as window);
* :func:`butter_lowpass_sos` designs the filter with scipy.signal on a miss of the disk
  cache (:mod:`rom.disk_cache`, keyed by order, cut-off, sampling rate and scipy's
  version) and :func:`sosfiltfilt` runs it (odd extension of 3 x (2 n_sections + 1)
  samples, initial states from ``sosfilt_zi``, the biquads compiled with numba);
* :func:`slope_p_value` is ``linregress``'s slope and two-sided p-value, with
  ``scipy.special.stdtr`` (a lighter import) for the t distribution;
  :func:`slope_is_significant` decides ``0.5 p < significance`` as the p-value would,
  from the t statistic against the critical t (``stdtrit``, kept on disk), so a summary
  imports no scipy at all unless a t statistic lies at the critical value.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from rom import disk_cache
from rom.jit import njit

__all__ = ["butter_lowpass_sos", "prominent_peaks", "slope_is_significant", "slope_p_value",
           "sosfiltfilt"]

_SOURCES = ("results/signal_tools.py", "disk_cache.py")


def prominent_peaks(x: np.ndarray, prominence: float) -> np.ndarray:
    """Indices of the maxima of ``x`` whose prominence is at least ``prominence``.

    Parameters
    ----------
    x : numpy.ndarray
        A finite 1D series.
    prominence : float
        Smallest prominence (height above the higher of the two lowest points between
        the maximum and the nearest higher sample on each side, or the series' end).

    Returns
    -------
    numpy.ndarray of intp
        In increasing order. A maximum is a sample (or the middle one of a flat run,
        rounded down) with a lower neighbour on each side; the end samples never are.
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1:
        raise ValueError(f"x must be 1D, got shape {x.shape}")
    if x.size < 3:
        return np.zeros(0, dtype=np.intp)
    # runs of equal values: a maximum is a run, not the first or last, higher than both
    # neighbouring runs
    start = np.flatnonzero(np.concatenate(([True], x[1:] != x[:-1])))
    end = np.concatenate((start[1:] - 1, [x.size - 1]))
    v = x[start]
    k = np.flatnonzero((v[1:-1] > v[:-2]) & (v[1:-1] > v[2:])) + 1
    peaks = ((start[k] + end[k]) // 2).astype(np.intp)
    prom = np.empty(peaks.size)
    for n, p in enumerate(peaks):
        h = x[p]
        higher_left = np.flatnonzero(x[:p] > h)
        lo = higher_left[-1] + 1 if higher_left.size else 0
        higher_right = np.flatnonzero(x[p + 1:] > h)
        hi = p + 1 + higher_right[0] if higher_right.size else x.size
        prom[n] = h - max(x[lo:p + 1].min(), x[p:hi].min())
    return peaks[prominence <= prom]


def _butter_now(order: int, cutoff_hz: float, fs_hz: float) -> dict[str, np.ndarray]:
    from scipy.signal import butter, sosfilt_zi

    sos = np.asarray(butter(order, cutoff_hz, fs=fs_hz, output="sos"), dtype=np.float64)
    return {"sos": sos, "zi": np.asarray(sosfilt_zi(sos), dtype=np.float64)}


def butter_lowpass_sos(order: int, cutoff_hz: float, fs_hz: float
                       ) -> tuple[np.ndarray, np.ndarray]:
    """``butter(order, cutoff_hz, fs=fs_hz, output="sos")`` and its ``sosfilt_zi``.

    Returns
    -------
    sos : numpy.ndarray, shape (n_sections, 6)
    zi : numpy.ndarray, shape (n_sections, 2)
        Steady-state initial conditions for a unit step.
    """
    key = disk_cache.key_of("butter-lowpass", {"order": int(order), "cutoff_hz": float(cutoff_hz),
                                               "fs_hz": float(fs_hz)}, _SOURCES, ("scipy",))
    v = disk_cache.cached(key, lambda: _butter_now(int(order), float(cutoff_hz), float(fs_hz)))
    sos = np.ascontiguousarray(v["sos"], dtype=np.float64)
    zi = np.ascontiguousarray(v["zi"], dtype=np.float64)
    return sos, zi


@njit(cache=True)
def _sosfilt(sos: np.ndarray, x: np.ndarray, zi: np.ndarray) -> None:  # pragma: no cover
    # scipy.signal._sosfilt's loop (transposed direct form II), operation for operation;
    # x and zi are changed in place
    n_sections = sos.shape[0]
    for n in range(x.shape[0]):
        x_cur = x[n]
        for s in range(n_sections):
            x_new = sos[s, 0] * x_cur + zi[s, 0]
            zi[s, 0] = sos[s, 1] * x_cur - sos[s, 4] * x_new + zi[s, 1]
            zi[s, 1] = sos[s, 2] * x_cur - sos[s, 5] * x_new
            x_cur = x_new
        x[n] = x_cur


def sosfiltfilt(sos: np.ndarray, zi: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``scipy.signal.sosfiltfilt(sos, x)`` of a 1D float64 series (odd padding).

    Parameters
    ----------
    sos, zi : numpy.ndarray
        From :func:`butter_lowpass_sos`.
    x : numpy.ndarray
        1D series, longer than the padding ``3 * (2 n_sections + 1)`` (fewer where
        sections have zero coefficients, as scipy counts them).

    Raises
    ------
    ValueError
        ``x`` not longer than the padding (scipy's own condition).
    """
    x = np.asarray(x, dtype=np.float64)
    n_sections = sos.shape[0]
    ntaps = 2 * n_sections + 1
    ntaps -= min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    edge = 3 * ntaps
    if x.ndim != 1 or x.shape[0] <= edge:
        raise ValueError(f"x must be 1D and longer than the padding, {edge} samples; "
                         f"got shape {x.shape}")
    ext = np.concatenate((2 * x[0:1] - x[edge:0:-1], x,
                          2 * x[-1:] - x[-2:-(edge + 2):-1]))
    y = np.array(ext, dtype=np.float64, order="C")
    z = np.ascontiguousarray(zi * ext[0])
    _sosfilt(sos, y, z)
    y = np.array(y[::-1], dtype=np.float64, order="C")
    z = np.ascontiguousarray(zi * y[0])
    _sosfilt(sos, y, z)
    return y[::-1][edge:-edge]


def _slope_t(x: np.ndarray, y: np.ndarray) -> tuple[float, Any, int]:
    """``linregress``'s slope, t statistic of the slope and degrees of freedom (n - 2).

    For two points the t statistic is not defined: returned as NaN with 0 degrees.
    """
    x = np.asarray(x)
    y = np.asarray(y)
    n = len(x)
    if n < 2 or np.amax(x) == np.amin(x):
        raise ValueError(f"need at least 2 points with distinct x, got {n}")
    tiny = 1.0e-20
    ssxm, ssxym, _, ssym = np.cov(x, y, bias=True).flat  # scipy passes bias=1: the same
    r: Any
    if ssxm == 0.0 or ssym == 0.0:
        r = np.asarray(np.nan if ssxym == 0 else 0.0)[()]
    else:
        r = ssxym / np.sqrt(ssxm * ssym)
        if r > 1.0:
            r = 1.0
        elif r < -1.0:
            r = -1.0
    slope = ssxym / ssxm
    if n == 2:
        return float(slope), np.nan, 0
    df = n - 2
    t = r * np.sqrt(df / ((1.0 - r + tiny) * (1.0 + r + tiny)))
    return float(slope), t, df


def slope_p_value(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Slope and two-sided p-value of ``scipy.stats.linregress(x, y)``.

    Parameters
    ----------
    x, y : numpy.ndarray
        At least 2 points; ``x`` not all equal (two points: p is 1 for equal ``y``,
        else 0, as scipy gives).

    Returns
    -------
    slope, p_value : float
    """
    from scipy.special import stdtr

    slope, t, df = _slope_t(x, y)
    if df == 0:
        y = np.asarray(y)
        return slope, 1.0 if y[0] == y[1] else 0.0
    p = 2 * stdtr(df, -np.abs(t))
    return slope, float(p)


#: relative half-width of the band around the critical t in which
#: :func:`slope_is_significant` computes the p-value itself: far above the relative
#: error of ``stdtr`` and ``stdtrit`` (about 1e-14 and 1e-12 at these arguments), so
#: outside it the comparison of t with the critical t decides as the p-value does
CRITICAL_T_BAND = 1e-6


def _critical_t_now(df: int, significance: float) -> dict[str, float]:
    from scipy.special import stdtrit

    return {"t": float(stdtrit(df, significance))}


@functools.cache
def critical_t(df: int, significance: float) -> float:
    """The t at which the t distribution's CDF with ``df`` degrees is ``significance``
    (``scipy.special.stdtrit``; negative for a significance below 0.5), from disk when
    computed before (:mod:`rom.disk_cache`, keyed by both and scipy's version)."""
    key = disk_cache.key_of("critical-t", {"df": int(df), "significance": float(significance)},
                            _SOURCES, ("scipy",))
    return float(disk_cache.cached(key, lambda: _critical_t_now(int(df),
                                                                float(significance)))["t"])


def slope_is_significant(x: np.ndarray, y: np.ndarray, significance: float
                         ) -> tuple[float, bool]:
    """Slope of ``linregress(x, y)`` and whether half its two-sided p-value (the
    one-sided p of the slope's sign) is below ``significance``.

    The same decision as ``0.5 * slope_p_value(x, y)[1] < significance``: the p-value
    ``stdtr(df, -|t|)`` grows with ``-|t|``, so it is below the significance exactly
    where ``-|t|`` is below the critical t (:func:`critical_t`). Within
    :data:`CRITICAL_T_BAND` of it, where round-off in either could decide, the p-value
    is computed as :func:`slope_p_value` does.

    Parameters
    ----------
    x, y : numpy.ndarray
        As for :func:`slope_p_value`.
    significance : float
        In (0, 0.5).

    Returns
    -------
    slope : float
    significant : bool
    """
    if not 0.0 < significance < 0.5:
        raise ValueError(f"significance {significance!r}: allowed 0 < significance < 0.5")
    slope, t, df = _slope_t(x, y)
    if df == 0:
        return slope, 0.5 * slope_p_value(x, y)[1] < significance
    neg = -abs(float(t))
    if not math.isfinite(neg):
        return slope, False  # NaN t: the p-value is NaN, never below
    t_c = critical_t(df, significance)
    if abs(neg - t_c) <= CRITICAL_T_BAND * abs(t_c):
        return slope, 0.5 * slope_p_value(x, y)[1] < significance
    return slope, neg < t_c
