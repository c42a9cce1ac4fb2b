"""A priori error estimates of the model reductions ``fidelity.auto`` may make.

Each estimate is a pure function of a few numbers or arrays (derivation in its
docstring); :mod:`rom.auto.inputs` gathers them from a scene. Every estimate is a
*relative lift error*: an amplitude of the lift difference at the bore axis that the
reduction causes, over the largest lift of the run. An amplitude bounds the RMS of the
difference, so an estimate below the tolerance of ``fidelity.auto_tol`` (an RMS over
the maximum lift) is a conservative pass; the a posteriori check of
:mod:`rom.auto.choose` catches what the estimates miss.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

#: dynamic load factor of a suddenly applied constant load on an undamped linear
#: oscillator starting at rest: x_max = 2 F / k, the largest of any load that rises
#: monotonically to F (a ramp gives 1 + |sin(w t_r / 2)| / (w t_r / 2) <= 2)
DYNAMIC_LOAD_FACTOR = 2.0

#: Hertz impact of a mass on a spring F = K delta^1.5: contact duration
#: t_c = HERTZ_DURATION * delta_max / v (Johnson, Contact Mechanics, 1985, eq. 11.24)
HERTZ_DURATION = 2.9432


def peak_dp_quasi_steady(p_line_pa: float, p1_pa: float,
                         inflow_kg_s: Callable[[float], float],
                         outflow_kg_s: Callable[[float], float]) -> float:
    """The chamber's peak dp where inflow through the solenoid meets the valve's outflow.

    At the chamber pressure's peak dp0/dt = 0, and with adiabatic walls and a chamber
    much smaller than the line the chamber's mass balance is then steady: the
    solenoid's inflow from the line, here held at its initial pressure (the line only
    empties during a surge), equals the valve's outflow at the reed's quasi-static
    lift. ``inflow - outflow`` falls monotonically with dp (less pressure drop across
    the solenoid, a wider valve), so its root is unique; bisection finds it to 1e-6 of
    the interval.

    Parameters
    ----------
    p_line_pa, p1_pa : float
        Line (upstream of the solenoid) and ambient pressure [Pa].
    inflow_kg_s, outflow_kg_s : callable
        Mass flow [kg/s] into and out of the chamber as a function of dp [Pa].

    Returns
    -------
    float
        dp [Pa] of the balance; ``p_line_pa - p1_pa`` if the valve cannot pass the
        solenoid's flow below it.
    """
    lo, hi = 0.0, p_line_pa - p1_pa
    if hi <= 0.0:
        return 0.0
    if inflow_kg_s(hi) - outflow_kg_s(hi) >= 0.0:
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if inflow_kg_s(mid) - outflow_kg_s(mid) > 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-6 * (p_line_pa - p1_pa):
            break
    return 0.5 * (lo + hi)


def retainer_clearance_m(deflection_per_n: np.ndarray, gap_m: np.ndarray,
                         force_max_n: float) -> float:
    """Smallest clearance left between reed and retainer under the largest pressure force.

    The reed's static deflection at each contact point under a bore-axis load is
    ``deflection_per_n * F`` (linear: no contact); a load rising monotonically to
    ``F`` gives at most :data:`DYNAMIC_LOAD_FACTOR` times it. The clearance is the
    smallest ``gap - 2 F u`` over the contact points: a positive clearance means the
    reed never reaches the retainer.

    Parameters
    ----------
    deflection_per_n : (nc,) array
        Static deflection per newton of bore-axis load at the contact points [m/N].
    gap_m : (nc,) array
        The retainer's gap above each contact point (inf where there is none).
    force_max_n : float
        The largest pressure force on the reed [N].

    Returns
    -------
    float
        Clearance [m]; inf without a retainer.
    """
    gap = np.asarray(gap_m, dtype=float)
    if not np.isfinite(gap).any():
        return math.inf
    reach = DYNAMIC_LOAD_FACTOR * force_max_n * np.asarray(deflection_per_n, dtype=float)
    return float(np.min(np.where(np.isfinite(gap), gap - reach, np.inf)))


def rigid_retainer_error(force_max_n: float, k_retainer_n_m: float, lift_max_m: float) -> float:
    """Relative lift error of a rigid retainer: its largest deflection over the lift.

    With the reed held on a flexible retainer, the lift at the bore is the retainer's
    lift plus its deflection; the retainer carries at most the whole pressure force
    there, so its deflection is at most ``F_max / k_ret`` (the published
    superposition, valve_facts.md: x_ret = F_p / k_ret). A rigid retainer misses
    exactly that deflection; the error is at most ``F_max / (k_ret x_max)``. Impacts
    on the retainer load it harder for a contact duration; the a posteriori check
    sees that.
    """
    if lift_max_m <= 0.0:
        return math.inf
    return force_max_n / k_retainer_n_m / lift_max_m


def hertz_contact_duration_s(mass_kg: float, k_hertz_n_m15: float, speed_m_s: float) -> float:
    """Contact duration of a mass hitting a Hertz spring ``F = K delta^1.5``.

    Energy balance at the deepest point: ``m v^2 / 2 = (2/5) K delta_max^2.5``, so
    ``delta_max = (5 m v^2 / (4 K))^(2/5)``; the elastic contact lasts
    ``t_c = 2.9432 delta_max / v`` (Johnson 1985, eq. 11.24; the scene's damping
    shortens the rebound, the estimate is the longer elastic one).
    """
    if speed_m_s <= 0.0 or k_hertz_n_m15 <= 0.0:
        return math.inf
    delta = (5.0 * mass_kg * speed_m_s**2 / (4.0 * k_hertz_n_m15)) ** 0.4
    return HERTZ_DURATION * delta / speed_m_s


def truncation_errors(phi_bore: np.ndarray, omega_rad_s: np.ndarray, rise_s: float,
                      contact_s: float) -> np.ndarray:
    """Relative bore-lift error of keeping only the first n modes, n = 1 .. N.

    Mass-normalised modes ``phi_k`` with bore values ``b_k = phi_k(bore)``; a load
    ``F(t)`` at the bore axis drives mode k by ``b_k F``, and mode k adds ``b_k q_k``
    to the bore lift.

    *Pressure load.* A mode whose period is short against the load's rise time
    responds quasi-statically: ``b_k q_k = b_k^2 F / w_k^2`` (its static
    correction), plus a free oscillation that a ramp of rise time ``t_r`` leaves with
    amplitude at most ``2 / (w_k t_r)`` of it. Dropping modes ``k > n`` misses
    ``P_n = sum_{k>n} s_k (1 + 2 / (w_k t_r)) / sum_k s_k``, ``s_k = b_k^2 / w_k^2``
    (the denominator is the static bore flexibility of the complete basis).

    *Impacts.* A contact force lasting ``t_c`` with impulse ``J`` gives mode k the
    amplitude ``b_k^2 J / w_k`` if ``w_k t_c < pi / 2`` (an impulse), else about its
    quasi-static response to the peak force ``pi J / (2 t_c)``, i.e.
    ``b_k^2 J pi / (2 t_c w_k^2)``; both with ``i_k = b_k^2 min(1 / w_k,
    pi / (2 t_c w_k^2))``, dropping ``k > n`` misses ``C_n = sum_{k>n} i_k / sum_k
    i_k`` of the impact response (the oscillation an impact leaves, at most the lift).

    The bore point load stands for the pressure resultant (it acts at the bore axis,
    ``c_pv A_bore dp``, spread over the head: a point load is the slowest converging
    of such loads) and for a contact force at the seat around the bore.

    Parameters
    ----------
    phi_bore : (N,) array
        Every mode's value at the bore axis (the complete basis: all FE modes).
    omega_rad_s : (N,) array
        Their angular frequencies, ascending.
    rise_s : float
        Rise time of the pressure load [s] (inf: no time-varying load).
    contact_s : float
        Duration of an impact [s] (inf: no impacts).

    Returns
    -------
    (N,) array
        ``max(P_n, C_n)`` for n = 1 .. N (the last is 0).
    """
    b2 = np.asarray(phi_bore, dtype=float) ** 2
    w = np.asarray(omega_rad_s, dtype=float)
    s = b2 / w**2
    s_dyn = s * (1.0 + (2.0 / (w * rise_s) if math.isfinite(rise_s) else 0.0))
    tail_p = _tails(s_dyn) / np.sum(s)
    if math.isfinite(contact_s):
        imp = b2 * np.minimum(1.0 / w, 0.5 * math.pi / (contact_s * w**2))
        tail_c = _tails(imp) / np.sum(imp)
    else:
        tail_c = np.zeros_like(tail_p)
    return np.maximum(tail_p, tail_c)


def _tails(x: np.ndarray) -> np.ndarray:
    """``sum_{k>n} x_k`` for n = 1 .. N, summed from the small end (no cancellation)."""
    return np.concatenate([np.cumsum(x[::-1])[::-1][1:], [0.0]])


def fewest_modes(errors: np.ndarray, budget: float, n_max: int) -> int:
    """The smallest n <= n_max with ``errors[n - 1] <= budget`` (n_max if none)."""
    ok = np.flatnonzero(np.asarray(errors)[:n_max] <= budget)
    return int(ok[0]) + 1 if ok.size else n_max


#: the cost model of a run of the modal ROM, in reed-mode equivalents per step: the
#: kernel's work besides the reed modes (48 contact points and their films, the rig),
#: and one retainer mode against one reed mode. Measured, not derived (discharge-10bar,
#: CPU of the transient core: 0.23 / 0.32 / 0.45 / 0.59 s with 2 / 4 / 6 / 8 reed modes
#: and 3 retainer modes, 0.565 s with 8 and 1; the step count grows with the modes as
#: the cost does, 17.6k / 23.4k / 30.2k / 39.5k steps)
COST_OFFSET_MODES = 1.5
COST_RETAINER_MODE = 0.2
#: the share of a run's steps in its check window per share of its duration: the opening
#: is step-dense (the first 16 ms of the test-rig surges hold 13-15 % of the 160 ms
#: run's steps, 1.3-1.5 x their share of the time)
CHECK_STEP_DENSITY = 1.5
#: a check run's fixed cost in the same units: its assembly from the warm set-up cache
#: and the Python around the kernel (measured: two 16 ms check runs took 0.22 s of CPU
#: where the step shares account for 0.13 s, with one unit about 0.063 s)
CHECK_RUN_OVERHEAD = 0.7


def relative_cost(n_reed: int, n_retainer: int) -> float:
    """A run's cost in the units of :data:`COST_OFFSET_MODES` (a rigid retainer: 0 modes)."""
    return n_reed + COST_RETAINER_MODE * n_retainer + COST_OFFSET_MODES


