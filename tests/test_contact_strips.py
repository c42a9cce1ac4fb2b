"""The contact points' strips (rom.structure.strips): exact strip totals and a
discretisation error that falls as points are added.

Each contact point stands for a strip of the reed; its widths are the strip's means.
The totals over all strips are then integrals of the planform, known in closed form:
the reed's area from the clamp to the tip, and the seat land's annulus (the seat's
circle lies wholly under the reed's head, so the land part of the width is the seat's
chord less the bore's: its integral is the annulus, pi/4 (d_s^2 - d_b^2)).
"""

from __future__ import annotations

import numpy as np
import pytest

import rom
from rom import load_scene
from rom.structure.bodies import build_structure
from rom.structure.geometry import ReedPlanform
from rom.structure.strips import strip_means

# The strip quadrature is spectral on every smooth piece (module docstring of
# rom.structure.strips); what is left is rounding over a few hundred terms, measured
# 7e-13 at most: 1e-11 allowed.
RTOL_TOTAL = 1e-11


def reed_area_m2(pf: ReedPlanform, clamp_end_s_m: float) -> float:
    """The planform's area from ``clamp_end_s_m`` to the tip, in closed form: the neck up
    to where the head's circle is as wide as the neck, then the circle's part."""
    rh, half_neck = 0.5 * pf.head_diameter_m, 0.5 * pf.neck_width_m
    dj = np.sqrt(rh**2 - half_neck**2)
    join = pf.bore_axis_s_m - dj
    circle = 0.5 * np.pi * rh**2 + dj * half_neck + rh**2 * np.arcsin(dj / rh)
    return float(pf.neck_width_m * (join - clamp_end_s_m) + circle)


@pytest.mark.parametrize("n_points", [12, 37, 96])
def test_strip_totals_are_the_reed_and_land_areas(n_points: int) -> None:
    sc = load_scene().with_changes({"fidelity.contact_points": n_points})
    st = build_structure(sc)
    ds = st.contact_ds_m
    assert np.sum(st.contact_width_m * ds) == pytest.approx(
        reed_area_m2(st.planform, st.clamp_end_s_m), rel=RTOL_TOTAL)
    land = 0.25 * np.pi * (sc.valve.seat_outer_diameter_m**2 - sc.valve.bore_diameter_m**2)
    assert np.sum(st.seat_film_width_m * ds) == pytest.approx(land, rel=RTOL_TOTAL)
    # Outside the seat's circle the plate is recessed: no seat (fraction exactly 0);
    # the strips that reach into the circle have some land, none more than their width.
    ax, rs = st.planform.bore_axis_s_m, 0.5 * sc.valve.seat_outer_diameter_m
    reach = np.abs(st.contact_s_m - ax) < rs + 0.5 * ds
    assert np.all(st.plate_fraction[~reach] == 0.0)
    assert np.all(st.plate_fraction[reach] > 0.0)
    assert np.all(st.plate_fraction <= 1.0 + 1e-13)


def test_strip_totals_do_not_depend_on_the_points() -> None:
    """Every strip quantity's total is an integral along the reed: the same for any
    number of points (midpoint samples of the jumps at the bore's edges were not: the
    film's ``W^3`` total moved by several per cent between 24 and 48 points)."""
    totals = []
    for n in (12, 24, 48, 97):
        st = build_structure(load_scene().with_changes({"fidelity.contact_points": n}))
        ds = st.contact_ds_m
        totals.append([np.sum(q * ds) for q in (
            st.plate_fraction, st.seat_film_width_m, st.seat_film_width3_m3,
            st.retainer_film_width_m, st.retainer_film_width3_m3)])
    t = np.array(totals)
    np.testing.assert_allclose(t, np.broadcast_to(t[-1], t.shape), rtol=RTOL_TOTAL)


def test_strip_means_refuses_bad_strips() -> None:
    pf = ReedPlanform(0.02, 5e-3, 9e-3)
    with pytest.raises(ValueError, match="lengths > 0"):
        strip_means(np.array([1e-3, 2e-3]), np.array([1e-3, 0.0]), pf, 3.8e-3, 5e-3, 8e-3)
    with pytest.raises(ValueError, match="must match"):
        strip_means(np.array([1e-3, 2e-3]), np.array([1e-3]), pf, 3.8e-3, 5e-3, 8e-3)
    with pytest.raises(ValueError, match="seat_outer_diameter_m = 0.0038 must exceed"):
        strip_means(np.array([1e-3, 2e-3]), np.array([1e-3, 1e-3]), pf, 3.8e-3, 3.8e-3, 8e-3)


@pytest.mark.slow
def test_lift_converges_as_contact_points_are_added() -> None:
    """The 10 bar opening (12 ms: the reed peels off the seat land through its squeeze
    film) with 24, 48, 96 and 192 contact points against 384. Strips of
    piecewise-constant gap approximate the contact and film forces to at least first
    order in the strip length, so each doubling must lower the lift error and three
    doublings must lower it by at least 2^3. With the film on the seat land only the
    errors are small (1e-5 of the maximum lift at 24 points), so the integrator runs at
    rtol 1e-8, atol 1e-12 m, where its own global estimate (4e-8 of the lift) lies ten
    times below the smallest difference (measured: 1.03e-5, 2.66e-6, 6.2e-7, 4.4e-7 of the
    maximum lift, 23 times; at the default tolerances the last two, 7.9e-7 and 1.5e-6,
    are in the integrator's noise of 1e-5). Sampled at the strips' centres it did not
    converge (48 points 4.7 times the error of 24 over the whole 10 bar run, whole-plate
    seat)."""
    base = load_scene("discharge-10bar").with_changes(
        {"run.duration_s": 0.012, "run.rtol": 1e-8, "run.atol_lift_m": 1e-12})

    def lift(n: int) -> np.ndarray:
        return rom.simulate(base.with_changes({"fidelity.contact_points": n})).lift_m

    ref = lift(384)
    err = np.array([np.sqrt(np.mean((lift(n) - ref) ** 2)) for n in (24, 48, 96, 192)])
    err /= ref.max()
    assert np.all(np.diff(err) < 0.0), err
    assert err[0] / err[-1] >= 8.0, err
