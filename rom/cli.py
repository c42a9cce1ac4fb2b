"""``flapper`` command line: argument parsing and printing over :mod:`rom.api`.

    flapper run [SCENE] [--set K=V ...] [--out DIR] [--summary-json FILE] [--vtk]
                [--uncertainty] [--tol TOL]
    flapper modes [SCENE] [--set K=V ...] [--json FILE] [--plot] [--vtk]
    flapper scenes
    flapper bench [SCENE] [--set K=V ...] [--repeat N] [--json FILE] [--png FILE]
                  [--auto [--tol TOL]]
    flapper tables build|show|trim|merge ...
    flapper sweep [SCENE] [--grid KEY=V1,V2,... ...] [--list FILE] [--jobs N] --out FILE
                  [--scheduler ADDRESS]

Nothing heavy is imported at start-up (``flapper --help`` stays well under a
second): each command imports what it uses.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from rom import __version__
from rom.cli_auto import (
    TOL_HELP,
    add_bench_auto_args,
    auto_overrides,
    cmd_bench_auto,
    print_auto,
    tol_value,
)
from rom.cli_modes import cmd_modes
from rom.cli_sweep import add_sweep_command
from rom.cli_tables import add_tables_commands, scene_args
from rom.errors import SolveFailed, ToolMissing


def _freq_range(f: list[float]) -> str:
    return f"{min(f):.0f}-{max(f):.0f} Hz over {len(f)} intervals" if f else "none"


def _phases(p: list[dict[str, Any]]) -> str:
    return ", ".join(f"{q['name']} {q['start_s'] * 1e3:.1f}-{q['end_s'] * 1e3:.1f} ms"
                     for q in p) or "none"


def _print_summary(s: dict[str, Any]) -> None:
    lines = [
        f"scene {s['scene']} ({s['model']} model)",
        f"  max lift at bore axis   {s['max_lift_m'] * 1e3:8.4f} mm"
        f" at {s['time_of_max_lift_s'] * 1e3:.2f} ms",
        f"  max retainer deflection {s['max_retainer_deflection_m'] * 1e3:8.4f} mm",
        f"  max dp                  {s['max_dp_pa'] / 1e5:8.3f} bar",
        f"  open duration           {s['open_duration_s'] * 1e3:8.2f} ms"
        + (" (the lift is above 1 % of x_max when the run ends: a lower bound)"
           if s.get("open_at_end") else ""),
        f"  impacts                 {s['impacts']:8d}"
        f" (seat {s['seat_impacts']}, retainer {s['retainer_impacts']})",
        f"  oscillation, opening    {_freq_range(s['opening_interval_frequencies_hz'])}",
        f"  oscillation, closing    {_freq_range(s['closing_interval_frequencies_hz'])}",
        f"  surge phases            {_phases(s['phases'])}",
        f"  peak mass flow          {s['peak_mdot_kg_s'] * 1e3:8.3f} g/s,"
        f" total mass {s['mass_kg'] * 1e3:.4f} g",
        f"  integrator              {s['n_steps']} steps, error estimate"
        f" {s['integrator_error_estimate_m'] * 1e6:.3g} um,"
        f" max penetration {s['max_penetration_m'] * 1e6:.2f} um"
        + (f", propagated global error {s['integrator_global_error_m'] * 1e6:.3g} um"
           if "integrator_global_error_m" in s else ""),
        f"  wall time               {s['wall_time_s']:8.3f} s (transient core)"
        + (f", {s['compile_s']:.2f} s compiling or loading the kernel before it"
           if s["compile_s"] > 0 else ""),
    ]
    if "energy_residual_rel" in s:
        lines.append(f"  energy balance          residual {s['energy_residual_rel']:.2g} of the"
                     f" largest stored energy ({s['energy_stored_max_j'] * 1e6:.4g} uJ);"
                     f" gas work {s['energy_work_gas_j'] * 1e6:.4g} uJ")
    print("\n".join(lines))
    for note in s.get("extrapolation_notes", []):
        print(f"  NOTE: {note}")
    for note in s.get("table_mismatches", []):
        print(f"  NOTE: table mismatch accepted (tables.accept_mismatch): {note}")
    for note in s.get("energy_notes", []):
        print(f"  WARNING: {note}")


def _print_band(band: dict[str, Any]) -> None:
    """The bands of ``uncertainty.json`` (:func:`rom.api.run_uncertainty`)."""
    o = band["outputs"]
    print(f"mesh uncertainty of the table: {band['shifts']}")
    for key, label, scale, unit in (("max_lift_m", "max lift at bore axis", 1e3, "mm"),
                                    ("peak_mdot_kg_s", "peak mass flow", 1e3, "g/s"),
                                    ("max_dp_pa", "max dp", 1e-5, "bar")):
        b = o[key]
        note = "" if b["extremes_at_corners"] else " (not monotone over the grid: a sample)"
        print(f"  {label:22s} {b['nominal'] * scale:8.4f} {unit:3s} band "
              f"{b['low'] * scale:.4f} .. {b['high'] * scale:.4f} {unit} "
              f"({b['low_rel'] * 100:+.2f} / {b['high_rel'] * 100:+.2f} %){note}")
    n_runs = len(band["runs"])
    for phase in ("opening", "closing"):
        rows = band[f"{phase}_intervals"]
        print(f"  interval frequencies, {phase}: " + ("none" if not rows else
                                                      f"{len(rows)} intervals of the nominal run"))
        for r in rows:
            seen = "" if r["n_runs"] == n_runs else f", in {r['n_runs']} of {n_runs} runs"
            print(f"    {r['t_s'] * 1e3:7.2f} ms  {r['nominal_hz']:7.0f} Hz  band "
                  f"{r['low_hz']:.0f} .. {r['high_hz']:.0f} Hz{seen}")


def _start_work(args: argparse.Namespace) -> None:
    """The input checks are done: an error after this exits 1, not 2 (:func:`main`)."""
    args.work_started = True


def cmd_run(args: argparse.Namespace) -> int:
    from rom import api, output_paths
    from rom.scene import SceneError, load_scene

    overrides = [*args.overrides, *auto_overrides(args.tol)]
    scene = load_scene(args.scene, overrides)
    out = Path(args.out) if args.out else output_paths.default_out_dir(scene.name, overrides)
    output_paths.check_out_dir(out, scene, overwrite=args.overwrite)
    if args.summary_json:
        output_paths.check_file_target(args.summary_json, "--summary-json")
    if args.vtk:
        output_paths.check_vtk(scene)
    api.check_scene(scene)
    plots = False if args.no_plots else None
    if args.global_error:
        if args.uncertainty:
            raise SceneError("--global-error and --uncertainty: one at a time")
        api.check_global_error(scene)
    if args.uncertainty:
        api.check_uncertainty(scene)
        _start_work(args)
        print(f"running {scene.name} ({scene.fidelity.model}, {scene.run.duration_s * 1e3:g} "
              "ms) on its table and on the table shifted by its mesh uncertainty (9 runs) ...",
              flush=True)
        done = api.run_uncertainty(scene, out=out, plots=plots, vtk=args.vtk,
                                   overwrite=args.overwrite)
        ran = done.nominal
    else:
        _start_work(args)
        print(f"running {scene.name} ({scene.fidelity.model}, {scene.run.duration_s * 1e3:g} "
              "ms) ...", flush=True)
        ran = api.run(scene, out=out, plots=plots, vtk=args.vtk, overwrite=args.overwrite,
                      global_error=args.global_error)
    if args.summary_json:
        from rom.atomic import write_json

        write_json(args.summary_json, ran.summary)
    _print_summary(ran.summary)
    print_auto(ran.summary)
    if args.uncertainty:
        _print_band(done.band)
    for f in (done.files if args.uncertainty else ran.files):
        print(f"  wrote {f}")
    limit = scene.contact.penetration_tolerance_m
    if ran.summary["max_penetration_m"] > limit:
        print(f"WARNING: contact penetration {ran.summary['max_penetration_m']:.3g} m exceeds "
              f"contact.penetration_tolerance_m = {limit:g}: raise contact.stiffness_n_m25")
    return 0


def cmd_scenes(args: argparse.Namespace) -> int:
    from rom.scene import list_scenes, load_scene

    for name in list_scenes():
        print(f"{name:24s} {load_scene(name).description}")
    return 0


def cmd_cache(args: argparse.Namespace) -> int:
    from rom import disk_cache
    from rom.jit import configure_numba_cache

    numba_dir = configure_numba_cache()  # the folder a run would use

    if args.clear:
        print(f"removed {disk_cache.clear()} entries from {disk_cache.cache_root() / 'data'}")
        return 0
    files = disk_cache.entries()
    size = sum(f.stat().st_size for f in files)
    print(f"set-up cache   {disk_cache.cache_root() / 'data'} ({disk_cache.CACHE_ENV} overrides)")
    print(f"  {len(files)} entries, {size / 1e6:.2f} MB")
    kinds: dict[str, int] = {}
    for f in files:
        kind = f.name.rsplit("-", 1)[0]
        kinds[kind] = kinds.get(kind, 0) + 1
    for kind, n in sorted(kinds.items()):
        print(f"  {kind:22s}{n:4d}")
    print(f"compiled code  {numba_dir} (NUMBA_CACHE_DIR overrides)")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    if args.auto:
        return cmd_bench_auto(args)
    from rom import api
    from rom.compare.bench import run_bench
    from rom.output_paths import check_file_target
    from rom.scene import load_scene

    scene = load_scene(args.scene, args.overrides)
    if args.json:
        check_file_target(args.json, "--json")
    png = Path(args.png) if args.png else Path("out") / f"bench-{scene.name}.png"
    check_file_target(png, "--png")
    api.check_scene(scene)
    _start_work(args)
    run_bench(scene, repeat=args.repeat, json_file=args.json, png=png)
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    import math

    from rom.compare.against import compare_with_reference
    from rom.scene import parse_override

    units = dict(parse_override(u) for u in args.units)
    done = compare_with_reference(args.scene, args.reference, overrides=args.overrides,
                                  result=args.result, out=args.out, json_file=args.json,
                                  lift_scale=args.lift_scale, units=units,
                                  t_from_s=args.t_from)
    c = done.comparison

    def pct(x: float) -> str:
        return "n/a" if math.isnan(x) else f"{x * 100:+.2f} %"

    def ms(x: float) -> str:
        return "n/a" if math.isnan(x) else f"{x * 1e3:+.3f} ms"

    print(f"ROM against reference {done.reference.name}")
    (w0, w1), (r0, r1) = c.window_s, c.reference_span_s
    cut = [end for end, short in (("start", w0 > r0), ("end", w1 < r1)) if short]
    print(f"  compared over            {w0 * 1e3:.3f}-{w1 * 1e3:.3f} ms"
          + ("" if not cut else
             f" of the reference's {r0 * 1e3:.3f}-{r1 * 1e3:.3f} ms (the run does not cover "
             f"its {' and '.join(cut)}: the figures and the reference's wall time are not "
             "for the same span)"))
    print(f"  peak lift error          {pct(c.peak_lift_error_rel)}")
    print(f"  lift RMS error / max     {pct(c.lift_rms_error_rel)}")
    print(f"  opening, closing time    {ms(c.opening_time_error_s)}, {ms(c.closing_time_error_s)}")
    print(f"  frequency per interval   {pct(c.interval_frequency_error_rel)} (RMS)")
    print(f"  cumulative mass          {pct(c.mass_error_rel)}")

    def hz(x: float) -> str:
        return "n/a" if math.isnan(x) else f"{x:.1f} Hz"

    def num(x: float) -> str:
        return "n/a" if math.isnan(x) else f"{x:.4f}"

    print(f"  damped frequency         {hz(c.frequency_hz_rom)} against "
          f"{hz(c.frequency_hz_reference)} ({pct(c.frequency_error_rel)})")
    print(f"  damping ratio            {num(c.damping_ratio_rom)} against "
          f"{num(c.damping_ratio_reference)} ({num(c.damping_ratio_error)})")
    print(f"  fluid force RMS / mean   {pct(c.force_rms_error_rel)}")
    print(f"  wall time ROM, reference {c.rom_wall_s:.3f} s, "
          + ("n/a" if math.isnan(c.reference_wall_s) else f"{c.reference_wall_s:.1f} s"))
    for f in done.files:
        print(f"  wrote {f}")
    return 0


def cmd_retainer_error(args: argparse.Namespace) -> int:
    from rom.compare.retainer_error import retainer_error_table, rows_as_dicts

    if args.json:
        from rom.output_paths import check_file_target

        check_file_target(args.json, "--json")
    _start_work(args)
    rows = retainer_error_table(models=args.models)
    print("error of neglecting the retainer deflection (flexible against rigid retainer)")
    print(f"  {'test p / bar':>12s} {'model':>6s} {'x_ret,max / mm':>15s} "
          f"{'dmdot_max / %':>14s} {'dmass 0.1 s / %':>16s}")
    for r in rows:
        print(f"  {r.test_pressure_bar:12g} {r.model:>6s} {r.x_ret_max_m * 1e3:15.4f} "
              f"{r.dmdot_max_rel * 100:14.2f} {r.dmass_0p1s_rel * 100:16.2f}")
    if args.json:
        from rom.atomic import write_json

        print(f"  wrote {write_json(args.json, rows_as_dicts(rows))}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``flapper`` argument parser (every command and option)."""
    ap = argparse.ArgumentParser(prog="flapper", description="Reduced-order reed-valve FSI model")
    ap.add_argument("--version", action="version", version=f"flapper-rom {__version__}")
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("run", help="run a transient scene")
    scene_args(p)
    p.add_argument("--out", help="output folder (default out/SCENE, or out/SCENE+KEY=VALUE... "
                                 "with --set)")
    p.add_argument("--overwrite", action="store_true",
                   help="allow --out to hold another scene's results (they are replaced)")
    p.add_argument("--summary-json", help="also write the summary JSON here")
    p.add_argument("--vtk", action="store_true",
                   help="also write reed and retainer deflection over time as a VTK time "
                        "series (ParaView)")
    p.add_argument("--no-plots", action="store_true", help="write no PNG plots")
    p.add_argument("--tol", type=tol_value, default=None, help=TOL_HELP)
    p.add_argument("--global-error", action="store_true",
                   help="also propagate the integrator's global error estimate along the run "
                        "and print it (modal ROM only; about 1.5 x the CPU time of the core): "
                        "the summed local estimate is no bound where the physics amplifies an "
                        "error, as at the reed's lift-off through the squeeze film")
    p.add_argument("--uncertainty", action="store_true",
                   help="also run on the table shifted by its per-point mesh uncertainty "
                        "(alpha and c_pv each -U, 0, +U: 9 runs) and report the bands of max "
                        "lift, peak mass flow, max dp and the interval frequencies "
                        "(OUT/uncertainty.json); needs a table built with --mesh-study")
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("modes", help="natural frequencies of reed and retainer")
    scene_args(p)
    p.add_argument("--json", help="write the frequencies as JSON")
    p.add_argument("-n", type=int, default=5, help="modes per body (default 5)")
    p.add_argument("--plot", action="store_true", help="draw the mode shapes (PNG)")
    p.add_argument("--vtk", action="store_true", help="write the mode shapes as VTK")
    p.add_argument("--out", help="folder for --plot and --vtk (default out/SCENE-modes)")
    p.set_defaults(func=cmd_modes)
    p = sub.add_parser("scenes", help="list the shipped scenes")
    p.set_defaults(func=cmd_scenes)
    p = sub.add_parser("cache", help="where the set-up cache (gas tables, ...) is, and its size")
    p.add_argument("--clear", action="store_true", help="delete every set-up cache entry")
    p.set_defaults(func=cmd_cache)
    p = sub.add_parser("bench", help="work precision: wall time and error of the ROM at "
                                     "several fidelities and of the 1D model, against the "
                                     "full-order reference")
    scene_args(p)
    p.add_argument("--repeat", type=int, default=1,
                   help="timed runs per fidelity after a warm-up run (>= 1; the best counts)")
    p.add_argument("--json", help="write the figures as JSON (rom_wall_s, "
                                  "baseline_1d_radau_wall_s, full_order_wall_s, "
                                  "rom_lift_rms_error_rel, points, ...)")
    p.add_argument("--png", help="the work-precision plot (default out/bench-SCENE.png)")
    add_bench_auto_args(p)
    p.set_defaults(func=cmd_bench)
    p = sub.add_parser("compare", help="a ROM run against a reference time series "
                                       "(measurement or full FSI)")
    p.add_argument("--scene", default=None, help="shipped scene name or TOML file")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key (repeatable)")
    p.add_argument("--reference", required=True,
                   help="reference file (CSV with 'NAME [UNIT]' header, or HDF5) or the name "
                        "of a shipped reference")
    p.add_argument("--result", help="compare this result.h5 instead of running the scene")
    p.add_argument("--lift-scale", type=float, default=1.0,
                   help="factor on the reference's lifts (the published measurements: 0.83)")
    p.add_argument("--from", dest="t_from", type=float, default=None, metavar="T_S",
                   help="compare from this time on [s] (e.g. past a start-up transient); "
                        "default: the whole reference")
    p.add_argument("--units", action="append", default=[], metavar="QUANTITY=UNIT",
                   help="unit of a column the file does not declare, e.g. lift=mm")
    p.add_argument("--json", help="write the figures as JSON")
    p.add_argument("--out", help="folder of the PNGs (default out/compare-SCENE-REFERENCE)")
    p.set_defaults(func=cmd_compare)
    p = sub.add_parser("retainer-error",
                       help="the published error estimate of neglecting the retainer "
                            "deflection, at 10, 30, 60 and 120 bar")
    p.add_argument("--json", help="write the rows as JSON (test_pressure_bar, model, "
                                  "x_ret_max_m, dmdot_max_rel, dmass_0p1s_rel)")
    p.add_argument("--models", nargs="+", default=["1d", "modal"], choices=["1d", "modal"],
                   help="model levels (default both)")
    p.set_defaults(func=cmd_retainer_error)
    add_tables_commands(sub)
    add_sweep_command(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run the ``flapper`` command line; returns the exit code.

    0: done; 1: the work failed (a failed solve, unconverged table points; for run, bench
    and retainer-error any error after their input checks); 2: bad input, nothing run."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (ValueError, OSError) as exc:
        if getattr(args, "work_started", False):
            print(f"flapper: error during the run (its input checks had passed): {exc}",
                  file=sys.stderr)
            return 1
        # every input error of rom is a ValueError subclass naming the key or file;
        # OSError: a path the user gave that cannot be read or written
        print(f"flapper: error: {exc}", file=sys.stderr)
        return 2
    except ToolMissing as exc:
        print(f"flapper: error: {exc}", file=sys.stderr)
        return 2
    except SolveFailed as exc:
        print(f"flapper: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
