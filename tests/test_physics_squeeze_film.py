"""Physics tests of the squeeze film (rom.transient.contact) through the compiled kernel.

Independent sources:

Reynolds' long strip, incompressible (Hamrock, Fundamentals of Fluid Film Lubrication,
ch. 8). A rigid plate of width B (the direction the gas escapes in) and length L >> B at
gap h closing at speed v: ``d/dx(h^3/(12 mu) dp/dx) = dh/dt`` gives
``p = 6 mu v (B^2/4 - x^2) / h^3`` and the force ``F = mu B^3 L v / h^3``. A plate
pressed by a constant force F0 and slow enough for its inertia to be negligible then
follows ``1/h^2 = 1/h0^2 + 2 F0 t / (mu B^3 L)`` (closed form).

The compressible long strip (Griffin, Richardson & Yamanami 1966). The linearised
isothermal Reynolds equation for a harmonic gap change gives the dynamic stiffness
``F / (-dh) = (p_a B L / h) (1 - tanh(z) / z)``, ``z = sqrt(i sigma) / 2``, squeeze number
``sigma = 12 mu omega B^2 / (p_a h^2)``: Reynolds' damper for small sigma, the gas spring
``p_a B L / h`` for large.

The kernel's film is one Maxwell element per strip (that damper in series with that
spring): its harmonic response is ``k i omega tau / (1 + i omega tau)``, ``tau = c / k``.
"""

from __future__ import annotations

import numpy as np
import pytest
from kernel_harness import I_F_RET, I_F_SEAT, kernel_rates, one_dof, pressed, state, tolerances

from rom import load_scene
from rom.transient import expint
from rom.transient import layout as ly
from rom.transient.assembly import assemble

MU = 1.8e-5           # Pa s, nitrogen at room temperature
B_STRIP = 5e-3        # m, the neck width (flow escapes across it)
L_STRIP = 0.6e-3      # m, one contact strip along the reed
C_STRIP = MU * B_STRIP**3 * L_STRIP
A_STRIP = B_STRIP * L_STRIP
H_FLOOR = 10e-6


@pytest.fixture(scope="module")
def free_asm():
    """Assembled free-oscillation scene: its gas and table arrays feed the 1-DOF kernel."""
    return assemble(load_scene("free-oscillation"))


def exact_strip(sigma: np.ndarray) -> np.ndarray:
    """``1 - tanh(z)/z``: the compressible long strip's dynamic stiffness over p_a B L / h."""
    z = np.sqrt(1j * np.asarray(sigma, dtype=float)) / 2
    return 1 - np.tanh(z) / z


def maxwell(sigma: np.ndarray) -> np.ndarray:
    """The one-element film's dynamic stiffness over p_a B L / h: omega tau = sigma / 12."""
    s = 1j * np.asarray(sigma, dtype=float) / 12
    return s / (1 + s)


# ---------------------------------------------------------------------------
# the film's force and its rate at one state
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("h", [15e-6, 60e-6, 0.2e-3, 0.64e-3])
@pytest.mark.parametrize("v", [-0.5, 0.2])
def test_slow_film_is_reynolds_long_strip(free_asm, h: float, v: float) -> None:
    """At the state's fixed point (the slowly moving film) the seat film's force on the
    reed is Reynolds' mu B^3 L v / h^3 (v the closing speed -dh/dt), and it does not
    change; the reed feels it pushing it away from the seat."""
    f = C_STRIP * v / h**3
    dy = kernel_rates(free_asm, h, -v, f_seat=f, c_seat=C_STRIP, area_seat=A_STRIP,
                      h_floor=H_FLOOR)
    # the rate is (c v/h^3 - F) / tau: round-off of F over tau >= tau_min = 1e-9 s
    assert dy[I_F_SEAT] == pytest.approx(0.0, abs=1e-12 * abs(f) / 1e-9)
    assert dy[1] == pytest.approx(f, rel=1e-12)


