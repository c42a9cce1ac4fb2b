"""The energy balance of the 1D model (:mod:`rom.baseline.model1d`).

The model's force balance ``m(x) x'' = F_gas - b x' - F_s(x) - F_c + F_fs - F_fr`` times
``v = x'`` is a power balance. With ``d/dt(m v^2 / 2) = m v v' + m'(x) v^3 / 2``::

    P_gas + P_film_stiffness + P_mass = d/dt(E_kin + E_spring + E_contact + E_film)
                                        + b v^2 + F_fs^2 / c_fs + F_fr^2 / c_fr + P_contact

Terms (into :class:`rom.results.energy.EnergyBalance`):

- ``P_gas = F_gas v``: the gas force on the reed along its motion.
- ``E_kin = m(x) v^2 / 2`` and ``E_spring = int_0^x F_s``: ``stored_modal_j``. F_s is the
  model's own spring: linear interpolation of the static solutions (so the integral is
  exact, piecewise quadratic), ``k_lin x`` below the seat plane, held at its last value
  beyond the last static lift (as :func:`rom.baseline.model1d.simulate_1d` evaluates it).
- ``P_mass = m'(x) v^3 / 2`` (``work_mass_variation_j``): the power the non-Lagrangian
  equation ``m(x) x'' = F`` injects. Lagrange's equation of a lift-dependent mass is
  ``m x'' + m' v^2 / 2 = F`` and conserves ``E_kin``; the published model omits the
  ``m' v^2 / 2`` term, so the kinetic energy changes by this power that no force does.
  It is 0 where m is constant (below x/x_max = 2/3, where the reed does not yet align
  with the retainer) and its size is reported, not hidden in the residual.
- Contacts (seat below x = 0, the end stop beyond x_max): the elastic part ``k d^1.5``
  stores ``2/5 k d^2.5`` (``stored_contact_j``), the rest of the impact law's force
  (damping, or the elastic force the no-adhesion clip removes) ``(F_c - k d^1.5) d'`` is
  dissipated (``dissipated_contact_j``), as in :mod:`rom.transient.kernel_contact`.
- Films (one Maxwell element each for seat and retainer, ``tau F' = c v_c - F``, ``tau =
  c / k``, c and k lumped on the static shape, :func:`rom.baseline.model1d.lumped_film`):
  the dashpot dissipates ``F^2 / c`` (``dissipated_film_j``), the spring stores ``F^2 /
  (2 k)`` (``stored_film_j``) and its stiffness changing with the lift brings in
  ``(F^2 / 2) d(1/k)/dt = -(F^2 / 2) k'(x) v / k^2`` (``work_film_stiffness_j``; the
  film energy of :func:`rom.transient.contact.film_rate_energy` with the 1D model's tau).
- ``b v^2`` with b the structural part of b(x) (``dissipated_damping_j``): the films'
  part of b(x) is their dashpots above.

The works and dissipations are extra states of the Radau solve (their powers at its
stages: the same order as the solution). Those with continuous powers are not
error-controlled (atol :data:`ENERGY_ATOL_J`: the steps are those of the physical
states); the m' term and the film stiffness, whose powers jump at the lift grid's nodes,
are (:func:`energy_atol`): without it their quadratures did not converge with the
tolerance (120 bar). The stored energies come from the state at each sample, so the
residual measures how well the solution keeps the balance: it is not closed by
construction.

Left out, on purpose: the superposed retainer deflection ``x_ret = F_p / k_ret`` is
massless, lossless and does not act back on x (the model adds it to the lift
afterwards): the gas's work along it, ``int F_p dF_p / k_ret = F_p^2 / (2 k_ret)``, is its
strain energy exactly. The rig's gas volumes exchange no work with the reed's equation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rom.results.energy import EnergyBalance

if TYPE_CHECKING:
    from rom.baseline.model1d import OneDofParameters

__all__ = ["CONTROLLED", "ENERGY_ATOL_J", "I_ENERGY", "N_ENERGY", "TOLERANCE_SCALE",
           "FilmSpringSlopes", "energy_atol", "energy_balance_1d", "energy_powers",
           "mass_slope_kg_m", "solver_tolerances", "spring_potential_j"]

N_PHYSICAL = I_ENERGY = 9
"""States before the quadratures (x, v, the rig's five, the two film forces): the index
of the first quadrature state."""
E_GAS, E_DAMP, E_FILM, E_FSTIFF, E_CONT, E_MASS = range(6)
N_ENERGY = 6

ENERGY_ATOL_J = 1e10
"""Radau's atol of the quadrature states [J]: ten orders above any energy a reed holds
(uJ to mJ), so they never limit a step or a Newton iteration (not error-controlled, as
the modal kernel's ``E_*``); finite, because scipy's finite-difference Jacobian steps
each state by a multiple of atol / rtol."""

TOLERANCE_SCALE = float(np.sqrt(N_PHYSICAL / (N_PHYSICAL + N_ENERGY)))
"""Factor on rtol and on the atol of the physical and the controlled states. scipy's
Radau judges its error estimate (and Newton's corrections) by the RMS over all states of
``error / (atol + rtol |y|)``; the uncontrolled quadratures add zeros to it, which would
loosen the control of the physical states by ``1 / TOLERANCE_SCALE`` (the default 1D run
took 1613 steps instead of 1684). With this factor the norm is ``sqrt(sum / 9)`` over
the physical and the controlled states: the physical states' control is the one the
model had without the quadratures, the controlled ones add to it (only Newton's
tolerance, ``rtol^0.5``, becomes ``TOLERANCE_SCALE^0.5 = 0.88`` times tighter)."""


CONTROLLED = (E_FSTIFF, E_MASS)
"""The quadratures whose powers jump (m'(x) and the films' k'(x) are piecewise constant
on the lift grid): error-controlled, see :func:`energy_atol`."""


def energy_atol(energy_atol_j: float) -> np.ndarray:
    """Radau's atol of the quadrature states [J], ``energy_atol_j`` for :data:`CONTROLLED`.

    The powers of :data:`CONTROLLED` jump where x crosses a node of the lift grid (a
    step across one integrates them to first order only, and the physical states'
    error estimate hardly sees it: the acceleration stays continuous). Their atol is the
    energy of the lift tolerance at full stroke, ``k_lin * stroke * atol_lift`` (the
    change of the spring's energy that a lift error of atol makes there): the
    quadratures are then held to the accuracy the state is held to. The other powers
    are continuous along the solution, integrated at the method's order between steps
    the physical states choose: atol :data:`ENERGY_ATOL_J` (not error-controlled).
    """
    atol = np.full(N_ENERGY, ENERGY_ATOL_J)
    atol[list(CONTROLLED)] = energy_atol_j
    return atol


def solver_tolerances(rtol: float, physical_atol: list[float], energy_atol_j: float
                      ) -> tuple[float, list[float]]:
    """Radau's rtol and atol of the whole state: the physical states' and the
    quadratures' (:func:`energy_atol`), all scaled by :data:`TOLERANCE_SCALE`.

    Parameters
    ----------
    rtol : float
        ``run.rtol``.
    physical_atol : list of float
        atol of the :data:`N_PHYSICAL` physical states.
    energy_atol_j : float
        ``k_lin * stroke * atol_lift`` [J] (:func:`energy_atol`).
    """
    atol = np.concatenate([physical_atol, energy_atol(energy_atol_j)])
    atol[:N_PHYSICAL] *= TOLERANCE_SCALE
    atol[N_PHYSICAL + np.array(CONTROLLED)] *= TOLERANCE_SCALE
    return rtol * TOLERANCE_SCALE, [float(a) for a in atol]


def spring_potential_j(prm: OneDofParameters, k_linear: float, x: np.ndarray) -> np.ndarray:
    """``int_0^x F_s`` [J] of the model's spring, exact for its piecewise-linear F_s.

    Parameters
    ----------
    prm : OneDofParameters
        ``lift_m`` (sorted, from 0) and ``spring_force_n``.
    k_linear : float
        The slope F_s has below the seat plane [N/m].
    x : numpy.ndarray
        Bore lifts [m].
    """
    lift, force = prm.lift_m, prm.spring_force_n
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (force[1:] + force[:-1]) * np.diff(lift))])
    x = np.asarray(x, dtype=float)
    xq = np.clip(x, lift[0], lift[-1])
    i = np.clip(np.searchsorted(lift, xq, side="right") - 1, 0, len(lift) - 2)
    dx = xq - lift[i]
    span = lift[i + 1] - lift[i]
    slope = np.divide(force[i + 1] - force[i], span, out=np.zeros_like(dx), where=span > 0.0)
    inside = cum[i] + force[i] * dx + 0.5 * slope * dx * dx
    below = np.minimum(x - lift[0], 0.0)
    above = np.maximum(x - lift[-1], 0.0)
    return inside + force[0] * below + 0.5 * k_linear * below * below + force[-1] * above


def mass_slope_kg_m(prm: OneDofParameters, x: float) -> float:
    """dm/dx of the model's m(x) (linear interpolation, held outside the grid) [kg/m]."""
    lift = prm.lift_m
    if not lift[0] < x < lift[-1]:
        return 0.0
    i = int(np.searchsorted(lift, x, side="right")) - 1
    return float((prm.mass_kg[i + 1] - prm.mass_kg[i]) / (lift[i + 1] - lift[i]))


@dataclass(frozen=True)
class FilmSpringSlopes:
    """dk/dx of the seat's and the retainer's lumped film springs [N/m^2], as a callable.

    The derivative of ``k = sum p_a A s(x)^2 / h`` of
    :func:`rom.baseline.model1d.lumped_film` (the same segment of its shape
    interpolation; a strip whose gap is held at the floor has ``h' = 0``; 0 outside the
    lift grid, where lumped_film holds the lift). Built once per run
    (:meth:`build`): the right-hand side calls it at every evaluation.
    """

    lift_m: np.ndarray
    shape: np.ndarray        # (n_lift, nc) strip deflection per bore lift
    shape_slope: np.ndarray  # (n_lift - 1, nc) its slope on each lift segment [1/m]
    pa_area_seat: np.ndarray
    pa_area_ret: np.ndarray
    gap_m: np.ndarray
    retainer: bool
    h_floor_m: float

    @classmethod
    def build(cls, prm: OneDofParameters, h_floor_m: float, p_a: float) -> FilmSpringSlopes:
        """From the model's parameters, its films' gap floor and ambient pressure."""
        _, _, a_s, a_r, gap = prm.film_strips
        span = np.diff(prm.lift_m)[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            slope = np.where(span > 0.0, np.diff(prm.strip_shape, axis=0) / span, 0.0)
        return cls(prm.lift_m, prm.strip_shape, slope, p_a * a_s, p_a * a_r, gap,
                   bool(np.isfinite(gap).all()), h_floor_m)

    def __call__(self, x: float) -> tuple[float, float]:
        lift = self.lift_m
        if not lift[0] < x < lift[-1]:
            return 0.0, 0.0
        i = int(np.clip(np.searchsorted(lift, x) - 1, 0, len(lift) - 2))
        w = (x - lift[i]) / (lift[i + 1] - lift[i])
        s = (1.0 - w) * self.shape[i] + w * self.shape[i + 1]
        ds = self.shape_slope[i]
        hf = self.h_floor_m
        h = s * x
        he = np.maximum(h, hf)
        dh = (s + x * ds) * (h > hf)
        dk_s = float(np.dot(self.pa_area_seat, (2.0 * s * ds - s * s * dh / he) / he))
        if not self.retainer:
            return dk_s, 0.0
        h = self.gap_m - s * x
        he = np.maximum(h, hf)
        dh = (s + x * ds) * (h > hf)  # h' = -(s + x s'): the sign enters below
        dk_r = float(np.dot(self.pa_area_ret, (2.0 * s * ds + s * s * dh / he) / he))
        return dk_s, dk_r


def energy_powers(prm: OneDofParameters, e: dict[str, float], y: np.ndarray,
                  film_slopes: FilmSpringSlopes) -> np.ndarray:
    """The rates of the quadrature states ``y[I_ENERGY:]`` [W] (module docstring).

    Parameters
    ----------
    prm : OneDofParameters
        The model's parameters (seat and end-stop stiffness, x_max).
    e : dict
        :func:`rom.baseline.model1d.simulate_1d`'s evaluation at ``y``: ``x``, ``v``,
        ``f_fluid``, ``b`` (structural damping), ``f_seat``, ``f_end`` (contact forces),
        ``c_fs``, ``k_fs``, ``c_fr``, ``k_fr`` (lumped films).
    y : numpy.ndarray
        The state (film forces at ``I_FSEAT = 7``, ``I_FRET = 8``).
    film_slopes : FilmSpringSlopes
        The films' spring slopes.
    """
    x, v = e["x"], e["v"]
    p = np.zeros(N_ENERGY)
    p[E_GAS] = e["f_fluid"] * v
    p[E_DAMP] = e["b"] * v * v
    if x < 0.0 and prm.seat_stiffness > 0.0:
        d = -x
        p[E_CONT] += (e["f_seat"] - prm.seat_stiffness * d * np.sqrt(d)) * (-v)
    elif x > prm.x_max_m:
        d = x - prm.x_max_m
        p[E_CONT] += (e["f_end"] - prm.end_stiffness * d * np.sqrt(d)) * v
    f_s, f_r = y[7], y[8]
    dk_s, dk_r = film_slopes(x) if (
        e["c_fs"] > 0.0 or e["c_fr"] > 0.0) else (0.0, 0.0)
    if e["c_fs"] > 0.0:
        p[E_FILM] += f_s * f_s / e["c_fs"]
        p[E_FSTIFF] -= 0.5 * f_s * f_s * dk_s * v / (e["k_fs"] * e["k_fs"])
    if e["c_fr"] > 0.0:
        p[E_FILM] += f_r * f_r / e["c_fr"]
        p[E_FSTIFF] -= 0.5 * f_r * f_r * dk_r * v / (e["k_fr"] * e["k_fr"])
    p[E_MASS] = 0.5 * mass_slope_kg_m(prm, x) * v * v * v
    return p


def stored_mechanical_j(prm: OneDofParameters, k_linear: float, x: np.ndarray,
                        v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kinetic + spring energy, and the contacts' elastic energy [J], at lifts ``x`` and
    rates ``v`` (the film springs' need their forces: :func:`energy_balance_1d`)."""
    m = np.interp(np.clip(x, prm.lift_m[0], prm.lift_m[-1]), prm.lift_m, prm.mass_kg)
    stored = 0.5 * m * v * v + spring_potential_j(prm, k_linear, x)
    d_seat = np.maximum(-x, 0.0) if prm.seat_stiffness > 0.0 else np.zeros_like(x)
    d_end = np.maximum(x - prm.x_max_m, 0.0) if np.isfinite(prm.x_max_m) else np.zeros_like(x)
    contact = 0.4 * (prm.seat_stiffness * d_seat**2.5 + prm.end_stiffness * d_end**2.5)
    return stored, contact


def energy_balance_1d(prm: OneDofParameters, k_linear: float, y: np.ndarray,
                      film: np.ndarray, steps: np.ndarray | None = None) -> EnergyBalance:
    """The 1D model's :class:`~rom.results.energy.EnergyBalance` at its samples.

    Parameters
    ----------
    prm : OneDofParameters
        The model's parameters.
    k_linear : float
        F_s's slope below the seat plane [N/m].
    y : numpy.ndarray
        The state at the samples (state x samples).
    film : numpy.ndarray
        ``k_fs, k_fr`` at the samples (2 x samples; 0 where there is no film).
    steps : numpy.ndarray or None
        Lift and rate at the solver's accepted steps (2 x steps), for
        :attr:`~rom.results.energy.EnergyBalance.stored_peak_j` (without the films'
        energy, so a lower bound of the peak); None: 0, not known.
    """
    x, v = y[0], y[1]
    stored, contact = stored_mechanical_j(prm, k_linear, x, v)
    peak = 0.0
    if steps is not None and steps.size:
        s_m, s_c = stored_mechanical_j(prm, k_linear, steps[0], steps[1])
        peak = float(np.max(s_m + s_c))
    with np.errstate(divide="ignore", invalid="ignore"):
        films = [np.where(k > 0.0, 0.5 * f * f / k, 0.0)
                 for f, k in ((y[7], film[0]), (y[8], film[1]))]
    q = y[I_ENERGY:I_ENERGY + N_ENERGY]
    q = q - q[:, :1]  # from the first sample on
    return EnergyBalance(
        work_gas_j=q[E_GAS], work_film_stiffness_j=q[E_FSTIFF], stored_modal_j=stored,
        stored_contact_j=contact, stored_film_j=films[0] + films[1],
        dissipated_damping_j=q[E_DAMP], dissipated_film_j=q[E_FILM],
        dissipated_contact_j=q[E_CONT], work_mass_variation_j=q[E_MASS], stored_peak_j=peak)
