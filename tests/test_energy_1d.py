"""Physics tests of the 1D model's energy balance (rom.baseline.energy1d).

The works and dissipations are quadrature states of the model's Radau solve, the
stored energies come from the state at the samples: the balance is not closed by
construction. Two systems with an exact answer test the terms one by one: the linear
damped oscillator (constant m, linear spring, linear damping: the free-oscillation
scene without retainer or seat), and a reed with the lift-dependent mass m(x) of the
reference valve and no force at all (v stays constant, so the kinetic energy changes by
the m'(x) v^3 / 2 term alone, ``m(x) v0^2 / 2``). The shipped scenes then must close to
the issue's 1e-3 with every term in place.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rom import load_scene, simulate, summary
from rom.baseline import model1d
from rom.baseline.energy1d import TOLERANCE_SCALE, FilmSpringSlopes, spring_potential_j
from rom.baseline.model1d import lumped_film, one_dof_parameters
from rom.results.energy import ENERGY_TOLERANCE_REL
from rom.results.result_file import read_result, write_result
from rom.scene import SCENES_DIR

# ---------------------------------------------------------------------------
# the linear damped oscillator: dissipated = int b v^2 of the exact solution
# ---------------------------------------------------------------------------


def test_linear_oscillator_dissipates_int_b_v2_of_the_exact_solution() -> None:
    """free-oscillation in the 1D model: no retainer, no seat, no gas, so m, k = F_s / x
    and b (structural only: no film without a seat) are constant, and the reed released
    from x0 at rest is ``x = x0 e^(-zeta w t) (cos wd t + zeta w / wd sin wd t)``.

    Exact: ``D(t) = int_0^t b v^2 = E0 - E(t)`` with ``E = m v^2 / 2 + k x^2 / 2`` of
    that solution. Tolerance derived from the integrator's tolerances: every accepted
    Radau step keeps its local error within 3 ``(atol_i + rtol |y_i|)`` per state (the
    RMS over the 9 physical states is held below 1), for a damped linear system these
    add up at most linearly, so the state's energy-norm error is at most
    ``N * 3 * sqrt(k dx^2 / 2 + m dv^2 / 2) = e`` and the energy's
    ``2 sqrt(E0) e + e^2``; D inherits it, plus the quadrature's own error, of the same
    order per step (the stages of the same Radau step)."""
    rtol, atol = 1e-7, 1e-15
    scene = load_scene("free-oscillation", {"fidelity.model": "1d", "run.duration_s": 0.008,
                                            "run.rtol": rtol, "run.atol_lift_m": atol})
    prm = one_dof_parameters(scene)
    m = float(prm.mass_kg[0])
    k = float(prm.spring_force_n[-1] / prm.lift_m[-1])
    b = float(prm.structural_damping_n_s_m[0])
    # the system is linear: the model's own parameters say so (to round-off)
    np.testing.assert_allclose(prm.mass_kg, m, rtol=1e-12)
    np.testing.assert_allclose(prm.spring_force_n[1:] / prm.lift_m[1:], k, rtol=1e-12)
    np.testing.assert_allclose(prm.damping_n_s_m, b, rtol=1e-12)
    res = simulate(scene)
    eb = res.energy
    assert eb is not None
    x0 = scene.initial.bore_lift_m
    w = math.sqrt(k / m)
    zeta = b / (2.0 * m * w)
    wd = w * math.sqrt(1.0 - zeta**2)
    t = res.t_s
    env = x0 * np.exp(-zeta * w * t)
    x = env * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t))
    v = -env * (w * w / wd) * np.sin(wd * t)
    e_exact = 0.5 * m * v**2 + 0.5 * k * x**2
    d_exact = e_exact[0] - e_exact
    n = res.stats["n_steps"]
    scale = TOLERANCE_SCALE
    dx = 3 * scale * (atol + rtol * x0)
    dv = 3 * scale * (1e-6 + rtol * w * x0)  # the model's velocity atol is 1e-6 m/s
    err = n * math.sqrt(0.5 * k * dx**2 + 0.5 * m * dv**2)
    tol = 2.0 * math.sqrt(e_exact[0]) * err + err**2
    assert d_exact[-1] > 0.5 * e_exact[0]  # a test of the damping: most of E0 is gone
    np.testing.assert_allclose(eb.dissipated_damping_j, d_exact, rtol=0, atol=2 * tol)
    np.testing.assert_allclose(eb.stored_j, e_exact, rtol=0, atol=tol)
    # nothing else acts
    for term in (eb.work_gas_j, eb.work_film_stiffness_j, eb.stored_contact_j,
                 eb.stored_film_j, eb.dissipated_film_j, eb.dissipated_contact_j):
        assert np.all(term == 0.0)
    assert eb.work_mass_variation_j is not None
    assert np.max(np.abs(eb.work_mass_variation_j)) <= 1e-12 * e_exact[0]
    assert eb.residual_rel() <= 3 * tol / e_exact[0]


# ---------------------------------------------------------------------------
# m(x) varying: the m' term is the only change of the kinetic energy
# ---------------------------------------------------------------------------


@pytest.mark.slow
def test_varying_mass_term_closes_the_balance_of_a_force_free_reed(monkeypatch) -> None:
    """The reference valve's m(x) (65 times its seat value where the reed aligns with
    the retainer) with every force removed: m(x) x'' = 0 keeps v = v0, so the non-Lagrangian
    equation changes E_kin = m(x) v0^2 / 2 by ``W_mass = int m' v^3 / 2 dt = v0^2 (m(x)
    - m(x0)) / 2`` exactly, and nothing else acts.

    Tolerance derived: the motion is exact (x'' = 0 is integrated exactly); W_mass's
    power is piecewise constant in x (m is piecewise linear), so the Radau quadrature
    is exact on every step but those holding a kink, where it errs by at most ``h``
    times the power's jump there (h <= the solver's max_step); summed over the kinks
    crossed."""
    # the constant-curvature retainer (exponent 2) concentrates m(x)'s growth in the last
    # 1.5 % of the lift, where this test's tolerance resolves the term best; the term's
    # balance does not depend on the profile
    base = load_scene("discharge-60bar", {"retainer.profile_exponent": 2.0})
    prm = one_dof_parameters(base)
    c_s, c_r, a_s, a_r, gap = prm.film_strips
    # A spring of 1e-20 N/m (not 0: the films' atol is scaled by it) changes v by
    # k x t / (m v) ~ 1e-17 of itself: far below the tolerance below.
    free = dataclasses.replace(
        prm, spring_force_n=1e-20 * prm.lift_m, damping_n_s_m=0.0 * prm.lift_m,
        structural_damping_n_s_m=0.0 * prm.lift_m, seat_stiffness=0.0, x_max_m=math.inf,
        film_strips=(0.0 * c_s, 0.0 * c_r, a_s, a_r, gap))
    monkeypatch.setattr(model1d, "one_dof_parameters", lambda scene: free)
    # through the last 1.5 % of the lift below the retainer, where m grows from 3 to 65
    # times its seat value; slowly, so that the kinks' bound (v0^3 h) is small against
    # the term (v0^2)
    x0, v0, t_end, h_step = 0.985 * prm.x_max_m, 3e-3, 3.3e-3, 1e-7
    scene = base.with_changes({"fidelity.model": "1d", "source.kind": "free",
                               "initial.bore_lift_m": x0, "initial.bore_velocity_m_s": v0,
                               "run.duration_s": t_end, "run.max_step_s": h_step,
                               "run.output_interval_s": 1e-5})
    res = simulate(scene)
    eb = res.energy
    assert eb is not None and eb.work_mass_variation_j is not None
    x = x0 + v0 * res.t_s
    m_x = np.interp(x, prm.lift_m, prm.mass_kg)
    w_exact = 0.5 * v0**2 * (m_x - m_x[0])
    slopes = np.diff(prm.mass_kg) / np.diff(prm.lift_m)
    crossed = (prm.lift_m[1:-1] > x0) & (prm.lift_m[1:-1] < x[-1])
    jumps = 0.5 * v0**3 * np.abs(np.diff(slopes))[crossed]
    tol = float(np.sum(jumps)) * 10 * h_step  # the model's max_step is 10 run.max_step_s
    assert w_exact[-1] > 100 * tol  # the term is large against what the test resolves
    np.testing.assert_allclose(res.lift_m, x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(eb.work_mass_variation_j, w_exact, rtol=0, atol=tol)
    np.testing.assert_allclose(eb.stored_j - eb.stored_j[0], w_exact, rtol=0, atol=tol)
    assert np.max(np.abs(eb.residual_j)) <= 2 * tol
    # without the term the balance would be off by all of it
    assert np.max(np.abs(eb.residual_j - eb.work_mass_variation_j)) > 100 * tol


# ---------------------------------------------------------------------------
# a seat impact: the contact dissipates what the rebound lost
# ---------------------------------------------------------------------------


def test_seat_impact_dissipates_the_kinetic_energy_the_rebound_lost() -> None:
    """The reed, started on the seat plane moving in at v (no gas, damping or film),
    rebounds at v_out (the contact's end event, from the state: independent of the
    quadratures). Below the seat plane its spring stores k_lin x^2 / 2 and gives it
    back by the exit (x = 0 at both ends), and m is m(0) throughout, so the contact
    dissipated ``m0 (v^2 - v_out^2) / 2``; after the exit nothing more is dissipated.
    Tolerance: each accepted step keeps the velocity's local error within 3 ``(1e-6 +
    rtol |v|)`` (RMS over the physical states below 1); over n steps the exit speed is
    off by at most n times that, its kinetic energy by ``m0 v dv``; the quadrature's own
    error (atol 1e10: uncontrolled) is of the same order per step."""
    v = 0.5
    base = load_scene("discharge-60bar", {"source.kind": "free", "reed.damping_ratio": 0.0,
                                          "contact.squeeze_film": False,
                                          "contact.restitution": 0.7, "fidelity.model": "1d",
                                          "run.rtol": 1e-10, "run.atol_lift_m": 1e-15})
    prm = one_dof_parameters(base)
    m0 = float(prm.mass_kg[0])
    d_scale = (m0 * v * v / prm.seat_stiffness) ** 0.4
    t_run = 10.0 * d_scale / v  # the contact lasts ~3.2 D / v
    res = simulate(base.with_changes({"initial.bore_velocity_m_s": -v, "run.duration_s": t_run,
                                      "run.output_interval_s": t_run / 20}))
    (contact,) = res.stats["contacts"]
    v_out = contact["v_out_m_s"]
    eb = res.energy
    assert eb is not None
    lost = 0.5 * m0 * (v * v - v_out * v_out)
    assert lost > 0.3 * 0.5 * m0 * v * v  # e = 0.7: half the energy goes
    dv = res.stats["n_steps"] * 3 * TOLERANCE_SCALE * (1e-6 + 1e-10 * v)
    after = res.t_s > contact["t_out_s"]
    assert after.sum() >= 5
    np.testing.assert_allclose(eb.dissipated_contact_j[after], lost, rtol=0,
                               atol=2 * m0 * v * dv)
    assert eb.residual_rel() <= 2 * m0 * v * dv / float(np.max(eb.stored_j))


# ---------------------------------------------------------------------------
# the pieces: spring potential and the films' spring slope
# ---------------------------------------------------------------------------


def test_spring_potential_is_the_integral_of_the_spring_force() -> None:
    """Exact for the piecewise-linear F_s: against a fine trapezoidal sum of the model's
    F_s as simulate_1d evaluates it (k_lin x below the seat plane, held beyond the grid),
    whose error on a piecewise-linear integrand is zero between kinks and at most
    ``dx^2 max|F_s'|`` per kink cell."""
    prm = one_dof_parameters(load_scene("discharge-60bar"))
    k_lin = float(prm.spring_force_n[1] / prm.lift_m[1])
    xs = np.concatenate([np.linspace(-0.1e-3, 0.0, 40001),
                         np.linspace(0.0, 1.2 * prm.lift_m[-1], 400001)[1:]])
    f = np.interp(np.clip(xs, 0.0, prm.lift_m[-1]), prm.lift_m, prm.spring_force_n)
    f = f + k_lin * np.minimum(xs, 0.0)
    i0 = 40000  # x = 0
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(xs))])
    ref = cum - cum[i0]
    dx = float(np.max(np.diff(xs)))
    slope = np.abs(np.diff(prm.spring_force_n) / np.diff(prm.lift_m))
    tol = prm.lift_m.size * dx**2 * float(slope.max())
    np.testing.assert_allclose(spring_potential_j(prm, k_lin, xs), ref, rtol=0, atol=tol)


