"""Contact laws shared by the modal ROM and the 1D model: one definition each.

:func:`contact_force` is a plain function of floats: the 1D model calls it as it
is, the numba kernel (:mod:`rom.transient.kernel_contact`) compiles it with
``njit``.

Impact law (Flores et al. 2011; Hu & Guo 2015 use the same form)
    ``F = k d^1.5 (1 + chi d'/v_in)``, d the penetration, v_in the approach speed
    of that contact point at the onset of that contact (held while it lasts).

    Nondimensionalised (pure Hertz contact of a mass m, d(0) = 0, d'(0) = v_in) with
    ``D = (m v_in^2 / k)^(2/5)``, ``T = D / v_in``, ``d = D delta``, ``d' = v_in u``:
    ``u' = -delta^1.5 (1 + chi u)``, ``delta' = u``, ``u(0) = 1``. No m, k or v_in is
    left: the restitution e = -u(exit) depends on chi alone. It is exact in closed
    form: ``Q = G(u) + delta^2.5 / 2.5`` with ``G(u) = u/chi - ln(1 + chi u)/chi^2``
    has ``dQ/dtau = u/(1 + chi u) u' + delta^1.5 u = 0`` (``1 + chi u`` never
    reaches 0: there ``u' = 0``), so entry and exit (delta = 0 at both) have
    ``G(1) = G(-e)``, i.e. with ``x = chi``, ``y = chi e``::

        x - ln(1 + x) = -y - ln(1 - y)                         (exact, 0 < e <= 1)

    :func:`restitution_chi` solves it for chi by root finding (Flores'
    ``8 (1 - e) / (5 e)`` is its approximation near e = 1: 0.686 against the exact
    0.635 at e = 0.7).

Floor on v_in (resting contact)
    A point pressed onto a surface by a load after a slow approach has a tiny
    v_in, so ``chi k d^1.5 / v_in`` would be a huge damping: an overdamped stiff
    contact whose fast eigenvalue ``-c/m`` collapses an explicit step (the first 30 ms
    of the 60 bar run took 62 times the steps without a floor). The law uses
    ``max(v_in, v_f(d))`` with ``v_f(d) = a d^1.25``,
    ``a = chi sqrt(1.5 k / m) / (3 zeta_max)`` (:func:`approach_speed_floor_coefficient`):
    linearised at penetration d (contact frequency ``omega_c^2 = 1.5 k d^0.5 / m``)
    the damping ``chi k d^1.5 / v_f(d)`` is then ``zeta_max`` times the critical
    ``2 sqrt(1.5 k d^0.5 m)``, with ``zeta_max = max(1/2, chi)``. For damping ratios
    up to 1 the linearised contact's eigenvalues stay on the circle ``|s| = omega_c``
    of the undamped contact; beyond it the fast one grows as ``2 zeta omega_c`` and
    sets the step.

    A free impact of a point mass m never reaches the floor: it penetrates at most
    ``delta = 1.25^0.4`` (the undamped depth), where ``v_f / v_in = chi sqrt(1.5)
    delta^1.25 / (3 zeta_max) = 0.456 chi / zeta_max <= 0.456``, so it gets the
    restitution e exactly, at any speed. Only a contact whose penetration a load holds
    beyond the impact's own depth (``d > D (2.45 zeta_max / chi)^0.8``) is damped at
    ``zeta_max`` instead: no rebound if it rests, a restitution between e and 1 if it
    is released.

    In the modal ROM m is the strip mass of the point (its length ds of reed, in
    series with ds of retainer at the retainer), so k / m is a ratio per length and a
    resting region's damping per length is independent of the number of contact
    points (a point's impulse mass in the kept modes, ``1 / sum(phi^2)``, is not a
    mass per length: it made that damping grow as sqrt(points)). The impulse mass is
    1.4-3.8 strip masses at the default's points (the two next to the clamp
    excepted), so a resting contact's damping ratio against it is ``zeta_max`` /
    1.2-1.9 and the step is the elastic contact's; an impact whose effective mass is
    below ``1 / 0.456^2 = 4.8`` strip masses (``(zeta_max / (0.456 chi))^2`` of them)
    still never reaches the floor, a heavier one has its damping capped near its
    deepest penetration (e above the scene's there).

Squeeze film (per contact strip: width W across which the gas escapes, length L = ds)
    Incompressible, Reynolds' long strip gives ``F = c v / h^3``, ``c = mu W^3 L``
    (Hamrock, Fundamentals of Fluid Film Lubrication, ch. 8), v the closing speed.
    Below about 50 um the gas is compressed before it escapes: the linearised
    isothermal Reynolds equation (the gap's heat diffusion time h^2 / alpha is 5 us at
    10 um, against periods of 0.3 ms) for a harmonic gap change dh gives
    ``F = -(p_a W L / h) (1 - tanh(z) / z) dh``, ``z = sqrt(i sigma) / 2``, squeeze
    number ``sigma = 12 mu omega W^2 / (p_a h^2)`` (Griffin, Richardson & Yamanami 1966;
    Blech 1983 for plates): for small sigma Reynolds' damper, for large sigma the
    trapped gas spring ``p_a W L / h``, the film turning from damper to spring near
    sigma = 10. The time-domain form here is one Maxwell element, that spring
    ``k = p_a A / h`` (A = W L) in series with that damper, a film-force state with
    ``dF/dt = (c v / h^3 - F) / tau``, ``tau = c / (k h^3) = mu W^2 / (p_a h^2)``
    (:func:`film_force_rate`; Veijola et al. 1995 sum such elements): exact in both
    limits, within 18 % of ``1 - tanh(z)/z`` in magnitude at every sigma (worst at
    sigma = 35). p_a is the ambient pressure p1, around the reed neck and the retainer;
    the seat lands next to the bore have a higher mean pressure while dp > 0, so a
    smaller sigma there: p1 overstates their compressibility.

    The damping grows towards contact down to ``h_f = contact.penetration_tolerance_m``
    (10 um) and is held there below it (c, k, tau at h_f: the force stays bounded). Why
    that gap and not contact (h = 0), where the flat-film law diverges: the model
    places the surfaces only to within the penetration it accepts (the contact
    springs overlap by up to that); the reed's flatness and tilt across a strip are
    not resolved below it; and the published b(x) has local maxima near seat and
    retainer, not an unbounded growth. Above h_f the continuum film holds: nitrogen's
    mean free path at 1 bar is 65 nm, Kn <= 0.0065, slip (mu / (1 + 9.638 Kn^1.159),
    Veijola et al. 1995) changes mu by at most 3 %.

    Where the gap is large, tau falls as 1/h^2 and the film state would be the
    stiffest part of the system; tau is held at least ``tau_min = 1 / omega_max``,
    the highest kept modal frequency, which bounds the explicit step already. That
    only lags the film force by omega tau_min (1.9 % at 3 kHz for 8 reed modes) where
    tau < tau_min, i.e. where the film is a pure damper (sigma < 12 omega / omega_max).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from rom.scene import Scene

if TYPE_CHECKING:
    from rom.structure.bodies import Structure


def _g_plus(x: float) -> float:
    """``x - ln(1 + x)``, accurate for small x (series below 1e-2)."""
    if abs(x) < 1e-2:
        return x * x * (1 / 2 - x * (1 / 3 - x * (1 / 4 - x * (1 / 5 - x * (1 / 6 - x / 7)))))
    return x - math.log1p(x)


def _g_minus(s: float) -> float:
    """``-y - ln(1 - y)`` with ``y = 1 - exp(-s)``: ``s - y``, accurate for small s."""
    if s < 1e-2:
        return s * s * (1 / 2 - s * (1 / 6 - s * (1 / 24 - s * (1 / 120 - s / 720))))
    return s + math.expm1(-s)


def restitution_chi(e: float) -> float:
    """Damping factor chi of :func:`contact_force` giving restitution ``e`` exactly.

    Solves ``x - ln(1 + x) = -y - ln(1 - y)``, ``x = chi``, ``y = chi e`` (module
    docstring: exact for a Hertz contact with this damping, any mass, stiffness and
    impact speed). The unknown is ``s = -ln(1 - y)`` so that y near 1 (e near 0,
    chi near 1/e) stays resolved.

    Parameters
    ----------
    e : float
        Coefficient of restitution, 0 < e <= 1.

    Returns
    -------
    float
        chi >= 0 (0 at e = 1).
    """
    from scipy.optimize import brentq

    if not 0.0 < e <= 1.0:
        raise ValueError(f"restitution e = {e!r}: need 0 < e <= 1")
    if e == 1.0:
        return 0.0

    def f(s: float) -> float:  # G(y/e) - G(-y), positive near s = 0, negative beyond the root
        y = -math.expm1(-s)
        return _g_plus(y / e) - _g_minus(s)

    # f(s) ~ s^2 (1/e^2 - 1) / 2 > 0 for small s; f < 0 once s - 1 > G(1/e), since
    # G(-y) >= s - 1 and G(y/e) <= G(1/e).
    s_lo = 1e-8 * (1.0 - e)
    s_hi = _g_plus(1.0 / e) + 2.0
    s = brentq(f, s_lo, s_hi, xtol=1e-300, rtol=1e-15, maxiter=500)
    return -math.expm1(-s) / e


def scene_chi(scene: Scene) -> float:
    """:func:`restitution_chi` of the scene's ``contact.restitution``."""
    return restitution_chi(scene.contact.restitution)


