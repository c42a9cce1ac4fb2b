"""The contact points' strips: each point's widths as the mean over its strip.

Every contact point stands for a strip of the reed of length ``ds``. The widths that
enter its seat contact and squeeze film (the part of the reed width on the valve
plate, the film's ``W^3``, the overlap with the retainer) are not smooth along the
reed: the seat land's part rises and drops with square-root edges at the seat's and
the bore's circles (the plate is recessed outside the land,
:func:`rom.structure.geometry.seat_land_fraction`), and the planform has a corner
where the neck meets the head. Sampled at each strip's centre, such a jump
counts as a whole strip or not at all depending on where the points fall, so the
discretisation error jumps around as the number of points changes (measured on the
3.8 mm valve at 10 bar: lift RMS against 384 points 8e-4, 4e-3, 1e-3, 5e-3, 5e-3 of the
maximum lift at 12, 16, 24, 32, 48 points). Integrating each strip's widths over the
strip, in pieces between those break points (Gauss-Legendre on each piece, in an
angle that smooths the square-root edges), makes the strip's totals exact to rounding
(about 1e-13), so only the variation of the gap within a strip is left:
an error of order ``ds^2`` (``tests/test_contact_strips.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rom.structure.geometry import ReedPlanform, seat_land_fraction

# Gauss-Legendre points per piece, in the angle theta of s = lo + (hi - lo)(1 - cos
# theta) / 2: the pieces between break points are smooth except for square-root ends
# at the bore's, the seat's and the head's edges, which the angle makes smooth (sqrt(s - lo) ~
# sin(theta / 2)), so the rule converges spectrally instead of as n^-1.5.
_GAUSS_POINTS = 16


@dataclass(frozen=True)
class StripMeans:
    """Means over each contact point's strip (arrays of the points' length).

    Attributes
    ----------
    width_m : mean reed width.
    plate_fraction : mean share of the reed width that lies on the seat land,
        ``mean(p)`` with ``p = (min(w, seat chord) - min(w, bore chord)) / w`` (the
        seat contact's share; 0 outside the seat's circle, where the plate is
        recessed).
    seat_film_width_m : mean land part of the width, ``mean(p w)`` (the film's area
        per length). The land is an annulus venting radially into the bore and the
        recess, whose film pressure is the same over its whole area, so a strip's film
        coefficient is this times the land's annular factor
        (:func:`rom.structure.geometry.land_squeeze_area_factor_m2`;
        ``Structure.seat_film_width3_m3``). (A strip of the reed across the land is not a
        long strip venting across the reed: where the land runs across the reed, beyond
        the bore, it vents along it.)
    retainer_film_width_m : mean overlap of reed and retainer widths.
    retainer_film_width3_m3 : mean cube of that overlap.
    """

    width_m: np.ndarray
    plate_fraction: np.ndarray
    seat_film_width_m: np.ndarray
    retainer_film_width_m: np.ndarray
    retainer_film_width3_m3: np.ndarray


def break_points_m(planform: ReedPlanform, bore_diameter_m: float,
                   seat_outer_diameter_m: float, retainer_width_m: float) -> np.ndarray:
    """Stations where the strip widths are not smooth: the bore's and the seat's edges,
    the head's start and its join with the neck, the bore axis (the planform's
    ``where``), where the neck is as wide as the seat's chord, and where the head is as
    wide as the retainer (the overlap's corner)."""
    ax, rb, rh = planform.bore_axis_s_m, 0.5 * bore_diameter_m, 0.5 * planform.head_diameter_m
    rs = 0.5 * seat_outer_diameter_m
    half_neck = 0.5 * planform.neck_width_m
    join = ax - np.sqrt(max(rh * rh - half_neck * half_neck, 0.0))
    points = [ax - rh, join, ax - rs, ax - rb, ax, ax + rb, ax + rs]
    if half_neck < rs:
        points.append(ax - np.sqrt(rs * rs - half_neck * half_neck))
    half_ret = 0.5 * retainer_width_m
    if half_ret < rh:
        d = np.sqrt(rh * rh - half_ret * half_ret)
        points += [ax - d, ax + d]
    return np.array(points)


def _widths(s: np.ndarray, planform: ReedPlanform, bore_diameter_m: float,
            seat_outer_diameter_m: float, retainer_width_m: float
            ) -> tuple[np.ndarray, ...]:
    w = planform.width_m(s)
    p = seat_land_fraction(s, w, planform.bore_axis_s_m, bore_diameter_m,
                           seat_outer_diameter_m)
    pw = p * w
    overlap = np.minimum(w, retainer_width_m)
    return w, p, pw, overlap, overlap**3


def strip_means(centres_m: np.ndarray, ds_m: np.ndarray, planform: ReedPlanform,
                bore_diameter_m: float, seat_outer_diameter_m: float,
                retainer_width_m: float) -> StripMeans:
    """Each strip's widths averaged over its length (module docstring).

    Parameters
    ----------
    centres_m, ds_m : numpy.ndarray
        Strip centres along the reed and their lengths [m] (strips must not overlap).
    planform : ReedPlanform
    bore_diameter_m, seat_outer_diameter_m : float
        The bore's and the seat land's outer diameter [m].
    retainer_width_m : float
        Width of the retainer (``inf``: the overlap is the reed width).

    Returns
    -------
    StripMeans
    """
    centres = np.asarray(centres_m, dtype=float)
    ds = np.asarray(ds_m, dtype=float)
    if centres.shape != ds.shape or np.any(ds <= 0.0):
        raise ValueError(f"strip_means: centres {centres.shape} and lengths {ds.shape} must "
                         "match, lengths > 0")
    x, wq = np.polynomial.legendre.leggauss(_GAUSS_POINTS)
    theta = 0.5 * np.pi * (x + 1.0)
    if not seat_outer_diameter_m > bore_diameter_m:
        raise ValueError(f"strip_means: seat_outer_diameter_m = {seat_outer_diameter_m!r} "
                         f"must exceed bore_diameter_m = {bore_diameter_m!r}")
    kinks = break_points_m(planform, bore_diameter_m, seat_outer_diameter_m,
                           retainer_width_m)
    sums = np.zeros((5, centres.size))
    for i, (c, h) in enumerate(zip(centres, ds, strict=True)):
        a, b = c - 0.5 * h, c + 0.5 * h
        edges = np.concatenate(([a], np.sort(kinks[(kinks > a) & (kinks < b)]), [b]))
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            s = lo + 0.5 * (hi - lo) * (1.0 - np.cos(theta))
            jac = 0.5 * (hi - lo) * np.sin(theta) * (0.5 * np.pi) * wq
            vals = _widths(s, planform, bore_diameter_m, seat_outer_diameter_m,
                           retainer_width_m)
            for k, v in enumerate(vals):
                sums[k, i] += float(jac @ v)
    means = sums / ds
    return StripMeans(width_m=means[0], plate_fraction=means[1], seat_film_width_m=means[2],
                      retainer_film_width_m=means[3], retainer_film_width3_m3=means[4])
