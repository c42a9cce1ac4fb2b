"""Work-precision bench: every model level's wall time against its error, in one process.

The scene runs at several fidelities (reed modes, retainer modes, contact points,
integrator tolerances, the published 1D model), each timed (the transient core,
best of ``repeat``; setup and JIT compilation excluded) and compared with the
full-order reference (:mod:`rom.compare.full_order`) by
:func:`rom.compare.metrics.compare`. The reference is the shipped file for the
scene when its provenance matches the scene and the code, else it is computed here
(minutes); the output says which. A point is on the front when no other point costs
no more CPU time and is at least as close to the reference (and better in one, or
cheaper) in each of the figures an
engineer reads off a run: the lift (RMS lift error over max lift), the peak lift, and
the retainer's largest deflection (``retainer_deflection_error_rel``, relative to the
reference's; not counted where the reference's retainer deflects by less than
:data:`RETAINER_FIGURE_SHARE` of its max lift). The RMS lift alone does not see a
retainer with too few modes: one retainer mode matches the default's RMS lift at 60
and 120 bar (by cancelling errors, 0.98 and 0.85 x) but its deflection is 2.3 and 1.7 %
low and its peak lift 13 and 30 times further off (session 13).

"Faster" is by CPU time, printed beside the wall time: the kernels are single-threaded,
so on an idle machine their CPU time is their wall time, while on a shared one the wall
time follows the load (on 2 cores shared with a CFD batch the same run's wall time
varied by 2x between points, its CPU time by a few percent).

The Python API of ``flapper bench`` is :func:`run_bench` (as ``flapper compare``'s is
:func:`rom.compare.against.compare_with_reference`): ``rom.api`` cannot offer it, since
the comparison stage imports ``rom.api`` (``tests/test_layout.py``: no stage cycles).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rom.compare.full_order import (
    DEFAULT_SETTINGS,
    FullOrderSettings,
    provenance_matches,
    read_provenance,
    reference_file_name,
    run_full_order,
)
from rom.compare.full_order_convergence import as_reference
from rom.compare.metrics import compare
from rom.compare.reference import Reference, read_reference
from rom.results.oscillation import open_threshold_m
from rom.scene import Scene

#: a reference retainer deflection below this share of the reference's max lift gives no
#: retainer figure (NaN): the retainer is barely touched, and a relative error of a
#: deflection under 0.1 % of the lift says nothing a valve engineer reads
RETAINER_FIGURE_SHARE = 1e-3

#: the fidelities besides the scene's own: (name, scene overrides)
POINTS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("reed modes 2", {"fidelity.reed_modes": 2}),
    ("reed modes 4", {"fidelity.reed_modes": 4}),
    ("reed modes 6", {"fidelity.reed_modes": 6}),
    ("reed modes 12", {"fidelity.reed_modes": 12}),
    ("reed modes 16", {"fidelity.reed_modes": 16}),
    ("retainer modes 1", {"fidelity.retainer_modes": 1}),
    ("retainer modes 6", {"fidelity.retainer_modes": 6}),
    # around the default scene's 48 (a point equal to the default would only time noise)
    ("contact points 12", {"fidelity.contact_points": 12}),
    ("contact points 24", {"fidelity.contact_points": 24}),
    ("contact points 96", {"fidelity.contact_points": 96}),
    ("rtol x 10", {"run.rtol": 10.0, "run.atol_lift_m": 10.0}),
    ("rtol / 10", {"run.rtol": 0.1, "run.atol_lift_m": 0.1}),
    ("1D model (Radau)", {"fidelity.model": "1d"}),
)
"""``run.rtol`` and ``run.atol_lift_m`` values are factors on the scene's."""


