"""Impacts of the reed body on the seat and on the retainer, told apart from contact chatter.

An impact is one event of the reed body hitting a surface: the first sample at which
a contact point touches it after the body was clear of that surface (no contact
point touching it, and the bore-axis gap above :data:`MIN_SEPARATION_M`) for longer
than the minimum clear time of the reed (:func:`min_clear_time_s`). Any other new touch,
after a shorter clear spell, is contact chatter: contact points flickering while
the reed wraps onto the surface, rings in its higher modes or rests on it at zero
gap within the integrator's noise. The kernel's ``impacts_seat`` and
``impacts_retainer`` statistics count every such flicker (9 in the default run,
where this definition finds one impact: the reed reaching the retainer at 6.8 ms).

The flags come from the sampled series (``run.output_interval_s``): a whole contact
shorter than the output interval that falls between two samples is not seen.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rom.results.result import Result
from rom.scene import Scene

# Minimum clear time between two impacts on one surface: a quarter of the reed's
# mounted first-mode period (min_clear_time_s); for the reference reed
# 0.25 / 729 Hz = 0.34 ms (its compliant clamp; 0.30 ms with a rigid one, 829 Hz).
# Why: after an impact the reed body rebounds in its first mode (the mode that
# carries the head's mass), and a first-mode flight that leaves the surface and
# returns lasts half a period (0.69 ms for the reference reed) when the reed's rest
# position is at the surface; a gas load pressing it back onto the surface by a
# static deflection d shortens a flight of amplitude A to (pi - 2 asin(d / A)) / omega,
# which is still longer than a quarter period for every rebound with A > sqrt(2) d.
# Anything faster is no flight of the body: for the reference reed the second
# mounted mode has a period of 0.18 ms (5.63 kHz), a Hunt-Crossley contact with the
# default stiffness lasts ~10-20 us, and the default output interval is 10 us.
CLEAR_TIME_PERIODS = 0.25
"""The minimum clear time in periods of the reed's mounted first mode."""

# A gap below this at the bore axis is no separation: the reed rests on the surface
# (its rest position is exactly on the seat, where the contact force is zero). 10 nm
# is 10x the default integrator tolerance on lift (run.atol_lift_m = 1 nm; rest noise
# in the shipped scenes is below 0.5 nm) and far below the roughness of lapped steel
# (~0.1 um), so every real separation still counts as clear.
MIN_SEPARATION_M = 10e-9


@dataclass(frozen=True)
class ContactEvents:
    """New touches of one surface, split into impacts and chatter.

    Attributes
    ----------
    impacts : int
        Touches after a clear spell longer than the minimum clear time.
    chatter : int
        Touches after a shorter clear spell.
    impact_times_s : ndarray
        Time of each impact (first touching sample).
    """

    impacts: int
    chatter: int
    impact_times_s: np.ndarray


def first_mode_hz(scene: Scene) -> tuple[float, float | None]:
    """Free and mounted first-mode frequency of the scene's reed [Hz].

    Returns
    -------
    free_hz, mounted_hz : float, float or None
        Mounted is None without a retainer (the reed is then not clamped by a land:
        the free mode is the mode it has). From
        :func:`rom.structure.bodies.modes_summary`, through the disk cache
        (:func:`rom.structure.modes_cache.cached_first_mode_hz`).
    """
    from rom.structure.modes_cache import cached_first_mode_hz

    return cached_first_mode_hz(scene)


def min_clear_time_s(res: Result) -> float:
    """Minimum clear time between two impacts of a run: a quarter period of the reed's
    first mode as the run had it mounted.

    The modal ROM's own first mode (``res.reed_omega_rad_s[0]``, the reed as it was
    mounted in the run) when it has one; otherwise (the 1D model) the scene's
    (:func:`first_mode_hz`: mounted, or free without a retainer).
    """
    if res.model == "modal" and res.reed_omega_rad_s.size:
        hz = float(res.reed_omega_rad_s[0]) / (2.0 * np.pi)
    else:
        free, mounted = first_mode_hz(res.scene)
        hz = mounted if mounted is not None else free
    return CLEAR_TIME_PERIODS / hz


