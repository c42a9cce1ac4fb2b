"""Bounds that tell a failed run from a result: the step budget and the lift bound.

Shared by the modal ROM (:mod:`rom.transient.simulate`) and the 1D model
(:mod:`rom.baseline.model1d`). A run that needs far more steps than its scene should
(a collapsed step) or reaches a lift no reed can (a diverged solution) ends in
:class:`rom.errors.SolveFailed`, never in a result.
"""

from __future__ import annotations

import math

from rom.scene import Scene

BUDGET_FACTOR = 10
"""The automatic step budget is this many times the steps a scene is expected to need
(:func:`rom.transient.simulate.step_budget`)."""


def contact_frequency_rad_s(scene: Scene) -> float:
    """Angular frequency of a reed strip on the Hertz contact at the accepted penetration.

    Per unit reed length the contact force is ``k d^1.5`` (``contact.stiffness_n_m25``),
    its tangent stiffness ``1.5 k d^0.5``, the strip's mass ``rho t (1 + coating) b``;
    at ``d = contact.penetration_tolerance_m`` on the narrowest strip (the neck, b =
    ``reed.neck_width_m``) this is the fastest contact oscillation a run should see
    (the reference scene: 1.08e6 rad/s, next to its highest kept mode's 9.3e5).
    """
    r, c = scene.reed, scene.contact
    mass_per_length = r.density_kg_m3 * r.thickness_m * (1.0 + r.coating_mass_ratio) \
        * r.neck_width_m
    k_t = 1.5 * c.stiffness_n_m25 * c.penetration_tolerance_m ** 0.5
    return float(math.sqrt(k_t / mass_per_length))


#: the other cause of a lift beyond :func:`lift_bound_m` than divergence, said with it
#: (the stress suite found a 1e9 Pa reed without retainer or seat deflected 36 mm by
#: 0.05 bar, a static deflection, not a diverged solution)
LIFT_BOUND_LOAD_NOTE = (
    "unless the load itself deflects the reed that far: a reed without a retainer "
    "(retainer.present) or seat (contact.seat) to stop it, soft (reed.youngs_modulus_pa, "
    "reed.thickness_m) or under a large dp (the source.* keys), is outside the "
    "small-deflection model")


def lift_bound_m(scene: Scene) -> float:
    """The largest bore lift (either sign) a solution may reach: ``reed.free_length_m``.

    The structure is linear small-deflection beam bending: at a deflection of the
    length over which the reed bends its rotations are of order one radian, far outside
    the model (a retainer stops the reed at ``retainer.lift_at_bore_m``, 3 % of the
    reference reed's free length; its deflection and the contact penetration add
    micrometres). A larger lift is a diverged solution, not a motion.
    """
    return float(scene.reed.free_length_m)


