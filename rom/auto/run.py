"""``fidelity.auto``: choose a priori, run, check a posteriori against the next finer model.

:func:`run_auto` builds a ladder from the a priori choice of
:func:`rom.auto.choose.choose` to the scene's own fidelity, each rung the next finer
model of the one below (:func:`rom.auto.choose.finer_settings`). Each rung runs over a
short window, from when the pressure starts to rise to :data:`CHECK_WINDOW_S` later
(the first opening, whose oscillations the reduced modes and a rigid retainer change
first), and the lift at the bore axis of each rung is compared with the next one's
there. The first rung within the tolerance of its finer neighbour runs the whole scene;
a rung that fails is rejected and the next is checked in turn (each window runs once),
up to the scene's own fidelity. The result's ``stats["fidelity_auto"]`` (and the
summary's ``fidelity_auto``) holds the tolerance, the choice, one line per decision,
the checks and what ran.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from rom.auto.choose import choose, finer_settings, own_settings
from rom.auto.inputs import estimate_inputs
from rom.results.result import Result
from rom.scene import Scene

#: length of the a posteriori check's window after the pressure starts to rise [s]: the
#: first opening, where the reed lifts off, strikes the retainer or seat and oscillates
#: at its largest amplitudes (the opening oscillations of the test-rig scenes decay
#: within it); the finer model's run over it costs about a sixth of a default run
CHECK_WINDOW_S = 0.01

#: what ``fidelity.auto_tol`` is relative to, in words (the record and the CLI say it)
TOL_DEFINITION = ("RMS of the lift difference at the bore axis against the next finer "
                  "model, over that model's maximum lift (a priori: the estimated error "
                  "amplitudes of the reductions, over the quasi-static lift under the "
                  "largest pressure force)")


def forcing_start_s(scene: Scene) -> float:
    """When the scene's pressure starts to rise [s] (0 for a free oscillation)."""
    s = scene.source
    if s.kind == "test_rig":
        return s.solenoid_open_s
    if s.kind == "surge":
        return s.surge_start_s
    if s.kind == "prescribed":
        from rom.sources.arrays import source_arrays

        src = source_arrays(scene)
        dp = np.asarray(src.p0_pa) - scene.gas.ambient_pressure_pa
        if dp.max() <= 0.0:
            return 0.0
        return float(np.asarray(src.t_s)[np.argmax(dp >= 0.1 * dp.max())])
    return 0.0


def check_window_s(scene: Scene) -> float:
    """End of the a posteriori check's window: :data:`CHECK_WINDOW_S` after the pressure
    starts to rise, at most the run's duration."""
    end = forcing_start_s(scene) + CHECK_WINDOW_S
    return min(scene.run.duration_s, max(end, scene.run.output_interval_s))


def lift_difference_rel(t_s: np.ndarray, lift_m: np.ndarray, t_ref_s: np.ndarray,
                        lift_ref_m: np.ndarray) -> float:
    """RMS of ``lift - lift_ref`` on the reference's samples, over ``max |lift_ref|``."""
    x = np.interp(t_ref_s, t_s, lift_m)
    scale = float(np.max(np.abs(lift_ref_m)))
    if scale == 0.0:
        return 0.0 if np.all(x == 0.0) else math.inf
    return float(np.sqrt(np.mean((x - lift_ref_m) ** 2)) / scale)


def _simulate(scene: Scene) -> Result:
    from rom.transient.simulate import simulate_modal

    return simulate_modal(scene)


def ladder_from(scene: Scene, first: dict[str, Any], n_reed_all: int) -> list[dict[str, Any]]:
    """``first``, its next finer model, that one's, ... up to the scene's own fidelity."""
    own = own_settings(scene)
    ladder = [first]
    while ladder[-1] != own:
        ladder.append(finer_settings(scene, ladder[-1], n_reed_all))
    return ladder