@dataclass(frozen=True)
class BenchPoint:
    """One fidelity's wall and CPU time, errors against the full-order reference, and its
    accepted steps (a cost that does not depend on the machine's load)."""

    name: str
    settings: dict[str, Any]
    wall_s: float
    cpu_s: float
    lift_rms_error_rel: float
    peak_lift_error_rel: float
    interval_frequency_error_rel: float
    mass_error_rel: float
    n_steps: int = 0
    on_front: bool = False
    retainer_deflection_error_rel: float = math.nan

    def errors(self) -> tuple[float, float, float]:
        """The figures the front compares: RMS lift, |peak lift|, |retainer deflection|."""
        return (self.lift_rms_error_rel, abs(self.peak_lift_error_rel),
                abs(self.retainer_deflection_error_rel))


@dataclass(frozen=True)
class BenchOutput:
    """What :func:`run_bench` measured (``as_dict`` is the JSON)."""

    scene: str
    points: tuple[BenchPoint, ...]
    full_order_wall_s: float
    full_order_cpu_s: float
    reference_source: str
    default_position: str
    files: tuple[Path, ...]

    def point(self, name: str) -> BenchPoint:
        return next(p for p in self.points if p.name == name)

    def as_dict(self) -> dict[str, Any]:
        d = self.point("default")
        return {
            "scene": self.scene, "rom_wall_s": d.wall_s,
            "baseline_1d_radau_wall_s": self.point("1D model (Radau)").wall_s,
            "full_order_wall_s": self.full_order_wall_s,
            "full_order_cpu_s": self.full_order_cpu_s, "rom_cpu_s": d.cpu_s,
            "rom_lift_rms_error_rel": d.lift_rms_error_rel,
            "rom_steps": d.n_steps,
            "rom_peak_lift_error_rel": d.peak_lift_error_rel,
            "rom_interval_frequency_error_rel": d.interval_frequency_error_rel,
            "rom_mass_error_rel": d.mass_error_rel,
            "rom_retainer_deflection_error_rel": d.retainer_deflection_error_rel,
            "full_order_over_rom_wall": self.full_order_wall_s / d.wall_s,
            "reference_source": self.reference_source,
            "default_position": self.default_position,
            "points": [dataclasses.asdict(p) for p in self.points],
        }


def _settings(scene: Scene) -> dict[str, Any]:
    f, r = scene.fidelity, scene.run
    return {"model": f.model, "reed_modes": f.reed_modes, "retainer_modes": f.retainer_modes,
            "contact_points": f.contact_points, "rtol": r.rtol, "atol_lift_m": r.atol_lift_m}


def _overrides(scene: Scene, changes: dict[str, Any]) -> dict[str, Any]:
    out = dict(changes)
    for key, value in (("run.rtol", scene.run.rtol), ("run.atol_lift_m", scene.run.atol_lift_m)):
        if key in out:
            out[key] = out[key] * value
    return out


def _timed(scene: Scene, repeat: int) -> tuple[Any, float, float]:
    """The result, the best transient-core wall time of ``repeat`` runs (after a warm run)
    and the CPU time of that run (on a shared machine the wall time follows the load, the
    CPU time much less): the modal ROM's integration alone, as for the full order; the 1D
    model's run with its setup (it has no separate one)."""
    if scene.fidelity.model == "modal":
        from rom.transient.assembly import assemble
        from rom.transient.simulate import run_assembled

        asm = assemble(scene)
        run: Any = lambda: run_assembled(asm)  # noqa: E731
    else:
        from rom.baseline.model1d import simulate_1d

        run = lambda: simulate_1d(scene)  # noqa: E731
    res = run()  # compiles or loads the kernel; not timed
    best, cpu = math.inf, math.inf
    for _ in range(repeat):
        c0 = time.process_time()
        res = run()
        c1 = time.process_time() - c0
        if res.wall_time_s < best:
            best, cpu = res.wall_time_s, c1
    return res, best, cpu


