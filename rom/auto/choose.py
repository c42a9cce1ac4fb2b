"""The a priori choice of ``fidelity.auto``: the cheapest reductions the estimates allow.

The scene's own fidelity (``fidelity.reed_modes``, ``fidelity.retainer``,
``fidelity.retainer_modes``) is the finest model auto considers: it only removes what
the estimates of :mod:`rom.auto.estimates` say the scene does not need. The
tolerance ``tol`` (``fidelity.auto_tol``) is a relative lift error: the RMS of the lift
difference at the bore axis against the next finer model, over its maximum lift.
Half of it goes to the retainer (out of reach: rigid at no error; else rigid if its
deflection is small enough, or fewer retainer modes), the rest (whatever the retainer
leaves) to the reed's modes (the larger of the modal-truncation estimate and, where the
reed reaches the retainer, the held-lift estimate); the estimated errors of the
reductions made add up to at most ``tol``. The reductions are then weighed against
the cost of their a posteriori check (:func:`rom.auto.estimates.reduction_pays`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rom.auto.estimates import (
    fewest_modes,
    held_lift_errors,
    reduction_pays,
    relative_cost,
    retainer_clearance_m,
    rigid_retainer_error,
    truncation_errors,
)
from rom.auto.inputs import EstimateInputs
from rom.scene import Scene

#: the fidelity keys auto sets
AUTO_KEYS = ("fidelity.reed_modes", "fidelity.retainer", "fidelity.retainer_modes")


@dataclass(frozen=True)
class Choice:
    """A fidelity auto chose, with one line per decision.

    Attributes
    ----------
    settings : dict
        The :data:`AUTO_KEYS` and their values (scene overrides).
    reasons : tuple of str
        One line per decision: what was skipped (or kept) and why.
    skipped : tuple of str
        The lines of ``reasons`` that skip something.
    estimate_rel : float
        The sum of the a priori error estimates of the reductions made.
    estimates : dict
        The numbers the decisions rest on (SI), for the record.
    """

    settings: dict[str, Any]
    reasons: tuple[str, ...]
    skipped: tuple[str, ...]
    estimate_rel: float
    estimates: dict[str, Any] = field(default_factory=dict)


def own_settings(scene: Scene) -> dict[str, Any]:
    """The scene's own values of :data:`AUTO_KEYS`."""
    f = scene.fidelity
    return {"fidelity.reed_modes": f.reed_modes, "fidelity.retainer": f.retainer,
            "fidelity.retainer_modes": f.retainer_modes}


def _text(settings: dict[str, Any]) -> str:
    return ", ".join(f"{k.split('.', 1)[1]}={v}" for k, v in settings.items())


def _modes(kept: int, of: int) -> str:
    return f"mode {of}" if kept + 1 == of else f"modes {kept + 1}-{of}"


def _n_or_all(n: int, n_all: int) -> int:
    return n_all if n == 0 else min(n, n_all)


