"""Geometry of the 3D half-model flapper case: valve, reed outline, reed bending shape.

Coordinates (SI, metres): x = s along the reed from its clamp edge, y across (half model
y >= 0, symmetry plane y = 0), z normal to the valve plate; the sketch and the meaning of
every length are in :mod:`rom.cfd.flapper3d.plan_mesh` and
:mod:`rom.cfd.flapper3d.extrude`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["Flapper3DGeometry", "check_shape", "reed_lower_z", "reed_outline_contains"]


def _check_real(name: str, value: object) -> float:
    """``value`` as a float; ValueError naming ``name`` unless finite and > 0."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return float(value)


@dataclass(frozen=True, kw_only=True)
class Flapper3DGeometry:
    """Geometry of the 3D half model (SI units, metres).

    Parameters
    ----------
    bore_diameter_m : float
        Bore (inlet port) diameter 2 r_b.
    seat_outer_diameter_m : float
        Outer diameter 2 r_s of the seat land (raised ring, top face at z = 0).
    head_diameter_m : float
        Reed head disk diameter 2 R_h (centred on the bore axis).
    neck_width_m : float
        Reed neck width 2 h (constant from the clamp to the head).
    bore_axis_s_m : float
        Arc length x_b from the clamp edge to the bore axis.
    reed_thickness_m : float
        Reed thickness t.
    bore_length_m : float
        Bore length below the plate face (inlet at z = -bore_length_m).
    recess_depth_m : float
        Depth of the plate recess outside the seat land.
    upstream_extent_m : float
        x_b - x_min, the box extent upstream (towards the clamp) of the bore axis.
    downstream_extent_m : float
        x_max - (x_b + R_h), the box extent beyond the reed tip.
    half_width_m : float
        y_max, the box half width.
    top_height_m : float
        z_top, the box top above the plate face.
    """

    bore_diameter_m: float = 6.0e-3
    seat_outer_diameter_m: float = 8.0e-3
    head_diameter_m: float = 9.0e-3
    neck_width_m: float = 5.0e-3
    bore_axis_s_m: float = 16.593e-3
    reed_thickness_m: float = 0.25e-3
    bore_length_m: float = 6.0e-3
    recess_depth_m: float = 1.0e-3
    upstream_extent_m: float = 8.0e-3
    downstream_extent_m: float = 6.0e-3
    half_width_m: float = 9.0e-3
    top_height_m: float = 7.0e-3

    def __post_init__(self) -> None:
        for f in fields(self):
            _check_real(f.name, getattr(self, f.name))
        if not self.bore_diameter_m < self.seat_outer_diameter_m < self.head_diameter_m:
            raise ValueError(
                "need bore_diameter_m < seat_outer_diameter_m < head_diameter_m, got "
                f"seat_outer_diameter_m={self.seat_outer_diameter_m!r} with bore "
                f"{self.bore_diameter_m!r} and head {self.head_diameter_m!r}"
            )
        lo, hi = 0.35 * self.head_diameter_m, 0.85 * self.head_diameter_m
        if not lo <= self.neck_width_m <= hi:
            raise ValueError(
                f"neck_width_m must be in [{lo!r}, {hi!r}] m (0.35 .. 0.85 head diameter), "
                f"got {self.neck_width_m!r}"
            )
        if self.seat_outer_diameter_m > 0.98 * self.head_diameter_m:
            raise ValueError(
                "seat_outer_diameter_m must be <= 0.98 head_diameter_m "
                f"({0.98 * self.head_diameter_m!r} m), got {self.seat_outer_diameter_m!r}"
            )
        if self.reed_thickness_m > 0.5 * self.head_diameter_m:
            raise ValueError(
                f"reed_thickness_m must be <= half the head diameter, got "
                f"{self.reed_thickness_m!r}"
            )
        if not self.recess_depth_m < self.bore_length_m:
            raise ValueError(
                f"recess_depth_m must be < bore_length_m ({self.bore_length_m!r} m), got "
                f"{self.recess_depth_m!r}"
            )
        r_h = self.head_radius_m
        lo = 1.3 * r_h
        if not lo <= self.upstream_extent_m <= self.bore_axis_s_m:
            raise ValueError(
                f"upstream_extent_m must be in [{lo!r}, bore_axis_s_m={self.bore_axis_s_m!r}]"
                f" m (x_min between the clamp and 0.3 R_h upstream of the head), got "
                f"{self.upstream_extent_m!r}"
            )
        if self.downstream_extent_m < 0.2 * r_h:
            raise ValueError(
                f"downstream_extent_m must be >= 0.2 R_h ({0.2 * r_h!r} m), got "
                f"{self.downstream_extent_m!r}"
            )
        if self.half_width_m < 1.2 * r_h:
            raise ValueError(
                f"half_width_m must be >= 1.2 R_h ({1.2 * r_h!r} m), got {self.half_width_m!r}"
            )
        top_min = 2.0 * self.reed_thickness_m + 1.0e-3
        if self.top_height_m <= top_min:
            raise ValueError(
                f"top_height_m must exceed 2 t + 1 mm ({top_min!r} m), got {self.top_height_m!r}"
            )

    @property
    def bore_radius_m(self) -> float:
        """r_b [m]."""
        return 0.5 * self.bore_diameter_m

    @property
    def seat_radius_m(self) -> float:
        """r_s [m]."""
        return 0.5 * self.seat_outer_diameter_m

    @property
    def head_radius_m(self) -> float:
        """R_h [m]."""
        return 0.5 * self.head_diameter_m

    @property
    def neck_half_width_m(self) -> float:
        """h = neck_width_m / 2 [m]."""
        return 0.5 * self.neck_width_m

    @property
    def x_min_m(self) -> float:
        """Upstream box face x_min [m]."""
        return self.bore_axis_s_m - self.upstream_extent_m

    @property
    def x_max_m(self) -> float:
        """Downstream box face x_max [m]."""
        return self.bore_axis_s_m + self.head_radius_m + self.downstream_extent_m

    @property
    def neck_junction_deg(self) -> float:
        """Angle theta_n [deg from +x about the bore axis] where the neck edge meets the head."""
        return 180.0 - math.degrees(math.asin(self.neck_half_width_m / self.head_radius_m))

    @property
    def neck_junction_x_m(self) -> float:
        """x where the neck edge y = h meets the head circle [m]."""
        r, h = self.head_radius_m, self.neck_half_width_m
        return self.bore_axis_s_m - math.sqrt(r * r - h * h)

    def half_outline_area_m2(self) -> float:
        """Area of the half reed outline (y >= 0) inside the box, exact [m^2].

        Half the head disk plus the neck strip from x_min to the head circle.
        """
        r, h = self.head_radius_m, self.neck_half_width_m
        a = math.sqrt(r * r - h * h)
        strip = h * (self.neck_junction_x_m - self.x_min_m)
        # part of that strip inside the head disk (x_b - R_h .. x_b - a, below the circle)
        overlap = math.pi * r * r / 4.0 - 0.5 * a * h - 0.5 * r * r * math.asin(a / r)
        return 0.5 * math.pi * r * r + strip - overlap