def resting_damping_ratio(chi: float) -> float:
    """``zeta_max`` of the floor on v_in: max(1/2, chi) (module docstring)."""
    return max(0.5, chi)


def approach_speed_floor_coefficient(chi: float, k: np.ndarray | float,
                                     m: np.ndarray | float) -> np.ndarray:
    """Coefficient ``a`` of the floor ``v_f(d) = a d^1.25`` on the approach speed [m^-0.25/s].

    ``a = chi sqrt(1.5 k / m) / (3 zeta_max)`` (module docstring): a contact held at
    penetration d is at most ``zeta_max`` times critically damped.

    Parameters
    ----------
    chi : float
        :func:`restitution_chi`.
    k : float or array
        Contact stiffness [N/m^1.5] (0: no contact, coefficient 0).
    m : float or array
        Mass of the contact point [kg] (inf: coefficient 0).
    """
    k = np.asarray(k, dtype=float)
    m = np.asarray(m, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = chi * np.sqrt(1.5 * k / m) / (3.0 * resting_damping_ratio(chi))
    return np.where(np.isfinite(a) & (k > 0.0), a, 0.0)


def contact_force(k: float, delta: float, delta_rate: float, chi: float, v_in: float,
                  floor_coef: float) -> float:
    """Contact force ``k d^1.5 (1 + chi d' / max(v_in, a d^1.25))``, never pulling.

    Parameters
    ----------
    k : float
        Contact stiffness [N/m^1.5].
    delta : float
        Penetration d [m], >= 0.
    delta_rate : float
        Rate of penetration d' [m/s] (> 0: pressing in).
    chi : float
        Damping factor (:func:`restitution_chi`).
    v_in : float
        Approach speed of this point at the onset of this contact [m/s], >= 0.
    floor_coef : float
        ``a`` of the floor on v_in (:func:`approach_speed_floor_coefficient`).

    Returns
    -------
    float
        The force pushing the bodies apart [N]; 0 where the law would pull (no adhesion).
    """
    root = math.sqrt(delta)
    fc = k * delta * root
    if chi > 0.0:
        # d^1.25 by square roots: a power call here was a fifth of a step's cost
        v = max(v_in, floor_coef * delta * math.sqrt(root))
        if v > 0.0:
            fc += fc * chi * delta_rate / v
    return fc if fc > 0.0 else 0.0


def contact_force_tangent(k: float, delta: float, delta_rate: float, chi: float,
                          v_in: float, floor_coef: float) -> tuple[float, float]:
    """Tangent stiffness and damping of :func:`contact_force`: ``dF/dd`` and ``dF/dd'``.

    The linear part of the exponential integrator (:mod:`rom.transient.contact_basis`).
    ``dF/dd'`` is exact; ``dF/dd`` is ``1.5 k d^0.5 (1 + chi d'/v)`` with v held (the
    floor's own ``d`` dependence, a term in ``d'``, left out), floored at 0: the two
    agree in a resting contact (``d' = 0``), and any tangent keeps the integrator
    consistent (what it leaves out is in the loads). Both 0 where the force is (clipped
    to) 0.

    Returns
    -------
    stiffness, damping : float
        [N/m], [N s/m].
    """
    root = math.sqrt(delta)
    fc = k * delta * root
    if chi <= 0.0:
        return (1.5 * k * root if fc > 0.0 else 0.0), 0.0
    v = max(v_in, floor_coef * delta * math.sqrt(root))
    if v <= 0.0:
        return (1.5 * k * root if fc > 0.0 else 0.0), 0.0
    g = 1.0 + chi * delta_rate / v
    if fc * g <= 0.0:
        return 0.0, 0.0
    return 1.5 * k * root * g, fc * chi / v


def squeeze_film_coefficients(structure: Structure, mu_pa_s: float, seat: bool
                              ) -> tuple[np.ndarray, np.ndarray]:
    """Squeeze-film coefficients of the contact strips at seat and retainer.

    Per contact point the coefficient c gives the force ``c v / h^3`` at gap h and
    closing speed v. Retainer: a long strip of width b (the overlap of reed and
    retainer widths) venting across the reed carries ``mu b^3 v / h^3`` per length, so
    ``c = mu b^3 ds``. Seat: the land is an annulus venting radially into the bore and
    the recess (outside it the plate is recessed: no film); its film pressure is the
    same over its area, ``mu K v / h^3`` with K of
    :func:`rom.structure.geometry.land_squeeze_area_factor_m2`, so ``c = mu K A`` with A
    the strip's land area. Both come as means over each point's strip
    (:mod:`rom.structure.strips`): exact strip totals, whatever the points' positions
    against the bore's and the seat's edges.

    Parameters
    ----------
    structure : Structure
        Contact points (``contact_ds_m``, ``seat_film_width3_m3``,
        ``retainer_film_width3_m3``, ``retainer_gap_m``).
    mu_pa_s : float
        Gas viscosity (0: no squeeze film).
    seat : bool
        ``contact.seat``: without a seat there is no seat film either.

    Returns
    -------
    c_seat, c_ret : numpy.ndarray
        Per contact point [N s m] (0 where there is no seat / retainer).
    """
    st = structure
    on = np.isfinite(st.retainer_gap_m)
    c_seat = (mu_pa_s * st.seat_film_width3_m3 * st.contact_ds_m if seat
              else np.zeros_like(st.contact_ds_m))
    c_ret = np.where(on, mu_pa_s * st.retainer_film_width3_m3 * st.contact_ds_m, 0.0)
    return c_seat, c_ret


def squeeze_film_areas(structure: Structure, seat: bool) -> tuple[np.ndarray, np.ndarray]:
    """Film areas ``A = W L`` of the contact strips at seat and retainer [m^2].

    The same widths as :func:`squeeze_film_coefficients` (the seat land's part of the
    reed width, its overlap with the retainer), times ``ds``; 0 where there is no film.
    """
    st = structure
    a_seat = (st.seat_film_width_m * st.contact_ds_m if seat
              else np.zeros_like(st.contact_ds_m))
    a_ret = np.where(np.isfinite(st.retainer_gap_m),
                     st.retainer_film_width_m * st.contact_ds_m, 0.0)
    return a_seat, a_ret


def film_force_rate(c: float, area: float, p_a: float, h: float, h_floor: float,
                    tau_min: float, closing_speed: float, force: float) -> float:
    """Rate of the film force of one strip, ``(c v / h^3 - F) / tau`` (module docstring).

    Parameters
    ----------
    c : float
        Reynolds coefficient ``mu W^3 L`` [N s m] (:func:`squeeze_film_coefficients`);
        0: no film, rate 0.
    area : float
        Film area ``W L`` [m^2] (:func:`squeeze_film_areas`).
    p_a : float
        Ambient pressure of the film [Pa].
    h : float
        Gap [m]; below ``h_floor`` the film is that at ``h_floor``.
    h_floor : float
        Gap down to which the film grows [m].
    tau_min : float
        Smallest relaxation time [s].
    closing_speed : float
        Rate at which the gap closes [m/s] (``-dh/dt``).
    force : float
        Film force [N] (> 0: pushes the surfaces apart).

    Returns
    -------
    float
        dF/dt [N/s].
    """
    if c <= 0.0:
        return 0.0
    he = max(h, h_floor)
    damping = c / (he * he * he)
    tau = max(damping * he / (p_a * area), tau_min)
    return (damping * closing_speed - force) / tau



def film_rate_energy(c: float, area: float, p_a: float, h: float, h_floor: float,
                     tau_min: float, closing_speed: float, force: float
                     ) -> tuple[float, float, float, float]:
    """:func:`film_force_rate` (the same operations: the same float) and the film's energy.

    The Maxwell element's dashpot is ``b = c / h^3`` and its spring's compliance ``C =
    tau / b`` (``h / (p_a A)``, or ``tau_min h^3 / c`` where tau is held at tau_min).
    The rate law ``tau F' = b v - F`` gives ``F v = d(C F^2 / 2)/dt + F^2 / b - C' F^2 /
    2``: the work the structure does on the film (F v, v the closing speed) is stored
    in the spring, dissipated in the dashpot, and ``C' F^2 / 2`` is brought in by the
    spring's stiffness changing with the gap (``C' = C h'/h``, three times that where
    tau is held; a term of the linearised film, of relative size ``F / (2 p_a A)``
    against F v, where a real gas has its compression work). One pass for the kernel,
    which needs all four at every evaluation.

    Parameters
    ----------
    c, area, p_a, h, h_floor, tau_min, closing_speed, force : float
        As in :func:`film_force_rate`.

    Returns
    -------
    rate, stored_j, dissipation_w, stiffness_power_w : float
        dF/dt [N/s], ``C F^2 / 2`` [J], ``F^2 / b`` [W] (>= 0) and ``C' F^2 / 2`` [W];
        zeros without a film.
    """
    if c <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    he = max(h, h_floor)
    damping = c / (he * he * he)
    tau_gas = damping * he / (p_a * area)
    tau = max(tau_gas, tau_min)
    rate = (damping * closing_speed - force) / tau
    f2_b = force * force / damping
    stored = 0.5 * tau * f2_b
    # the gap below the floor is held there: its film does not change
    if h <= h_floor:
        return rate, stored, f2_b, 0.0
    growth = -closing_speed / he if tau_gas >= tau_min else -3.0 * closing_speed / he
    return rate, stored, f2_b, stored * growth
