"""Contact laws shared by the modal ROM and the 1D model: one definition each.

:func:`hunt_crossley_force` is a plain function of floats: the 1D model calls it
as it is, the numba kernel (:mod:`rom.transient.kernel`) compiles it with
``njit``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from rom.scene import Scene

if TYPE_CHECKING:
    from rom.structure.bodies import Structure


def hunt_crossley_damping_s_m(scene: Scene) -> float:
    """Hunt-Crossley damping factor ``lambda`` [s/m] of the scene's contacts.

    The contact force is ``k delta^1.5 (1 + lambda delta_dot)``; the coefficient of
    restitution ``e`` at impact speed ``v_ref`` is reproduced (for e near 1) by
    ``lambda = 3 (1 - e) / (2 v_ref)``.

    Parameters
    ----------
    scene : Scene
        Its ``contact.restitution`` and ``contact.reference_velocity_m_s``.
    """
    c = scene.contact
    return 1.5 * (1.0 - c.restitution) / c.reference_velocity_m_s


def hunt_crossley_force(k: float, delta: float, lam: float, delta_rate: float) -> float:
    """Hunt-Crossley contact force ``k delta^1.5 (1 + lam delta_rate)``, never pulling.

    Parameters
    ----------
    k : float
        Contact stiffness [N/m^1.5].
    delta : float
        Penetration [m], >= 0.
    lam : float
        Damping factor [s/m] (:func:`hunt_crossley_damping_s_m`).
    delta_rate : float
        Rate of penetration [m/s] (> 0: pressing in).

    Returns
    -------
    float
        The force pushing the bodies apart [N]; 0 where the law would pull (no adhesion).
    """
    fc = k * delta * math.sqrt(delta) * (1.0 + lam * delta_rate)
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
