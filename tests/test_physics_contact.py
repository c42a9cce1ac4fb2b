"""Physics tests of the kernel's contact laws against independent analytic results.

Both laws are exercised through the compiled kernel itself (``kernel.rhs`` and
``kernel.integrate``) on a one-mode, one-contact-point system: a unit modal
mass whose coordinate *is* the gap (``phi = 1``), no spring, no damping, no
flow (``source.kind = "free"`` gives dp = 0, so every table term is zero).

Squeeze film (independent source: Reynolds lubrication equation)
    A rigid plate of width B (the direction in which the gas escapes) and length
    L >> B approaching a flat at speed -hdot across a film h, with ambient
    pressure at both long edges: d/dx(h^3/(12 mu) dp/dx) = hdot gives
    p(x) = 6 mu hdot (x^2 - B^2/4) / h^3 and the resultant
    F = -mu B^3 L hdot / h^3 (Hamrock, Fundamentals of Fluid Film Lubrication,
    ch. 8; the long-strip limit). The kernel applies that law per contact strip:
    B = the strip's width over the plate (seat) or its overlap with the retainer,
    L = the strip length ``ds`` along the reed; below ``contact.squeeze_min_gap_m``
    it freezes h (a regularisation of the model, not physics).

Hunt-Crossley impact (independent source: the closed-form solution of the law)
    m d'' = -k d^1.5 (1 + lam d'), with penetration d and d'(0) = v_in. With
    u = d' and m u du/dd = -k d^1.5 (1 + lam u), separation gives
    int u / (1 + lam u) du = -(k/m) int d^1.5 dd; between entry and exit (d = 0
    at both) the right side vanishes, so with x = lam v_in, y = lam v_out:
        x - ln(1 + x) = -y - ln(1 - y)                  (exact, any m and k)
    and e = y / x = 1 - (2/3) x + (4/9) x^2 - O(x^3) (series of both sides).
    The scene sets lam = 3 (1 - e_t) / (2 v_ref) (Hunt & Crossley 1975, first
    order in 1 - e_t), so at v_in = v_ref, x = 1.5 (1 - e_t) and
        e - e_t = (1 - e_t)^2 - O((1 - e_t)^3)       (the next term is negative).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from rom import load_scene
from rom.transient import kernel as kn
from rom.transient import layout as ly
from rom.transient.assembly import assemble


@pytest.fixture(scope="module")
def free_asm():
    """Assembled free-oscillation scene: its gas and table arrays feed the 1-DOF kernel."""
    return assemble(load_scene("free-oscillation"))


def one_dof(asm, *, k_seat=0.0, c_seat=0.0, k_ret=0.0, c_ret=0.0, gap0=1.0, lam=0.0,
            h_min=50e-6):
    """Kernel inputs of one unit-mass mode with one contact point (phi = 1 everywhere)."""
    st = (np.zeros(1), np.zeros(1), np.zeros(0), np.zeros(0), np.ones((1, 1)), np.ones(1),
          np.ones(1), np.zeros((1, 0)), np.zeros(0), np.array([float(k_seat)]),
          np.array([float(k_ret)]), np.array([float(gap0)]), np.array([float(c_seat)]),
          np.array([float(c_ret)]))
    fl = list(asm.fl)
    fl[2] = np.ascontiguousarray(fl[2][:, :, :1])  # modal load of one mode (times dp = 0)
    par = asm.par.copy()
    par[ly.P_NR], par[ly.P_NT], par[ly.P_NC] = 1, 0, 1
    par[ly.P_HCLAM] = lam
    par[ly.P_HSQ] = h_min
    assert int(par[ly.P_SRC]) == 0  # source kind "free": p0 = p1, no fluid load, no flow
    return par, st, tuple(fl)


def kernel_force(asm, q: float, qd: float, **kw) -> float:
    """Generalised force on the unit modal mass (its acceleration) at gap q, speed qd."""
    par, st, fl = one_dof(asm, **kw)
    dy = np.zeros(5)
    aux = np.zeros(ly.N_AUX)
    kn.rhs(0.0, np.array([q, qd, 0.0, 0.0, 0.0]), par, st, fl, asm.gs, asm.src, dy, aux)
    return float(dy[1])


# ---------------------------------------------------------------------------
# squeeze film
# ---------------------------------------------------------------------------

MU = 1.8e-5           # Pa s, nitrogen at room temperature
B_STRIP = 5e-3        # m, the neck width (flow escapes across it)
L_STRIP = 0.6e-3      # m, one contact strip along the reed
H_MIN = 50e-6


def reynolds_long_strip(mu, b, length, h, hdot):
    """Force on the plate of a long strip squeeze film (positive = pushes the plate away)."""
    return -mu * b**3 * length * hdot / h**3


@pytest.mark.parametrize("h", [60e-6, 0.1e-3, 0.2e-3, 0.4e-3, 0.64e-3])
@pytest.mark.parametrize("hdot", [-0.5, 0.2])
def test_seat_squeeze_film_is_reynolds_long_strip(free_asm, h: float, hdot: float) -> None:
    c = MU * B_STRIP**3 * L_STRIP  # the coefficient simulate.assemble builds (checked below)
    f = kernel_force(free_asm, h, hdot, c_seat=c, h_min=H_MIN)
    # Same closed form evaluated in floating point: only round-off separates them.
    assert f == pytest.approx(reynolds_long_strip(MU, B_STRIP, L_STRIP, h, hdot), rel=1e-12)


@pytest.mark.parametrize("g", [60e-6, 0.1e-3, 0.3e-3])
def test_retainer_squeeze_film_is_reynolds_long_strip(free_asm, g: float) -> None:
    # Gap to the retainer g = gap0 - w; the reed approaching the retainer (w' > 0)
    # closes the film (g' = -w'), so the film pushes the reed back down.
    c = MU * B_STRIP**3 * L_STRIP
    gap0, w, wd = 0.64e-3, 0.64e-3 - g, 0.3
    f = kernel_force(free_asm, w, wd, k_ret=1.0, c_ret=c, gap0=gap0, h_min=H_MIN)
    assert f == pytest.approx(-reynolds_long_strip(MU, B_STRIP, L_STRIP, g, -wd), rel=1e-9)


def test_squeeze_film_frozen_below_min_gap(free_asm) -> None:
    # Model regularisation (not Reynolds): below squeeze_min_gap_m the film force
    # is that at the minimum gap, so contact stays finite.
    c = MU * B_STRIP**3 * L_STRIP
    f_min = kernel_force(free_asm, H_MIN * 1.000001, -0.5, c_seat=c, h_min=H_MIN)
    for h in (1e-6, 20e-6, 0.5 * H_MIN):
        assert kernel_force(free_asm, h, -0.5, c_seat=c, h_min=H_MIN) == pytest.approx(
            f_min, rel=1e-5)


@pytest.fixture(scope="module")
def default_asm():
    return assemble(load_scene())


def test_assembled_coefficients_are_long_strip_reynolds(default_asm) -> None:
    """On the neck every strip lies wholly on the plate (one strip of the reed width)
    and under the retainer (overlap = min of both widths): the assembled
    coefficients must be Reynolds' mu B^3 L there."""
    st = default_asm.structure
    mu = default_asm.gas.mu_pa_s
    c_seat, c_ret = default_asm.st[12], default_asm.st[13]
    whole = st.plate_fraction == 1.0
    assert whole.sum() >= 10
    np.testing.assert_allclose(c_seat[whole],
                               mu * st.contact_width_m[whole] ** 3 * st.contact_ds_m[whole],
                               rtol=1e-12)
    overlap = np.minimum(st.contact_width_m, st.retainer_width_m)
    np.testing.assert_allclose(c_ret, mu * overlap**3 * st.contact_ds_m, rtol=1e-12)


