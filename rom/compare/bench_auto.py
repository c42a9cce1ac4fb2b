"""``flapper bench --auto``: the time ``fidelity.auto`` saves and the error it holds.

Per scene: the scene's own fidelity ("default") and ``fidelity.auto`` at a tolerance,
each run ``repeat`` times after a warm-up run (the best counts), and each one's lift
RMS error against the full-order reference (:func:`rom.compare.bench.bench_reference`,
:func:`rom.compare.metrics.compare`). Times are CPU times of this process (the kernels
are single-threaded: on a shared machine the wall time follows the load); the default
is timed twice, its transient core alone (``rom_cpu_s`` of ``flapper bench``) and its
whole simulation (assembly from the warm set-up cache, then the core), since auto's
time is all of it: its estimates, the check windows (assembly and core each) and the
run. The figures are printed and returned as :func:`auto_bench`'s dict (the JSON).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from rom.compare.bench import bench_reference
from rom.compare.metrics import compare
from rom.results.result import Result
from rom.scene import Scene

#: the four test-rig scenes with shipped full-order references
RIG_SCENES = ("discharge-10bar", "discharge-30bar", "discharge-60bar", "discharge-120bar")


def _best(run: Callable[[], Result], repeat: int) -> tuple[Result, float, float]:
    """The result, the best CPU time of ``repeat`` runs after a warm one, and the wall
    time of that run."""
    res = run()
    cpu, wall = math.inf, math.inf
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        res = run()
        c, w = time.process_time() - c0, time.perf_counter() - w0
        if c < cpu:
            cpu, wall = c, w
    return res, cpu, wall


def auto_row(scene: Scene, tol: float, repeat: int) -> dict[str, Any]:
    """Default against ``fidelity.auto`` on one scene (see the module docstring)."""
    from rom.auto.run import run_auto
    from rom.results.oscillation import open_threshold_m
    from rom.transient.assembly import assemble
    from rom.transient.simulate import run_assembled, simulate_modal

    ref, _, _, source = bench_reference(scene, progress=False)
    thr = open_threshold_m(scene)

    def err(res: Result) -> float:
        return compare(res.t_s, res.lift_m, res.mdot_kg_s, ref,
                       open_threshold_m=thr).lift_rms_error_rel

    asm = assemble(scene)
    core, core_cpu, core_wall = _best(lambda: run_assembled(asm), repeat)
    _, total_cpu, total_wall = _best(lambda: simulate_modal(scene), repeat)
    auto_scene = scene.with_changes({"fidelity.auto": True, "fidelity.auto_tol": tol})
    res, auto_cpu, auto_wall = _best(lambda: run_auto(auto_scene), repeat)
    rec = res.stats["fidelity_auto"]
    return {
        "scene": scene.name, "reference_source": source,
        "default": {"settings": rec["requested"], "core_cpu_s": core_cpu,
                    "core_wall_s": core_wall, "total_cpu_s": total_cpu,
                    "total_wall_s": total_wall, "lift_rms_error_rel": err(core)},
        "auto": {"tol": tol, "chosen": rec["chosen"], "used": rec["used"],
                 "accepted_a_priori_choice": rec["accepted_a_priori_choice"],
                 "total_cpu_s": auto_cpu, "total_wall_s": auto_wall,
                 "cpu_split_s": rec["cpu_s"], "lift_rms_error_rel": err(res),
                 "checks": rec["checks"], "lines": rec["lines"]},
        "cpu_saved_vs_total_rel": 1.0 - auto_cpu / total_cpu,
        "cpu_saved_vs_core_rel": 1.0 - auto_cpu / core_cpu,
    }


def auto_bench(scenes: Sequence[Scene], tol: float, repeat: int = 3, *,
               json_file: str | Path | None = None, quiet: bool = False) -> dict[str, Any]:
    """Run :func:`auto_row` on each scene; print a table; optionally write the JSON.

    Parameters
    ----------
    scenes : sequence of Scene
    tol : float
        ``fidelity.auto_tol`` (> 0 and <= 0.5).
    repeat : int
        Timed runs after a warm-up run (>= 1; the best counts).
    json_file : str or Path, optional
        Write ``{"tol", "repeat", "scenes": [row, ...]}`` here.
    quiet : bool
        Print nothing.

    Returns
    -------
    dict
        The JSON.

    Raises
    ------
    ValueError
        ``repeat`` or ``tol`` out of range.
    """
    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        raise ValueError(f"repeat = {repeat!r}: must be an integer >= 1 (timed runs, the best "
                         "counts)")
    if not (isinstance(tol, float | int) and 0.0 < tol <= 0.5):
        raise ValueError(f"tol = {tol!r}: allowed > 0 and <= 0.5 (relative lift tolerance)")
    say = (lambda s: None) if quiet else (lambda s: print(s, flush=True))
    say(f"bench --auto: fidelity.auto at tol {tol:g} against each scene's own fidelity, CPU "
        f"time best of {repeat}; lift RMS error / max lift against the full-order reference")
    say(f"  {'scene':18s} {'default core':>12s} {'default all':>11s} {'auto all':>9s} "
        f"{'saved':>7s} {'err default':>11s} {'err auto':>9s}  auto ran")
    rows = []
    for sc in scenes:
        r = auto_row(sc, float(tol), repeat)
        rows.append(r)
        d, a = r["default"], r["auto"]
        used = ", ".join(f"{k}={v}" for k, v in a["used"].items())
        say(f"  {sc.name:18s} {d['core_cpu_s']:10.3f} s {d['total_cpu_s']:9.3f} s "
            f"{a['total_cpu_s']:7.3f} s {r['cpu_saved_vs_total_rel'] * 100:6.1f}% "
            f"{d['lift_rms_error_rel']:11.2e} {a['lift_rms_error_rel']:9.2e}  {used}"
            + ("" if a["accepted_a_priori_choice"] else " (a priori choice rejected)"))
    out = {"tol": float(tol), "repeat": repeat, "scenes": rows}
    if json_file is not None:
        from rom.atomic import write_json

        say(f"  wrote {write_json(json_file, out)}")
    return out
