"""Start-up and first-run times of ``flapper``, side by side with a baseline revision.

    python tools/startup_bench.py [--baseline REV] [--repeat N] [--scene NAME]

Times, for this checkout and (with ``--baseline``) a git revision checked out into a
temporary worktree, each in a fresh interpreter:

* ``flapper --help`` and ``flapper scenes`` (best of N);
* ``flapper run`` with an empty numba cache (the first run after an install: it
  compiles the kernel) and again with the cache that run left (a warm run).

Each side runs as ``python -m rom.cli`` with its own tree first on ``PYTHONPATH`` and
its own ``NUMBA_CACHE_DIR``, so the two never share compiled code. A benchmark, not a
test: it prints and asserts nothing.
"""

from __future__ import annotations

import argparse
import os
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


def measure(tree: Path, repeat: int, scene: str, work: Path) -> dict[str, float]:
    """The four timings of one source tree."""
    env = {**os.environ, "PYTHONPATH": str(tree), "NUMBA_CACHE_DIR": str(work / "numba")}
    py = [sys.executable, "-m", "rom.cli"]
    out: dict[str, float] = {}
    out["--help"] = min(_timed([*py, "--help"], env, work) for _ in range(repeat))
    out["scenes"] = min(_timed([*py, "scenes"], env, work) for _ in range(repeat))
    run = [*py, "run", scene, "--out", str(work / "out")]
    out["run, cold cache"] = _timed(run, env, work)
    out["run, warm"] = min(_timed(run, env, work) for _ in range(repeat))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", help="git revision to compare with (e.g. 72848f2)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per timing, best taken (>= 1)")
    ap.add_argument("--scene", default="discharge-60bar")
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
                rows[name] = measure(tree, args.repeat, args.scene, work)
        finally:
            if args.baseline:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                                str(tmp_path / "baseline")], check=False, capture_output=True)
    names = list(rows)
    print(f"\n{'seconds':18s}" + "".join(f"{n:>22s}" for n in names))
    for key in rows[names[0]]:
        print(f"{key:18s}" + "".join(f"{rows[n][key]:22.2f}" for n in names))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
