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
    of the 60 bar run took 57 times the steps without a floor). The law uses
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
    d15 = delta * math.sqrt(delta)
    v = max(v_in, floor_coef * delta ** 1.25)
    fc = k * d15
    if v > 0.0:
        fc += fc * chi * delta_rate / v
    return fc if fc > 0.0 else 0.0


def squeeze_film_coefficients(structure: Structure, mu_pa_s: float, seat: bool
                              ) -> tuple[np.ndarray, np.ndarray]:
    """Squeeze-film coefficients of the contact strips at seat and retainer.

    A long strip of width b at gap h moving at v carries a force per length of
    ``mu b^3 v / h^3``; per contact point the coefficient is ``mu b^3 ds`` (force
    = coefficient x v / h^3), with b the part of the reed width on the valve plate
    (seat) or under the retainer. Where the bore splits the plate part into two
    lands, each is such a strip of width b/2.

    Parameters
    ----------
    structure : Structure
        Contact points (``contact_ds_m``, ``contact_width_m``, ``plate_fraction``,
        ``retainer_gap_m``, ``retainer_width_m``).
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
    plate = st.plate_fraction if seat else np.zeros_like(st.plate_fraction)
    # Where the bore cuts a strip (0 < plate fraction < 1) the plate part is two lands of
    # half that width, one each side of the bore (the reed is centred on it), each
    # venting into the bore and outwards: Reynolds gives 2 mu (b/2)^3 = mu b^3 / 4.
    lands = np.where((plate > 0.0) & (plate < 1.0), 0.25, 1.0)
    c_seat = mu_pa_s * lands * (plate * st.contact_width_m) ** 3 * st.contact_ds_m
    c_ret = np.where(np.isfinite(st.retainer_gap_m),
                     mu_pa_s * np.minimum(st.contact_width_m, st.retainer_width_m) ** 3
                     * st.contact_ds_m, 0.0)
    return c_seat, c_ret