@pytest.mark.parametrize("g", [15e-6, 0.1e-3, 0.3e-3])
def test_slow_retainer_film_pushes_the_reed_away(free_asm, g: float) -> None:
    """Gap to the retainer g = gap0 - w: the reed rising (w' > 0) closes it, the film
    pushes the reed back down with Reynolds' force."""
    gap0, w, wd = 0.64e-3, 0.64e-3 - g, 0.3
    f = C_STRIP * wd / g**3
    dy = kernel_rates(free_asm, w, wd, f_ret=f, c_ret=C_STRIP, area_ret=A_STRIP, gap0=gap0,
                      h_floor=H_FLOOR)
    assert dy[I_F_RET] == pytest.approx(0.0, abs=1e-12 * abs(f) / 1e-9)
    assert dy[1] == pytest.approx(-f, rel=1e-9)


def test_film_is_held_below_the_floor(free_asm) -> None:
    """Below the floor gap the film's damper, spring and relaxation time are those at the
    floor: its force rate, for any state, is bounded by that at the floor."""
    kw = dict(c_seat=C_STRIP, area_seat=A_STRIP, h_floor=H_FLOOR)
    at_floor = kernel_rates(free_asm, H_FLOOR, -0.5, f_seat=0.01, **kw)[I_F_SEAT]
    for h in (5e-6, 1e-7, 0.0, -2e-6):
        assert kernel_rates(free_asm, h, -0.5, f_seat=0.01, **kw)[I_F_SEAT] == at_floor


def test_film_relaxes_with_its_time_constant(free_asm) -> None:
    """Away from its fixed point the film force relaxes at 1/tau, tau = mu B^2 / (p_a h^2)
    (the damper over the gas spring p_a B L / h), or tau_min where that is smaller."""
    p_a = free_asm.par[ly.P_P1]
    for h, tau_min in ((20e-6, 1e-9), (0.5e-3, 1e-6)):
        tau = max(MU * B_STRIP**2 / (p_a * h**2), tau_min)
        dy = kernel_rates(free_asm, h, 0.0, f_seat=0.02, c_seat=C_STRIP, area_seat=A_STRIP,
                          h_floor=H_FLOOR, tau_min=tau_min)
        assert dy[I_F_SEAT] == pytest.approx(-0.02 / tau, rel=1e-12)


# ---------------------------------------------------------------------------
# integrated: a plate pressed towards the wall, and a harmonic gap
# ---------------------------------------------------------------------------


def test_plate_under_constant_force_follows_reynolds(free_asm) -> None:
    """A unit mass pressed onto the seat by F0 = 1 N through an incompressible film
    (huge film area: tau held at tau_min) from 50 to 25 um. Inertia is a first-order
    correction: with the inertialess speed u0 = -F0 h^3 / c the decelerating mass needs
    m du0/dt = 3 m F0^2 h^5 / c^2 more film force, so d(1/h^2)/dt = (2 F0/c)(1 + 3 eps(h)),
    eps = m F0 h^5 / c^2 <= eps0 = eps(h0) = 1e-3: the kernel's 1/h^2 - 1/h0^2 lies above
    the closed form by a fraction between 0 and 3 eps0 (started at the first-order speed,
    no transient). The film state lags c v/h^3 by tau_min d(c v/h^3)/dt, and c v/h^3 ~ F0
    (1 + 3 eps) changes by 15 eps F0 |dh/dt| / h: a 1e-7 fraction at tau_min = 10 us."""
    f0, h0, eps0 = 1.0, 50e-6, 1e-3
    c = np.sqrt(f0 * h0**5 / eps0)
    par, st, fl = one_dof(free_asm, c_seat=c, area_seat=1e12, h_floor=1e-7, tau_min=1e-5)
    par, fl, src = pressed(free_asm, par, fl, -f0)
    t_end = c / (2 * f0) * (1 / (0.5 * h0) ** 2 - 1 / h0**2)
    u0 = -f0 * h0**3 / c * (1 + 3 * eps0)
    y0 = state(h0, u0, f_seat=c * -u0 / h0**3)
    atol = tolerances(1e-15, 1e-12, f_seat=1e-12)
    t, y, _, stats = expint.integrate(y0, 0.0, t_end, t_end / 8, 1e-10, atol, 1e-3, 0.0, par, st,
                                  fl, free_asm.gs, src)
    assert not stats[ly.S_FAIL]
    rel = (1 / y[1:, 0] ** 2 - 1 / h0**2) / (2 * f0 * t[1:] / c) - 1
    assert np.all(rel > 0.0) and np.all(rel < 3 * eps0), rel
    assert y[-1, 0] == pytest.approx(0.5 * h0, rel=3 * eps0)