def test_film_spring_slope_is_the_derivative_of_lumped_film() -> None:
    """dk/dx of the lumped film springs against central differences of lumped_film
    (away from the lift grid's nodes and the gap floor's switches: there k has kinks).
    Central differences of a smooth function err by ``h^2 |k'''| / 6``: at h = 1e-10 m
    on lifts of 1e-4 m, 1e-12 of k' and below the round-off ``eps k / h`` (1e-6 of k' at
    most here), which sets the tolerance."""
    scene = load_scene("discharge-60bar")
    prm = one_dof_parameters(scene)
    h_f, p_a = scene.contact.penetration_tolerance_m, scene.gas.ambient_pressure_pa
    slopes = FilmSpringSlopes.build(prm, h_f, p_a)
    mids = 0.5 * (prm.lift_m[1:] + prm.lift_m[:-1])
    h = 1e-10
    checked = 0
    for x in mids[1:]:
        up, down = lumped_film(prm, x + h, h_f, p_a), lumped_film(prm, x - h, h_f, p_a)
        fd = ((up[1] - down[1]) / (2 * h), (up[3] - down[3]) / (2 * h))
        k_here = lumped_film(prm, x, h_f, p_a)
        for got, want, k in zip(slopes(float(x)), fd, (k_here[1], k_here[3]), strict=True):
            assert got == pytest.approx(want, rel=1e-5, abs=1e-15 * k / h)
        checked += 1
    assert checked > 20


