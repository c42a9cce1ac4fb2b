"""Valve geometry: bore and seat, reed planform, retainer profile.

Pure geometry, no mechanics: widths, gaps and areas as functions of the arc
length ``s`` measured along the reed from its clamp (the valve-plate clamp edge).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rom.structure.area import bore_area_m2, flow_area_m2


@dataclass(frozen=True)
class SeatGeometry:
    """Bore through the valve plate and the seat land around it.

    Attributes
    ----------
    bore_diameter_m : float
        Diameter d_v of the bore (port); the published 1D model's force area is
        ``pi/4 d_v^2``.
    seat_outer_diameter_m : float
        Outer diameter of the seat land on which the reed head rests.
    """

    bore_diameter_m: float
    seat_outer_diameter_m: float

    @property
    def bore_area_m2(self) -> float:
        return bore_area_m2(self.bore_diameter_m)

    def flow_area_m2(self, lift_m: float | np.ndarray) -> float | np.ndarray:
        """Smallest shell area between seat and reed: curtain, capped by the bore."""
        return flow_area_m2(lift_m, self.bore_diameter_m, self.bore_area_m2)


@dataclass(frozen=True)
class ReedPlanform:
    """Reed tongue: a neck of constant width ending in a round head over the bore.

    The head is a disk of ``head_diameter_m`` centred on the bore axis; the reed
    tip is the far edge of that disk, so ``bore_axis_s_m = free_length_m -
    head_diameter_m / 2``.
    """

    free_length_m: float
    neck_width_m: float
    head_diameter_m: float

    @property
    def bore_axis_s_m(self) -> float:
        return self.free_length_m - 0.5 * self.head_diameter_m

    def width_m(self, s_m: np.ndarray) -> np.ndarray:
        s = np.asarray(s_m, dtype=float)
        r = 0.5 * self.head_diameter_m
        d = s - self.bore_axis_s_m
        chord = 2.0 * np.sqrt(np.maximum(r * r - d * d, 0.0))
        # Before the head centre the reed is at least the neck; past it only the disk.
        return np.where(d <= 0.0, np.maximum(chord, self.neck_width_m), chord)


@dataclass(frozen=True)
class RetainerProfile:
    """Curved underside of the retainer, as a gap above the valve plate.

    The retainer clamps the reed flat over ``land_length_m`` (gap zero, the
    mounting that shortens the reed's free length), then curves away as
    ``gap = lift_at_bore_m * ((s - land) / (s_bore - land))**exponent``.
    With exponent 2 (constant curvature) a tip-loaded cantilever first touches
    the retainer at the land edge when its bore-axis lift reaches 2/3 of the
    maximum, the x/x_max ~ 0.68 at which the published 1D model's mass and
    spring start to change; the reed then wraps outwards as load grows. On a
    compliant clamp (``reed.clamp_effective_length_m > 0``, a rotational spring at
    the end of the land) the reed turns at the land edge, where this gap starts
    with zero slope, so it touches the retainer next to the edge at once (at the
    first contact station's gap: 0.11 x_max for the reference valve) and that
    contact holds it there as a further clamp.
    """

    land_length_m: float
    lift_at_bore_m: float
    bore_axis_s_m: float
    exponent: float = 2.0

    def gap_m(self, s_m: np.ndarray) -> np.ndarray:
        s = np.asarray(s_m, dtype=float)
        u = np.maximum(s - self.land_length_m, 0.0) / (self.bore_axis_s_m - self.land_length_m)
        return self.lift_at_bore_m * u**self.exponent


def seat_land_fraction(
    s_m: np.ndarray, width_m: np.ndarray, bore_axis_s_m: float, bore_diameter_m: float,
    seat_outer_diameter_m: float,
) -> np.ndarray:
    """Fraction of the reed strip at ``s`` that lies over the seat land.

    The land is the annulus between the bore's circle and the seat's outer circle; the
    valve plate is recessed outside it (as in both CFD cases behind the tables,
    :mod:`rom.cfd.axisymmetric` and :mod:`rom.cfd.flapper3d`), so only the land seats
    the reed and squeezes a film. Across the reed the land's part is the seat circle's
    chord, capped by the reed width, less the bore's chord.
    """
    rb, rs = 0.5 * bore_diameter_m, 0.5 * seat_outer_diameter_m
    d = np.asarray(s_m, dtype=float) - bore_axis_s_m
    bore_chord = 2.0 * np.sqrt(np.maximum(rb * rb - d * d, 0.0))
    seat_chord = 2.0 * np.sqrt(np.maximum(rs * rs - d * d, 0.0))
    w = np.asarray(width_m, dtype=float)
    land = np.minimum(w, seat_chord) - np.minimum(w, bore_chord)
    return np.clip(land / np.maximum(w, 1e-30), 0.0, 1.0)


def land_squeeze_area_factor_m2(bore_diameter_m: float, seat_outer_diameter_m: float
                                ) -> float:
    """Squeeze-film coefficient of the seat land per unit land area, over ``mu`` [m^2].

    The land is an annulus r_i = d_b / 2 .. r_o = d_s / 2 under a parallel plate at gap h,
    vented to ambient at both edges (into the bore and into the recess). The
    axisymmetric Reynolds equation ``(1/r) d/dr (r dp/dr) = -12 mu v / h^3`` with
    ``p(r_i) = p(r_o) = 0`` integrates to the closed form (checked against a finite-
    difference solution in tests/test_physics_squeeze_film.py)

        F = 3 pi mu v / (2 h^3) [r_o^4 - r_i^4 - (r_o^2 - r_i^2)^2 / ln(r_o / r_i)],

    and this returns that bracket times ``3 pi / 2`` over the land's area
    ``pi (r_o^2 - r_i^2)``: the film's mean pressure is this times ``mu v / h^3``, the same
    over the whole land, so a strip's share is this times its land area. For a narrow
    land (width delta = r_o - r_i << r_i) it tends to ``delta^2`` (a long strip of width
    delta venting on both sides: mu delta^3 v / h^3 per length).
    """
    ri, ro = 0.5 * bore_diameter_m, 0.5 * seat_outer_diameter_m
    if not 0.0 < ri < ro:
        raise ValueError(f"land_squeeze_area_factor_m2: need 0 < bore_diameter_m = "
                         f"{bore_diameter_m!r} < seat_outer_diameter_m = "
                         f"{seat_outer_diameter_m!r}")
    a2 = ro * ro - ri * ri
    bracket = ro**4 - ri**4 - a2 * a2 / math.log(ro / ri)
    return 1.5 * math.pi * bracket / (math.pi * a2)

