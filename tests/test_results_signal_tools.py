"""rom.results.signal_tools gives scipy's results bit for bit (it replaces scipy.signal's
find_peaks, butter + sosfiltfilt and scipy.stats' linregress in the summary, to spare
their imports). Equality is exact (==, not approx): the functions repeat scipy's
floating-point operations in scipy's order, so any difference is a defect."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter, find_peaks
from scipy.signal import sosfiltfilt as scipy_sosfiltfilt
from scipy.stats import linregress

from rom.results import signal_tools
from rom.results.signal_tools import (
    butter_lowpass_sos,
    critical_t,
    prominent_peaks,
    slope_is_significant,
    slope_p_value,
    sosfiltfilt,
)


def _series(seed: int, n: int, quantum: float | None) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, n)
    x = np.sin(2 * np.pi * rng.uniform(2, 40) * t) * np.exp(-rng.uniform(0, 3) * t)
    x = x + rng.normal(0.0, rng.uniform(0.0, 0.3), n)
    # quantised values make flat maxima (plateaus), which find_peaks treats specially
    return np.round(x / quantum) * quantum if quantum else x


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("quantum", [None, 0.05, 0.5])
def test_prominent_peaks_are_find_peaks(seed: int, quantum: float | None) -> None:
    x = _series(seed, 3000, quantum)
    for prom in (0.0, 0.01, 0.1, 0.5, 2.0):
        expected, _ = find_peaks(x, prominence=prom)
        assert np.array_equal(prominent_peaks(x, prom), expected), prom


def test_prominent_peaks_edges_and_plateaus() -> None:
    cases = [[0, 1, 1, 0], [0, 1, 1, 1, 0], [1, 1, 0], [0, 1, 1], [0, 2, 2, 1, 2, 2, 0],
             [3, 1, 2, 1, 3], [0, 1, 0, 1, 0], [0.0, 0.0, 0.0], [1, 0, 1], [0, 1]]
    for c in cases:
        x = np.asarray(c, dtype=float)
        expected, _ = find_peaks(x, prominence=0.0)
        assert np.array_equal(prominent_peaks(x, 0.0), expected), c


@pytest.mark.parametrize("seed", range(6))
def test_sosfiltfilt_is_scipys(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    fs = rng.uniform(1e4, 2e5)
    cutoff = rng.uniform(0.001, 0.2) * fs
    x = _series(seed, int(rng.integers(40, 20000)), None)
    sos, zi = butter_lowpass_sos(4, cutoff, fs)
    ref = butter(4, cutoff, fs=fs, output="sos")
    assert np.array_equal(sos, ref)
    assert np.array_equal(sosfiltfilt(sos, zi, x), scipy_sosfiltfilt(ref, x))
    # the second call reads the disk cache: the same coefficients
    sos2, zi2 = butter_lowpass_sos(4, cutoff, fs)
    assert np.array_equal(sos2, sos) and np.array_equal(zi2, zi)


def test_sosfiltfilt_refuses_a_series_no_longer_than_its_padding() -> None:
    sos, zi = butter_lowpass_sos(4, 100.0, 1e4)
    with pytest.raises(ValueError, match="padding, 15 samples"):
        sosfiltfilt(sos, zi, np.zeros(15))  # 2 sections: 3 x 5 samples


@pytest.mark.parametrize("seed", range(10))
def test_slope_p_value_is_linregress(seed: int) -> None:
    rng = np.random.default_rng(200 + seed)
    n = int(rng.integers(2, 60))
    x = np.sort(rng.uniform(0.0, 0.1, n))
    y = rng.uniform(-1, 1) * x + rng.normal(0.0, rng.uniform(1e-4, 1e-1), n)
    fit = linregress(x, y)
    slope, p = slope_p_value(x, y)
    assert slope == float(fit.slope)
    assert p == float(fit.pvalue)


def test_slope_p_value_perfect_fit() -> None:
    x = np.linspace(0.0, 1.0, 7)
    for y in (2 * x + 1, -x, np.ones(7)):
        fit = linregress(x, y)
        slope, p = slope_p_value(x, y)
        assert slope == float(fit.slope)
        assert p == float(fit.pvalue) or (np.isnan(p) and np.isnan(fit.pvalue))


@pytest.mark.parametrize("seed", range(40))
def test_slope_is_significant_decides_as_the_p_value(seed: int) -> None:
    # noise levels from far below to far above the trend, so both answers occur; the
    # decision must be that of 0.5 p < significance (phases.TREND_SIGNIFICANCE) exactly
    rng = np.random.default_rng(400 + seed)
    n = int(rng.integers(3, 40))
    x = np.sort(rng.uniform(0.0, 0.1, n))
    y = x + rng.normal(0.0, 10.0 ** rng.uniform(-3, 0), n)
    for significance in (0.05, 0.01, 0.2):
        slope, significant = slope_is_significant(x, y, significance)
        s, p = slope_p_value(x, y)
        assert slope == s
        assert significant == (0.5 * p < significance)


def test_slope_is_significant_at_the_critical_t() -> None:
    # a series placed on the critical t to within the band goes through the p-value
    # itself: build y with a t statistic of exactly -critical_t (the boundary)
    n, significance = 10, 0.05
    x = np.linspace(0.0, 1.0, n)
    e = np.resize([1.0, -1.0], n)
    e = e - np.polyval(np.polyfit(x, e, 1), x)  # residuals orthogonal to 1 and x
    t_c = -critical_t(n - 2, significance)
    # slope b over residuals e: t = b sqrt(Sxx) / sqrt(SSE / df)
    b = t_c * np.sqrt(np.sum(e ** 2) / (n - 2)) / np.sqrt(np.sum((x - x.mean()) ** 2))
    for scale in (1.0 - 1e-9, 1.0, 1.0 + 1e-9, 1.0 - 1e-3, 1.0 + 1e-3):
        y = scale * b * x + e
        _, p = slope_p_value(x, y)
        assert slope_is_significant(x, y, significance)[1] == (0.5 * p < significance)
    assert not slope_is_significant(x, (1 - 1e-3) * b * x + e, significance)[1]
    assert slope_is_significant(x, (1 + 1e-3) * b * x + e, significance)[1]


def test_critical_t_is_scipys_and_kept_on_disk(monkeypatch: pytest.MonkeyPatch) -> None:
    from scipy.special import stdtr, stdtrit

    # degrees of freedom no other test here uses, so the first call builds the entry
    t = critical_t(101, 0.05)
    assert t == float(stdtrit(101, 0.05))
    assert abs(float(stdtr(101, t)) - 0.05) < 1e-12
    # a second process finds it on disk: with the in-memory cache cleared and scipy's
    # solver made to fail, the value comes back from the disk cache unchanged
    critical_t.cache_clear()
    monkeypatch.setattr(signal_tools, "_critical_t_now", lambda *a: 1 / 0)
    assert critical_t(101, 0.05) == t
    critical_t.cache_clear()
    with pytest.raises(ZeroDivisionError):  # another key is built, not taken from disk
        critical_t(102, 0.05)
    critical_t.cache_clear()


def test_slope_is_significant_refuses_a_two_sided_significance() -> None:
    with pytest.raises(ValueError, match="significance"):
        slope_is_significant(np.arange(4.0), np.arange(4.0), 0.5)