# ---------------------------------------------------------------------------
# shipped scenes, summary and file
# ---------------------------------------------------------------------------

SCENES = sorted(p.stem for p in SCENES_DIR.glob("*.toml") if not p.stem.startswith("_"))


@pytest.mark.slow
@pytest.mark.parametrize("name", SCENES)
def test_shipped_scene_1d_balance_closes_at_the_default_tolerance(name: str) -> None:
    """Issue 15's requirement (not a measured value) for the 1D model: every shipped
    scene run with fidelity.model = "1d" closes below ENERGY_TOLERANCE_REL at its own
    tolerances, with no energy warning."""
    res = simulate(load_scene(name, {"fidelity.model": "1d"}))
    s = summary(res)
    assert s["energy_residual_rel"] < ENERGY_TOLERANCE_REL, s["energy_residual_rel"]
    assert not s.get("energy_notes")


@pytest.mark.slow
def test_1d_balance_holds_as_the_tolerance_tightens() -> None:
    """The first 9 ms of the 120 bar surge (the reed's first flight onto the retainer,
    where m(x) grows 65-fold over the last 1.5 % of the lift and the films stiffen):
    the balance stays within ENERGY_TOLERANCE_REL at every tolerance and gets no worse
    as rtol and atol_lift_m tighten. (With the m' and film-stiffness quadratures left
    out of the error control it did not converge: 7.4e-4 at rtol 1e-5, 2.2e-3 at 1e-6
    and 1e-7; their powers jump at the lift grid's nodes.)"""
    base = load_scene("discharge-120bar", {"fidelity.model": "1d", "run.duration_s": 0.009})
    residuals = []
    for rtol, atol in ((1e-5, 1e-9), (1e-6, 1e-10), (1e-7, 1e-11)):
        res = simulate(base.with_changes({"run.rtol": rtol, "run.atol_lift_m": atol}))
        assert res.energy is not None and res.energy.work_mass_variation_j is not None
        # the m' term matters here: without it the balance would be far off
        assert (np.max(np.abs(res.energy.work_mass_variation_j))
                > 10 * ENERGY_TOLERANCE_REL * np.max(res.energy.stored_j))
        residuals.append(res.energy.residual_rel())
    assert max(residuals) < ENERGY_TOLERANCE_REL, residuals
    assert residuals[2] <= residuals[0], residuals


def test_1d_summary_keys_and_result_file_round_trip(tmp_path) -> None:
    res = simulate(load_scene("free-oscillation", {"fidelity.model": "1d",
                                                   "run.duration_s": 0.005}))
    s = summary(res)
    assert {"energy_residual_rel", "energy_work_gas_j", "energy_dissipated_damping_j",
            "energy_dissipated_film_j", "energy_dissipated_contact_j",
            "energy_work_film_stiffness_j", "energy_stored_max_j",
            "energy_work_mass_variation_j", "energy_work_mass_variation_abs_max_j"} <= set(s)
    # damping only (no gas, seat, retainer or film): the stored energy lost is dissipated
    assert s["energy_dissipated_damping_j"] > 0.0 and s["energy_work_gas_j"] == 0.0
    back = read_result(write_result(tmp_path / "r.h5", res, s))
    assert back.energy is not None and res.energy is not None
    assert set(back.energy.series()) == set(res.energy.series())
    for name, data in res.energy.series().items():
        np.testing.assert_array_equal(getattr(back.energy, name), data)
