"""The damping-ratio metric (logarithmic decrement of successive swings) on synthetic
damped sines with known frequency and damping ratio."""

from __future__ import annotations

import numpy as np
import pytest

from rom.results.oscillation import damped_oscillation, turning_points


def _damped(zeta: float, f_n: float, t: np.ndarray, offset: float = 3e-4,
            amp: float = 1e-4) -> np.ndarray:
    w = 2 * np.pi * f_n
    return offset + amp * np.exp(-zeta * w * t) * np.cos(w * np.sqrt(1 - zeta**2) * t + 0.3)


@pytest.mark.parametrize("zeta", [0.0, 0.02, 0.1, 0.3])
def test_known_damping_and_frequency(zeta: float) -> None:
    f_n = 800.0
    # 4000 samples per period: an extremum is found within half a sample, dt/2 = T/8000,
    # so its value is off by at most (omega dt / 2)^2 / 2 = (pi/4000)^2 / 2 = 3e-7 of the
    # amplitude and each swing's logarithm by about as much: zeta to 1e-5 absolute; the
    # frequency is the extrema's span over their count, the span off by at most dt (half
    # a sample at each end): relative error <= dt / span <= (T / 4000) / T = 2.5e-4 with
    # the extrema spanning at least a period (at zeta 0.3 the swings fall below the 1 %
    # hysteresis after four extrema, 1.5 periods).
    t = np.arange(0.0, 8 / f_n, 1 / (4000 * f_n))
    osc = damped_oscillation(t, _damped(zeta, f_n, t))
    assert osc.damping_ratio == pytest.approx(zeta, abs=1e-5)
    assert osc.frequency_hz == pytest.approx(f_n * np.sqrt(1 - zeta**2), rel=2.5e-4)
    assert osc.n_extrema >= 4


def test_ripple_is_not_an_extremum() -> None:
    f_n, zeta = 500.0, 0.05
    t = np.arange(0.0, 6 / f_n, 1 / (4000 * f_n))
    clean = _damped(zeta, f_n, t)
    # ripple of 0.2 % of the range at 40x the frequency: below the 1 % hysteresis
    rippled = clean + 0.002 * np.ptp(clean) * np.sin(2 * np.pi * 40 * f_n * t)
    assert turning_points(rippled, 0.01 * np.ptp(rippled)).size == \
        turning_points(clean, 0.01 * np.ptp(clean)).size
    # the ripple moves each extremum by at most its own amplitude, 0.2 % of the range,
    # a few percent of the smallest swing: zeta within 0.01
    assert damped_oscillation(t, rippled).damping_ratio == pytest.approx(zeta, abs=0.01)


def test_too_few_extrema_is_nan() -> None:
    t = np.linspace(0.0, 1.0, 100)
    osc = damped_oscillation(t, t**2)
    assert np.isnan(osc.damping_ratio) and np.isnan(osc.frequency_hz) and osc.n_extrema == 0
