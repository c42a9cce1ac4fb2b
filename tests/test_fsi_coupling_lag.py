"""The one-step restraint lag of OpenFOAM's rigid-body Newmark step (rom.cfd.fsi.coupling_lag).

No OpenFOAM: the recursion is replayed in Python; the FSI runs with one and two outer
correctors that it explains are in docs/openfoam_fsi.md.
"""

from __future__ import annotations

import numpy as np
import pytest

from rom.cfd.fsi.coupling_lag import lagged_newmark, restraint_lag_damping

OMEGA = np.sqrt(2.0e4 / 1.2405e-4)  # the fsi-disk scene's disk on its spring [rad/s]


def _eigen_damping(dt: float) -> float:
    """Damping ratio of the lagged recursion from its amplification matrix (independent
    of the extrema metric): state (x, v, a_old) -> next state, constant dt."""
    w2 = OMEGA**2
    # a = -w2 x; v' = v + dt (a + a_old)/2; x' = x + dt v + dt^2 (a + a_old)/4; a_old' = a
    m = np.array([[1.0 - w2 * dt * dt / 4.0, dt, dt * dt / 4.0],
                  [-w2 * dt / 2.0, 1.0, dt / 2.0],
                  [-w2, 0.0, 0.0]])
    lam = np.linalg.eigvals(m)
    osc = lam[np.argmax(np.abs(lam.imag))]
    sigma_dt, wd_dt = np.log(np.abs(osc)), abs(np.angle(osc))
    return float(-sigma_dt / np.hypot(sigma_dt, wd_dt))


@pytest.mark.parametrize("dt", [1.85e-7, 3.7e-7, 5.7e-7])  # the study's mean steps
def test_lag_is_negative_damping_of_half_omega_dt(dt: float) -> None:
    steps = np.full(int(1.0e-3 / dt), dt)  # 1 ms, the study's window
    zeta = restraint_lag_damping(steps, OMEGA)
    # the extrema metric against the recursion's eigenvalue: extrema sampled at steps
    # shift a swing by O((omega dt)^2) relative, far below 1 % of zeta
    assert zeta == pytest.approx(_eigen_damping(dt), rel=1e-2)
    # against the delay-equation estimate -omega dt / 2, whose first neglected term is
    # O(omega dt) relative (omega dt <= 7.4e-3 here): 2 omega dt as the tolerance
    assert zeta == pytest.approx(-0.5 * OMEGA * dt, rel=2.0 * OMEGA * dt)


def test_implicit_newmark_does_not_damp() -> None:
    # the trapezoidal rule keeps a linear oscillator's amplitude exactly: only rounding
    steps = np.full(5000, 3.7e-7)
    x = lagged_newmark(steps, OMEGA, lagged=False)
    from rom.results.oscillation import damped_oscillation

    t = np.concatenate([[0.0], np.cumsum(steps)])
    assert abs(damped_oscillation(t, x).damping_ratio) < 1e-6
    # the lagged one grows (energy input): over the last period (1320 steps) the
    # amplitude is exp(omega dt / 2 * omega * 1.6 ms) = 1.05 against 1 at the start
    assert np.abs(lagged_newmark(steps, OMEGA)[-1400:]).max() > 1.03
