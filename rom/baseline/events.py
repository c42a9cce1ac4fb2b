"""Integration of the 1D model from contact event to contact event.

The impact law (:func:`rom.transient.contact.contact_force`) needs the approach speed at
the onset of each contact. :func:`integrate_with_contact_events` runs scipy's
``solve_ivp`` until the reed reaches the seat (x = 0, downwards) or x_max (upwards), a
terminal event; the speed there becomes that contact's v_in, and the integration restarts
from that state, watching for the contact's end (the reverse crossing).
:func:`counting_radau` is the solver class it runs: Radau with the step count and budget.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import Radau, solve_ivp

from rom.scene import Scene
from rom.transient.budget import BUDGET_FACTOR


@dataclass(frozen=True)
class Joined:
    """scipy solutions between contact events, joined: samples, the approach speeds in
    use at each (rows seat, end), the contacts, and scipy's counters and outcome."""

    t: np.ndarray
    y: np.ndarray
    v_in: np.ndarray
    contacts: list
    nfev: int
    njev: int
    success: bool
    message: str


def integrate_with_contact_events(rhs: Callable, y0: np.ndarray, t_eval: np.ndarray,
                                  scene: Scene, method: type, seat: bool, x_max_m: float,
                                  v_in: dict[str, float], options: dict[str, Any]) -> Joined:
    """solve_ivp from contact event to contact event, with v_in known at each restart.

    Parameters
    ----------
    rhs, y0, t_eval, method, options
        As for ``solve_ivp`` (state ``y[0]`` the lift x, ``y[1]`` its rate).
    scene : Scene
        Its ``run.duration_s`` and ``run.atol_lift_m``.
    seat : bool
        Whether there is a seat (a contact at x < 0).
    x_max_m : float
        The lift where the end stop begins (inf: none).
    v_in : dict
        ``"seat"`` and ``"end"``: the approach speeds the right-hand side reads; set here
        at each onset (and at the start).

    Returns
    -------
    Joined
        Samples, the approach speeds in use at each, the contacts (``surface``,
        ``t_in_s``, ``v_in_m_s``, where it ended ``t_out_s``, ``v_out_m_s``).
    """
    end = bool(np.isfinite(x_max_m))

    # The crossings are taken a thousandth of the lift tolerance inside the surface: a
    # reed lying exactly on the seat plane (x = 0 at rest before the surge) is then no
    # sequence of zero-length contacts, and v_in changes by a negligible a * 1e-3 atol / v.
    eps = 1e-3 * scene.run.atol_lift_m

    def at_seat(t: float, y: np.ndarray) -> float:
        return float(y[0] + eps)

    def at_end(t: float, y: np.ndarray) -> float:
        return float(y[0] - x_max_m - eps)

    t_end = scene.run.duration_s
    ts: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    vins: list[np.ndarray] = []
    contacts: list[dict] = []
    nfev = njev = 0
    t0, y = 0.0, np.asarray(y0, dtype=float)
    in_seat, in_end = seat and y[0] < 0.0, end and y[0] > x_max_m
    v_in["seat"], v_in["end"] = max(-y[1], 0.0), max(y[1], 0.0)
    first = True
    while True:
        events, names = [], []
        for name, fun, present, inside, onset in (("seat", at_seat, seat, in_seat, -1),
                                                  ("end", at_end, end, in_end, 1)):
            if present:
                # the onset of a contact where out of it, its end where in it
                fun = _event(fun, -onset if inside else onset)
                events.append(fun)
                names.append((name, inside))
        te = t_eval[(t_eval >= t0) if first else (t_eval > t0)]
        sol = solve_ivp(rhs, (t0, t_end), y, method=method, t_eval=te, events=events or None,
                        **options)
        # without a sample in the segment scipy gives empty lists, not (n, 0) arrays
        ts.append(np.asarray(sol.t, dtype=float))
        ys.append(np.asarray(sol.y, dtype=float).reshape(len(y), -1))
        vins.append(np.tile([[v_in["seat"]], [v_in["end"]]], (1, len(sol.t))))
        nfev += int(sol.nfev)
        njev += int(sol.njev)
        first = False
        if sol.status != 1:
            break
        k = next(i for i, te_ in enumerate(sol.t_events) if len(te_))
        t0, y = float(sol.t_events[k][0]), np.array(sol.y_events[k][0], dtype=float)
        name, inside = names[k]
        surface = "seat" if name == "seat" else "retainer"
        speed = -y[1] if name == "seat" else y[1]  # towards the surface: > 0
        if inside:  # the contact ends
            contacts[-1].update({"t_out_s": t0, "v_out_m_s": float(-speed)})
        else:
            v_in[name] = max(float(speed), 0.0)
            contacts.append({"surface": surface, "t_in_s": t0, "v_in_m_s": v_in[name]})
        if name == "seat":
            in_seat = not inside
        else:
            in_end = not inside
    return Joined(np.concatenate(ts), np.concatenate(ys, axis=1), np.concatenate(vins, axis=1),
                   contacts, nfev, njev, bool(sol.success), str(sol.message))


def _event(fun: Callable, direction: int) -> Callable:
    """A terminal solve_ivp event of ``fun`` crossing zero in ``direction``."""
    def event(t: float, y: np.ndarray) -> float:
        return fun(t, y)

    event.terminal = True  # type: ignore[attr-defined]
    event.direction = direction  # type: ignore[attr-defined]
    return event


def counting_radau(scene: Scene, budget: int, accepted: list[int],
                   states: list[np.ndarray] | None = None) -> type:
    """scipy's Radau, counting accepted steps in ``accepted[0]`` and failing at ``budget``;
    with ``states``, each accepted step's lift and rate are appended there.

    A successful ``_step_impl`` is one accepted step. Its finite-difference Jacobian's
    relative steps are held at most 1: scipy multiplies a column's by 10 at every
    Jacobian where nothing depends on that state (the 1D model's m_out and energy
    quadratures) until it overflows, with a RuntimeWarning (the column is 0 at any step).
    """

    class CountingRadau(Radau):
        def _step_impl(self) -> tuple[bool, str | None]:
            if self.jac_factor is not None:
                np.minimum(self.jac_factor, 1.0, out=self.jac_factor)
            if accepted[0] >= budget:
                return False, (f"the step budget of {budget} accepted steps is used up "
                               f"(run.max_steps = {scene.run.max_steps}, 0: {BUDGET_FACTOR} "
                               f"times the steps the scene should need): the step collapsed; "
                               f"raise run.max_step_s or run.max_steps")
            try:
                ok, message = super()._step_impl()
            except ValueError as exc:  # scipy's LU of a Jacobian holding NaN or inf
                # found by the stress suite (a 4-element reed lying on a 50 um retainer)
                return False, (f"the right-hand side's Jacobian is not finite at t = "
                               f"{self.t:.6g} s ({exc}): the 1D model's force and mass "
                               f"tables (rom.baseline.model1d.one_dof_parameters) do not "
                               f"cover this state; refine reed.elements or use "
                               f"fidelity.model = 'modal'")
            if ok:
                accepted[0] += 1
                if states is not None:
                    states.append(self.y[:2].copy())
            return ok, message

    return CountingRadau
