"""Running a scene: the modal ROM's integration, and the one place that picks the model.

Every model level (the modal ROM assembled by :mod:`rom.transient.assembly`, the
published 1D model in :mod:`rom.baseline.model1d`) takes a
:class:`~rom.scene.Scene` and returns a :class:`~rom.results.result.Result`;
:func:`simulate` dispatches on ``fidelity.model``. Neither model imports this
module.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np

from rom.errors import SolveFailed
from rom.results.energy import EnergyBalance, energy_note
from rom.results.result import Result
from rom.scene import Scene
from rom.transient import layout as ly
from rom.transient.assembly import Assembled, assemble
from rom.transient.budget import (
    BUDGET_FACTOR,
    LIFT_BOUND_LOAD_NOTE,
    contact_frequency_rad_s,
    lift_bound_m,
)
from rom.transient.extrapolation import (
    extrapolation_record,
    refuse_unallowed,
    table_notes,
)

_KEYS_TO_CHANGE = ("run.rtol or run.atol_lift_m (the tolerances), run.max_step_s (a smaller "
                   "largest step), contact.stiffness_n_m25 (a softer contact makes a less "
                   "stiff system) or fidelity.reed_modes (fewer, lower modes)")


def expected_steps(asm: Assembled) -> float:
    """The steps a run of the assembled scene should need at most (an a priori figure).

    In free flight the exponential integrator takes ``run.max_step_s`` (or fewer,
    larger steps set by the forcing); near a contact the contact-step limit
    (:mod:`rom.transient.contact_step`) resolves every mode that can close the gap with
    ``omega h <= OMEGA_H``, and the contact itself oscillates at
    :func:`~rom.transient.budget.contact_frequency_rad_s`. A run in contact over its
    whole duration at the fastest of those frequencies is the most it should need at
    the default tolerance: ``duration * max(1 / max_step_s, omega / OMEGA_H)``. A
    tighter ``run.rtol`` shrinks the steps the error estimate sets (an O(h^3) estimate:
    h ~ rtol^(1/3)), so below 1e-5 the contact term grows by ``(1e-5 / rtol)^(1/3)``.
    The shipped scenes take 5 to 11 % of it (discharge-60bar: 11,760 of 172,890; 22 % before
    the contact joined the linear part, :mod:`rom.transient.contact_basis`).
    """
    from rom.transient.contact_step import OMEGA_H

    sc = asm.scene
    omega = [float(asm.st[0].max()) if asm.st[0].size else 0.0,
             float(asm.st[2].max()) if asm.st[2].size else 0.0]
    if sc.contact.seat or sc.retainer.present:
        omega.append(contact_frequency_rad_s(sc))
    tighter = max(1.0, (1e-5 / sc.run.rtol) ** (1.0 / 3.0))
    return sc.run.duration_s * max(1.0 / sc.run.max_step_s, max(omega) / OMEGA_H * tighter)


def step_budget(asm: Assembled) -> int:
    """``run.max_steps``, or when it is 0 :data:`BUDGET_FACTOR` times
    :func:`expected_steps` (plus 1000 for the start): steps, accepted and rejected,
    after which the run fails instead of running on with a collapsed step."""
    n = asm.scene.run.max_steps
    return int(n) if n > 0 else int(BUDGET_FACTOR * expected_steps(asm)) + 1000


def _check_solved(scene: Scene, t: np.ndarray, y: np.ndarray, aux: np.ndarray,
                  stats: np.ndarray, budget: int) -> None:
    """Raise SolveFailed when the kernel stopped early or left a non-finite sample."""
    from rom.transient import stop_codes as sc_

    t_end = float(stats[ly.S_TEND])
    h_min = float(stats[ly.S_HMIN])
    smallest = (f"smallest accepted step {h_min:.3g} s" if stats[ly.S_NACC] > 0
                else "no step accepted")
    where = (f"modal ROM ({scene.name}): the integration reached t = {t_end:.6g} s of "
             f"run.duration_s = {scene.run.duration_s:.6g} s")
    fail = float(stats[ly.S_FAIL])
    n_acc, n_rej = int(stats[ly.S_NACC]), int(stats[ly.S_NREJ])
    if fail in (sc_.FAIL_GAVE_UP, sc_.FAIL_NONFINITE):
        why = ("; the loads were not finite (NaN or inf) at every step size tried: an input "
               "(table, source, structure) holds NaN or inf, or the state left the range "
               "the loads are defined on" if fail == sc_.FAIL_NONFINITE else "")
        raise SolveFailed(
            f"{where} and gave up: the step size fell to {float(stats[ly.S_HFAIL]):.3g} s "
            f"after {n_rej} rejected steps ({smallest}){why}; the samples after "
            f"that are no solution. Change {_KEYS_TO_CHANGE}")
    if fail == sc_.FAIL_BUDGET:
        auto = scene.run.max_steps == 0
        raise SolveFailed(
            f"{where} and stopped at its step budget: {n_acc + n_rej} steps ({n_acc} "
            f"accepted, {n_rej} rejected; {smallest}), run.max_steps = "
            f"{scene.run.max_steps}" + (f" (automatic: {budget}, {BUDGET_FACTOR} times the "
                                        "steps the scene should need)" if auto else "")
            + f". A run needs at least run.duration_s / run.max_step_s = "
            f"{scene.run.duration_s / scene.run.max_step_s:.3g} steps in free flight and more "
            f"at contacts; far more means a collapsed step: a stiff contact "
            f"(contact.stiffness_n_m25 = {scene.contact.stiffness_n_m25:g}), a thin film "
            f"(contact.penetration_tolerance_m = {scene.contact.penetration_tolerance_m:g}) or "
            f"a tight run.rtol = {scene.run.rtol:g}. Change those or run.max_step_s, or raise "
            f"run.max_steps if the run needs the steps")
    if fail == sc_.FAIL_DIVERGED:
        lift = float(stats[ly.S_HFAIL])
        what = (f"the bore lift reached {lift:.3g} m, beyond the bound "
                f"+-{lift_bound_m(scene):.3g} m (reed.free_length_m: no small-deflection beam "
                f"gets there)" if np.isfinite(lift) else
                f"the state is not finite (bore lift {lift}) at a step that was accepted "
                f"(error control off: a fixed step)")
        raise SolveFailed(
            f"{where} and diverged: {what}; {smallest}; the samples after that are no "
            f"solution. Change {_KEYS_TO_CHANGE}; {LIFT_BOUND_LOAD_NOTE}")
    if fail != 0.0:
        raise SolveFailed(f"{where} and stopped (kernel code {fail:g}); the samples after that "
                          f"are no solution")
    if stats[ly.S_RIGOUT] > 0.0:
        raise SolveFailed(
            f"{where}: a rig volume's gas state left its equation-of-state table "
            f"(by {float(stats[ly.S_RIGOUT]):.3g} grid cells; rom.flow.volume_gas): the line "
            f"or chamber became colder, hotter or denser than the rig model covers. Check "
            f"source.line_volume_m3, source.chamber_volume_m3 and the valve areas")
    # a sample no step reached holds zeros, not a solution
    if t.size and t[-1] - t_end > 1e-9 * scene.run.output_interval_s:
        raise SolveFailed(f"{where}, but its last sample is at t = {float(t[-1]):.17g} s, "
                          "after it: no solution there (a kernel defect; please report it)")
    bad_y = ~np.isfinite(y).all(axis=1)
    bad_aux = ~np.isfinite(aux).all(axis=1)
    bad = bad_y | bad_aux
    if bad.any():
        i = int(np.argmax(bad))
        raise SolveFailed(
            f"{where}, but the state or outputs are not finite from the sample at "
            f"t = {float(t[i]):.6g} s on ({int(bad.sum())} of {t.size} samples; "
            f"{smallest}): the solution diverged. Change {_KEYS_TO_CHANGE}")


def kernel_energy(y: np.ndarray, aux: np.ndarray, nr: int, nt: int, nc: int,
                  resolution_j: float = 0.0, stored_peak_j: float = 0.0) -> EnergyBalance:
    """The energy balance from the kernel's samples (quadratures in y, stored in aux);
    ``stored_peak_j``: the kernel's largest stored energy at its steps
    (``stats[ly.S_ESTORED_MAX]``)."""
    e = y[:, ly.energy_start(nr, nt, nc):]
    return EnergyBalance(
        work_gas_j=e[:, ly.E_GAS], work_film_stiffness_j=e[:, ly.E_FSTIFF],
        stored_modal_j=aux[:, ly.A_EMODAL], stored_contact_j=aux[:, ly.A_ECONT],
        stored_film_j=aux[:, ly.A_EFILM], dissipated_damping_j=e[:, ly.E_DAMP],
        dissipated_film_j=e[:, ly.E_FILM], dissipated_contact_j=e[:, ly.E_CONT],
        resolution_j=resolution_j, stored_peak_j=stored_peak_j)


def energy_resolution_j(asm: Assembled) -> float:
    """Energy of a deflection error of ``run.atol_lift_m`` at every contact point: the
    Hertz contacts' elastic energy at that penetration, 2/5 k ds d^2.5 summed over the
    reed (the stiffest store a state error of that size fills; the reed's own strain
    energy at it is smaller by orders). The stress suite found a reed resting on its
    seat without load (stored energy 1e-20 J, integrator noise of 1e-12 m against an
    atol of 2e-10 m) warning of a residual 95 times its stored energy: 1e-18 J."""
    sc = asm.scene
    length_m = float(np.sum(asm.structure.contact_ds_m))
    return 0.4 * sc.contact.stiffness_n_m25 * length_m * sc.run.atol_lift_m ** 2.5


def _ignore_errors(work: Callable[[], object]) -> None:
    try:
        work()
    except Exception:  # noqa: BLE001, S110 - work done ahead: whoever needs it does it again
        pass


def run_assembled(asm: Assembled, *, fixed_step_s: float = 0.0,
                  alongside: Callable[[], object] | None = None,
                  global_error: bool = False) -> Result:
    """Integrate an assembled scene; ``fixed_step_s > 0`` switches error control off.

    ``global_error``: also propagate the global error estimate along the run
    (:mod:`rom.transient.expint_global`; about twice the integration's cost), reported
    as ``Result.stats["integrator_global_error_m"]``, the largest over the run of its
    bore lift. ``integrator_error_estimate_m``, the sum of the local lift estimates, is a
    global error estimate only where the dynamics does not amplify errors (a lift-off
    through a squeeze film does, 18-20 times in discharge-60bar's opening).

    ``alongside`` runs in a thread while the compiled core integrates (it holds no
    GIL, so on a free core the two run at once) and is joined before this returns:
    work done ahead of need, such as importing the plotting modules. What it raises is
    dropped (whoever needs that work does it again and meets the error there); it
    must not touch the scene's result.

    The integrator is :mod:`rom.transient.expint` (``Result.stats["integrator"]``
    says so), for the ROM and the full-order reference alike.

    ``Result.energy`` is the energy balance (:mod:`rom.results.energy`); a residual
    above its tolerance is a sentence in ``Result.stats["energy_notes"]``.

    Besides the integrator counters, ``Result.stats`` holds ``extrapolation`` (see
    :mod:`rom.transient.extrapolation`), the same as sentences in
    ``extrapolation_notes``, and ``table_mismatches`` (the accepted table/scene
    differences, a list of str).

    Raises
    ------
    rom.errors.SolveFailed
        The integrator gave up (its step fell below the kernel's floor), ran past its
        step budget (:func:`step_budget`), diverged (a bore lift beyond
        :func:`lift_bound_m`), or a sample holds a non-finite value: there is no
        result.
    """
    # numba is imported (and the kernel loaded from its cache) only when a run starts.
    from rom.transient import expint as kn

    sc = asm.scene
    budget, bound = step_budget(asm), lift_bound_m(sc)
    compile_s = 0.0
    if not kn.integrate.signatures:
        # The first call in a process compiles the kernel (or loads it from numba's
        # cache): a run of one output interval does that, so that wall_time_s is the
        # integration alone and the compile time is reported apart from it.
        t0 = time.perf_counter()
        kn.integrate(asm.y0, 0.0, sc.run.output_interval_s, sc.run.output_interval_s,
                     sc.run.rtol, asm.atol, sc.run.max_step_s, fixed_step_s, asm.par,
                     asm.st, asm.fl, asm.gs, asm.src, budget, bound)
        compile_s = time.perf_counter() - t0
    # started once the kernel is loaded: while it integrates, this thread is the only
    # one that imports
    helper = (threading.Thread(target=_ignore_errors, args=(alongside,), daemon=True,
                               name="flapper-alongside-core") if alongside is not None else None)
    if helper is not None:
        helper.start()
    try:
        par = asm.par.copy()
        par[ly.P_GLOBERR] = 1.0 if global_error else 0.0
        t0 = time.perf_counter()
        t, y, aux, stats = kn.integrate(
            asm.y0, 0.0, sc.run.duration_s, sc.run.output_interval_s, sc.run.rtol, asm.atol,
            sc.run.max_step_s, fixed_step_s, par, asm.st, asm.fl, asm.gs, asm.src, budget,
            bound)
        wall = time.perf_counter() - t0
    finally:
        if helper is not None:
            helper.join()
    _check_solved(sc, t, y, aux, stats, budget)
    nr, nt = asm.structure.n_reed_modes, asm.structure.n_retainer_modes
    ib = ly.rig_start(nr, nt)
    energy = kernel_energy(y, aux, nr, nt, int(asm.par[ly.P_NC]), energy_resolution_j(asm),
                           float(stats[ly.S_ESTORED_MAX]))
    lift_grid, dp_grid = asm.fluid.lift_grid_m, asm.fluid.dp_grid_pa
    extrapolation = extrapolation_record(
        {"lift_low": int(stats[ly.S_LIFT_BELOW_STEPS]),
         "lift_high": int(stats[ly.S_LIFT_ABOVE_STEPS]),
         "dp_high": int(stats[ly.S_DP_ABOVE_STEPS])},
        {"lift_low": float(stats[ly.S_LIFT_BELOW_MAX]),
         "lift_high": float(stats[ly.S_LIFT_ABOVE_MAX]),
         "dp_high": float(stats[ly.S_DP_ABOVE_MAX])},
        {"lift_low": float(lift_grid[0]), "lift_high": float(lift_grid[-1]),
         "dp_high": float(dp_grid[-1])})
    refuse_unallowed(extrapolation, extrapolate=sc.tables.extrapolate,
                     source_kind=sc.source.kind, where=f"modal ROM ({sc.name})")
    return Result(
        scene=sc, model="modal", t_s=t, lift_m=aux[:, ly.A_LIFT], tip_lift_m=aux[:, ly.A_TIP],
        retainer_deflection_m=aux[:, ly.A_RETB], p0_pa=aux[:, ly.A_P0], dp_pa=aux[:, ly.A_DP],
        mdot_kg_s=aux[:, ly.A_MDOT], mass_kg=y[:, ib + ly.Y_MOUT], seat_force_n=aux[:, ly.A_FSEAT],
        retainer_force_n=aux[:, ly.A_FRET], fluid_force_n=aux[:, ly.A_FFLUID],
        line_pressure_pa=aux[:, ly.A_PLINE],
        line_temperature_k=aux[:, ly.A_TLINE], chamber_temperature_k=aux[:, ly.A_TCH],
        seat_contact_points=aux[:, ly.A_NSEAT_MAX].astype(np.int32),
        retainer_contact_points=aux[:, ly.A_NRET_MAX].astype(np.int32),
        modal_reed=y[:, :nr], modal_reed_velocity=y[:, nr:2 * nr],
        modal_retainer=y[:, 2 * nr:2 * nr + nt],
        modal_retainer_velocity=y[:, 2 * nr + nt:ib],
        reed_omega_rad_s=asm.structure.reed.modes.omega_rad_s,
        retainer_omega_rad_s=(asm.structure.retainer.modes.omega_rad_s
                              if asm.structure.retainer is not None else np.zeros(0)),
        stats={
            "integrator": "exponential",
            "n_steps": int(stats[ly.S_NACC]), "n_rejected": int(stats[ly.S_NREJ]),
            "n_rhs": int(stats[ly.S_NRHS]),
            "n_basis_steps": int(stats[ly.S_NBASIS]),
            "integrator_error_estimate_m": float(stats[ly.S_ERRLIFT]),
            **({"integrator_global_error_m": float(stats[ly.S_ERRGLOB])} if global_error
               else {}),
            "max_seat_penetration_m": float(stats[ly.S_MAXPEN_SEAT]),
            "max_retainer_penetration_m": float(stats[ly.S_MAXPEN_RET]),
            "impacts_seat": int(stats[ly.S_IMP_SEAT]),
            "impacts_retainer": int(stats[ly.S_IMP_RET]),
            "table_out_of_range_steps": int(stats[ly.S_OOR]),
            "extrapolation": extrapolation,
            "extrapolation_notes": table_notes(
                extrapolation, "accepted steps", t, aux[:, ly.A_LIFT], aux[:, ly.A_DP], dp_grid,
                lift_grid, asm.fluid.mass_flow_coefficient(sc.fidelity.mass_flow)),
            "table_mismatches": list(asm.table_mismatches),
            "energy_notes": energy_note(energy, f"modal ROM ({sc.name})"),
            # a failed run raised above: "failed" is always False in a Result
            "compile_s": compile_s,
            "min_step_s": float(stats[ly.S_HMIN]), "failed": bool(stats[ly.S_FAIL]),
            "projection_scale_min": float(asm.fluid.projection_scale.min()),
            "projection_scale_max": float(asm.fluid.projection_scale.max()),
        },
        table_sha256=asm.table.file_sha256 or "",
        wall_time_s=wall, energy=energy,
    )


def simulate_modal(scene: Scene, *, alongside: Callable[[], object] | None = None,
                   global_error: bool = False) -> Result:
    """Run the scene with the modal ROM (whatever its ``fidelity.model`` says).

    :func:`rom.api.simulate` is the one place that picks the model level.
    ``alongside``: work for a thread while the core integrates; ``global_error``: also
    propagate the global error estimate (both: :func:`run_assembled`).

    Raises
    ------
    SceneError
        From :func:`rom.transient.inputs.check_scene_resources`, before the run.
    rom.errors.SolveFailed
        The integration failed (see :func:`run_assembled`).
    """
    return run_assembled(assemble(scene), alongside=alongside, global_error=global_error)