def contact_events(t_s: np.ndarray, touching: np.ndarray, min_clear_s: float
                   ) -> ContactEvents:
    """Count impacts and chatter in a sampled touching flag.

    Parameters
    ----------
    t_s : ndarray
        Sample times, increasing.
    touching : ndarray of bool
        True where any contact point touches the surface.
    min_clear_s : float
        A touch is an impact when the body was clear for longer than this before it
        (for a run: :func:`min_clear_time_s`).

    Returns
    -------
    ContactEvents

    Notes
    -----
    The clear spell before a touch at sample ``i`` is ``t[i] - t[k]`` with ``k`` the
    last touching sample before it: the midpoint estimate of a spell whose ends fall
    somewhere in the sampling intervals. Before the first touch the body counts as
    clear since the first sample. A series that starts touching has no impact there:
    how the body got onto the surface is not in the series.
    """
    t = np.asarray(t_s, dtype=float)
    on = np.asarray(touching, dtype=bool)
    if t.shape != on.shape:
        raise ValueError(f"touching has shape {on.shape}: must match t_s {t.shape}")
    if min_clear_s < 0:
        raise ValueError(f"min_clear_s = {min_clear_s!r}: must be >= 0")
    if t.size == 0:
        return ContactEvents(0, 0, np.zeros(0))
    starts = np.flatnonzero(on[1:] & ~on[:-1]) + 1
    if starts.size == 0:
        return ContactEvents(0, 0, np.zeros(0))
    ends = np.flatnonzero(on[:-1] & ~on[1:])  # last touching sample of each contact
    # the contact that ended last before each start (-1: none, clear since t[0])
    k = np.searchsorted(ends, starts, side="left") - 1
    last_touch_t = np.full(starts.size, t[0])
    has = k >= 0
    last_touch_t[has] = t[ends[k[has]]]
    clear = t[starts] - last_touch_t
    is_impact = clear > min_clear_s
    return ContactEvents(int(is_impact.sum()), int((~is_impact).sum()), t[starts[is_impact]])


def seat_touching(res: Result) -> np.ndarray:
    """True where the reed touches the seat: a contact point touching since the previous
    sample, or bore-axis lift within
    :data:`MIN_SEPARATION_M` of the seat (resting on it). All false without a seat."""
    if not res.scene.contact.seat:
        return np.zeros(res.t_s.shape, dtype=bool)
    return (res.seat_contact_points > 0) | (res.lift_m <= MIN_SEPARATION_M)


def retainer_touching(res: Result) -> np.ndarray:
    """True where the reed touches the retainer: a contact point touching since the previous
    sample, or bore-axis gap to the
    (deflected) retainer within :data:`MIN_SEPARATION_M`. All false without a retainer."""
    if not res.scene.retainer.present:
        return np.zeros(res.t_s.shape, dtype=bool)
    gap = res.scene.retainer.lift_at_bore_m + res.retainer_deflection_m - res.lift_m
    return (res.retainer_contact_points > 0) | (gap <= MIN_SEPARATION_M)


def impact_counts(res: Result, min_clear_s: float | None = None) -> dict[str, int]:
    """Summary entries ``impacts``, ``seat_impacts``, ``retainer_impacts`` and
    ``contact_chatter_events`` (seat and retainer together) of a run.

    Parameters
    ----------
    res : Result
    min_clear_s : float, optional
        Default :func:`min_clear_time_s` of the run.
    """
    if min_clear_s is None:
        min_clear_s = min_clear_time_s(res)
    seat = contact_events(res.t_s, seat_touching(res), min_clear_s)
    ret = contact_events(res.t_s, retainer_touching(res), min_clear_s)
    return {
        "impacts": seat.impacts + ret.impacts,
        "seat_impacts": seat.impacts,
        "retainer_impacts": ret.impacts,
        "contact_chatter_events": seat.chatter + ret.chatter,
    }
