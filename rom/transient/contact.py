"""Hunt-Crossley contact law parameters shared by the modal ROM and the 1D model."""

from __future__ import annotations

from rom.scene import Scene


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
