"""``flapper sweep``: many scenes into one table, on all cores or a Dask cluster.

Argument parsing and printing over :func:`rom.api.sweep`, as :mod:`rom.cli` for the
other commands; nothing heavy is imported until the command runs.
"""

from __future__ import annotations

import argparse
import math
from typing import Any


def _mean(rows: list[dict[str, Any]], key: str) -> float:
    vals = [float(r[key]) for r in rows if math.isfinite(float(r[key]))]
    return sum(vals) / len(vals) if vals else math.nan


def cmd_sweep(args: argparse.Namespace) -> int:
    from rom.sweeps.runner import check_jobs, check_rows, plan_sweep, run_rows
    from rom.sweeps.table import check_out_file

    out, _ = check_out_file(args.out)
    jobs = check_jobs(args.jobs)
    rows = plan_sweep(args.scene, grid=args.grid, list_file=args.list)
    check_rows(rows)
    if args.scheduler:
        where = f"on the Dask cluster at {args.scheduler}"
        if args.jobs is not None:
            where += f" (--jobs {args.jobs} ignored: the cluster's workers set the parallelism)"
    else:
        where = f"on {jobs} {'job' if jobs == 1 else 'jobs'}"
    print(f"sweep of {len(rows)} scenes {where} into {out} ...", flush=True)
    done = run_rows(rows, out, jobs=jobs, scheduler=args.scheduler,
                    progress=not args.no_progress, rerun_failed=args.rerun_failed)
    now = set(done.ran)
    ran = [r for r in done.rows if r["status"] == "ok" and r["index"] in now]
    print(f"  {done.n_ran} scenes run in {done.elapsed_s:.2f} s "
          f"({done.scenes_per_s:.3g} scenes/s, workers' start included), "
          f"{done.n_resumed} finished before")
    if ran:
        print(f"  per scene (mean of the ok rows run now): setup {_mean(ran, 'setup_s'):.3f} s, "
              f"core {_mean(ran, 'core_s'):.3f} s, summary {_mean(ran, 'summary_s'):.3f} s, "
              f"all {_mean(ran, 'wall_s'):.3f} s (CPU {_mean(ran, 'cpu_s'):.3f} s)")
    warm = sum(float(r["warm_s"]) for r in done.rows if r["index"] in now)
    print(f"  workers' warm-up {warm:.2f} s (summed over workers, in the rows' warm_s), "
          f"writing the table {done.write_s:.3f} s")
    print(f"  wrote {done.out} ({len(done.rows)} rows)")
    if done.n_failed:
        print(f"flapper: {done.n_failed} of {len(done.rows)} scenes failed (status failed, "
              f"their errors in the table's error column)")
        return 1
    return 0


def add_sweep_command(sub: Any) -> None:
    """The ``flapper sweep`` parser (``sub``: the subparsers of :func:`rom.cli.build_parser`)."""
    p = sub.add_parser("sweep", help="run many scenes (a grid of keys or a list) into one "
                                     "table, on all cores or a Dask cluster; resumable")
    p.add_argument("scene", nargs="?", default=None,
                   help="base scene: shipped name or TOML file (default: discharge-60bar)")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...",
                   help="a scene key (as for --set) and its values; the rows are the "
                        "product of every --grid (repeatable)")
    p.add_argument("--list", metavar="FILE",
                   help="rows, one per line: [SCENE] [KEY=VALUE ...] (a scene file or name, "
                        "and/or overrides on the base scene); combined with every --grid "
                        "point")
    p.add_argument("--jobs", type=int, default=None,
                   help="worker processes (default: every core); ignored with --scheduler")
    p.add_argument("--out", required=True,
                   help="the table: FILE.h5 (HDF5) or FILE.parquet (needs pyarrow); "
                        "rerunning with the same --out resumes, another sweep is refused")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask distributed cluster (tcp://HOST:8786) instead of "
                        "local processes")
    p.add_argument("--rerun-failed", action="store_true",
                   help="run again the rows an earlier run of this sweep finished as failed")
    p.add_argument("--no-progress", action="store_true", help="show no progress bar")
    p.set_defaults(func=cmd_sweep)
