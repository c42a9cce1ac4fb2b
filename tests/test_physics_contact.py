"""Physics tests of the kernel's impact law against independent results.

The law is exercised through the compiled kernel itself (``kernel.rhs`` and
``expint.integrate``) on the one-mode, one-contact-point system of
``kernel_harness`` (a unit modal mass whose coordinate is the gap, no flow). The
squeeze film's tests are in ``test_physics_squeeze_film.py``.

Impact law (independent source: the nondimensional impact ODE integrated by scipy)
    m d'' = -k d^1.5 (1 + chi d'/v_in), d'(0) = v_in: nondimensionalised
    (rom.transient.contact) the restitution depends on chi alone, and
    ``rom.transient.contact.restitution_chi`` inverts its exact closed form. The ODE
    integrated independently (DOP853, tight tolerances) must return e; the kernel's
    own single impacts must return e at every impact speed, within their
    integration error.
"""

from __future__ import annotations

import numpy as np
import pytest
from kernel_harness import kernel_force, one_dof, pressed, state, tolerances
from scipy.integrate import solve_ivp

from rom import load_scene
from rom.transient import expint
from rom.transient import kernel_contact as kc
from rom.transient import layout as ly
from rom.transient.assembly import assemble
from rom.transient.contact import (
    approach_speed_floor_coefficient,
    resting_damping_ratio,
    restitution_chi,
)


@pytest.fixture(scope="module")
def free_asm():
    """Assembled free-oscillation scene: its gas and table arrays feed the 1-DOF kernel."""
    return assemble(load_scene("free-oscillation"))


# ---------------------------------------------------------------------------
# the impact law: restitution of one impact
# ---------------------------------------------------------------------------

K_HC = 1e6            # N/m^1.5 on a 1 kg modal mass: e is independent of k and m
SPEEDS = [0.05, 0.1, 0.3, 0.5, 1.0, 1.5, 2.0]
RESTITUTIONS = [0.3, 0.7, 0.95]
RTOL = 1e-11


def ode_restitution(chi: float) -> float:
    """Restitution of the nondimensional impact u' = -delta^1.5 (1 + chi u), delta' = u,
    delta(0) = 0, u(0) = 1, integrated by scipy's DOP853 to the exit (delta = 0)."""
    def f(t, z):
        d = max(z[0], 0.0)
        return [z[1], -d * np.sqrt(d) * (1.0 + chi * z[1])]

    def leaves(t, z):
        return z[0]

    leaves.terminal, leaves.direction = True, -1
    sol = solve_ivp(f, (0.0, 1e4), [0.0, 1.0], method="DOP853", rtol=1e-13, atol=1e-16,
                    events=leaves, first_step=1e-6)
    assert sol.status == 1, "the nondimensional mass did not leave the contact"
    return float(-sol.y_events[0][0][1])


@pytest.mark.parametrize("e", [0.01, 0.05, 0.3, 0.5, 0.7, 0.9, 0.95, 0.999, 1.0])
def test_chi_gives_the_restitution_by_independent_integration(e: float) -> None:
    """restitution_chi solves the exact closed form; the impact ODE, integrated
    independently, must rebound with e. DOP853 at rtol 1e-13 over its ~100-1000
    steps: global error below 1e-10; 1e-9 allows the event location (to rtol)."""
    assert ode_restitution(restitution_chi(e)) == pytest.approx(e, abs=1e-9)


def test_flores_approximation_is_not_exact() -> None:
    """The closed form Flores et al. give, chi = 8 (1 - e) / (5 e), is an approximation:
    at e = 0.7 it rebounds at 0.68 (exact chi 0.635 against 0.686)."""
    e = 0.7
    assert abs(ode_restitution(8 * (1 - e) / (5 * e)) - e) > 0.01
    assert restitution_chi(e) == pytest.approx(0.6348, abs=1e-4)