def pareto_front(wall_s: Sequence[float], error: Sequence[Any]) -> list[bool]:
    """True for each point that no other point beats in time and every error.

    ``error`` holds one error per point, or a tuple of errors per point (one column per
    figure). A column that is NaN for every point is no figure and is left out; a point
    with a NaN in a kept column (or a NaN first column) is not on the front. Point j
    dominates point i when it costs no more, is no worse in any kept column, and is
    strictly better in cost or in one of them.
    """
    w = np.asarray(wall_s, dtype=float)
    e = np.asarray(error, dtype=float).reshape(w.size, -1)
    kept = ~np.all(np.isnan(e), axis=0)
    kept[0] = True
    e = e[:, kept]
    out = []
    for i in range(w.size):
        no_worse = (w <= w[i]) & np.all(e <= e[i], axis=1)
        better = (w < w[i]) | np.any(e < e[i], axis=1)
        dominated = np.any(no_worse & better)
        out.append(bool(np.all(np.isfinite(e[i])) and not dominated))
    return out


def retainer_deflection_error_rel(t_s: np.ndarray, retainer_m: np.ndarray,
                                  ref: Reference) -> float:
    """(max retainer deflection - the reference's) / the reference's, over the run's span
    within the reference's; NaN without a reference retainer series or where it deflects
    by less than :data:`RETAINER_FIGURE_SHARE` of the reference's max lift."""
    if ref.retainer_lift_m is None:
        return math.nan
    window = (ref.t_s >= t_s[0]) & (ref.t_s <= t_s[-1])
    if window.sum() < 2:
        return math.nan
    ref_max = float(np.max(ref.retainer_lift_m[window]))
    if ref_max <= RETAINER_FIGURE_SHARE * float(np.max(ref.lift_m[window])):
        return math.nan
    tw = ref.t_s[window]
    rom_max = float(np.max(retainer_m[(t_s >= tw[0]) & (t_s <= tw[-1])]))
    return (rom_max - ref_max) / ref_max


def bench_reference(scene: Scene, settings: FullOrderSettings = DEFAULT_SETTINGS,
                    progress: bool = True) -> tuple[Reference, float, float, str]:
    """The full-order reference of ``scene``: the shipped file if it matches, else computed.

    Returns
    -------
    reference, wall_s, cpu_s, source
        The integration's wall and CPU time; ``source`` says which, and why a shipped
        file was not used.
    """
    from rom.resources import tables_dir

    path = tables_dir() / "reference" / reference_file_name(scene.name)
    ok, why = provenance_matches(path, scene, settings)
    if ok:
        ref = read_reference(path)
        cpu = float(read_provenance(path).get("cpu_time_s", math.nan))
        return ref, float(ref.wall_time_s or math.nan), cpu, f"shipped file {path.name}"
    if progress:
        print(f"  full-order reference: computing it ({why})", flush=True)
    run = run_full_order(scene, settings)
    return (as_reference(run), run.result.wall_time_s, float(run.provenance["cpu_time_s"]),
            f"computed in this process ({why})")


