"""Convergence of the full-order reference: its figures as each setting is refined.

Each row changes one thing against the base run (:class:`FullOrderSettings`, the
scene's element counts and contact stiffness) and reports the change of the figures
an engineer compares (max lift, RMS lift difference over max lift, the first
oscillation interval's frequency, the mass through the valve), all by
:func:`rom.compare.metrics.compare` with the base run as the reference: one
implementation of the metrics.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rom.compare.full_order import (
    DEFAULT_SETTINGS,
    FullOrderRun,
    FullOrderSettings,
    run_full_order,
)
from rom.compare.metrics import compare
from rom.compare.reference import Reference
from rom.results.oscillation import open_threshold_m, oscillation_intervals
from rom.scene import Scene


@dataclass(frozen=True)
class ConvergenceRow:
    """One refinement against the base run (relative changes; the base row has zeros).

    Attributes
    ----------
    change : str
        What was changed.
    max_lift_m, first_interval_hz, mass_kg : float
        The run's own figures.
    peak_lift_change_rel, lift_rms_change_rel, first_interval_change_rel, mass_change_rel
        Against the base run.
    wall_s : float
    n_steps : int
    """

    change: str
    max_lift_m: float
    first_interval_hz: float
    mass_kg: float
    peak_lift_change_rel: float
    lift_rms_change_rel: float
    first_interval_change_rel: float
    mass_change_rel: float
    wall_s: float
    n_steps: int


def as_reference(run: FullOrderRun) -> Reference:
    """A full-order run as a :class:`Reference` (what the metrics compare against)."""
    r = run.result
    return Reference(name=f"full-order {run.scene.name}", t_s=r.t_s, lift_m=r.lift_m,
                     retainer_lift_m=r.retainer_deflection_m, p0_pa=r.p0_pa, dp_pa=r.dp_pa,
                     mdot_kg_s=r.mdot_kg_s, wall_time_s=r.wall_time_s)


def first_interval_hz(t_s: np.ndarray, lift_m: np.ndarray, threshold_m: float) -> float:
    """The first oscillation interval's frequency (the run summary's analysis); NaN without."""
    iv = oscillation_intervals(t_s, lift_m, threshold_m)
    return float(iv.freq_hz[0]) if iv.freq_hz.size else float("nan")


def refinements(scene: Scene, base: FullOrderSettings
                ) -> list[tuple[str, Scene, FullOrderSettings]]:
    """The runs of the study: base; tolerances and largest step halved; elements doubled;
    contact points doubled; contact stiffness doubled and halved."""
    r = dataclasses.replace
    k = scene.contact.stiffness_n_m25
    return [
        ("base", scene, base),
        ("rtol, atol, max step / 2", scene,
         r(base, rtol=base.rtol / 2, atol_lift_m=base.atol_lift_m / 2,
           max_step_s=base.max_step_s / 2)),
        ("elements x 2 (reed, retainer)",
         scene.with_changes({"reed.elements": 2 * scene.reed.elements,
                             "retainer.elements": 2 * scene.retainer.elements}), base),
        ("contact points x 2", scene, r(base, contact_points=2 * base.contact_points)),
        ("contact stiffness x 2", scene.with_changes({"contact.stiffness_n_m25": 2 * k}), base),
        ("contact stiffness / 2", scene.with_changes({"contact.stiffness_n_m25": k / 2}), base),
    ]


def convergence_study(scene: Scene, base: FullOrderSettings = DEFAULT_SETTINGS,
                      progress: Callable[[str], None] | None = None) -> list[ConvergenceRow]:
    """Run the base and each refinement (:func:`refinements`) and compare them.

    Parameters
    ----------
    scene : Scene
    base : FullOrderSettings
    progress : callable, optional
        Called with a line after each run.

    Returns
    -------
    list of ConvergenceRow
    """
    thr = open_threshold_m(scene)
    rows: list[ConvergenceRow] = []
    ref: Reference | None = None
    for change, sc, settings in refinements(scene, base):
        run = run_full_order(sc, settings)
        res = run.result
        if ref is None:
            ref = as_reference(run)
        c = compare(res.t_s, res.lift_m, res.mdot_kg_s, ref, open_threshold_m=thr)
        f1 = first_interval_hz(res.t_s, res.lift_m, thr)
        f1_ref = first_interval_hz(ref.t_s, ref.lift_m, thr)
        mass = float(np.trapezoid(res.mdot_kg_s, res.t_s))
        rows.append(ConvergenceRow(
            change=change, max_lift_m=float(res.lift_m.max()), first_interval_hz=f1,
            mass_kg=mass, peak_lift_change_rel=c.peak_lift_error_rel,
            lift_rms_change_rel=c.lift_rms_error_rel,
            first_interval_change_rel=f1 / f1_ref - 1.0, mass_change_rel=c.mass_error_rel,
            wall_s=res.wall_time_s, n_steps=int(res.stats["n_steps"])))
        if progress is not None:
            progress(format_row(rows[-1]))
    return rows


HEADER = ("| change | max lift / mm | first interval / Hz | mass / g | d peak lift | "
          "RMS d lift / max lift | d first interval | d mass | wall / s | steps |\n"
          "|---|---|---|---|---|---|---|---|---|---|")


def format_row(r: ConvergenceRow) -> str:
    """One Markdown table row (relative changes as fractions, 2 digits)."""
    return (f"| {r.change} | {r.max_lift_m * 1e3:.5f} | {r.first_interval_hz:.1f} | "
            f"{r.mass_kg * 1e3:.5f} | {r.peak_lift_change_rel:+.1e} | "
            f"{r.lift_rms_change_rel:.1e} | {r.first_interval_change_rel:+.1e} | "
            f"{r.mass_change_rel:+.1e} | {r.wall_s:.1f} | {r.n_steps} |")