def choose(scene: Scene, tol: float, est: EstimateInputs,
           window_share: float | None = None) -> Choice:
    """The cheapest fidelity whose estimated lift error stays within ``tol``.

    With ``window_share`` (the a posteriori check window over the run's duration) the
    reductions are made only where they and their check cost less than the scene's own
    run (:func:`rom.auto.estimates.reduction_pays`); else the scene's own fidelity is
    the choice, and a line says so.

    Parameters
    ----------
    scene : Scene
        Its fidelity is the finest considered.
    tol : float
        Relative lift tolerance (see the module docstring), > 0.
    est : EstimateInputs
        From :func:`rom.auto.inputs.estimate_inputs`.
    window_share : float, optional
        The check window's share of the run; None: the check's cost is not weighed.

    Returns
    -------
    Choice
    """
    own = own_settings(scene)
    out = dict(own)
    reasons: list[str] = []
    skipped: list[str] = []

    def skip(line: str) -> None:
        """A reduction made: a reason, and a line of what was skipped."""
        reasons.append(line)
        skipped.append(line)

    used = 0.0
    lift = est.lift_ref_m
    f_n = est.force_max_n
    record: dict[str, Any] = {
        "dp_max_pa": est.forcing.dp_max_pa, "dp_max_from": est.forcing.how,
        "rise_s": est.forcing.rise_s, "force_max_n": f_n, "lift_ref_m": lift,
        "k_bore_n_m": est.k_bore_n_m, "impact_duration_s": est.contact_s}

    # retainer: out of reach, or its deflection small against the lift
    flexible = scene.retainer.present and scene.fidelity.retainer == "flexible"
    clearance = retainer_clearance_m(est.deflection_per_n, est.gap_m, f_n)
    record["retainer_clearance_m"] = clearance
    reached = clearance <= 0.0
    if not scene.retainer.present:
        reasons.append("retainer: none in the scene (retainer.present = false)")
    elif not flexible:
        reasons.append("retainer: rigid already (fidelity.retainer = rigid)")
    elif not reached:
        out["fidelity.retainer"] = "rigid"
        line = (f"skipped the retainer's modes (rigid retainer, whose contact cannot close): "
                f"the reed never reaches it, twice its static deflection under the largest "
                f"pressure force {f_n:.3g} N leaves {clearance * 1e6:.1f} um at every contact "
                f"point")
        skip(line)
    else:
        e_rigid = rigid_retainer_error(f_n, est.k_retainer_n_m, lift)
        record["rigid_retainer_error_rel"] = e_rigid
        if e_rigid <= 0.5 * tol:
            out["fidelity.retainer"] = "rigid"
            used += e_rigid
            line = (f"skipped the retainer's flexibility (rigid retainer): its deflection "
                    f"F/k_ret <= {f_n / est.k_retainer_n_m * 1e6:.2f} um is {e_rigid:.2e} of "
                    f"the lift {lift * 1e3:.3f} mm, within half the tolerance {0.5 * tol:.2e}")
            skip(line)
        else:
            n_all = est.retainer_psi_bore.size
            n_own = _n_or_all(scene.fidelity.retainer_modes, n_all)
            err_t = truncation_errors(est.retainer_psi_bore, est.retainer_omega_rad_s,
                                      est.forcing.rise_s, est.contact_s) * e_rigid
            n_t = fewest_modes(err_t, 0.5 * tol, n_own)
            used += float(err_t[n_t - 1])
            out["fidelity.retainer_modes"] = n_t if n_t < n_all else 0
            head = (f"retainer kept flexible: its deflection (<= {e_rigid:.2e} of the lift) "
                    f"exceeds half the tolerance {0.5 * tol:.2e}")
            if n_t < n_own:
                line = (f"skipped retainer {_modes(n_t, n_own)}: {head}; modes above "
                        f"{est.retainer_omega_rad_s[n_t - 1] / (2 * math.pi):.0f} Hz respond "
                        f"quasi-statically, static-correction estimate {err_t[n_t - 1]:.2e}")
                skip(line)
            else:
                reasons.append(f"{head}; all {n_own} of its modes kept (estimate of dropping "
                               f"one: {err_t[n_own - 2] if n_own > 1 else math.inf:.2e})")

    # reed modes: forcing bandwidth (rise time) and impacts (contact duration)
    budget = tol - used
    n_all = est.reed_phi_bore.size
    n_own = _n_or_all(scene.fidelity.reed_modes, n_all)
    err = truncation_errors(est.reed_phi_bore, est.reed_omega_rad_s, est.forcing.rise_s,
                            est.contact_s)[:n_own]
    record["reed_truncation_error_rel"] = [float(e) for e in err]
    held = ""
    if reached:
        # held on the retainer at the pressure peak: the kept modes must carry the
        # shortened bending length (a penalty of 1e4 k_bore: 1e-4 of the lift)
        wrap = held_lift_errors(est.reed_omega_rad_s, est.reed_phi_bore, est.reed_phi_contact,
                                est.gap_m, f_n, n_own, 1e4 * est.k_bore_n_m)
        record["reed_held_lift_error_rel"] = [float(e) for e in wrap]
        err = np.maximum(err, wrap)
        held = "held"
    n = fewest_modes(err, budget, n_own)
    parts = [f"a load rising in {est.forcing.rise_s * 1e3:.2f} ms"
             if math.isfinite(est.forcing.rise_s) else "no pressure load",
             f"impacts of {est.contact_s * 1e6:.1f} us" if math.isfinite(est.contact_s)
             else "no impacts"]
    why = (" and ".join(parts)
           + (", and of the reed held on the retainer (static contact solution)" if held
              else ""))
    if n < n_own:
        used += float(err[n - 1])
        out["fidelity.reed_modes"] = n
        line = (f"skipped reed {_modes(n, n_own)} (above "
                f"{est.reed_omega_rad_s[n - 1] / (2 * math.pi):.0f} Hz): their share of the "
                f"lift under {why} is estimated at {err[n - 1]:.2e}, within {budget:.2e}")
        skip(line)
    else:
        reasons.append(f"reed modes: all {n_own} kept (under {why}, dropping one is estimated "
                       f"at {err[n_own - 2] if n_own > 1 else math.inf:.2e} > {budget:.2e})")

    # the 1D model and the mass-flow law: reported, never chosen (see the lines)
    one_mode = float(err[0])
    enough = one_mode <= budget and out["fidelity.retainer"] != "flexible"
    reasons.append(
        "1D model: " + (f"enough by estimate (one-mode error {one_mode:.2e})" if enough
                        else f"not enough (one-mode error {one_mode:.2e} against "
                        f"{budget:.2e}" + (", flexible retainer needed)"
                                           if out["fidelity.retainer"] == "flexible" else ")"))
        + "; not chosen: the published 1D model (scipy Radau, a Python right-hand side) "
          "costs several times the compiled modal ROM")
    reasons.append("mass-flow law: kept; rom.flow has no incompressible law to switch to "
                   "(both laws are table lookups of the same cost)")
    reasons.append(f"contact points: kept at {scene.fidelity.contact_points} (no a priori "
                   "estimate)")
    if window_share is not None and out != own:
        n_reed = est.reed_phi_bore.size
        finer = finer_settings(scene, out, n_reed)
        costs = [relative_cost(_n_or_all(x["fidelity.reed_modes"], n_reed),
                               0 if x["fidelity.retainer"] == "rigid" or not scene.retainer.present
                               else _n_or_all(x["fidelity.retainer_modes"],
                                              est.retainer_psi_bore.size))
                 for x in (own, out, finer)]
        record["relative_costs_own_chosen_finer"] = costs
        if not reduction_pays(costs[0], costs[1], costs[2], window_share):
            line = (f"skipped nothing: the reductions the estimates allow ({_text(out)}) would "
                    f"save less than their check costs (relative cost {costs[1]:.2f} plus the "
                    f"check of {window_share:.2f} of the run against {costs[0]:.2f} for the "
                    f"scene's own)")
            record["kept_because"] = line
            return Choice(own, (*reasons, line), (), 0.0, record)
    return Choice(out, tuple(reasons), tuple(skipped), used, record)


def finer_settings(scene: Scene, settings: dict[str, Any], n_reed_all: int) -> dict[str, Any]:
    """The next finer model: every reduction of ``settings`` one step back towards the
    scene's own fidelity (reed modes n -> max(n + 2, 3n/2), at most the scene's own or
    all ``n_reed_all``; a rigid retainer flexible again, retainer modes back to the
    scene's)."""
    own = own_settings(scene)
    out = dict(settings)
    n = settings["fidelity.reed_modes"]
    n_own = _n_or_all(own["fidelity.reed_modes"], n_reed_all)
    if n != own["fidelity.reed_modes"]:
        step = max(n + 2, int(np.ceil(1.5 * n)))
        out["fidelity.reed_modes"] = step if step < n_own else own["fidelity.reed_modes"]
    out["fidelity.retainer"] = own["fidelity.retainer"]
    out["fidelity.retainer_modes"] = own["fidelity.retainer_modes"]
    return out
