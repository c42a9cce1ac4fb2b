"""Impact counting on synthetic contact series with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from rom.results.impacts import contact_events, first_mode_hz, min_clear_time_s

G = 9.81
DT = 1e-6  # fine sampling: each flight's clear time is known to a microsecond
T_CONTACT = 20e-6  # each bounce touches for 20 us (a Hunt-Crossley-like contact duration)
CLEAR = 0.25 / 829.0  # the reference reed's minimum clear time (quarter of its 829 Hz period)


def _bouncing_ball(h0_m: float, e: float, t_end: float) -> tuple[np.ndarray, np.ndarray,
                                                                   list[float]]:
    """Height of a ball dropped from rest at h0 at t = 0, restitution e, each contact
    lasting T_CONTACT at height <= 0. Returns t, height, and the flight times."""
    t = np.arange(0.0, t_end, DT)
    y = np.zeros_like(t)
    t_hit = np.sqrt(2 * h0_m / G)
    drop = t < t_hit
    y[drop] = h0_m - 0.5 * G * t[drop] ** 2
    v = e * G * t_hit  # rebound speed after the first impact
    start = t_hit + T_CONTACT
    flights = []
    while start < t_end and v > 0:
        flight = 2 * v / G
        flights.append(flight)
        seg = (t >= start) & (t < start + flight)
        tau = t[seg] - start
        y[seg] = v * tau - 0.5 * G * tau**2
        start += flight + T_CONTACT
        v *= e
        if flight < DT:
            break
    return t, y, flights


def test_bouncing_ball_counts_each_bounce_with_a_long_enough_flight() -> None:
    # Dropped from 1 mm (hits at 0.14 m/s), e = 0.7: flight k after impact k
    # lasts 2 v e^k / g, from 20 ms down to microseconds. Impacts: the first drop (clear
    # since t = 0 for 14 ms) plus every bounce whose flight exceeds the clear time; the
    # rest, after shorter flights, are chatter.
    t, y, flights = _bouncing_ball(1e-3, 0.7, 0.1)
    touching = y <= 0.0
    ev = contact_events(t, touching, CLEAR)
    # The measured clear time is the flight plus up to one sample either side: make sure
    # no flight sits within that of the limit, so the expected count is exact.
    assert min(abs(np.array(flights) - CLEAR)) > 2 * DT
    n_long = sum(f > CLEAR for f in flights)
    assert ev.impacts == 1 + n_long
    assert n_long == 12  # 2 * 0.14 * 0.7^k / 9.81 > 0.30 ms for k = 1..12
    n_touches = int(np.sum(touching[1:] & ~touching[:-1]))
    assert ev.chatter == n_touches - ev.impacts
    assert ev.impact_times_s[0] == pytest.approx(np.sqrt(2e-3 / G), abs=DT)


def test_chatter_within_the_clear_time_counts_once() -> None:
    t = np.arange(0.0, 0.02, 1e-5)
    touching = np.zeros(t.size, dtype=bool)
    # impact at 2 ms, then flicker: clear 30 us, touch 10 us, clear 50 us, touch 100 us
    for a, b in ((2.0e-3, 2.05e-3), (2.08e-3, 2.09e-3), (2.14e-3, 2.24e-3)):
        touching[(t >= a - 1e-9) & (t < b - 1e-9)] = True
    # a second impact after 5 ms clear
    touching[(t >= 7.24e-3) & (t < 7.3e-3)] = True
    ev = contact_events(t, touching, CLEAR)
    assert (ev.impacts, ev.chatter) == (2, 2)
    np.testing.assert_allclose(ev.impact_times_s, [2.0e-3, 7.24e-3], atol=1e-12)


def test_a_series_starting_in_contact_has_no_impact_there() -> None:
    t = np.arange(0.0, 0.01, 1e-5)
    touching = t < 1e-3  # resting on the surface, then lifting off for good
    assert contact_events(t, touching, CLEAR).impacts == 0
    assert contact_events(t, np.zeros(t.size, dtype=bool), CLEAR).impacts == 0
    # one touch to the end after a long clear spell, no contact ending anywhere
    assert contact_events(t, t > 5e-3, CLEAR).impacts == 1
    assert contact_events(t, t > 1e-4, CLEAR).impacts == 0  # clear only 0.1 ms since the start


def test_clear_time_is_a_parameter_and_checked() -> None:
    t = np.arange(0.0, 0.01, 1e-5)
    touching = (np.abs(t - 2e-3) < 1e-5) | (np.abs(t - 2.2e-3) < 1e-5)  # 200 us apart
    assert contact_events(t, touching, min_clear_s=1e-4).impacts == 2
    assert contact_events(t, touching, min_clear_s=3e-4).impacts == 1
    with pytest.raises(ValueError, match="min_clear_s"):
        contact_events(t, touching, min_clear_s=-1.0)
    with pytest.raises(ValueError, match="touching"):
        contact_events(t, touching[:-1], CLEAR)


def _run_like(scene, reed_omega_rad_s=None, model="modal"):
    """A Result that rests on the seat, lifts onto the retainer and closes again."""
    from rom.results.result import Result
    from rom.results.result_file import SERIES

    t = np.arange(0.0, 0.03, 1e-5)
    x_max = scene.retainer.lift_at_bore_m
    lift = np.interp(t, [0, 6e-3, 10e-3, 15e-3, 20e-3, 0.03], [0, 0, 1.1 * x_max, 1.1 * x_max,
                                                               0, 0])
    n = t.size
    s = {name: np.zeros(n) for name in SERIES}
    s.update(t_s=t, lift_m=lift, retainer_deflection_m=np.zeros(n),
             # resting at zero gap the contact force flickers with the integrator's noise
             seat_force_n=np.where((np.abs(t - 5.0e-3) < 2e-5) | (t >= 20e-3), 1.0, 0.0),
             retainer_force_n=np.where(lift > x_max, 5.0, 0.0))
    s["seat_contact_points"] = (s["seat_force_n"] > 0.0).astype(np.int32)
    s["retainer_contact_points"] = (s["retainer_force_n"] > 0.0).astype(np.int32)
    z = np.zeros((n, 0))
    omega = np.zeros(0) if reed_omega_rad_s is None else np.asarray(reed_omega_rad_s)
    return Result(scene=scene, model=model, **s, modal_reed=z, modal_reed_velocity=z,
                  modal_retainer=z, modal_retainer_velocity=z, reed_omega_rad_s=omega,
                  retainer_omega_rad_s=np.zeros(0))


def test_run_counts_seat_and_retainer_separately() -> None:
    from rom.results.impacts import impact_counts
    from rom.scene import load_scene

    scene = load_scene("discharge-60bar")
    counts = impact_counts(_run_like(scene))
    # resting on the seat (lift 0) is contact, so the force flicker at 5 ms is neither
    # impact nor chatter; the reed hits the retainer once and the seat once on closing
    assert counts == {"impacts": 2, "seat_impacts": 1, "retainer_impacts": 1,
                      "contact_chatter_events": 0}
    no_seat = scene.with_changes({"contact.seat": False})
    assert impact_counts(_run_like(no_seat))["seat_impacts"] == 0


def test_min_clear_time_is_a_quarter_of_the_runs_mounted_first_period() -> None:
    from rom.scene import load_scene

    scene = load_scene("discharge-60bar")
    free_hz, mounted_hz = first_mode_hz(scene)
    assert mounted_hz is not None and mounted_hz > free_hz  # the land shortens the reed
    # the reference reed's mounted mode (predicted 729 Hz with its compliant clamp; 829 Hz,
    # the FEA's calibration target, with a rigid one); the 1D model's result takes it
    from rom.structure.bodies import modes_summary

    assert mounted_hz == modes_summary(scene, 1).reed_mounted_hz[0]
    rigid = scene.with_changes({"reed.clamp_effective_length_m": 0.0})
    assert first_mode_hz(rigid)[1] == pytest.approx(829.0, rel=0.01)
    assert min_clear_time_s(_run_like(scene, model="1d")) == 0.25 / mounted_hz
    # a modal run takes its own first mode, as it ran mounted
    assert min_clear_time_s(_run_like(scene, [2 * np.pi * 1000.0])) == pytest.approx(
        0.25e-3, rel=1e-15)
    # without a retainer the reed is not mounted on a land: its free mode
    free = scene.with_changes({"retainer.present": False})
    free_only_hz, none = first_mode_hz(free)
    assert none is None
    assert min_clear_time_s(_run_like(free, model="1d")) == 0.25 / free_only_hz


def test_min_clear_time_follows_the_reed() -> None:
    # Scaling the whole beam's thickness by s scales stiffness by s^3 and mass by s,
    # so every frequency by s (exactly, in the FE model: K and M scale as matrices)
    # and the clear time by 1/s; a reed 2x stiffer no longer uses 829 Hz.
    from rom.scene import load_scene

    scene = load_scene("discharge-60bar")
    t1 = min_clear_time_s(_run_like(scene, model="1d"))
    thick = scene.with_changes({"reed.thickness_m": 2 * scene.reed.thickness_m})
    t2 = min_clear_time_s(_run_like(thick, model="1d"))
    assert t2 == pytest.approx(t1 / 2, rel=1e-6)
