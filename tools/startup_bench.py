"""Start-up and first-run times of ``flapper``, side by side with a baseline revision.

    python tools/startup_bench.py [--baseline REV] [--repeat N] [--scene NAME] [--phases]

Times, for this checkout and (with ``--baseline``) a git revision checked out into a
temporary worktree, each in a fresh interpreter:

* ``flapper --help`` and ``flapper scenes`` (median of N);
* ``flapper run`` with an empty numba cache (the first run after an install: it
  compiles the kernel) and again with the cache that run left (a warm run, median of N).

Each side runs as ``python -m rom.cli`` with its own tree first on ``PYTHONPATH`` and
its own ``NUMBA_CACHE_DIR`` and ``FLAPPER_CACHE_DIR`` (the gas-table cache), so the two
never share compiled code or cached tables. A benchmark, not a test: it prints and
asserts nothing.

With ``--phases`` it times instead, for each side, one run phase by phase
(``tools/run_phases.py``: imports, checks, structure, gas tables, volume gas, fluid
grids, assembly, transient core, result, summary, HDF5, JSON, plots), cold (empty
caches: compiling the kernel, building the tables) and warm (the median of N runs for each
phase; the total is the median of the runs' totals),
with and without plots: wall and CPU seconds, and how much of each phase was importing
modules (``-X importtime``). On a machine shared with other work the CPU time is the
steadier figure; wall time is what a user waits.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _timed(cmd: list[str], env: dict[str, str], cwd: Path) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    return dt


def _env(tree: Path, work: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(tree), "NUMBA_CACHE_DIR": str(work / "numba"),
            "FLAPPER_CACHE_DIR": str(work / "cache")}


def measure(tree: Path, repeat: int, scene: str, work: Path) -> dict[str, float]:
    """The four timings of one source tree."""
    env = _env(tree, work)
    py = [sys.executable, "-m", "rom.cli"]
    out: dict[str, float] = {}
    out["--help"] = statistics.median(_timed([*py, "--help"], env, work) for _ in range(repeat))
    out["scenes"] = statistics.median(_timed([*py, "scenes"], env, work) for _ in range(repeat))
    run = [*py, "run", scene, "--out", str(work / "out")]
    out["run, cold cache"] = _timed(run, env, work)
    out["run, warm"] = statistics.median(_timed(run, env, work) for _ in range(repeat))
    return out


def _import_seconds(stderr: str) -> dict[str, float]:
    """Seconds of importing per phase, from ``-X importtime`` lines between the markers."""
    out: dict[str, float] = {}
    phase = "python start-up"
    for line in stderr.splitlines():
        if line.startswith("PHASE "):
            phase = line[6:]
        elif line.startswith("import time:") and "|" in line:
            _, cum, name = line.split("|", 2)
            # only the outermost imports: nested ones are inside their cumulative time
            if not name.startswith("  ") and cum.strip().isdigit():
                out[phase] = out.get(phase, 0.0) + int(cum) * 1e-6
    return out


def phase_run(tree: Path, work: Path, scene: str, plots: bool) -> dict[str, dict[str, float]]:
    """One timed run (``tools/run_phases.py``): phase -> wall_s, cpu_s, import_s."""
    cmd = [sys.executable, "-X", "importtime", str(ROOT / "tools" / "run_phases.py"), scene,
           str(work / "out"), *([] if plots else ["--no-plots"])]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=_env(tree, work), cwd=work, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    data = json.loads(proc.stdout.strip().splitlines()[-1])
    imports = _import_seconds(proc.stderr)
    rows = {k: {**v, "import_s": imports.get(k, 0.0)} for k, v in data["phases"].items()}
    rows["total (process)"] = {"wall_s": wall, "cpu_s": data["total_cpu_s"],
                               "import_s": sum(imports.values())}
    return rows


def measure_phases(tree: Path, repeat: int, scene: str, work: Path
                   ) -> dict[str, dict[str, dict[str, float]]]:
    """Cold and warm phase timings of one tree, with and without plots."""
    out = {"cold, plots": phase_run(tree, work, scene, True)}
    for label, plots in (("warm, plots", True), ("warm, no plots", False)):
        runs = [phase_run(tree, work, scene, plots) for _ in range(repeat)]
        out[label] = {k: {m: statistics.median(r[k][m] for r in runs if k in r)
                          for m in runs[0][k]} for k in runs[0]}
    return out


def print_phases(rows: dict[str, dict[str, dict[str, dict[str, float]]]]) -> None:
    """One table per side and case: wall, CPU and import seconds of each phase."""
    for side, cases in rows.items():
        for case, phases in cases.items():
            print(f"\n{side}: {case}")
            print(f"  {'phase':18s}{'wall s':>9s}{'CPU s':>9s}{'of it import s':>16s}")
            for name, v in phases.items():
                print(f"  {name:18s}{v['wall_s']:9.3f}{v['cpu_s']:9.3f}{v['import_s']:16.3f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", help="git revision to compare with (e.g. 72848f2)")
    ap.add_argument("--repeat", type=int, default=5, help="runs per timing, median taken (>= 1)")
    ap.add_argument("--scene", default="discharge-60bar")
    ap.add_argument("--phases", action="store_true",
                    help="time a run phase by phase (cold and warm, with and without plots)")
    ap.add_argument("--json", help="also write the figures as JSON here")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error(f"--repeat {args.repeat}: allowed an integer >= 1")
    with tempfile.TemporaryDirectory(prefix="flapper-startup-") as tmp:
        tmp_path = Path(tmp)
        sides = {"this tree": ROOT}
        if args.baseline:
            base = tmp_path / "baseline"
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(base),
                            args.baseline], check=True, capture_output=True)
            sides[f"baseline {args.baseline}"] = base
        try:
            rows = {}
            for name, tree in sides.items():
                work = tmp_path / name.replace(" ", "_")
                work.mkdir()
                print(f"timing {name} ...", flush=True)
                rows[name] = (measure_phases if args.phases else measure)(
                    tree, args.repeat, args.scene, work)
        finally:
            if args.baseline:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                                str(tmp_path / "baseline")], check=False, capture_output=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")
    if args.phases:
        print_phases(rows)
        return 0
    names = list(rows)
    print(f"\n{'seconds':18s}" + "".join(f"{n:>22s}" for n in names))
    for key in rows[names[0]]:
        print(f"{key:18s}" + "".join(f"{rows[n][key]:22.2f}" for n in names))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
