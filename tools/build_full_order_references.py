"""Regenerate the shipped full-order references, tables/reference/full-order-*.h5.

    PYTHONPATH=$PWD nice python tools/build_full_order_references.py [--force] [SCENE ...]

One command: for each test-rig scene (default discharge-10bar, -30bar, -60bar,
-120bar) it runs the full-order reference (rom.compare.full_order, all FE modes,
the exponential integrator, DEFAULT_SETTINGS) and writes its file atomically as it
finishes, printing progress. A file whose provenance still matches the scene and the
code (scene, table, model sources, settings) is kept unless --force. After a change
to the physics (e.g. the compressible squeeze film) every file no longer matches and
this one command rebuilds them; commit the files with the change.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from rom.compare.full_order import (
    DEFAULT_SETTINGS,
    provenance_matches,
    reference_file_name,
    run_full_order,
    write_reference,
)
from rom.scene import load_scene

SCENES = ("discharge-10bar", "discharge-30bar", "discharge-60bar", "discharge-120bar")
FOLDER = Path(__file__).resolve().parent.parent / "tables" / "reference"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenes", nargs="*", default=list(SCENES))
    ap.add_argument("--force", action="store_true", help="rebuild files that still match")
    args = ap.parse_args()
    t_all = time.perf_counter()
    for i, name in enumerate(args.scenes, 1):
        scene = load_scene(name)
        path = FOLDER / reference_file_name(scene.name)
        ok, why = provenance_matches(path, scene, DEFAULT_SETTINGS)
        if ok and not args.force:
            print(f"[{i}/{len(args.scenes)}] {name}: {path.name} matches, kept", flush=True)
            continue
        print(f"[{i}/{len(args.scenes)}] {name}: running full order ({why}) ...", flush=True)
        run = run_full_order(scene, DEFAULT_SETTINGS)
        write_reference(path, run)
        r = run.result
        print(f"[{i}/{len(args.scenes)}] {name}: wrote {path} ({path.stat().st_size / 1e3:.0f} "
              f"kB): max lift {r.lift_m.max() * 1e3:.4f} mm, {r.stats['n_steps']} steps, "
              f"{r.wall_time_s:.1f} s wall, {run.provenance['cpu_time_s']:.1f} s CPU", flush=True)
    print(f"done in {time.perf_counter() - t_all:.0f} s", flush=True)


if __name__ == "__main__":
    main()
