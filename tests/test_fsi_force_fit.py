"""The gas-force fit of the FSI study (rom.cfd.fsi.history.gas_force_fit), on synthetic
histories with known damping and stiffness (no OpenFOAM)."""

from __future__ import annotations

import numpy as np
import pytest

from rom.cfd.fsi.history import FsiHistory, gas_force_fit, oscillation_figures


def _history(c: float, k_gas: float, n: int = 4000) -> FsiHistory:
    t = np.linspace(0.0, 1.2e-3, n)
    w, sigma = 2.0 * np.pi * 2030.0, 150.0
    x = 2.1e-4 + 6e-5 * np.exp(-sigma * t) * np.cos(w * t)
    v = 6e-5 * np.exp(-sigma * t) * (-sigma * np.cos(w * t) - w * np.sin(w * t))
    force = 1.3 - k_gas * (x - 2.1e-4) - c * v
    z = np.zeros_like(t)
    return FsiHistory(t_s=t, lift_m=x, velocity_m_s=v, force_n=force, mdot_in_kg_s=z + 1e-3,
                      mdot_out_kg_s=z + 1e-3, dt_s=np.gradient(t),
                      record={"disk_mass_kg": 1.2405e-4, "spring_stiffness_n_m": 2.0e4,
                              "n_cells": 1})


def test_fit_recovers_damping_and_stiffness() -> None:
    hist = _history(c=0.048, k_gas=400.0)
    c, k = gas_force_fit(hist, 4e-4, 1.2e-3)
    # the model is exact (a constant, x and v span the force): rounding only; the
    # constant absorbs the window's mean lift, so k does not depend on it
    assert c == pytest.approx(0.048, rel=1e-8)
    assert k == pytest.approx(400.0, rel=1e-8)
    fig = oscillation_figures(hist)
    assert fig["gas_damping_ratio"] == pytest.approx(0.048 / (2 * np.sqrt(1.2405e-4 * 2.04e4)),
                                                     rel=1e-8)


def test_fit_needs_a_window() -> None:
    with pytest.raises(ValueError, match="time steps"):
        gas_force_fit(_history(0.01, 0.0), 2.0e-3, 3.0e-3)


def test_figures_start_at_the_first_peak() -> None:
    """A dip of the first steps below the initial lift (a leading minimum) changes neither
    the first swing (first peak to first trough) nor the decay: the swings of the damped
    cosine fall by exp(-sigma pi / omega_d) per half period, so the fitted damping ratio
    is sigma / omega_n exactly up to the sampling of the extrema (dt w / 2pi = 1/1000 of
    a period: the extrema are found to a relative 2e-5 in value, tolerance 1e-3)."""
    n = 4000
    t = np.linspace(0.0, 1.2e-3, n)
    w, sigma = 2.0 * np.pi * 2030.0, 150.0
    x = 2.1e-4 - 6e-5 * np.exp(-sigma * t) * np.cos(w * t)   # starts at its lowest lift
    dipped = x.copy()
    dipped[1:60] -= 2e-6 * np.sin(np.pi * np.arange(1, 60) / 60)  # sinks, then rises
    z = np.zeros_like(t)
    figs = []
    for lift in (x, dipped):
        hist = FsiHistory(t_s=t, lift_m=lift, velocity_m_s=np.gradient(lift, t),
                          force_n=z + 1.3, mdot_in_kg_s=z + 1e-3, mdot_out_kg_s=z + 1e-3,
                          dt_s=np.gradient(t), record={"disk_mass_kg": 1.2405e-4,
                                                       "spring_stiffness_n_m": 2.0e4,
                                                       "n_cells": 1})
        figs.append(oscillation_figures(hist))
    zeta = sigma / np.hypot(sigma, w)
    for f in figs:
        assert f["damping_ratio"] == pytest.approx(zeta, rel=1e-3)
        peak, trough = x[np.argmax(x[: n // 3])], x[n // 3 + np.argmin(x[n // 3: 2 * n // 3])]
        assert f["first_swing_m"] == pytest.approx(peak - trough, rel=1e-3)
    assert figs[0]["n_extrema"] == figs[1]["n_extrema"]