def harmonic_film(free_asm, sigma: float) -> tuple[complex, float, float]:
    """The retainer film's dynamic stiffness (over p_a A / h0) under a harmonic gap.

    A unit mass on its modal spring (1 kHz) oscillates by 1e-4 h0 about a rigid retainer
    at h0 = 10 um; the film is tiny (A = 1e-13 m^2: spring 1e-3 N/m, damping ratio below
    1e-8), so it does not move the mass. After 20 relaxation times the film force is fit
    to a x + b x' + const over 10 periods (x the closing displacement): Z = (a + i omega b) h0 /
    (p_a A). Returns Z, and the Reynolds damping c/h0^3 and gas spring p_a A / h0.
    """
    p_a = free_asm.par[ly.P_P1]
    omega = 2 * np.pi * 1e3
    h0, area = 10e-6, 1e-13
    tau = sigma / (12 * omega)
    c = tau * p_a * area * h0**2   # tau = (c / h^3) / (p_a A / h)
    par, st, fl = one_dof(free_asm, c_ret=c, area_ret=area, gap0=h0, h_floor=1e-7,
                          tau_min=1e-9, omega=omega)
    period = 2 * np.pi / omega
    n_per = int(np.ceil(20 * tau / period)) + 10
    t_end = n_per * period
    amp = 1e-4 * h0
    y0 = state(amp, 0.0)
    atol = tolerances(1e-17, 1e-14, f_ret=1e-20)
    t, y, _, stats = expint.integrate(y0, 0.0, t_end, period / 64, 1e-10, atol, period / 200, 0.0,
                                  par, st, fl, free_asm.gs, free_asm.src)
    assert not stats[ly.S_FAIL]
    last = np.zeros(t.size, dtype=bool)
    last[-640:] = True  # 10 whole periods of 64 samples: the harmonics are orthogonal
    # closing displacement w and speed, and a constant: the gap-dependent coefficients
    # give the force a mean of order dh / h (it must not leak into the fit)
    basis = np.column_stack([y[last, 0], y[last, 1], np.ones(last.sum())])
    (a, b, _), *_ = np.linalg.lstsq(basis, y[last, I_F_RET], rcond=None)
    k = p_a * area / h0
    return complex(a, omega * b) / k, c / h0**3, k


@pytest.mark.parametrize("sigma", [0.1, 3.0, 12.0, 35.0, 1000.0])
def test_harmonic_film_is_the_maxwell_element(free_asm, sigma: float) -> None:
    """The kernel's film under a harmonic gap responds as its one Maxwell element:
    Z = i w tau / (1 + i w tau), w tau = sigma / 12. The fit's errors: the film's
    coefficients vary with the gap by dh / h = 1e-4 over the cycle, which moves the
    fundamental at second order (1e-8); the start transient is e^-20 = 2e-9; the integrator at rtol
    1e-10. 1e-6 of |Z| is 100 times the largest."""
    z, _, _ = harmonic_film(free_asm, sigma)
    assert abs(z - maxwell(sigma)) <= 1e-6 * abs(maxwell(sigma))