def run_bench(scene: Scene, repeat: int = 1, *, json_file: str | Path | None = None,
              png: str | Path | None = None,
              points: Sequence[tuple[str, dict[str, Any]]] = POINTS,
              settings: FullOrderSettings = DEFAULT_SETTINGS,
              quiet: bool = False) -> BenchOutput:
    """Run every fidelity and the full-order reference; print and return the figures.

    Parameters
    ----------
    scene : Scene
        Its own fidelity is the point ``default``.
    repeat : int
        Timed runs per fidelity after a warm-up run (the best counts); >= 1.
    json_file, png : str or Path, optional
        Write :meth:`BenchOutput.as_dict` as JSON; the work-precision PNG.
    points : sequence of (name, overrides)
        The fidelities besides the default (:data:`POINTS`).
    settings : FullOrderSettings
        The reference's fidelity.
    quiet : bool
        Print nothing.

    Returns
    -------
    BenchOutput

    Raises
    ------
    ValueError
        ``repeat`` is not an integer >= 1.
    rom.errors.SolveFailed
        A run failed (nothing is reported for a failed solve).
    """
    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        raise ValueError(f"repeat = {repeat!r}: must be an integer >= 1 (timed runs per "
                         "model level, the best counts)")
    say = (lambda s: None) if quiet else (lambda s: print(s, flush=True))
    say(f"bench {scene.name}: {scene.run.duration_s * 1e3:g} ms simulated, best of {repeat}")
    ref, ref_wall, ref_cpu, source = bench_reference(scene, settings, progress=not quiet)
    say(f"  reference: full order ({source}), {ref_wall:.1f} s wall, {ref_cpu:.1f} s CPU")
    thr = open_threshold_m(scene)
    rows = []
    for name, changes in (("default", {}), *points):
        sc = scene.with_changes(_overrides(scene, changes)) if changes else scene
        res, wall, cpu = _timed(sc, repeat)
        c = compare(res.t_s, res.lift_m, res.mdot_kg_s, ref, open_threshold_m=thr)
        rows.append(BenchPoint(name, _settings(sc), wall, cpu, c.lift_rms_error_rel,
                               c.peak_lift_error_rel, c.interval_frequency_error_rel,
                               c.mass_error_rel, int(res.stats.get("n_steps", 0)),
                               retainer_deflection_error_rel=retainer_deflection_error_rel(
                                   res.t_s, res.retainer_deflection_m, ref)))
    front = pareto_front([p.cpu_s for p in rows], [p.errors() for p in rows])
    pts = tuple(dataclasses.replace(p, on_front=f) for p, f in zip(rows, front, strict=True))
    position = default_position(pts)
    files: list[Path] = []
    out = BenchOutput(scene.name, pts, ref_wall, ref_cpu, source, position, ())
    say(f"  {'fidelity':20s} {'wall/s':>8s} {'CPU/s':>7s} {'RMS lift':>9s} {'peak':>8s} "
        f"{'x_ret':>8s} {'freq':>8s} {'mass':>8s} front")
    for p in pts:
        say(f"  {p.name:20s} {p.wall_s:8.3f} {p.cpu_s:7.3f} {_pct(p.lift_rms_error_rel)} "
            f"{_pct(p.peak_lift_error_rel)} {_pct(p.retainer_deflection_error_rel)} "
            f"{_pct(p.interval_frequency_error_rel)} "
            f"{_pct(p.mass_error_rel)} {'*' if p.on_front else ''}")
    d = out.point("default")
    say(f"  full order {ref_wall:.1f} s = {ref_wall / d.wall_s:.0f} x the default ROM's "
        f"{d.wall_s:.3f} s wall (CPU: {ref_cpu:.1f} s, {ref_cpu / d.cpu_s:.0f} x); 1D Radau "
        f"{out.point('1D model (Radau)').wall_s:.3f} s")
    say(f"  default: {position}")
    if png is not None:
        from rom.compare.plots import plot_work_precision

        files.append(plot_work_precision(pts, Path(png), title=f"{scene.name}: error against "
                                         f"the full-order reference ({source.split(' (')[0]})"))
    if json_file is not None:
        from rom.atomic import write_json

        files.append(write_json(json_file, out.as_dict()))
    for f in files:
        say(f"  wrote {f}")
    return dataclasses.replace(out, files=tuple(files))


def _pct(x: float) -> str:
    return "     n/a" if math.isnan(x) else f"{x * 100:7.3f}%"


def default_position(points: Sequence[BenchPoint]) -> str:
    """Where the default sits relative to the front, in a sentence."""
    d = next(p for p in points if p.name == "default")
    if d.on_front:
        faster = [p.name for p in points if p.on_front and p.cpu_s < d.cpu_s]
        figures = "RMS lift, peak lift" + (
            " and retainer deflection" if math.isfinite(d.retainer_deflection_error_rel)
            else " (the retainer barely deflects: no retainer figure)")
        return (f"on the front (no fidelity is as cheap in CPU time and no worse in "
                f"{figures}); faster points on the front: {', '.join(faster) or 'none'}")
    # p dominates d where d is off the front of the pair
    better = [f"{p.name} ({p.lift_rms_error_rel / d.lift_rms_error_rel:.2f} x the RMS lift "
              f"error, {p.cpu_s / d.cpu_s:.2f} x the CPU time)" for p in points
              if p is not d and not pareto_front([p.cpu_s, d.cpu_s],
                                                 [p.errors(), d.errors()])[1]]
    return f"off the front: dominated by {', '.join(better)}"