def test_bore_strips_are_two_lands(default_asm) -> None:
    """Over the bore the plate part of a strip is two lands of width B/2, one each side of
    the bore, each venting into the bore and outwards: Reynolds gives 2 mu (B/2)^3 L."""
    st = default_asm.structure
    mu = default_asm.gas.mu_pa_s
    split = (st.plate_fraction > 0.0) & (st.plate_fraction < 1.0)
    assert split.sum() >= 5
    b = st.plate_fraction[split] * st.contact_width_m[split]
    np.testing.assert_allclose(default_asm.st[12][split],
                               2.0 * mu * (0.5 * b) ** 3 * st.contact_ds_m[split], rtol=1e-6)


# ---------------------------------------------------------------------------
# Hunt-Crossley restitution of one impact
# ---------------------------------------------------------------------------

K_HC = 1e6            # N/m^1.5 on a 1 kg modal mass: e is independent of k and m
V_REF = 1.0
SPEEDS = [0.05, 0.1, 0.3, 0.5, 1.0, 1.5, 2.0]
RTOL = 1e-11


def hc_exact(x: float) -> float:
    """Restitution of the Hunt-Crossley law from its closed form (x = lam v_in)."""
    f = x - np.log1p(x)
    y = brentq(lambda y: -y - np.log1p(-y) - f, 1e-300, 1.0 - 1e-15, xtol=1e-300, rtol=1e-15)
    return y / x


