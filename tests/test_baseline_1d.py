"""The 1D model's own consistency: its contacts as in the modal ROM, and its impact law."""

from __future__ import annotations

import numpy as np
import pytest

from rom import load_scene
from rom.baseline.model1d import lumped_film, one_dof_parameters, simulate_1d
from rom.transient.contact import restitution_chi


def test_no_seat_means_no_seat_squeeze_film() -> None:
    # free-oscillation: no retainer and contact.seat = false, so no contact strip
    # has a film; the squeeze-film switch must change nothing (it added the seat's
    # film regardless before).
    scene = load_scene("free-oscillation")
    assert not scene.contact.seat and not scene.retainer.present
    with_film = one_dof_parameters(scene.with_changes({"contact.squeeze_film": True}))
    without = one_dof_parameters(scene.with_changes({"contact.squeeze_film": False}))
    np.testing.assert_array_equal(with_film.damping_n_s_m, without.damping_n_s_m)
    # with the seat the film is there, largest near the seat
    seated = scene.with_changes({"contact.seat": True, "contact.squeeze_film": True})
    b = one_dof_parameters(seated).damping_n_s_m
    assert b[0] > without.damping_n_s_m[0]


# ---------------------------------------------------------------------------
# the impact law in the 1D model: one seat impact
# ---------------------------------------------------------------------------

SPEEDS = [0.05, 0.1, 0.3, 0.5, 1.0, 1.5, 2.0]


@pytest.mark.slow
@pytest.mark.parametrize("e_t", [0.3, 0.7, 0.95])
def test_1d_seat_impact_has_the_restitution_at_every_speed(e_t: float) -> None:
    """The 1D reed, started on the seat plane moving in at v (no flow, no damping, no
    film), rebounds with e at every speed: the onset event gives the law its v_in.

    The law alone rebounds with e exactly (rom.transient.contact). Two things move it:
    (1) below the seat the 1D reed keeps its linear spring k_lin x. Nondimensionalised
    (D = (m v^2/k)^0.4, kappa = k_lin / (k D^0.5)) it adds -kappa delta to u', and
    Q = G(u) + delta^2.5/2.5 changes over the impact by
    dQ = kappa int delta [1/(1 + chi u_r) - 1/(1 + chi u_c)] d delta, between 0 and
    kappa delta_max^2 / 2 [1/(1 - chi e) - 1/(1 + chi)] (u falls monotonically from 1
    to -e, delta_max <= 1.25^0.4); at the exit G'(-e) = -e/(1 - chi e), so e grows by
    dQ (1 - chi e)/e. (2) Radau's error: each accepted step keeps its local error below
    atol_v + rtol |v| (the model's velocity atol is 1e-6 m/s), n_steps of them at most.
    """
    chi = restitution_chi(e_t)
    base = load_scene("discharge-60bar", {"source.kind": "free", "reed.damping_ratio": 0.0,
                                          "contact.squeeze_film": False,
                                          "contact.restitution": e_t,
                                          "run.rtol": 1e-10, "run.atol_lift_m": 1e-15})
    prm = one_dof_parameters(base)
    m0 = float(np.interp(0.0, prm.lift_m, prm.mass_kg))
    k = prm.seat_stiffness
    k_lin = (prm.spring_force_n[1] - prm.spring_force_n[0]) / (prm.lift_m[1] - prm.lift_m[0])
    for v in SPEEDS:
        d_scale = (m0 * v * v / k) ** 0.4
        t_run = 10.0 * d_scale / v  # the contact lasts ~3.2 D / v
        res = simulate_1d(base.with_changes({"initial.bore_velocity_m_s": -v,
                                             "run.duration_s": t_run,
                                             "run.output_interval_s": t_run / 20}))
        (contact,) = res.stats["contacts"]
        assert contact["surface"] == "seat" and contact["v_in_m_s"] == pytest.approx(v)
        e = contact["v_out_m_s"] / contact["v_in_m_s"]
        kappa = k_lin / (k * np.sqrt(d_scale))
        spring = (kappa * 1.25 ** 0.8 / 2 * (1 / (1 - chi * e_t) - 1 / (1 + chi))
                  * (1 - chi * e_t) / e_t)
        radau = res.stats["n_steps"] * (1e-6 + 1e-10 * v) / v
        assert -radau <= e - e_t <= spring + radau, (v, e - e_t, spring, radau)


