"""The energy balance of a run: work of the gas against stored and dissipated energy.

Every term is a time series at the run's samples [J]:

    W_gas + W_film_stiffness [+ W_mass] = (E_stored - E_stored(0)) + D_damping + D_film
                                          + D_contact

``E_stored`` is the kinetic and strain energy of reed and retainer (the modal energy,
``(qdot^2 + omega^2 q^2) / 2`` per mass-normalised mode), the contact laws' elastic part
while in contact (``2/5 k d^2.5`` per point) and the squeeze films' gas springs (``C F^2
/ 2`` per strip, :func:`rom.transient.contact.film_rate_energy`). ``D_*`` are dissipated: by
modal damping (``2 zeta omega qdot^2``), by the films' dashpots (``F^2 / b``), by the
contact laws' damping part. ``W_film_stiffness`` is the work the film springs' gap-
dependent stiffness brings in (a term of the linearised film model). In the modal ROM
the works and dissipations are quadrature states of the integrator
(:mod:`rom.transient.layout`, ``E_*``), integrated with its stages and order (the gas's
work by parts, :mod:`rom.transient.energy_kernel`), and the stored energies come from
the state at each sample; so the residual measures how well the integrator keeps the
physics' balance (it is not closed by construction). The rigid-disk model integrates the
gas's work along its solver's dense output (:mod:`rom.baseline.rigid_disk`). The 1D
model integrates its powers as extra states of its Radau solve
(:mod:`rom.baseline.energy1d`), and has one more term, ``W_mass``
(``work_mass_variation_j``): the power ``m'(x) v^3 / 2`` its non-Lagrangian equation
``m(x) x'' = F`` injects (None, i.e. absent, for the other models).

The modal damping's dissipation: the three-node quadrature of ``2 zeta omega qdot^2``
where a mode moves little within a step (``omega h <= 0.25``); above, where that
quadrature would resolve it only to the order of the mode's ringing energy, exactly
from the step's own solution (:mod:`rom.transient.damping_energy`). Known limit: in
steps of the contact basis (a touching contact's tangent in the integrator's linear
part, :mod:`rom.transient.contact_basis`) the modes are coupled and the quadrature is
used at every ``omega h``; in the shipped scenes such ringing holds a small part of the
energy.

Tolerance :data:`ENERGY_TOLERANCE_REL`: the residual relative to the largest stored
energy of the run. Why 1e-3 (issue 15's requirement): the energy is quadratic in the
amplitude, so an energy error of 1e-3 of the peak is an amplitude error of 5e-4 of the
largest amplitude, a twentieth of the rig's 1 % reproducibility of lift
(/work/shared/reference/valve_facts.md): below it a run cannot be told from a balanced
one by the measurement; above it the integrator (or a force law) makes or loses energy
that no physical term accounts for, and the run says so in a warning.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

__all__ = ["ENERGY_SERIES", "ENERGY_TOLERANCE_REL", "OPTIONAL_ENERGY_SERIES", "EnergyBalance",
           "energy_note", "energy_summary"]

ENERGY_TOLERANCE_REL = 1e-3
"""Largest energy residual relative to the largest stored energy before a run warns."""


@dataclass(frozen=True)
class EnergyBalance:
    """The energy terms of a run at its samples [J] (module docstring).

    Attributes
    ----------
    work_gas_j : numpy.ndarray
        Work of the gas on the reed since the start.
    work_film_stiffness_j : numpy.ndarray
        Work brought in by the film springs' gap-dependent stiffness.
    stored_modal_j, stored_contact_j, stored_film_j : numpy.ndarray
        Kinetic + strain energy of reed and retainer; elastic energy of the contacts;
        energy of the film springs.
    dissipated_damping_j, dissipated_film_j, dissipated_contact_j : numpy.ndarray
        Dissipated since the start by modal damping, the film dashpots, the contacts.
    work_mass_variation_j : numpy.ndarray or None
        The 1D model's ``int m'(x) v^3 / 2 dt``: the power its equation ``m(x) x'' = F``
        (not Lagrange's ``m x'' + m' v^2 / 2 = F``) injects into ``m v^2 / 2``; None for
        models with a constant mass matrix.
    resolution_j : float
        Energy of a state error at the integrator's absolute tolerance [J]: the smallest
        scale of the relative residual (:meth:`residual_rel`); 0 = none.
    stored_peak_j : float
        The largest stored energy at the model's own steps [J] (the samples may miss it:
        an output interval longer than the motion; the 1D model's counts its mechanical
        and contact energy, a lower bound); 0 = not known.
    """

    work_gas_j: np.ndarray
    work_film_stiffness_j: np.ndarray
    stored_modal_j: np.ndarray
    stored_contact_j: np.ndarray
    stored_film_j: np.ndarray
    dissipated_damping_j: np.ndarray
    dissipated_film_j: np.ndarray
    dissipated_contact_j: np.ndarray
    work_mass_variation_j: np.ndarray | None = None
    #: energy of a state error at the integrator's absolute tolerance [J]: the smallest
    #: scale of the relative residual (:meth:`residual_rel`); 0 = none
    resolution_j: float = 0.0
    #: the largest stored energy at the model's own steps [J]; 0 = not known
    stored_peak_j: float = 0.0

    @property
    def stored_j(self) -> np.ndarray:
        """All stored energy [J]."""
        return self.stored_modal_j + self.stored_contact_j + self.stored_film_j

    @property
    def residual_j(self) -> np.ndarray:
        """Work in minus (change of stored + dissipated) [J]; 0 for an exact solution."""
        stored = self.stored_j
        work = self.work_gas_j + self.work_film_stiffness_j
        if self.work_mass_variation_j is not None:
            work = work + self.work_mass_variation_j
        return (work - (stored - stored[0]) - self.dissipated_damping_j
                - self.dissipated_film_j - self.dissipated_contact_j)

    def residual_rel(self) -> float:
        """max over time of |residual| / the largest stored energy of the run.

        The largest stored energy is that of the samples or, where the model's own steps
        saw more (:attr:`stored_peak_j`: samples sparser than the motion), that: found by
        the stress suite, a 0.2 ms surge sampled once a second gave 7e18 of the 2e-30 J
        its last sample stored. The scale is at least :attr:`resolution_j`: a reed resting
        on its seat without load stores only the integrator's noise (1e-20 J at a picometre), and
        a residual of that noise's size is no energy the run made. Where nothing was
        ever stored the scale is the largest of the work and dissipation terms
        instead; 0 when all are zero.
        """
        res = float(np.max(np.abs(self.residual_j))) if self.residual_j.size else 0.0
        scale = float(np.max(self.stored_j)) if self.stored_j.size else 0.0
        scale = max(scale, self.stored_peak_j, self.resolution_j)
        if scale <= 0.0:
            terms = (self.work_gas_j, self.work_film_stiffness_j, self.dissipated_damping_j,
                     self.dissipated_film_j, self.dissipated_contact_j,
                     self.work_mass_variation_j)
            scale = max((float(np.max(np.abs(a))) for a in terms if a is not None and a.size),
                        default=0.0)
        return res / scale if scale > 0.0 else 0.0

    def series(self) -> dict[str, np.ndarray]:
        """The series by name (the result file's ``energy`` group): the eight of
        :data:`ENERGY_SERIES`, and those of :data:`OPTIONAL_ENERGY_SERIES` the run has."""
        out = {name: getattr(self, name) for name in ENERGY_SERIES}
        out.update({name: getattr(self, name) for name in OPTIONAL_ENERGY_SERIES
                    if getattr(self, name) is not None})
        return out


ENERGY_SERIES = ("work_gas_j", "work_film_stiffness_j", "stored_modal_j", "stored_contact_j",
                 "stored_film_j", "dissipated_damping_j", "dissipated_film_j",
                 "dissipated_contact_j")
OPTIONAL_ENERGY_SERIES = ("work_mass_variation_j",)
"""Series only some models have (None in :class:`EnergyBalance` where absent)."""
assert set(ENERGY_SERIES) | set(OPTIONAL_ENERGY_SERIES) | {"resolution_j", "stored_peak_j"} == {
    f.name for f in fields(EnergyBalance)}


def energy_summary(eb: EnergyBalance) -> dict[str, float]:
    """The summary's energy keys: the residual, and each term's total at the run's end [J].

    ``energy_residual_rel`` (:meth:`EnergyBalance.residual_rel`), ``energy_work_gas_j``,
    ``energy_work_film_stiffness_j``, ``energy_dissipated_damping_j``,
    ``energy_dissipated_film_j``, ``energy_dissipated_contact_j``,
    ``energy_stored_change_j`` (end minus start) and ``energy_stored_max_j`` (the scale of
    the relative residual); with the 1D model also ``energy_work_mass_variation_j`` (the
    work of its m'(x) term) and ``energy_work_mass_variation_abs_max_j`` (the largest
    magnitude of that term's running total: it changes sign between opening and closing).
    """
    stored = eb.stored_j
    extra = {}
    if eb.work_mass_variation_j is not None:
        extra = {"energy_work_mass_variation_j": float(eb.work_mass_variation_j[-1]),
                 "energy_work_mass_variation_abs_max_j":
                     float(np.max(np.abs(eb.work_mass_variation_j)))}
    return {
        "energy_residual_rel": eb.residual_rel(),
        "energy_work_gas_j": float(eb.work_gas_j[-1]),
        "energy_work_film_stiffness_j": float(eb.work_film_stiffness_j[-1]),
        "energy_dissipated_damping_j": float(eb.dissipated_damping_j[-1]),
        "energy_dissipated_film_j": float(eb.dissipated_film_j[-1]),
        "energy_dissipated_contact_j": float(eb.dissipated_contact_j[-1]),
        "energy_stored_change_j": float(stored[-1] - stored[0]),
        "energy_stored_max_j": float(np.max(stored)),
        **extra,
    }


def energy_note(eb: EnergyBalance, where: str) -> list[str]:
    """The warning (one sentence in a list) when the residual exceeds the tolerance, else []."""
    rel = eb.residual_rel()
    if rel <= ENERGY_TOLERANCE_REL:
        return []
    i = int(np.argmax(np.abs(eb.residual_j)))
    return [f"energy balance of {where} does not close: residual {rel:.3g} of the largest "
            f"stored energy (tolerance {ENERGY_TOLERANCE_REL:g}; largest at sample {i}): "
            f"the integration made or lost energy that no physical term accounts for; "
            f"tighten run.rtol or run.atol_lift_m"]