def reed_outline_contains(
    x_m: np.ndarray | float, y_m: np.ndarray | float, geometry: Flapper3DGeometry
) -> np.ndarray:
    """Whether plan points lie on or inside the reed outline (neck strip union head disk).

    Parameters
    ----------
    x_m, y_m : array_like
        Plan coordinates [m] (x from the clamp edge; y across, either sign).
    geometry : Flapper3DGeometry
        Geometry.

    Returns
    -------
    np.ndarray of bool
        True on or inside the outline (the neck runs from the clamp x = 0 to the head).
    """
    x = np.asarray(x_m, dtype=float)
    y = np.abs(np.asarray(y_m, dtype=float))
    g = geometry
    head = np.hypot(x - g.bore_axis_s_m, y) <= g.head_radius_m
    neck = (x >= 0.0) & (x <= g.bore_axis_s_m) & (y <= g.neck_half_width_m)
    return head | neck


def _pchip_slopes(s: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Fritsch-Carlson (PCHIP) node slopes, scipy's end conditions."""
    h = np.diff(s)
    m = np.diff(w) / h
    n = s.size
    if n == 2:
        return np.array([m[0], m[0]])
    d = np.zeros(n)
    w1 = 2.0 * h[1:] + h[:-1]
    w2 = h[1:] + 2.0 * h[:-1]
    same = (np.sign(m[1:]) * np.sign(m[:-1])) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        hm = (w1 + w2) / (w1 / m[:-1] + w2 / m[1:])
    d[1:-1] = np.where(same, hm, 0.0)

    def edge(h0: float, h1: float, m0: float, m1: float) -> float:
        e = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
        if np.sign(e) != np.sign(m0):
            return 0.0
        if np.sign(m0) != np.sign(m1) and abs(e) > abs(3.0 * m0):
            return 3.0 * m0
        return float(e)

    d[0] = edge(h[0], h[1], m[0], m[1])
    d[-1] = edge(h[-1], h[-2], m[-1], m[-2])
    return d


def check_shape(shape_s_m: np.ndarray, shape_w_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reed bending shape samples as float arrays, validated.

    Raises
    ------
    ValueError
        Unless ``shape_s_m`` and ``shape_w_m`` are finite, of equal length >= 2, s
        strictly increasing and w >= 0.
    """
    s = np.asarray(shape_s_m, dtype=float).ravel()
    w = np.asarray(shape_w_m, dtype=float).ravel()
    if s.size < 2 or s.size != w.size:
        raise ValueError(
            f"shape_s_m and shape_w_m must have the same length >= 2, got {s.size} and {w.size}"
        )
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(w))):
        raise ValueError("shape_s_m and shape_w_m must be finite")
    if np.any(np.diff(s) <= 0.0):
        raise ValueError("shape_s_m must increase strictly")
    if np.any(w < 0.0):
        raise ValueError(f"shape_w_m must be >= 0, got min {w.min()!r}")
    return s, w


def reed_lower_z(
    x_m: np.ndarray | float,
    geometry: Flapper3DGeometry,
    shape_s_m: np.ndarray,
    shape_w_m: np.ndarray,
) -> np.ndarray:
    """z of the reed underside, w(x) [m]: monotone cubic (PCHIP) through the samples.

    Beyond the sampled range w is extrapolated linearly with the end slopes of the
    interpolant (C1).  The geometry is accepted for a uniform call signature (the shape
    depends on x only).

    Parameters
    ----------
    x_m : array_like
        Stations x = s along the reed [m].
    geometry : Flapper3DGeometry
        Geometry (not used by the interpolation itself).
    shape_s_m, shape_w_m : array_like
        Bending shape samples: strictly increasing s [m] and deflection w >= 0 [m].

    Returns
    -------
    np.ndarray
        w(x) [m], the shape of ``x_m``.
    """
    del geometry
    s, w = check_shape(shape_s_m, shape_w_m)
    d = _pchip_slopes(s, w)
    x = np.asarray(x_m, dtype=float)
    xf = x.ravel()
    i = np.clip(np.searchsorted(s, xf, side="right") - 1, 0, s.size - 2)
    h = s[i + 1] - s[i]
    t = (xf - s[i]) / h
    h00 = (1.0 + 2.0 * t) * (1.0 - t) ** 2
    h10 = t * (1.0 - t) ** 2
    h01 = t * t * (3.0 - 2.0 * t)
    h11 = t * t * (t - 1.0)
    out = h00 * w[i] + h10 * h * d[i] + h01 * w[i + 1] + h11 * h * d[i + 1]
    out = np.where(xf < s[0], w[0] + d[0] * (xf - s[0]), out)
    out = np.where(xf > s[-1], w[-1] + d[-1] * (xf - s[-1]), out)
    return out.reshape(x.shape)
