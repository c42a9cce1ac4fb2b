"""``flapper run --tol``: the option's parsing and the printout of ``fidelity.auto``.

Apart from :mod:`rom.cli` so that the command-line module stays one job; imports
nothing heavy.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

#: the tolerance's allowed range, as the scene key ``fidelity.auto_tol`` has it
TOL_MAX = 0.5

TOL_HELP = ("choose the cheapest model meeting this relative lift tolerance "
            "(sets fidelity.auto = true, fidelity.auto_tol = TOL): the RMS of the lift "
            "difference at the bore axis against the next finer model, over that model's "
            f"maximum lift; > 0 and <= {TOL_MAX:g}, e.g. 0.01. Prints what it skipped and why")


def tol_value(text: str) -> float:
    """Parse ``--tol``: a number > 0 and <= :data:`TOL_MAX`.

    Raises
    ------
    argparse.ArgumentTypeError
        Naming the value and what is allowed (argparse prints it, exit code 2).
    """
    try:
        tol = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a number: allowed a relative lift tolerance > 0 and "
            f"<= {TOL_MAX:g}, e.g. 0.01") from None
    if not math.isfinite(tol) or not 0.0 < tol <= TOL_MAX:
        raise argparse.ArgumentTypeError(
            f"{text!r} is out of range: allowed > 0 and <= {TOL_MAX:g} (a relative lift "
            "tolerance: RMS lift difference over max lift, e.g. 0.01)")
    return tol


def auto_overrides(tol: float | None) -> list[str]:
    """The ``--set`` overrides ``--tol`` stands for (none without it)."""
    return [] if tol is None else ["fidelity.auto=true", f"fidelity.auto_tol={tol!r}"]


def print_auto(summary: dict[str, Any]) -> None:
    """What ``fidelity.auto`` skipped and why, one line each (nothing without it)."""
    rec = summary.get("fidelity_auto")
    if rec is None:
        return
    used = ", ".join(f"{k}={v}" for k, v in rec["used"].items())
    print(f"  fidelity.auto, tol {rec['tol']:g} (RMS lift difference over max lift): ran {used}")
    for line in rec["lines"]:
        print(f"    {line}")


def add_bench_auto_args(p: argparse.ArgumentParser) -> None:
    """``flapper bench --auto [--tol TOL]``."""
    p.add_argument("--auto", action="store_true",
                   help="instead of the fidelity points: the scene's own fidelity against "
                        "fidelity.auto (CPU time, best of --repeat, and lift RMS error against "
                        "the full-order reference); without SCENE the four test-rig scenes "
                        "(discharge-10bar, -30bar, -60bar, -120bar)")
    p.add_argument("--tol", type=tol_value, default=None,
                   help="with --auto: fidelity.auto_tol (default the scene's, 0.01)")


def cmd_bench_auto(args: argparse.Namespace) -> int:
    """``flapper bench --auto``: :func:`rom.compare.bench_auto.auto_bench`."""
    from rom.compare.bench_auto import RIG_SCENES, auto_bench
    from rom.output_paths import check_file_target
    from rom.scene import load_scene
    from rom.transient.inputs import check_scene_resources

    names = [args.scene] if args.scene else list(RIG_SCENES)
    scenes = [load_scene(n, args.overrides) for n in names]
    if args.json:
        check_file_target(args.json, "--json")
    for sc in scenes:
        check_scene_resources(sc)
    tol = args.tol if args.tol is not None else scenes[0].fidelity.auto_tol
    auto_bench(scenes, tol, repeat=args.repeat, json_file=args.json)
    return 0
