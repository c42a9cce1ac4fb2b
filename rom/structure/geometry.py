"""Valve geometry: bore and seat, reed planform, retainer profile.

Pure geometry, no mechanics: widths, gaps and areas as functions of the arc
length ``s`` measured along the reed from its clamp (the valve-plate clamp edge).
"""

from __future__ import annotations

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