@pytest.mark.slow
def test_1d_run_whose_last_event_segment_has_no_sample() -> None:
    """The 10 bar surge with a rigid retainer ends in a contact-event segment holding no
    output sample (scipy then returns empty lists): the run joins it and completes."""
    from rom import simulate

    res = simulate(load_scene("discharge-10bar", {"fidelity.model": "1d",
                                                  "fidelity.retainer": "rigid"}))
    assert res.t_s.size == res.lift_m.size == res.mass_kg.size
    assert res.t_s[-1] == pytest.approx(res.scene.run.duration_s)


def test_1d_film_is_the_damping_of_b_at_slow_motion() -> None:
    """The 1D model's films (one Maxwell element each for seat and retainer, lumped on
    the static shape) have b(x)'s film part as their slow-motion damping: at every lift
    of the grid, structural damping + seat + retainer film damping = b(x)."""
    scene = load_scene()
    prm = one_dof_parameters(scene)
    h_f = scene.contact.penetration_tolerance_m
    p1 = scene.gas.ambient_pressure_pa
    for x, b, b_struct in zip(prm.lift_m, prm.damping_n_s_m, prm.structural_damping_n_s_m,
                              strict=True):
        c_s, k_s, c_r, k_r = lumped_film(prm, float(x), h_f, p1)
        assert b_struct + c_s + c_r == pytest.approx(b, rel=1e-9)
        assert k_s > 0.0 and k_r > 0.0


def test_1d_damping_has_the_published_shape() -> None:
    """valve_facts.md: b(x) has local maxima near the seat (x/x_max ~ 0) and the retainer
    (~ 1), the seat one smaller. With the films growing to the contact tolerance both
    ends rise above the middle: falling away from the seat, rising towards the retainer
    (a qualitative check of the published shape; no factor is published). Measured with
    the seat film on the land: 0.091 N s/m at the seat, 0.027 at 0.1 x_max, 0.030 at
    0.3-0.5, 34-102 at 0.99-1 (with the whole plate's film the seat end was 10 times
    the middle and more)."""
    prm = one_dof_parameters(load_scene())
    r = prm.lift_m / prm.x_max_m
    b = prm.damping_n_s_m
    middle = b[(r > 0.3) & (r < 0.5)].max()
    seat, ret = b[r < 0.01].max(), b[r > 0.99].max()
    near_seat = b[(r > 0.05) & (r < 0.15)].max()
    assert seat > near_seat > 0.0 and seat > middle
    assert ret > middle
    assert seat < ret


@pytest.mark.parametrize(("duration_s", "interval_s"), [(0.18, 1e-5), (0.16, 1e-5),
                                                        (2e-3, 1e-6), (0.1, 3e-5)])
def test_output_times_keep_the_last_sample_as_the_kernel_does(duration_s, interval_s) -> None:
    """The scipy models' sample grid is the modal kernel's: floor(T / dt + 1e-9) + 1 samples
    (np.arange(0, 0.18 + dt / 2, 1e-5) ends one ulp past 0.18, and a filter t <= T dropped
    the last sample), with the last one at T exactly when T / dt is an integer."""
    from rom.baseline.sampling import output_times

    t = output_times(duration_s, interval_s)
    n = int(np.floor(duration_s / interval_s + 1e-9)) + 1
    assert t.size == n and t[0] == 0.0 and t[-1] <= duration_s
    np.testing.assert_allclose(np.diff(t), interval_s, rtol=1e-9)
    if abs(duration_s / interval_s - round(duration_s / interval_s)) < 1e-9:
        assert t[-1] == duration_s
