"""The numerical damping of OpenFOAM's rigid-body step when the spring lags a time step.

OpenFOAM v1912's ``sixDoFRigidBodyMotion`` Newmark solver (``sixDoFSolvers::Newmark``)
first updates the acceleration (gas force and restraints, ``updateAcceleration``) and then
the velocity and position from it.  The restraints are evaluated at the body's current
state, which in the first outer corrector of a time step is still the old one: the step
from ``t_n`` to ``t_n+1`` uses the spring force at ``x_n`` where Newmark's trapezoidal
rule needs it at ``x_n+1``.  With one PIMPLE outer corrector that is the whole step, so
the restoring force lags by one time step, and a lag ``dt`` of a restoring force
``-k x`` acts as a negative damping: ``x'' = -w^2 x(t - dt) ~ -w^2 x + w^2 dt x'``, a
damping ratio ``-w dt / 2``.  With a second outer corrector that moves the mesh again
(``moveMeshOuterCorrectors yes``) the spring is evaluated at the predicted new position
and the lag drops to O(dt^2).

:func:`lagged_newmark` replays that recursion for a spring-mass body on a run's own
time steps (no gas); :func:`restraint_lag_damping` is the damping ratio it produces over
a window, the correction of a one-corrector run's measured damping.
"""

from __future__ import annotations

import numpy as np

__all__ = ["lagged_newmark", "restraint_lag_damping"]


def lagged_newmark(dt_s: np.ndarray, omega_rad_s: float, *, lagged: bool = True,
                   x0: float = 1.0, gamma: float = 0.5, beta: float = 0.25) -> np.ndarray:
    """Free oscillation of a spring-mass body stepped as OpenFOAM's Newmark solver does.

    Parameters
    ----------
    dt_s : numpy.ndarray
        The time steps [s].
    omega_rad_s : float
        Natural angular frequency sqrt(k/m) [rad/s].
    lagged : bool
        True: the restraint at the step's old position (one outer corrector); False:
        the implicit Newmark step (the restraint at the new position).
    x0 : float
        Initial displacement (the body starts at rest).
    gamma, beta : float
        Newmark's parameters (OpenFOAM's defaults 0.5 and 0.25: the trapezoidal rule,
        which alone neither damps nor excites).

    Returns
    -------
    numpy.ndarray
        Displacement at t = 0 and after every step (``dt_s.size + 1`` values).
    """
    w2 = float(omega_rad_s) ** 2
    x, v = float(x0), 0.0
    a0 = -w2 * x
    out = np.empty(np.size(dt_s) + 1)
    out[0] = x
    for i, dt in enumerate(np.asarray(dt_s, dtype=float)):
        if lagged:
            a = -w2 * x
        else:
            a = -w2 * (x + dt * v + dt * dt * (0.5 - beta) * a0) / (1.0 + w2 * dt * dt * beta)
        v_new = v + dt * (gamma * a + (1.0 - gamma) * a0)
        x = x + dt * v + dt * dt * (beta * a + (0.5 - beta) * a0)
        v, a0 = v_new, a
        out[i + 1] = x
    return out


def restraint_lag_damping(dt_s: np.ndarray, omega_rad_s: float) -> float:
    """Damping ratio the one-step restraint lag gives a run with these time steps.

    The log decrement of :func:`lagged_newmark` over the steps, measured as the FSI
    study measures the disk (:func:`rom.results.oscillation.damped_oscillation`):
    negative, about ``-omega <dt> / 2`` with ``<dt>`` the time-weighted mean step
    ``sum(dt^2) / sum(dt)``.  Subtracting it from a one-corrector run's damping
    ratio gives the run's damping without the lag.

    Parameters
    ----------
    dt_s : numpy.ndarray
        The run's time steps over the window [s].
    omega_rad_s : float
        sqrt(k/m) of the disk on its spring [rad/s].

    Returns
    -------
    float
    """
    from rom.results.oscillation import damped_oscillation

    dt = np.asarray(dt_s, dtype=float)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    return damped_oscillation(t, lagged_newmark(dt, omega_rad_s)).damping_ratio