def kernel_restitution(asm, e_target: float, v_in: float, *, floor: bool = True
                       ) -> tuple[float, int]:
    """Exit over entry speed of one seat impact integrated by the kernel's DP5.

    The mass starts at the seat plane moving in at v_in (the contact memory takes
    that speed), with no other force: after the impact its speed is constant."""
    par, st, fl = one_dof(asm, k_seat=K_HC, chi=restitution_chi(e_target), floor=floor)
    # Hertz contact time ~3.2 (m^2 / (k^2 v))^(1/5), longer with damping: run 3x that.
    t_c = 3.3 * (1.0 / (K_HC**2 * v_in)) ** 0.2
    y0 = state(0.0, -v_in)
    atol = tolerances(1e-13, 1e-12)
    _, y, _, stats = expint.integrate(y0, 0.0, 3 * t_c, 3 * t_c / 100, RTOL, atol, t_c / 50,
                                  0.0, par, st, fl, asm.gs, asm.src)
    assert y[-1, 0] > 0.0 and y[-1, 1] > 0.0, f"the mass did not leave the seat ({v_in} m/s)"
    return float(y[-1, 1] / v_in), int(stats[ly.S_NACC])


@pytest.mark.parametrize("e_t", RESTITUTIONS)
@pytest.mark.parametrize("v_in", SPEEDS)
def test_kernel_impact_has_the_restitution_at_every_speed(free_asm, e_t: float,
                                                          v_in: float) -> None:
    """The kernel's impact law rebounds with e at every impact speed."""
    e, n_steps = kernel_restitution(free_asm, e_t, v_in)
    # Global error of the speed <= steps * local error ~ n_steps * RTOL (~2e-9 for
    # ~180 steps). 100x that covers the onset of contact, where d^1.5 has an unbounded
    # second derivative and DP5 drops order for one step.
    assert e == pytest.approx(e_t, abs=100 * n_steps * RTOL)


def test_scene_restitution_holds_at_every_impact_speed(free_asm) -> None:
    """The scene's e = 0.7 at 0.05-2 m/s (the old law, lam = 1.5 (1 - e)/v_ref, gave
    0.985 ... 0.620 over this range)."""
    e_t = load_scene().contact.restitution
    assert e_t == 0.7
    for v in SPEEDS:
        e, n_steps = kernel_restitution(free_asm, e_t, v)
        assert e == pytest.approx(e_t, abs=100 * n_steps * RTOL), v


@pytest.mark.parametrize("e_t", [0.05, *RESTITUTIONS, 1.0])
def test_free_impact_never_reaches_the_floor(e_t: float) -> None:
    """The bound of rom.transient.contact: at the undamped depth 1.25^0.4 D of a free
    impact the floor is at most 0.456 v_in, for any mass, stiffness and speed."""
    chi = restitution_chi(e_t)
    for m, k, v in ((1.0, K_HC, 0.05), (2e-5, 1.5e9, 2.0), (1e-3, 3e10, 0.3)):
        depth = 1.25 ** 0.4 * (m * v * v / k) ** 0.4
        v_floor = float(approach_speed_floor_coefficient(chi, k, m)) * depth ** 1.25
        assert v_floor <= 0.4565 * v * min(1.0, 2.0 * chi) + 1e-15


def test_resting_contact_is_damped_at_zeta_max(free_asm) -> None:
    """A contact point with no approach speed (v_in = 0, pressed after a slow approach):
    its damping is zeta_max times the critical 2 sqrt(1.5 k d^0.5 m) at every
    penetration (m = 1 kg), so the step it needs is the elastic contact's."""
    e_t = 0.7
    chi = restitution_chi(e_t)
    for d in (1e-7, 1e-5, 1e-3):
        f = [kernel_force(free_asm, -d, -rate, v_in=0.0, k_seat=K_HC, chi=chi)
             for rate in (1e-6, -1e-6)]
        c = (f[0] - f[1]) / 2e-6  # the law is linear in the rate: exact to round-off
        assert c == pytest.approx(resting_damping_ratio(chi) * 2 * np.sqrt(1.5 * K_HC
                                                                           * np.sqrt(d)),
                                  rel=1e-6)


