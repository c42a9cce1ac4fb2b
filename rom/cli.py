"""``flapper`` command line: argument parsing and printing over :mod:`rom.api`.

    flapper run [SCENE] [--set K=V ...] [--out DIR] [--summary-json FILE] [--vtk]
    flapper modes [SCENE] [--set K=V ...] [--json FILE] [--plot] [--vtk]
    flapper scenes
    flapper bench [SCENE] [--set K=V ...] [--repeat N]
    flapper tables build|show|trim ...

Nothing heavy is imported at start-up (``flapper --help`` stays well under a
second): each command imports what it uses.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from rom import __version__
from rom.errors import SolveFailed, ToolMissing


def _scene_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", nargs="?", default=None,
                   help="shipped scene name or TOML file (default: discharge-60bar)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. --set reed.thickness_m=0.3e-3 (repeatable; "
                        "file names relative to the working directory)")


def _freq_range(f: list[float]) -> str:
    return f"{min(f):.0f}-{max(f):.0f} Hz over {len(f)} intervals" if f else "none"


def _print_summary(s: dict[str, Any]) -> None:
    lines = [
        f"scene {s['scene']} ({s['model']} model)",
        f"  max lift at bore axis   {s['max_lift_m'] * 1e3:8.4f} mm"
        f" at {s['time_of_max_lift_s'] * 1e3:.2f} ms",
        f"  max retainer deflection {s['max_retainer_deflection_m'] * 1e3:8.4f} mm",
        f"  max dp                  {s['max_dp_pa'] / 1e5:8.3f} bar",
        f"  open duration           {s['open_duration_s'] * 1e3:8.2f} ms",
        f"  impacts                 {s['impacts']:8d}"
        f" (seat {s['seat_impacts']}, retainer {s['retainer_impacts']})",
        f"  oscillation, opening    {_freq_range(s['opening_interval_frequencies_hz'])}",
        f"  oscillation, closing    {_freq_range(s['closing_interval_frequencies_hz'])}",
        f"  peak mass flow          {s['peak_mdot_kg_s'] * 1e3:8.3f} g/s,"
        f" total mass {s['mass_kg'] * 1e3:.4f} g",
        f"  integrator              {s['n_steps']} steps, error estimate"
        f" {s['integrator_error_estimate_m'] * 1e6:.3g} um,"
        f" max penetration {s['max_penetration_m'] * 1e6:.2f} um",
        f"  wall time               {s['wall_time_s']:8.3f} s (transient core)"
        + (f", {s['compile_s']:.2f} s compiling or loading the kernel before it"
           if s["compile_s"] > 0 else ""),
    ]
    print("\n".join(lines))
    for note in s.get("extrapolation_notes", []):
        print(f"  NOTE: {note}")
    for note in s.get("table_mismatches", []):
        print(f"  NOTE: table mismatch accepted (tables.accept_mismatch): {note}")


def cmd_run(args: argparse.Namespace) -> int:
    from rom import api, output_paths
    from rom.scene import load_scene

    scene = load_scene(args.scene, args.overrides)
    out = Path(args.out) if args.out else output_paths.default_out_dir(scene.name, args.overrides)
    output_paths.check_out_dir(out, scene, overwrite=args.overwrite)
    if args.summary_json:
        output_paths.check_file_target(args.summary_json, "--summary-json")
    if args.vtk:
        output_paths.check_vtk(scene)
    api.check_scene(scene)
    print(f"running {scene.name} ({scene.fidelity.model}, {scene.run.duration_s * 1e3:g} ms) ...",
          flush=True)
    ran = api.run(scene, out=out, plots=False if args.no_plots else None, vtk=args.vtk,
                  overwrite=args.overwrite)
    if args.summary_json:
        from rom.atomic import write_json

        write_json(args.summary_json, ran.summary)
    _print_summary(ran.summary)
    for f in ran.files:
        print(f"  wrote {f}")
    limit = scene.contact.penetration_tolerance_m
    if ran.summary["max_penetration_m"] > limit:
        print(f"WARNING: contact penetration {ran.summary['max_penetration_m']:.3g} m exceeds "
              f"contact.penetration_tolerance_m = {limit:g}: raise contact.stiffness_n_m25")
    return 0


def cmd_modes(args: argparse.Namespace) -> int:
    from rom import api, output_paths
    from rom.scene import load_scene

    scene = load_scene(args.scene, args.overrides)
    out = (Path(args.out) if args.out
           else output_paths.default_out_dir(f"{scene.name}-modes", args.overrides))
    if args.json:
        output_paths.check_file_target(args.json, "--json")
    if args.plot or args.vtk:
        output_paths.check_out_dir(out, scene, overwrite=True)
    m = api.modes(scene, n=args.n)
    print(f"scene {scene.name}")
    for name in ("reed_free_hz", "reed_mounted_hz", "retainer_hz"):
        values = getattr(m, name)
        print(f"  {name:16s} " + ("  ".join(f"{f:9.1f}" for f in values) if values
                                  else "none (no retainer)"))
    k_ret, t_ret = m.retainer_stiffness_n_m, m.retainer_thickness_m
    if k_ret is None or t_ret is None:
        print(f"  no retainer; reed mass {m.reed_mass_kg * 1e3:.4f} g")
    else:
        print(f"  retainer stiffness at bore axis {k_ret:.4g} N/m "
              f"(thickness {t_ret * 1e3:.3f} mm), reed mass {m.reed_mass_kg * 1e3:.4f} g")
    for f in api.write_modes(scene, out=out, plot=args.plot, vtk=args.vtk, n=args.n,
                             json_file=args.json):
        print(f"  wrote {f}")
    return 0


def cmd_scenes(args: argparse.Namespace) -> int:
    from rom.scene import list_scenes, load_scene

    for name in list_scenes():
        print(f"{name:24s} {load_scene(name).description}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from rom.compare.bench import run_bench
    from rom.scene import load_scene

    run_bench(load_scene(args.scene, args.overrides), repeat=args.repeat,
              reference_modes=args.reference_modes)
    return 0


def cmd_retainer_error(args: argparse.Namespace) -> int:
    from rom.compare.retainer_error import retainer_error_table, rows_as_dicts

    if args.json:
        from rom.output_paths import check_file_target

        check_file_target(args.json, "--json")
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


def cmd_tables_show(args: argparse.Namespace) -> int:
    from rom.api import show_table

    text, png = show_table(args.file, args.png)
    print(text)
    print(f"  plot: {png}")
    return 0


def cmd_tables_trim(args: argparse.Namespace) -> int:
    from rom.api import resolve_table_path, trim_table
    from rom.tables.table_file import read_table

    table, out = trim_table(args.file, args.out)
    src = read_table(resolve_table_path(args.file), allow_unconverged=True)
    print(f"wrote {out}: {table.lift_m.size} of {src.lift_m.size} lifts, {table.dp_pa.size} of "
          f"{src.dp_pa.size} dp levels, all {table.converged.size} points converged")
    print(f"  {table.attrs['provenance'].split(';')[0]}")
    return 0


def cmd_tables_build(args: argparse.Namespace) -> int:
    from rom.api import build_table

    built = build_table(
        args.scene, overrides=args.overrides, case=args.case, lifts=args.lifts, dp=args.dp,
        jobs=args.jobs, n_procs=args.np, slurm=args.slurm, resolution=args.resolution,
        scheme=args.scheme, land_cells=args.land_cells, gap_cells=args.gap_cells,
        turbulence=args.turbulence, max_iter=args.max_iter,
        corner_cell_ratio=args.corner_cell_ratio, max_co=args.max_co,
        n_outer_correctors=args.n_outer_correctors, wall_function=args.wall_function,
        time_average_s=args.time_average_s, discard_s=args.discard_s,
        time_average_max_co=args.time_average_max_co, timeout_s=args.timeout,
        assemble_only=args.assemble_only, reevaluate=args.reevaluate,
        retry_failed=args.retry_failed, rerun_errors=args.rerun_errors, name=args.name,
        out=args.out, work=args.work)
    print(f"wrote {built.table_path}: {built.n_converged} of {built.n_points} points converged")
    return 0 if built.n_converged == built.n_points else 1


def _tables_build_args(t: argparse.ArgumentParser) -> None:
    from rom.cfd.settings import (
        CASE_KINDS,
        DEFAULT_SCHEME,
        DEFAULT_TURBULENCE,
        SCHEMES,
        TURBULENCE_MODELS,
        WALL_FUNCTIONS,
    )

    _scene_args(t)
    t.add_argument("--case", default="axisymmetric", choices=CASE_KINDS)
    t.add_argument("--lifts", required=True,
                   help="lifts in m: a,b,c or geom:START:STOP:N (e.g. geom:2e-5:7e-4:12)")
    t.add_argument("--dp", required=True, help="dp levels in Pa: a,b,c or geom:START:STOP:N")
    t.add_argument("--jobs", type=int, default=1, help="cases run at once (default 1)")
    t.add_argument("--np", type=int, default=1,
                   help="MPI ranks per case (decomposePar simple, mpiexec; default 1 = serial)")
    t.add_argument("--slurm", action="store_true",
                   help="run every OpenFOAM command as a Slurm job (salloc/srun, through "
                        "foamlib AsyncSlurmFoamCase); needs salloc on PATH")
    t.add_argument("--resolution", type=int, default=1, help="mesh resolution factor")
    t.add_argument("--scheme", default=DEFAULT_SCHEME, choices=list(SCHEMES),
                   help="convection scheme (default upwind: the one that converges in the "
                        "choked range; recorded in the table's provenance)")
    t.add_argument("--land-cells", type=int, default=10,
                   help="radial cells over the seat land (axisymmetric)")
    t.add_argument("--corner-cell-ratio", type=float, default=None,
                   help="axisymmetric: cells at the gap's entry and exit corners this "
                        "fraction of the lift in size, graded to the land size (default: "
                        "none, uniform land; the corner-refined batch uses 0.25)")
    t.add_argument("--gap-cells", type=int, default=None,
                   help="cells across the seat-reed gap (default: 8 axisymmetric, 6 flapper3d)")
    t.add_argument("--turbulence", default=DEFAULT_TURBULENCE, choices=TURBULENCE_MODELS)
    t.add_argument("--wall-function", default=None, choices=list(WALL_FUNCTIONS),
                   help="wall treatment of nut: nutk (default; nutkWallFunction, no wall "
                        "viscosity below y+ 11) or spalding (nutUSpaldingWallFunction, one "
                        "law through the buffer layer)")
    t.add_argument("--max-iter", type=int, default=None,
                   help="LTS iterations per case at most (default 3000); runs stop earlier "
                        "once converged")
    t.add_argument("--max-co", type=float, default=None,
                   help="LTS Courant number (default 0.5 axisymmetric; on corner-refined "
                        "meshes the steady run does not converge at any setting tried, see "
                        "--time-average-s)")
    t.add_argument("--n-outer-correctors", type=int, default=None,
                   help="PIMPLE outer correctors per LTS iteration (default 1)")
    t.add_argument("--time-average-s", type=float, default=None,
                   help="continue every unconverged steady case this long in physical time "
                        "and use its window means if they drift < 0.5 %% and balance inlet "
                        "and outlet within 0.5 %% (rom.cfd.time_average); default: off")
    t.add_argument("--discard-s", type=float, default=None,
                   help="start-up time left out of the time average (default a third)")
    t.add_argument("--time-average-max-co", type=float, default=1.0,
                   help="Courant number of the time-accurate continuation (default 1)")
    t.add_argument("--timeout", type=float, default=1800.0,
                   help="seconds per solver run (steady, and time average)")
    t.add_argument("--assemble-only", action="store_true",
                   help="run nothing: write the table from the finished cases, the others "
                        "marked unconverged ('not run')")
    t.add_argument("--reevaluate", action="store_true",
                   help="judge finished unconverged cases again with the current convergence "
                        "criteria (after a change of the criteria)")
    t.add_argument("--retry-failed", action="store_true",
                   help="rerun unconverged levels from the nearest converged higher dp level of "
                        "the same lift (continuation downwards) or lower one, else from the "
                        "same dp level of a neighbouring lift; never twice from the same "
                        "start; earlier attempts are kept as CASE.unconverged[.N]")
    t.add_argument("--rerun-errors", action="store_true",
                   help="clear and rerun the cases that ended in an error (e.g. meshing, or "
                        "a solver timeout), as a first run would")
    t.add_argument("--name", help="table name (default SCENE-CASE)")
    t.add_argument("--out", help="table file (default tables/NAME.h5)")
    t.add_argument("--work", help="batch work folder (default runs/NAME); reruns resume")
    t.set_defaults(func=cmd_tables_build)


def build_parser() -> argparse.ArgumentParser:
    """The ``flapper`` argument parser (every command and option)."""
    ap = argparse.ArgumentParser(prog="flapper", description="Reduced-order reed-valve FSI model")
    ap.add_argument("--version", action="version", version=f"flapper-rom {__version__}")
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("run", help="run a transient scene")
    _scene_args(p)
    p.add_argument("--out", help="output folder (default out/SCENE, or out/SCENE+KEY=VALUE... "
                                 "with --set)")
    p.add_argument("--overwrite", action="store_true",
                   help="allow --out to hold another scene's results (they are replaced)")
    p.add_argument("--summary-json", help="also write the summary JSON here")
    p.add_argument("--vtk", action="store_true",
                   help="also write reed and retainer deflection over time as a VTK time "
                        "series (ParaView)")
    p.add_argument("--no-plots", action="store_true", help="write no PNG plots")
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("modes", help="natural frequencies of reed and retainer")
    _scene_args(p)
    p.add_argument("--json", help="write the frequencies as JSON")
    p.add_argument("-n", type=int, default=5, help="modes per body (default 5)")
    p.add_argument("--plot", action="store_true", help="draw the mode shapes (PNG)")
    p.add_argument("--vtk", action="store_true", help="write the mode shapes as VTK")
    p.add_argument("--out", help="folder for --plot and --vtk (default out/SCENE-modes)")
    p.set_defaults(func=cmd_modes)
    p = sub.add_parser("scenes", help="list the shipped scenes")
    p.set_defaults(func=cmd_scenes)
    p = sub.add_parser("bench", help="time and error of the ROM against the 1D Radau baseline")
    _scene_args(p)
    p.add_argument("--repeat", type=int, default=3, help="timed runs per model (>= 1)")
    p.add_argument("--reference-modes", type=int, default=None,
                   help="reed modes of the reference run (default 3x the scene's; 0 = all)")
    p.set_defaults(func=cmd_bench)
    p = sub.add_parser("retainer-error",
                       help="the published error estimate of neglecting the retainer "
                            "deflection, at 10, 30, 60 and 120 bar")
    p.add_argument("--json", help="write the rows as JSON (test_pressure_bar, model, "
                                  "x_ret_max_m, dmdot_max_rel, dmass_0p1s_rel)")
    p.add_argument("--models", nargs="+", default=["1d", "modal"], choices=["1d", "modal"],
                   help="model levels (default both)")
    p.set_defaults(func=cmd_retainer_error)
    p = sub.add_parser("tables", help="lookup tables: build from a CFD batch, show, trim")
    tsub = p.add_subparsers(dest="tables_cmd", required=True)
    t = tsub.add_parser("show", help="print a summary of a table and write a PNG")
    t.add_argument("file", help="table file (HDF5); @tables/NAME.h5 = a shipped table")
    t.add_argument("--png", help="plot file (default out/tables/TABLE.png)")
    t.set_defaults(func=cmd_tables_show)
    t = tsub.add_parser("trim", help="keep a fully converged sub-grid of a table (greedy: "
                                     "whole lift rows and dp columns are dropped)")
    t.add_argument("file", help="source table (HDF5, may hold unconverged points)")
    t.add_argument("--out", required=True, help="trimmed table file")
    t.set_defaults(func=cmd_tables_trim)
    _tables_build_args(tsub.add_parser("build",
                                       help="run a steady CFD batch and write a lookup table"))
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run the ``flapper`` command line; returns the exit code.

    0: done; 1: the work ran but did not succeed (a failed solve, unconverged table
    points); 2: bad input (scene key, file, option), nothing was run.
    """
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (ValueError, OSError) as exc:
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
