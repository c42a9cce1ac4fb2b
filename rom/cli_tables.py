"""``flapper tables``: build a lookup table from a CFD batch, show one, trim one.

Argument parsing and printing over :mod:`rom.api`, as :mod:`rom.cli` for the other
commands; nothing heavy is imported until a command runs.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any


def scene_args(p: argparse.ArgumentParser) -> None:
    """The scene argument and ``--set`` overrides every scene command takes."""
    p.add_argument("scene", nargs="?", default=None,
                   help="shipped scene name or TOML file (default: discharge-60bar)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. --set reed.thickness_m=0.3e-3 (repeatable; "
                        "file names relative to the working directory)")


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


def cmd_tables_merge(args: argparse.Namespace) -> int:
    from rom.api import merge_tables

    table, out = merge_tables(args.first, args.second, args.out)
    print(f"wrote {out}: {table.lift_m.size} lifts x {table.dp_pa.size} dp levels "
          f"{[round(float(x) / 1e5, 4) for x in table.dp_pa]} bar, "
          f"{int(table.converged.sum())} of "
          f"{table.converged.size} points converged"
          f"{', mesh uncertainty kept' if table.uncertainty is not None else ''}")
    return 0


def cmd_tables_build(args: argparse.Namespace) -> int:
    from rom.api import build_table

    built = build_table(
        args.scene, overrides=args.overrides, case=args.case, lifts=args.lifts, dp=args.dp,
        jobs=args.jobs, n_procs=args.np, slurm=args.slurm, resolution=args.resolution,
        scheme=args.scheme, land_cells=args.land_cells, gap_cells=args.gap_cells,
        turbulence=args.turbulence, max_iter=args.max_iter,
        corner_cell_ratio=args.corner_cell_ratio, corner_cell_m=args.corner_cell_m,
        max_co=args.max_co, cold_start_max_co=args.cold_start_max_co,
        n_outer_correctors=args.n_outer_correctors, wall_function=args.wall_function,
        time_average_s=args.time_average_s, discard_s=args.discard_s,
        time_average_max_co=args.time_average_max_co,
        time_average_max_window=args.time_average_max_window,
        lts_mean_max_spread=args.lts_mean_max_spread,
        lts_mean_min_iter=args.lts_mean_min_iter, timeout_s=args.timeout,
        assemble_only=args.assemble_only, reevaluate=args.reevaluate,
        retry_failed=args.retry_failed, rerun_errors=args.rerun_errors,
        chain_start_dp_pa=args.chain_start_dp, name=args.name,
        out=args.out, work=args.work, mesh_study=args.mesh_study,
        save_results=args.save_results)
    print(f"wrote {built.table_path}: {built.n_converged} of {built.n_points} points converged"
          f" (solver {built.core_hours:.2f} core-h of wall time x ranks, "
          f"{built.cpu_hours:.2f} h of CPU in its logs)")
    for res, n_conv, hours, cpu in zip(built.mesh_study, built.study_converged,
                                       built.study_core_hours, built.study_cpu_hours,
                                       strict=True):
        print(f"  mesh study, resolution {res:g}: {n_conv} of {built.n_points} points "
              f"converged (solver {hours:.2f} core-h of wall time x ranks, {cpu:.2f} h of "
              "CPU in its logs)")
    if built.mesh_study:
        print(f"  mesh uncertainty of alpha and c_pv at {built.n_with_uncertainty} of "
              f"{built.n_converged} converged points (flapper tables show for the methods)")
    if built.save_error:
        print(f"flapper: error: --save-results {args.save_results}: the last save failed "
              f"({built.save_error}); the table is written, the saved results are not up to "
              "date", file=sys.stderr)
    missing = sum(built.n_points - n for n in built.study_converged)
    if missing:
        print(f"  {missing} mesh-study point(s) not converged: no uncertainty from them")
    ok = built.n_converged == built.n_points and not missing and not built.save_error
    return 0 if ok else 1


def _tables_build_args(t: argparse.ArgumentParser) -> None:
    from rom.cfd.averaging import BALANCE_TOL, DRIFT_TOL, MAX_WINDOW_FACTOR
    from rom.cfd.lts_mean import MAX_SPREAD_ALLOWED, MIN_ITER_ALLOWED
    from rom.cfd.settings import (
        CASE_KINDS,
        DEFAULT_SCHEME,
        DEFAULT_TURBULENCE,
        SCHEMES,
        TURBULENCE_MODELS,
        WALL_FUNCTIONS,
    )

    scene_args(t)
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
    t.add_argument("--resolution", type=float, default=1,
                   help="mesh resolution factor (default 1; cell size goes as 1/resolution)")
    t.add_argument("--mesh-study", default=None, metavar="R1,R2",
                   help="coarser resolution factors, e.g. 0.707,0.5: after the table's batch, "
                        "run the same points on these meshes in WORK/mesh_resR (same options, "
                        "resumable; a larger study later reuses them) and store the per-point "
                        "mesh uncertainty (three-mesh GCI, else two-mesh) in the table")
    t.add_argument("--scheme", default=DEFAULT_SCHEME, choices=list(SCHEMES),
                   help="convection scheme (default upwind: the one that converges in the "
                        "choked range; recorded in the table's provenance)")
    t.add_argument("--land-cells", type=int, default=10,
                   help="radial cells over the seat land (axisymmetric)")
    corner = t.add_mutually_exclusive_group()
    corner.add_argument("--corner-cell-ratio", type=float, default=None,
                   help="cells at the gap's entry (bore edge) and exit (seat edge) corners "
                        "this fraction of the gap in size, graded to the land size "
                        "(flapper3d: of the local gap under the bent reed; default: none, "
                        "uniform land; the corner-refined axisymmetric batch uses 0.25)")
    corner.add_argument("--corner-cell-m", type=float, default=None, metavar="SIZE",
                        help="axisymmetric: corner cells of this fixed size in m at every "
                             "lift (at --resolution), as an FSI level's moving mesh keeps its "
                             "initial lift's, e.g. 2.679e-5 for corner-fine (0.25 x 0.15 mm "
                             "/ 1.4); recorded in the table's provenance")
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
    t.add_argument("--cold-start-max-co", type=float, default=None,
                   help="LTS Courant number of the cases that start from rest (each lift's "
                        "first dp level; default: --max-co); recorded in the provenance")
    t.add_argument("--chain-start-dp", type=float, default=None, metavar="PA",
                   help="the dp level [Pa] each lift's chain starts from rest (one of "
                        "--dp): up from it, then down from it by continuation; default the "
                        "lowest (the flapper3d cases at 0.3 bar diverged from rest)")
    t.add_argument("--n-outer-correctors", type=int, default=None,
                   help="PIMPLE outer correctors per LTS iteration (default 1)")
    t.add_argument("--time-average-s", type=float, default=None,
                   help="continue every unconverged steady case this long in physical time "
                        f"and use its window means if they drift < {DRIFT_TOL * 100:g} %% and "
                        "balance inlet, outlet and stored mass within "
                        f"{BALANCE_TOL * 100:g} %% (rom.cfd.time_average); default: off")
    t.add_argument("--discard-s", type=float, default=None,
                   help="start-up time left out of the time average (default a third)")
    t.add_argument("--time-average-max-co", type=float, default=1.0,
                   help="Courant number of the time-accurate continuation (default 1)")
    t.add_argument("--time-average-max-window", type=float, default=MAX_WINDOW_FACTOR,
                   help="with --retry-failed, a time average rejected for its drift alone "
                        "is continued from its latest time to a window twice as long, up to "
                        "this many times the first window (default "
                        f"{MAX_WINDOW_FACTOR:g}; 1 = never)")
    t.add_argument("--lts-mean-max-spread", type=float, default=None,
                   help="an unconverged steady case whose inlet flow and force vary by at "
                        "most this relative spread over its last 10 %% of iterations takes "
                        "their means instead of a time average (rom.cfd.lts_mean: within "
                        "2.7 %% of the time averages on 107 axisymmetric points); at most "
                        f"{MAX_SPREAD_ALLOWED:g}; needs --time-average-s; default: off")
    t.add_argument("--lts-mean-min-iter", type=int, default=None, metavar="N",
                   help="with --lts-mean-max-spread: a steady run stops as soon as it has "
                        "run N iterations and is flat to that spread, and takes its means "
                        f"(at least {MIN_ITER_ALLOWED}; default: it runs to --max-iter)")
    t.add_argument("--timeout", type=float, default=1800.0,
                   help="seconds per solver run (steady, and time average)")
    t.add_argument("--assemble-only", action="store_true",
                   help="run nothing: write the table from the finished cases, the others "
                        "marked unconverged ('not run')")
    t.add_argument("--reevaluate", action="store_true",
                   help="judge finished unconverged cases again with the current convergence "
                        "criteria (after a change of the criteria), and rejected time "
                        "averages with the current acceptance, from their stored windows")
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
    t.add_argument("--save-results", default=None, metavar="DIR",
                   help="save each finished case's result.json to DIR as it ends, and "
                        "restore them from DIR first: the batch resumes on another machine "
                        "(e.g. tables/batches/NAME, kept in git; rom.cfd.batch.persist)")
    t.set_defaults(func=cmd_tables_build)


def add_tables_commands(sub: Any) -> None:
    """Add ``tables show|trim|merge|build`` to the ``flapper`` subcommands ``sub``."""
    p = sub.add_parser("tables", help="lookup tables: build from a CFD batch, show, trim, merge")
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
    t = tsub.add_parser("merge", help="join two tables of the same case and lifts along dp "
                                      "(e.g. a batch of new dp levels into a shipped table)")
    t.add_argument("first", help="a table (HDF5; @tables/NAME.h5 = a shipped table)")
    t.add_argument("second", help="a table of the same case and lifts, other dp levels")
    t.add_argument("--out", required=True, help="merged table file")
    t.set_defaults(func=cmd_tables_merge)
    _tables_build_args(tsub.add_parser("build",
                                       help="run a steady CFD batch and write a lookup table"))