def reduction_pays(cost_own: float, cost_chosen: float, cost_finer: float,
                   window_share: float) -> bool:
    """Whether a reduced run and its check cost less than the scene's own run.

    The check runs the reduced and the next finer model over the window, which holds
    ``CHECK_STEP_DENSITY * window_share`` of a run's steps (at most all of them), each
    run with its fixed :data:`CHECK_RUN_OVERHEAD`:
    ``cost_chosen + share (cost_chosen + cost_finer) + 2 overhead < cost_own``.
    """
    share = min(1.0, CHECK_STEP_DENSITY * window_share)
    check = share * (cost_chosen + cost_finer) + 2.0 * CHECK_RUN_OVERHEAD
    return cost_chosen + check < cost_own


def static_contact_lift_m(omega_rad_s: np.ndarray, phi_bore: np.ndarray,
                          phi_contact: np.ndarray, gap_m: np.ndarray, load_n: float,
                          k_penalty_n_m: float) -> float:
    """Static bore lift under a bore-axis load with the retainer's contact, in given modes.

    In mass-normalised modal coordinates the stiffness is ``diag(w^2)`` and the load
    ``F phi_bore``; each contact point whose deflection ``phi_contact q`` exceeds its gap
    is held by a penalty spring ``k_penalty`` (the penetration is ``F / k_penalty``
    against the lift ``F / k_bore``: a penalty of 1e4 k_bore costs 1e-4 of the lift).
    The active set is iterated to a fixed point (at most 100 times).

    Parameters
    ----------
    omega_rad_s, phi_bore : (n,) arrays
        The kept modes' frequencies and bore values.
    phi_contact : (nc, n) array
        The kept modes at the contact points.
    gap_m : (nc,) array
        The retainer's gap above them (inf: none).
    load_n, k_penalty_n_m : float

    Returns
    -------
    float
        The bore lift [m].
    """
    w2 = np.asarray(omega_rad_s, dtype=float) ** 2
    b = np.asarray(phi_bore, dtype=float)
    r = np.asarray(phi_contact, dtype=float)
    g = np.asarray(gap_m, dtype=float)
    active = np.zeros(g.size, dtype=bool)
    q = load_n * b / w2
    for _ in range(100):
        ra = r[active]
        q = np.linalg.solve(np.diag(w2) + k_penalty_n_m * ra.T @ ra,
                            load_n * b + k_penalty_n_m * ra.T @ g[active])
        now = r @ q > g
        if np.array_equal(now, active):
            break
        active = now
    return float(b @ q)


def held_lift_errors(omega_rad_s: np.ndarray, phi_bore: np.ndarray, phi_contact: np.ndarray,
                     gap_m: np.ndarray, load_n: float, n_own: int,
                     k_penalty_n_m: float) -> np.ndarray:
    """Relative error of the static lift with the reed held on the retainer, n = 1 .. n_own.

    Where the reed lies on the retainer its free bending length shrinks: a change of
    the boundary, not a small load, which the kept modes must represent. Under the
    largest pressure force the reed rests where the static contact solution puts it
    (the load is quasi-static at the pressure peak); the estimate is that solution in
    the first n modes against the one in the scene's own ``n_own`` modes
    (:func:`static_contact_lift_m`): ``|x_n - x_own| / x_own``.
    """
    def lift(n: int) -> float:
        return static_contact_lift_m(omega_rad_s[:n], phi_bore[:n], phi_contact[:, :n],
                                     gap_m, load_n, k_penalty_n_m)

    own = lift(n_own)
    if own <= 0.0:
        return np.zeros(n_own)
    return np.array([abs(lift(n) - own) / own for n in range(1, n_own + 1)])
