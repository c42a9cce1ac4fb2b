"""Oscillation intervals of a lift series, on synthetic signals with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from rom.results.oscillation import (
    MIN_OSCILLATION_AMPLITUDE_M,
    oscillation_intervals,
)

DT = 1e-5  # the default output interval
MEAN = 0.5e-3  # lift the oscillation rides on, far above any open threshold
THRESHOLD = 6.42e-6  # 1 % of the reference maximum lift


def _decaying_sine(f_hz: float, amp_m: float, tau_s: float, t_end: float) -> tuple:
    t = np.arange(0.0, t_end, DT)
    return t, MEAN + amp_m * np.exp(-t / tau_s) * np.sin(2 * np.pi * f_hz * t)


@pytest.mark.parametrize("f_hz", [829.0, 2900.0])
def test_decaying_sine_gives_its_frequency(f_hz: float) -> None:
    # The maxima of exp(-t/tau) sin(w t) are exactly 2 pi / w apart (tan(w t) = w tau at
    # each), so every interval is one period of f. Each maximum is located to within
    # half a sample before the parabolic refinement, so an interval T = 1/f is known
    # to within DT and f to within f * DT / T = f^2 DT (1 % at 1 kHz, 8 % at 2.9 kHz:
    # the bound is loose; the refinement does far better, which the test does not need).
    t, lift = _decaying_sine(f_hz, 40e-6, tau_s=5e-3, t_end=0.01)
    iv = oscillation_intervals(t, lift, THRESHOLD)
    assert iv.freq_hz.size >= 5
    tol = f_hz**2 * DT / (1 - f_hz * DT)
    np.testing.assert_allclose(iv.freq_hz, f_hz, rtol=0, atol=tol)
    # peak-to-trough: 2 A exp(-t/tau) at most, and all above the threshold by definition
    assert np.all(iv.amplitude_m >= MIN_OSCILLATION_AMPLITUDE_M)
    assert np.all(iv.amplitude_m <= 2 * 40e-6 * (1 + 1e-9))


def test_monotone_ramp_gives_no_interval() -> None:
    t = np.arange(0.0, 0.02, DT)
    assert oscillation_intervals(t, MEAN * t / t[-1] + THRESHOLD, THRESHOLD).t_s.size == 0


def test_small_oscillation_and_slow_bump_are_not_intervals() -> None:
    # 10 periods at 2 kHz with 20 um peak to trough, then 10 with 1 um (below the
    # 2 um threshold, and not even maxima: their 1 um prominence is the ripple floor),
    # then a slow 30 um bump: only the 9 intervals between the 10 maxima of the large
    # oscillation count.
    t = np.arange(0.0, 0.04, DT)
    f = 2000.0
    big = np.where(t < 10 / f, 10e-6 * np.sin(2 * np.pi * f * t), 0.0)
    small = np.where((t >= 10 / f) & (t < 20 / f), 0.5e-6 * np.sin(2 * np.pi * f * t), 0.0)
    slow = np.where(t >= 20 / f, 30e-6 * np.sin(np.pi * (t - 20 / f) / 0.03) ** 2, 0.0)
    iv = oscillation_intervals(t, MEAN + big + small + slow, THRESHOLD)
    assert iv.t_s.size == 9 and np.all(iv.t_s < 10 / f)
    assert np.all(iv.amplitude_m >= MIN_OSCILLATION_AMPLITUDE_M)
    np.testing.assert_allclose(iv.freq_hz, f, atol=f**2 * DT / (1 - f * DT))


def test_trend_does_not_hide_an_oscillation() -> None:
    # A 5 um peak-to-trough oscillation on a lift rising by 7 um per period: the fall
    # from a maximum to the next trough is 5 - 7/2 = 1.5 um, below the 2 um threshold,
    # but the trough's depth below the chord of the two maxima is the full 5 um.
    f = 1500.0
    t = np.arange(0.0, 0.008, DT)
    lift = MEAN + 2.5e-6 * np.cos(2 * np.pi * f * t) + 7e-6 * f * t
    iv = oscillation_intervals(t, lift, THRESHOLD)
    assert iv.t_s.size == 10  # maxima near k / f, k = 1..11 (k = 0 and 12 are end samples)
    # Maxima and troughs shift to sin(w t) = sigma = s / (A w), so the chord depth is
    # 2 A cos(asin sigma). Each sampled extreme is off by at most half a sample in time:
    # in value only by the curvature term A w^2 (DT/2)^2 / 2 (first derivative zero), but
    # the chord moves with the trend slope s for each of its three times.
    a, w, slope = 2.5e-6, 2 * np.pi * f, 7e-6 * f
    expected = 2 * a * np.cos(np.arcsin(slope / (a * w)))
    tol = 3 * slope * DT / 2 + 3 * a * w**2 * (DT / 2) ** 2 / 2
    np.testing.assert_allclose(iv.amplitude_m, expected, rtol=0, atol=tol)
    np.testing.assert_allclose(iv.freq_hz, f, atol=f**2 * DT / (1 - f * DT))


def test_slow_rise_after_a_large_oscillation_is_no_interval() -> None:
    # The default run's 73 Hz case with a large last oscillation: 20 um at 2 kHz stops,
    # then the lift rises slowly by 40 um to its maximum. The trough between the last
    # fast maximum and the slow one is deep (the oscillation's) but right after the
    # first maximum: the trough-position test rejects it, the amplitude test could not.
    f = 2000.0
    t = np.arange(0.0, 0.03, DT)
    fast = np.where(t < 10 / f, 10e-6 * np.cos(2 * np.pi * f * t + np.pi), 0.0)
    t_stop = 10 / f
    rise = np.where(t >= t_stop, 40e-6 * np.sin(0.5 * np.pi * np.minimum(
        (t - t_stop) / 0.02, 1.0)) ** 2, 0.0)
    tail = np.where(t >= t_stop, -10e-6 * np.exp(-(t - t_stop) / 2e-4), 0.0)
    iv = oscillation_intervals(t, MEAN + fast + rise + tail, THRESHOLD)
    assert iv.t_s.size >= 8 and np.all(iv.t_s < t_stop)


def test_split_at_the_time_of_max_lift() -> None:
    t, lift = _decaying_sine(2000.0, 40e-6, tau_s=5e-3, t_end=0.01)
    iv = oscillation_intervals(t, lift, THRESHOLD)
    t_split = 0.004
    before, after = iv.before(t_split), iv.after(t_split)
    assert before.t_s.size + after.t_s.size == iv.t_s.size
    assert np.all(before.t_s < t_split) and np.all(after.t_s >= t_split)


def test_maxima_below_the_open_threshold_do_not_count() -> None:
    t, lift = _decaying_sine(2000.0, 40e-6, tau_s=5e-3, t_end=0.01)
    assert oscillation_intervals(t, lift - MEAN, THRESHOLD + 40e-6).t_s.size == 0
