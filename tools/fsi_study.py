"""Run the OpenFOAM FSI reference (rigid disk on a spring) and its time-step and mesh study.

    PYTHONPATH=$PWD nice -n 5 python tools/fsi_study.py [--levels base,dt,mesh] [--work runs/fsi]

Each level is rendered once into WORK/LEVEL and run to the end (resumable: a rerun
continues an unfinished level from its last written time and skips finished ones);
progress goes to stdout, one line per step.  The reference level's
(rom.cfd.fsi.levels.REFERENCE_LEVEL) reference file goes to
tables/reference/openfoam-fsi-disk.h5 and every level's to WORK/LEVEL/reference.h5; the
convergence table (lift amplitude, frequency, damping ratio, mean mass flow of each level
against the base) is printed and written to WORK/convergence.json.

    PYTHONPATH=$PWD python tools/fsi_study.py --write-reference [--work runs/fsi]

runs nothing: writes tables/reference/openfoam-fsi-disk.h5 from the finished
WORK/REFERENCE_LEVEL run (its end time is its controlDict's).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from rom.cfd.fsi.case import render_case
from rom.cfd.fsi.history import oscillation_figures, read_history, write_reference
from rom.cfd.fsi.levels import LEVELS, REFERENCE_LEVEL, fsi_case
from rom.cfd.fsi.run import is_finished, run_fsi_case
from rom.scene import load_scene

REFERENCE = Path("tables/reference/openfoam-fsi-disk.h5")


def markdown_table(figures: dict[str, dict[str, float]], against: str = "base") -> str:
    """Each level's figures and their change against level ``against`` (markdown; the
    first level if ``against`` is not among them)."""
    against = against if against in figures else next(iter(figures))
    base = figures[against]
    keys = [("first_swing_m", "first swing / um", 1e6), ("frequency_hz", "frequency / Hz", 1.0),
            ("damping_ratio", "damping ratio", 1.0),
            ("gas_damping_ratio", "damping ratio of the gas force", 1.0),
            ("mean_mdot_kg_s", "mean mdot / (g/s)", 1e3),
            ("mean_lift_m", "mean lift / um", 1e6)]
    head = ("| level | resolution, max Co, scheme, outer corr. | cells | steps | CPU / s | "
            "wall / s | "
            + " | ".join(label for _, label, _ in keys) + " |")
    rows = [head, "|" + "---|" * (6 + len(keys))]
    for name, f in figures.items():
        lvl = LEVELS.get(name)
        setting = (f"{lvl.resolution:g}, {lvl.max_co:g}, {lvl.scheme or 'upwind'}, "
                   f"{lvl.n_outer_correctors}" + (f", {lvl.turbulence}" if lvl.turbulence else "")
                   + (f", corner {lvl.corner_cell_ratio:g}" if lvl.corner_cell_ratio else "")
                   if lvl else "?")
        cells = [f"{f[k] * scale:.4g}" + ("" if name == against else
                                          f" ({(f[k] / base[k] - 1) * 100:+.2f} %)")
                 for k, _, scale in keys]
        rows.append(f"| {name} | {setting} | {f['n_cells']} | {f['n_steps']} | "
                    f"{f['cpu_time_s']:.0f} | {f['wall_time_s']:.0f} | " + " | ".join(cells) + " |")
    t_end = {f"{f.get('t_end_s', float('nan')) * 1e3:.3g}" for f in figures.values()}
    return "\n".join(rows) + f"\n\nwindow: 0 to {', '.join(sorted(t_end))} ms"


GCI_KEYS = (("frequency_hz", "frequency / Hz", 1.0), ("damping_ratio", "damping ratio", 1.0),
            ("gas_damping_ratio", "damping ratio of the gas force", 1.0),
            ("first_swing_m", "first swing / um", 1e6),
            ("mean_mdot_kg_s", "mean mdot / (g/s)", 1e3))


def gci_table(figures: dict[str, dict[str, float]], triplet: list[str]) -> str:
    """Three-mesh estimate (Celik et al. 2008: observed order, extrapolation, GCI) of each
    figure over ``triplet`` (fine, medium, coarse level names), with the representative
    cell size h = (1 / cells)^(1/2) of the 2-D wedge (markdown)."""
    from rom.grid_convergence import grid_convergence

    if len(triplet) != 3 or any(n not in figures for n in triplet):
        raise SystemExit(f"--gci {','.join(triplet)}: allowed three level names among "
                         f"{', '.join(figures)} (fine,medium,coarse)")
    h = tuple(float(figures[n]["n_cells"]) ** -0.5 for n in triplet)
    rows = [f"GCI over {', '.join(triplet)} (fine to coarse; h ratios {h[1] / h[0]:.3f}, "
            f"{h[2] / h[1]:.3f}, h = cells^-1/2)", "",
            "| figure | fine | medium | coarse | kind | order | extrapolated | GCI fine |",
            "|---|---|---|---|---|---|---|---|"]
    for key, label, scale in GCI_KEYS:
        v = tuple(figures[n][key] * scale for n in triplet)
        g = grid_convergence(v, h)
        rows.append(f"| {label} | {v[0]:.5g} | {v[1]:.5g} | {v[2]:.5g} | {g.kind} | "
                    f"{g.order:.3g} | {g.extrapolated:.5g} | {g.gci_fine * 100:.3g} % |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="fsi-disk")
    ap.add_argument("--levels", default=",".join(LEVELS))
    ap.add_argument("--work", default="runs/fsi")
    ap.add_argument("--timeout", type=float, default=None, help="seconds per solver start")
    ap.add_argument("--end-time", type=float, default=None, metavar="T_S",
                    help="simulate this long instead of the scene's run.duration_s")
    ap.add_argument("--table", action="store_true",
                    help="run nothing: print the convergence table (markdown) of WORK")
    ap.add_argument("--against", default="base",
                    help="with --table: the level the changes are against (default base)")
    ap.add_argument("--until", type=float, default=None, metavar="T_S",
                    help="with --table: every level's figures up to this time, read from its "
                         "case folder (levels still running included: one common window)")
    ap.add_argument("--gci", default=None, metavar="FINE,MEDIUM,COARSE",
                    help="with --table: also the three-mesh estimate (order, extrapolated "
                         "value, GCI) of each figure over these levels")
    ap.add_argument("--write-reference", action="store_true",
                    help=f"run nothing: write {REFERENCE} from the finished WORK/"
                         f"{REFERENCE_LEVEL} run")
    args = ap.parse_args(argv)
    if args.write_reference:
        folder = Path(args.work) / REFERENCE_LEVEL
        if not is_finished(folder):
            raise SystemExit(f"{folder}: not a finished run (its solver log does not end at "
                             "the controlDict's endTime)")
        path = write_reference(read_history(folder), REFERENCE, level=REFERENCE_LEVEL)
        print(f"wrote {path} from {folder}")
        return 0
    if args.table:
        if args.until is None:
            figs = json.loads((Path(args.work) / "convergence.json").read_text())
        else:
            figs = {name: oscillation_figures(read_history(Path(args.work) / name), args.until)
                    for name in args.levels.split(",") if (Path(args.work) / name).is_dir()}
        print(markdown_table(figs, args.against))
        if args.gci:
            print()
            print(gci_table(figs, args.gci.split(",")))
        return 0
    scene = load_scene(args.scene)
    if args.end_time is not None:
        scene = scene.with_changes({"run.duration_s": args.end_time})
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    table = work / "convergence.json"
    # levels run by other invocations (in parallel) are kept
    figures = json.loads(table.read_text()) if table.is_file() else {}
    for name in args.levels.split(","):
        case = fsi_case(scene, name)
        folder = work / name
        if not (folder / "system").is_dir():
            render_case(case, folder)
        t0 = time.time()
        run = run_fsi_case(folder, timeout_s=args.timeout,
                           progress=lambda s: print(time.strftime("%H:%M:%S"), s, flush=True))
        print(f"{name}: done, solver CPU {run.cpu_time_s:.0f} s, wall {run.clock_time_s:.0f} s "
              f"({time.time() - t0:.0f} s this call)", flush=True)
        hist = read_history(folder)
        write_reference(hist, folder / "reference.h5", level=name)
        if name == REFERENCE_LEVEL:
            write_reference(hist, REFERENCE, level=name)
        figures = json.loads(table.read_text()) if table.is_file() else {}
        figures[name] = oscillation_figures(hist)
        print(name, json.dumps(figures[name]), flush=True)
        table.write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
