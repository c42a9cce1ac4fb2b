"""The modal ROM refuses an initial state inside a contact.

Why refuse and not resolve: the scene's initial state is the static bore-point-load
shape at ``initial.bore_lift_m`` (:func:`rom.transient.assembly.initial_modal_state`),
with no contact force and no film force. Where that shape already presses into the
seat or the retainer, the first step finds a Hertz penetration that no impact built
up: its stored energy ``2/5 k d^2.5`` is released as an impulse that neither gas nor
contact supplied (a reed released at 0.1 mm next to the reference retainer's land edge
gained 5e-4 of its energy, at every tolerance), and the approach speed of that
contact (the impact law's v_in) is undefined. A start on a surface (lift 0 on the
seat) is not inside it. The range of lifts that starts free is printed, so the scene
can be changed to one the model can start.
"""

from __future__ import annotations

import math

import numpy as np

from rom.scene import Scene, SceneError


def free_start_range_m(shape: np.ndarray, k_seat: np.ndarray, k_ret: np.ndarray,
                       gap_m: np.ndarray) -> tuple[float, float]:
    """The bore lifts x at which the shape ``x * shape`` touches no contact.

    Parameters
    ----------
    shape : numpy.ndarray
        Reed deflection per unit bore lift at the contact points (the kept modes'
        projection of the static shape).
    k_seat, k_ret : numpy.ndarray
        Contact stiffness per point, or any weight > 0 where there is a seat or a
        retainer (0: none there).
    gap_m : numpy.ndarray
        Retainer gap at rest per point.

    Returns
    -------
    lo, hi : float
        ``x`` in ``[lo, hi]`` is free of contact (``-inf`` / ``inf`` where unbounded).
    """
    lo, hi = -math.inf, math.inf
    for s, ks, kr, g in zip(shape, k_seat, k_ret, gap_m, strict=True):
        if ks > 0.0 and s != 0.0:  # seat: x s >= 0
            if s > 0.0:
                lo = max(lo, 0.0)
            else:
                hi = min(hi, 0.0)
        if kr > 0.0 and s != 0.0:  # retainer: x s <= g
            if s > 0.0:
                hi = min(hi, g / s)
            else:
                lo = max(lo, g / s)
    return lo, hi


def check_initial_contact(scene: Scene, shape: np.ndarray, s_m: np.ndarray,
                          k_seat: np.ndarray, k_ret: np.ndarray, gap_m: np.ndarray) -> None:
    """Raise SceneError when ``initial.bore_lift_m`` starts the reed inside a contact.

    ``shape``, ``k_seat``, ``k_ret``, ``gap_m`` as for :func:`free_start_range_m`;
    ``s_m`` the contact points' stations along the reed (for the message).
    """
    x = scene.initial.bore_lift_m
    w = x * shape
    pen_seat = np.where(k_seat > 0.0, -w, 0.0)
    pen_ret = np.where(k_ret > 0.0, w - gap_m, 0.0)
    worst_seat, worst_ret = float(pen_seat.max(initial=0.0)), float(pen_ret.max(initial=0.0))
    if worst_seat <= 0.0 and worst_ret <= 0.0:
        return
    lo, hi = free_start_range_m(shape, k_seat, k_ret, gap_m)
    if worst_ret >= worst_seat:
        i, what, depth = int(np.argmax(pen_ret)), "the retainer", worst_ret
    else:
        i, what, depth = int(np.argmax(pen_seat)), "the seat", worst_seat
    allowed = " and ".join(p for p in ((f">= {lo:.4g}" if math.isfinite(lo) else ""),
                                       (f"<= {hi:.4g}" if math.isfinite(hi) else "")) if p)
    raise SceneError(
        f"initial.bore_lift_m = {x!r} starts the reed inside a contact: its static "
        f"bore-load shape presses into {what} by {depth:.3g} m at s = {s_m[i] * 1e3:.3g} mm "
        f"from the clamp, a contact force no impact built up (the model starts without "
        f"contact forces). Allowed for this scene: {allowed} m (no contact at the start"
        + ("; lift 0 lies on the seat)" if lo == 0.0 else ")"))


def one_dof_free_range_m(scene: Scene) -> tuple[float, float]:
    """The lifts at which the 1D model starts free: above the seat (where there is one,
    ``contact.seat``), up to ``retainer.lift_at_bore_m`` (where there is a retainer)."""
    lo = 0.0 if scene.contact.seat else -math.inf
    hi = scene.retainer.lift_at_bore_m if scene.retainer.present else math.inf
    return lo, hi


def check_initial_lift_1d(scene: Scene) -> None:
    """Raise SceneError when ``initial.bore_lift_m`` starts the 1D model inside the
    seat or beyond the retainer."""
    x0 = scene.initial.bore_lift_m
    lo, hi = one_dof_free_range_m(scene)
    if lo <= x0 <= hi:
        return
    what = "the seat" if x0 < lo else "the retainer (retainer.lift_at_bore_m)"
    allowed = " and ".join(p for p in ((f">= {lo:g}" if math.isfinite(lo) else ""),
                                       (f"<= {hi:g}" if math.isfinite(hi) else "")) if p)
    raise SceneError(f"initial.bore_lift_m = {x0!r} starts the 1D model inside {what}, a "
                     f"contact force no impact built up; allowed for this scene: {allowed} m")
