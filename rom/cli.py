"""``flapper`` command line: a thin layer over the Python API.

    flapper run [SCENE] [--set K=V ...] [--out DIR] [--summary-json FILE]
    flapper modes [SCENE] [--set K=V ...] [--json FILE]
    flapper scenes
    flapper bench [SCENE] [--set K=V ...] [--repeat N]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from rom.cfd.axisymmetric import WALL_FUNCTIONS
from rom.scene import SceneError, list_scenes, load_scene, resolve_scene_path
from rom.tables.lookup import TableError


def _scene_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", nargs="?", default=None,
                   help="shipped scene name or TOML file (default: discharge-60bar)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. --set reed.thickness_m=0.3e-3 (repeatable)")


def _print_summary(s: dict) -> None:
    f = s["interval_frequencies_hz"]
    fr = f"{min(f):.0f}-{max(f):.0f} Hz over {len(f)} intervals" if f else "none"
    lines = [
        f"scene {s['scene']} ({s['model']} model)",
        f"  max lift at bore axis   {s['max_lift_m'] * 1e3:8.4f} mm"
        f" at {s['time_of_max_lift_s'] * 1e3:.2f} ms",
        f"  max retainer deflection {s['max_retainer_deflection_m'] * 1e3:8.4f} mm",
        f"  max dp                  {s['max_dp_pa'] / 1e5:8.3f} bar",
        f"  open duration           {s['open_duration_s'] * 1e3:8.2f} ms",
        f"  impacts                 {s['impacts']:8d}"
        f" (seat {s['impacts_seat']}, retainer {s['impacts_retainer']})",
        f"  oscillation frequencies {fr}",
        f"  peak mass flow          {s['peak_mdot_kg_s'] * 1e3:8.3f} g/s,"
        f" total mass {s['mass_kg'] * 1e3:.4f} g",
        f"  integrator              {s['n_steps']} steps, error estimate"
        f" {s['integrator_error_estimate_m'] * 1e6:.3g} um,"
        f" max penetration {s['max_penetration_m'] * 1e6:.2f} um",
        f"  wall time               {s['wall_time_s']:8.3f} s (transient core)",
    ]
    print("\n".join(lines))
    if s["table_out_of_range_steps"]:
        print(f"  WARNING: {s['table_out_of_range_steps']} steps outside the table's lift/dp range "
              "(coefficients held at the table edge)")


def cmd_run(args: argparse.Namespace) -> int:
    from rom.results.plots import plot_result
    from rom.results.result_file import summary, write_json, write_result
    from rom.transient.simulate import simulate

    scene = load_scene(args.scene, args.overrides)
    print(f"running {scene.name} ({scene.fidelity.model}, {scene.run.duration_s * 1e3:g} ms) ...",
          flush=True)
    res = simulate(scene)
    out = Path(args.out) if args.out else Path("out") / scene.name
    out.mkdir(parents=True, exist_ok=True)
    write_result(out / "result.h5", res)
    s = summary(res)
    write_json(out / "summary.json", s)
    if args.summary_json:
        write_json(args.summary_json, s)
    _print_summary(s)
    if scene.outputs.plots:
        paths = plot_result(res, out)
        print("  plots: " + ", ".join(str(p) for p in paths))
    print(f"  result: {out / 'result.h5'}")
    limit = scene.contact.penetration_tolerance_m
    if s["max_penetration_m"] > limit:
        print(f"WARNING: contact penetration {s['max_penetration_m']:.3g} m exceeds "
              f"contact.penetration_tolerance_m = {limit:g}: raise contact.stiffness_n_m25")
    return 0


def cmd_modes(args: argparse.Namespace) -> int:
    from rom.results.result_file import write_json
    from rom.structure.bodies import modes_summary

    scene = load_scene(args.scene, args.overrides)
    m = modes_summary(scene, args.n)
    print(f"scene {scene.name}")
    for name in ("reed_free_hz", "reed_mounted_hz", "retainer_hz"):
        print(f"  {name:16s} " + "  ".join(f"{f:9.1f}" for f in getattr(m, name)))
    print(f"  retainer stiffness at bore axis {m.retainer_stiffness_n_m:.4g} N/m "
          f"(thickness {m.retainer_thickness_m * 1e3:.3f} mm),"
          f" reed mass {m.reed_mass_kg * 1e3:.4f} g")
    if args.json:
        write_json(args.json, dataclasses.asdict(m))
    return 0


def cmd_scenes(args: argparse.Namespace) -> int:
    import tomllib

    for name in list_scenes():
        desc = tomllib.loads(resolve_scene_path(name).read_text()).get("description", "")
        print(f"{name:24s} {desc}")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from rom.compare.bench import run_bench

    run_bench(load_scene(args.scene, args.overrides), repeat=args.repeat,
              reference_modes=args.reference_modes)
    return 0


def cmd_tables_show(args: argparse.Namespace) -> int:
    from rom.tables.lookup import read_table
    from rom.tables.report import plot_table, table_summary

    table = read_table(args.file, allow_unconverged=True)
    print(table_summary(table))
    png = Path(args.png) if args.png else Path(args.file).with_suffix(".png")
    print(f"  plot: {plot_table(table, png)}")
    return 0


def cmd_tables_trim(args: argparse.Namespace) -> int:
    from rom.tables.lookup import read_table, write_table
    from rom.tables.trim import trim_table

    src = read_table(args.file, allow_unconverged=True)
    out = Path(args.out)
    if out.resolve() == Path(args.file).resolve():
        raise TableError(f"--out {out}: must differ from the source table (it is kept)")
    table = trim_table(src)
    write_table(out, table)
    print(f"wrote {out}: {table.lift_m.size} of {src.lift_m.size} lifts, {table.dp_pa.size} of "
          f"{src.dp_pa.size} dp levels, all {table.converged.size} points converged")
    print(f"  {table.attrs['provenance'].split(';')[0]}")
    return 0


def cmd_tables_build(args: argparse.Namespace) -> int:
    import shutil
    import subprocess

    from rom.cfd.batch import (
        BatchError,
        assemble_table,
        case_factory,
        parse_levels,
        run_batch,
        table_metadata,
    )
    from rom.cfd.run import OpenFoamMissing, openfoam_env
    from rom.tables.lookup import write_table

    if args.np < 1:
        raise BatchError(f"--np {args.np}: allowed an integer >= 1 (MPI ranks per case)")
    if args.jobs < 1:
        raise BatchError(f"--jobs {args.jobs}: allowed an integer >= 1 (cases at once)")
    scene = load_scene(args.scene, args.overrides)
    lifts = parse_levels(args.lifts, "lifts")
    dps = parse_levels(args.dp, "dp")
    try:
        env = openfoam_env()
    except OpenFoamMissing as exc:
        print(f"flapper: error: {exc}", file=sys.stderr)
        return 2
    make_case = case_factory(args.case, scene, resolution=args.resolution, scheme=args.scheme,
                             land_cells=args.land_cells, gap_cells=args.gap_cells,
                             turbulence=args.turbulence, max_iter=args.max_iter,
                             corner_cell_ratio=args.corner_cell_ratio, max_co=args.max_co,
                             n_outer_correctors=args.n_outer_correctors,
                             wall_function=args.wall_function)
    averaging = None
    if args.time_average_s is not None:
        from rom.cfd.time_average import TimeAveraging

        discard = args.time_average_s / 3 if args.discard_s is None else args.discard_s
        averaging = TimeAveraging(args.time_average_s, discard, args.time_average_max_co)
    elif args.discard_s is not None:
        raise BatchError(f"--discard-s {args.discard_s!r}: needs --time-average-s")
    name = args.name or f"{scene.name}-{args.case}"
    out = Path(args.out) if args.out else Path("tables") / f"{name}.h5"
    work = Path(args.work) if args.work else Path("runs") / name
    # validate every case before starting anything
    first = [make_case(float(x), float(dp)) for x in lifts for dp in dps][0]
    if args.slurm and shutil.which("salloc") is None:
        print("flapper: error: --slurm: salloc is not on PATH; run on a Slurm login node or "
              "without --slurm", file=sys.stderr)
        return 2
    print(f"CFD batch {name} ({args.case}): {lifts.size} lifts x {dps.size} dp levels, jobs "
          f"{args.jobs}, np {args.np}{', Slurm' if args.slurm else ''}, work folder {work}",
          flush=True)
    res = run_batch(make_case, lifts, dps, work, jobs=args.jobs, n_procs=args.np,
                    slurm=args.slurm, timeout_s=args.timeout, retry_failed=args.retry_failed,
                    rerun_errors=args.rerun_errors,
                    assemble_only=args.assemble_only, reevaluate=args.reevaluate,
                    averaging=averaging)
    ver = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "openfoam"], env=env,
                         capture_output=True, text=True).stdout.strip() or "unknown"
    table = assemble_table(res, **table_metadata(first, scene, work, f"v1912 (Debian {ver})"))
    write_table(out, table)
    n_ok = int(table.converged.sum())
    print(f"wrote {out}: {n_ok} of {table.converged.size} points converged")
    return 0 if n_ok == table.converged.size else 1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="flapper", description="Reduced-order reed-valve FSI model")
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("run", help="run a transient scene")
    _scene_args(p)
    p.add_argument("--out", help="output folder (default out/SCENE)")
    p.add_argument("--summary-json", help="also write the summary JSON here")
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("modes", help="natural frequencies of reed and retainer")
    _scene_args(p)
    p.add_argument("--json", help="write the frequencies as JSON")
    p.add_argument("-n", type=int, default=5, help="modes per body (default 5)")
    p.set_defaults(func=cmd_modes)
    p = sub.add_parser("scenes", help="list the shipped scenes")
    p.set_defaults(func=cmd_scenes)
    p = sub.add_parser("bench", help="time and error of the ROM against the 1D Radau baseline")
    _scene_args(p)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--reference-modes", type=int, default=None,
                   help="reed modes of the reference run (default 3x the scene's; 0 = all)")
    p.set_defaults(func=cmd_bench)
    p = sub.add_parser("tables", help="lookup tables: build from a CFD batch, show")
    tsub = p.add_subparsers(dest="tables_cmd", required=True)
    t = tsub.add_parser("show", help="print a summary of a table and write a PNG")
    t.add_argument("file", help="table file (HDF5)")
    t.add_argument("--png", help="plot file (default: the table's name with .png)")
    t.set_defaults(func=cmd_tables_show)
    t = tsub.add_parser("trim", help="keep a fully converged sub-grid of a table (greedy: "
                                     "whole lift rows and dp columns are dropped)")
    t.add_argument("file", help="source table (HDF5, may hold unconverged points)")
    t.add_argument("--out", required=True, help="trimmed table file")
    t.set_defaults(func=cmd_tables_trim)
    t = tsub.add_parser("build", help="run a steady CFD batch and write a lookup table")
    _scene_args(t)
    t.add_argument("--case", default="axisymmetric", choices=["axisymmetric", "flapper3d"])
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
    t.add_argument("--scheme", default="upwind", choices=["upwind", "linearUpwind"],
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
    t.add_argument("--turbulence", default="kOmegaSST", choices=["kOmegaSST", "laminar"])
    t.add_argument("--wall-function", default=None, choices=sorted(WALL_FUNCTIONS),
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
                   help="clear and rerun the cases that ended in an error (reason 'failed:', "
                        "e.g. meshing, or a solver timeout), as a first run would")
    t.add_argument("--name", help="table name (default SCENE-CASE)")
    t.add_argument("--out", help="table file (default tables/NAME.h5)")
    t.add_argument("--work", help="batch work folder (default runs/NAME); reruns resume")
    t.set_defaults(func=cmd_tables_build)
    args = ap.parse_args(argv)
    try:
        return args.func(args)
    except (SceneError, TableError, ValueError) as exc:
        print(f"flapper: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