def check_ladder(scene: Scene, ladder: list[dict[str, Any]], tol: float
                 ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The first rung within ``tol`` of the next over the check window, and the checks.

    Each rung runs once over the window (:func:`check_window_s`); rung i is compared
    with rung i + 1 on the samples from :func:`forcing_start_s` on
    (:func:`lift_difference_rel`). The last rung (the scene's own fidelity) is taken
    when every check fails.

    Returns
    -------
    used, checks
        The settings to run; one dict per comparison made (``model``, ``finer``,
        ``lift_rms_error_rel``, ``passed``).
    """
    t_from, window = forcing_start_s(scene), check_window_s(scene)
    windows: dict[int, Result] = {}

    def window_run(i: int) -> Result:
        if i not in windows:
            windows[i] = _simulate(scene.with_changes({**ladder[i], "run.duration_s": window}))
        return windows[i]

    checks: list[dict[str, Any]] = []
    for i in range(len(ladder) - 1):
        a, b = window_run(i), window_run(i + 1)
        ka, kb = a.t_s >= t_from, b.t_s >= t_from
        err = lift_difference_rel(a.t_s[ka], a.lift_m[ka], b.t_s[kb], b.lift_m[kb])
        checks.append({"model": _plain(ladder[i]), "finer": _plain(ladder[i + 1]),
                       "lift_rms_error_rel": err, "passed": bool(err <= tol)})
        if err <= tol:
            return ladder[i], checks
    return ladder[-1], checks


def _plain(settings: dict[str, Any]) -> dict[str, Any]:
    return {k.split(".", 1)[1]: v for k, v in settings.items()}


def _text(settings: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in settings.items())


def run_auto(scene: Scene, *, tol: float | None = None) -> Result:
    """Run ``scene`` with the cheapest fidelity that meets the tolerance.

    Parameters
    ----------
    scene : Scene
        Its fidelity is the finest considered (``fidelity.model`` must be "modal").
    tol : float, optional
        Relative lift tolerance (:data:`TOL_DEFINITION`); default
        ``fidelity.auto_tol``.

    Returns
    -------
    Result
        The run of the model used (its ``scene`` carries the fidelity that ran);
        ``stats["fidelity_auto"]`` is the record: ``tol``, ``tol_definition``,
        ``chosen`` (settings a priori), ``reasons`` and ``skipped`` (one line each),
        ``estimate_rel``, ``estimates``, ``check_window_s`` (from, to), ``checks`` (one
        per comparison: ``model``, ``finer``, ``lift_rms_error_rel``, ``passed``; empty
        when nothing was skipped), ``accepted_a_priori_choice``, ``used`` (the settings
        that ran), ``lines`` (what was skipped and why, and each check, one line each),
        ``cpu_s`` (``estimates``, ``check``, ``run``).

    Raises
    ------
    SceneError
        ``tol`` out of range, or a scene auto cannot reduce.
    rom.errors.SolveFailed
        A run failed.
    """
    from rom.scene import SceneError

    tol = scene.fidelity.auto_tol if tol is None else tol
    if not (isinstance(tol, int | float) and 0.0 < tol <= 0.5):
        raise SceneError(f"fidelity.auto_tol = {tol!r}: allowed > 0 and <= 0.5 ({TOL_DEFINITION})")
    if scene.fidelity.model != "modal":
        raise SceneError(f"fidelity.auto = true needs fidelity.model = 'modal' (the model auto "
                         f"reduces), got {scene.fidelity.model!r}")
    c0 = time.process_time()
    est = estimate_inputs(scene)
    choice = choose(scene, float(tol), est, window_share=check_window_s(scene)
                    / scene.run.duration_s)
    c1 = time.process_time()
    own = own_settings(scene)
    ladder = ladder_from(scene, choice.settings, est.reed_phi_bore.size)
    # the check windows first, then one whole run: a rejected choice costs a window,
    # not a whole run (worst case: every rung's window and the scene's own run)
    used, checks = check_ladder(scene, ladder, float(tol))
    t_from, window = forcing_start_s(scene), check_window_s(scene)
    c2 = time.process_time()
    res = _simulate(scene.with_changes(used))
    c3 = time.process_time()
    span = f"{t_from * 1e3:.1f}-{window * 1e3:.1f} ms"
    # a rejected choice's skips did not happen: its lines say so
    rejected = "" if used == choice.settings else "rejected a priori choice: "
    lines = [rejected + line for line in choice.skipped]
    for c in checks:
        verdict = "passed" if c["passed"] else "failed"
        rel = "<=" if c["passed"] else ">"
        lines.append(f"a posteriori check {verdict}: ({_text(c['model'])}) against the next "
                     f"finer ({_text(c['finer'])}) over {span}: lift RMS difference "
                     f"{c['lift_rms_error_rel']:.2e} {rel} tol {tol:.2e}")
    if not checks:
        lines.append(choice.estimates.get("kept_because")
                     or "nothing skipped: the estimates allow no reduction within the "
                        "tolerance (the scene's own fidelity ran, no check needed)")
    elif used != choice.settings:
        lines.append(f"the a priori choice was rejected: ran ({_text(_plain(used))})"
                     + (", the scene's own fidelity" if used == own else ""))
    record = {
        "tol": float(tol), "tol_definition": TOL_DEFINITION,
        "requested": _plain(own), "chosen": _plain(choice.settings),
        "reasons": list(choice.reasons), "skipped": list(choice.skipped),
        "estimate_rel": choice.estimate_rel, "estimates": choice.estimates,
        "check_window_s": [t_from, window], "checks": checks,
        "accepted_a_priori_choice": used == choice.settings,
        "used": _plain(used), "lines": lines,
        "cpu_s": {"estimates": c1 - c0, "check": c2 - c1, "run": c3 - c2},
    }
    return dataclasses.replace(res, stats={**res.stats, "fidelity_auto": _json_ready(record)})


def _json_ready(value: Any) -> Any:
    """``value`` with every non-finite float as None (the summary is strict JSON)."""
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
