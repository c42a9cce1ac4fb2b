"""Convergence table of the full-order reference (docs/full_order_reference.md).

    PYTHONPATH=$PWD nice python tools/full_order_convergence.py [SCENE] [--set K=V ...]

Runs the full-order reference of SCENE (default discharge-60bar) at its settings
(rom.compare.full_order.DEFAULT_SETTINGS) and with each setting refined
(rom.compare.full_order_convergence.refinements), printing one Markdown row per run
as it finishes.
"""

from __future__ import annotations

import argparse

from rom.compare.full_order import DEFAULT_SETTINGS
from rom.compare.full_order_convergence import HEADER, convergence_study
from rom.scene import load_scene


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", nargs="?", default="discharge-60bar")
    ap.add_argument("--set", dest="overrides", action="append", default=[],
                    metavar="KEY=VALUE")
    args = ap.parse_args()
    scene = load_scene(args.scene, args.overrides)
    print(f"full-order convergence, {scene.name} {' '.join(args.overrides)}: base "
          f"{DEFAULT_SETTINGS}", flush=True)
    print(HEADER, flush=True)
    convergence_study(scene, DEFAULT_SETTINGS, progress=lambda line: print(line, flush=True))


if __name__ == "__main__":
    main()