def test_harmonic_film_limits(free_asm) -> None:
    """Against the exact long strip: at sigma = 0.1 the film is Reynolds' damper (the
    Maxwell element's damping is c / (1 + (sigma/12)^2), its spring (sigma/12)^2 of the
    damping's; the exact strip's damping differs from Reynolds' by 1e-4 there); at
    sigma = 1000 the gas spring p_a A / h (Maxwell: within (12/sigma)^2 = 1.4e-4; the exact
    strip's spring is 1 - 2/sqrt(2 sigma) = 0.955 of it, its damping falls as
    sigma^-1.5)."""
    z, c_rey, k = harmonic_film(free_asm, 0.1)
    omega = 2 * np.pi * 1e3
    assert z.imag * k / omega == pytest.approx(c_rey, rel=(0.1 / 12) ** 2 + 1e-6)
    assert z.imag * k / omega == pytest.approx(c_rey * exact_strip(0.1).imag / (0.1 / 12),
                                               rel=2e-4)
    z, _, _ = harmonic_film(free_asm, 1000.0)
    assert z.real == pytest.approx(1.0, rel=(12 / 1000) ** 2 + 1e-6)
    assert exact_strip(1000.0).real == pytest.approx(1 - 2 / np.sqrt(2 * 1000), rel=1e-3)


def test_one_element_film_is_within_18_percent_of_the_exact_strip() -> None:
    """The claim in rom.transient.contact: exact in both limits, within 18 % of the exact
    compressible long strip in magnitude at every squeeze number (worst near 35)."""
    sigma = np.geomspace(1e-3, 1e5, 4001)
    err = np.abs(maxwell(sigma) - exact_strip(sigma)) / np.abs(exact_strip(sigma))
    assert err.max() < 0.18
    assert 20 < sigma[np.argmax(err)] < 50
    assert err[0] < 1e-3 and err[-1] < 0.02


# ---------------------------------------------------------------------------
# what the assembly builds
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def default_asm():
    return assemble(load_scene())


def _neck(st) -> np.ndarray:
    """Strips wholly on the neck: constant width, outside the seat's circle."""
    pf = st.planform
    rh, half_neck = 0.5 * pf.head_diameter_m, 0.5 * pf.neck_width_m
    join = pf.bore_axis_s_m - np.sqrt(rh**2 - half_neck**2)
    return st.contact_s_m + 0.5 * st.contact_ds_m <= join


def test_assembled_coefficients_are_long_strip_reynolds(default_asm) -> None:
    """On the neck every strip lies under the retainer (overlap = min of both widths):
    the assembled retainer coefficients must be Reynolds' mu B^3 L there, the areas
    B L. The neck lies outside the seat's circle, where the plate is recessed: no seat
    film there at all."""
    st = default_asm.structure
    mu = default_asm.gas.mu_pa_s
    c_seat, c_ret, area_seat, area_ret = (default_asm.st[12], default_asm.st[13],
                                          default_asm.st[16], default_asm.st[17])
    neck = _neck(st)
    assert neck.sum() >= 10
    b = st.planform.neck_width_m
    assert np.all(c_seat[neck] == 0.0) and np.all(area_seat[neck] == 0.0)
    # Gauss weights sum to 1 to rounding: 1e-13 relative.
    overlap = min(b, st.retainer_width_m)
    np.testing.assert_allclose(c_ret[neck], mu * overlap**3 * st.contact_ds_m[neck],
                               rtol=1e-13)
    np.testing.assert_allclose(area_ret[neck], overlap * st.contact_ds_m[neck], rtol=1e-13)


def _annulus_force_fd(ri: float, ro: float, n: int) -> float:
    """F h^3 / (mu v) of an annular squeeze film from a second-order finite-difference
    solution of (1/r) d/dr (r dp/dr) = -12 mu v / h^3, p(ri) = p(ro) = 0 (mu v / h^3 = 1),
    integrated 2 pi r p dr by the trapezoidal rule: independent of the closed form."""
    r = np.linspace(ri, ro, n + 1)
    h = r[1] - r[0]
    rp, rm = r[1:-1] + 0.5 * h, r[1:-1] - 0.5 * h
    a = np.zeros((n - 1, n - 1))
    idx = np.arange(n - 1)
    a[idx, idx] = -(rp + rm) / (h * h * r[1:-1])
    a[idx[:-1], idx[:-1] + 1] = rp[:-1] / (h * h * r[1:-1][:-1])
    a[idx[1:], idx[1:] - 1] = rm[1:] / (h * h * r[1:-1][1:])
    p = np.zeros(n + 1)
    p[1:-1] = np.linalg.solve(a, np.full(n - 1, -12.0))
    return float(np.trapezoid(2.0 * np.pi * r * p, r))