def kernel_restitution(asm, e_target: float, v_in: float) -> tuple[float, int]:
    """Exit over entry speed of one seat impact integrated by the kernel's DP5."""
    lam = 1.5 * (1.0 - e_target) / V_REF  # exactly as simulate.assemble sets P_HCLAM
    par, st, fl = one_dof(asm, k_seat=K_HC, lam=lam)
    # Hertz contact time ~3.2 (m^2 / (k^2 v))^(1/5); run 1.5x that, the mass leaves.
    t_c = 3.3 * (1.0 / (K_HC**2 * v_in)) ** 0.2
    y0 = np.array([0.0, -v_in, 0.0, 0.0, 0.0])
    atol = np.array([1e-13, 1e-12, 1.0, 1.0, 1.0])
    _, y, _, stats = kn.integrate(y0, 0.0, 1.5 * t_c, 1.5 * t_c / 100, RTOL, atol, t_c / 50,
                                  0.0, par, st, fl, asm.gs, asm.src)
    if not (y[-1, 0] > 0.0 and y[-1, 1] > 0.0):  # not an AssertionError: see the xfail
        raise RuntimeError(f"the mass did not leave the seat (v_in {v_in} m/s)")
    return float(y[-1, 1] / v_in), int(stats[ly.S_NACC])


@pytest.mark.parametrize("v_in", SPEEDS)
def test_kernel_impact_matches_hunt_crossley_closed_form(free_asm, v_in: float) -> None:
    """The kernel implements the Hunt-Crossley law: its e equals the exact solution."""
    e_t = 0.95
    e, n_steps = kernel_restitution(free_asm, e_t, v_in)
    # Global error of the speed <= steps * local error ~ n_steps * RTOL (~2e-9 for
    # ~180 steps; measured <= 4e-9). 100x that covers the onset of contact, where
    # d^1.5 has an unbounded second derivative and DP5 drops order for one step.
    assert e == pytest.approx(hc_exact(1.5 * (1 - e_t) * v_in / V_REF),
                              abs=100 * n_steps * RTOL)


def test_restitution_at_reference_speed_first_order_in_one_minus_e(free_asm) -> None:
    """e_t = 0.95 at v_ref: the first-order law hits the target to O((1 - e_t)^2)."""
    e_t = 0.95
    e, _ = kernel_restitution(free_asm, e_t, V_REF)
    # Derived above: 0 < e - e_t <= (1 - e_t)^2 = 2.5e-3 (measured 2.37e-3).
    assert 0.0 < e - e_t <= (1.0 - e_t) ** 2


@pytest.mark.parametrize("v_in", SPEEDS)
def test_restitution_speed_dependence_first_order(free_asm, v_in: float) -> None:
    """e_t = 0.95: with a fixed lam the law's own first-order target is
    e(v) = 1 - (2/3) lam v = 1 - (1 - e_t) v / v_ref (Hunt-Crossley's linear
    speed dependence); the remainder is +(4/9) x^2 - O(x^3), x = lam v."""
    e_t = 0.95
    e, _ = kernel_restitution(free_asm, e_t, v_in)
    x = 1.5 * (1.0 - e_t) * v_in / V_REF
    assert 0.0 < e - (1.0 - 2.0 / 3.0 * x) <= 4.0 / 9.0 * x**2


@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "lam = 1.5 (1 - e)/v_ref is first order in 1 - e and fixed in speed: at the scene's "
    "e = 0.7 one impact rebounds with e = 0.985/0.971/0.917/0.869/0.768/0.690/0.620 at "
    "0.05/0.1/0.3/0.5/1/1.5/2 m/s (kernel DP5 = closed form to 1e-8). A law that gives "
    "the scene's restitution at every impact speed will make this pass."))
def test_scene_restitution_holds_at_every_impact_speed(free_asm) -> None:
    e_t = load_scene().contact.restitution
    assert e_t == 0.7
    got = {v: kernel_restitution(free_asm, e_t, v)[0] for v in SPEEDS}
    # 0.02 absolute: the accuracy asked of a replacement law (a tenth of 1 - e_t,
    # far above the 1e-8 integration error).
    bad = {v: round(e, 4) for v, e in got.items() if abs(e - e_t) > 0.02}
    assert not bad, f"restitution off the scene's {e_t} at v_in (m/s) -> e: {bad}"