def test_pressed_contact_does_not_collapse_the_step(free_asm) -> None:
    """A unit mass pressed onto the seat by a constant 10 N, lying at its static
    penetration after a slow approach (v_in = 1 um/s). Linearised there, the contact has
    stiffness w_c^2 = 1.5 k d_s^0.5 and damping c = chi k d_s^1.5 / v_in = chi F / v_in:
    without the floor c = 6.3e6 1/s, an overdamped pair whose fast eigenvalue -c bounded
    an explicit step by 3.3 / c; with the floor the damping is zeta_max times critical and
    the eigenvalues have |s| = w_c (70 rad/s). Both are in the integrator's linear part now
    (rom.transient.contact_basis): neither bounds the step, which the constant load lets
    grow to the largest step (1 ms) after the first ones."""
    e_t = 0.7
    chi = restitution_chi(e_t)
    f0 = 10.0
    v_slow = 1e-6
    t_end = 0.1
    d_s = (f0 / K_HC) ** (2 / 3)               # static penetration, 4.6 mm
    counts = {}
    for floor in (True, False):
        par, st, fl = one_dof(free_asm, k_seat=K_HC, chi=chi, floor=floor)
        par, fl, src = pressed(free_asm, par, fl, -f0)
        y0 = state(-d_s, -v_slow)
        atol = tolerances(1e-9, 1e-9)
        _, y, _, stats = expint.integrate(y0, 0.0, t_end, t_end / 10, 1e-6, atol, 1e-3, 0.0,
                                      par, st, fl, free_asm.gs, src)
        assert not stats[ly.S_FAIL]
        assert y[-1, 0] == pytest.approx(-d_s, rel=1e-3)  # it stays where the load holds it
        counts[floor] = stats[ly.S_NACC]
    # t_end / (1 ms) = 100 steps at the largest step; allow twice that (the first steps
    # grow from 1 us by at most 5x each: 6 of them). An explicit treatment of the
    # floorless contact needed at least t_end c / 3.3 = 1.9e5.
    for floor in (True, False):
        assert counts[floor] <= 2 * t_end / 1e-3


def test_contact_memory_moves_only_as_the_law_says() -> None:
    """kernel_contact.update_contact_memory, on one seat point (phi = 1): free at the end
    of a step, the memory is the approach speed; a contact begun within the step takes
    the speed where the quadratic from the step's start crosses the seat; a contact
    lasting through the step keeps it."""
    par = np.zeros(ly.P_NPAR)
    par[ly.P_NR], par[ly.P_NT], par[ly.P_NC] = 1, 0, 1
    unused = np.zeros(1)  # slots the memory does not read
    st = (unused,) * 4 + (np.ones((1, 1)),) + (unused,) * 2 + (np.zeros((1, 0)), unused,
                                                                np.array([1.0]), np.array([0.0]),
                                                                np.array([1.0]))
    vin = np.zeros((2, 1))
    y = state
    dy = lambda a: state(0.0, a)  # noqa: E731
    kin = np.zeros((4, 1))
    kc.init_contact_memory(y(2e-6, -0.3), par, st, vin, kin)
    assert vin[0, 0] == 0.3 and kin[0, 0] == 2e-6 and kin[1, 0] == -0.3
    assert not kc.update_contact_memory(kin, dy(0.0), y(1e-6, -0.2), 1e-5, par, st, vin)
    assert vin[0, 0] == 0.2 and kin[0, 0] == 1e-6  # kin follows the accepted state
    # w(s) = 1e-6 - 0.2 s - 1e3 s^2 / 2 crosses 0 at s0; approach speed 0.2 + 1e3 s0
    s0 = (-0.2 + np.sqrt(0.04 + 2e3 * 1e-6)) / 1e3
    assert kc.update_contact_memory(kin, dy(-1e3), y(-1e-6, -0.21), 1e-5, par, st, vin)
    assert vin[0, 0] == pytest.approx(0.2 + 1e3 * s0, rel=1e-12)
    before = vin[0, 0]
    assert not kc.update_contact_memory(kin, dy(-1e3), y(-2e-6, -0.01), 1e-5, par, st, vin)
    assert vin[0, 0] == before