def test_land_film_factor_is_the_annular_reynolds_solution() -> None:
    """The closed form behind the seat film (rom.structure.geometry.
    land_squeeze_area_factor_m2) against an independent finite-difference solution of
    the axisymmetric Reynolds equation: second order, so at 800 and 1600 cells the error
    falls about fourfold and is below 1e-5 at 1600; and a narrow land tends to a long
    strip of the land's width, K -> delta^2 (relative difference of order delta / r)."""
    from rom.structure.geometry import land_squeeze_area_factor_m2

    ri, ro = 1.9e-3, 2.5335e-3
    k = land_squeeze_area_factor_m2(2 * ri, 2 * ro)
    exact = k * np.pi * (ro**2 - ri**2)
    e1 = abs(_annulus_force_fd(ri, ro, 800) / exact - 1.0)
    e2 = abs(_annulus_force_fd(ri, ro, 1600) / exact - 1.0)
    assert e2 < 1e-5 and 3.0 < e1 / e2 < 5.0
    for width in (1e-4, 1e-5):
        delta_ratio = land_squeeze_area_factor_m2(2e-3, 2e-3 + 2 * width) / width**2 - 1.0
        assert abs(delta_ratio) < width / 1e-3
    with pytest.raises(ValueError, match="need 0 < bore_diameter_m"):
        land_squeeze_area_factor_m2(5e-3, 3.8e-3)


def test_seat_film_is_the_land_annulus_shared_by_area(default_asm) -> None:
    """The seat land's film is one annular film: its mean pressure is the same over the
    land, so every strip's coefficient is mu K times its land area (exactly, the same
    strip means), the strips' total is mu K pi (r_s^2 - r_b^2) (the land's area, exact to
    the strip quadrature's 1e-11), and strips beyond the seat's circle carry none."""
    from rom.structure.geometry import land_squeeze_area_factor_m2

    st = default_asm.structure
    mu = default_asm.gas.mu_pa_s
    c_seat, area_seat = default_asm.st[12], default_asm.st[16]
    rb, rs = 0.5 * st.seat.bore_diameter_m, 0.5 * st.seat.seat_outer_diameter_m
    k = land_squeeze_area_factor_m2(2 * rb, 2 * rs)
    on = area_seat > 0.0
    assert on.sum() >= 10
    np.testing.assert_allclose(c_seat[on], mu * k * area_seat[on], rtol=1e-14)
    assert np.sum(c_seat) == pytest.approx(mu * k * np.pi * (rs**2 - rb**2), rel=1e-11)
    d = st.contact_s_m - st.planform.bore_axis_s_m
    beyond = np.abs(d) >= rs + 0.5 * st.contact_ds_m
    assert beyond.sum() >= 10
    assert np.all(c_seat[beyond] == 0.0)


def test_film_floor_and_relaxation_bound_come_from_the_scene(default_asm) -> None:
    """The film grows down to contact.penetration_tolerance_m; its relaxation time is held
    at least 1 / (the highest kept modal frequency)."""
    sc, st = default_asm.scene, default_asm.structure
    assert default_asm.par[ly.P_HSQ] == sc.contact.penetration_tolerance_m
    w_max = max(st.reed.modes.omega_rad_s.max(), st.retainer.modes.omega_rad_s.max())
    assert default_asm.par[ly.P_TAUMIN] == pytest.approx(1.0 / w_max, rel=1e-12)
