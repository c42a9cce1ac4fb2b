"""Save a CFD batch's finished results into the repository, or restore them, to resume
the batch on another machine (rom.cfd.batch.persist).

    python tools/batch_results.py save WORK [--name NAME]
    python tools/batch_results.py restore WORK [--name NAME]

WORK is the batch work folder (``flapper tables build --work``); the saved copy is
``tables/batches/NAME/`` (NAME defaults to WORK's folder name), one ``<case>/result.json``
per finished case and earlier attempt, tracked by git but not shipped in the wheel.
``save`` writes changed results only; ``restore`` never replaces a result in WORK.
The same ``flapper tables build`` command then resumes: finished points are skipped, the
others start from rest where their continuation start was not run on this machine.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rom.cfd.batch.persist import restore_results, save_results

SAVED = Path(__file__).resolve().parent.parent / "tables" / "batches"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("action", choices=("save", "restore"))
    ap.add_argument("work", type=Path, help="the batch work folder")
    ap.add_argument("--name", default=None,
                    help="saved batch name under tables/batches (default: WORK's name)")
    args = ap.parse_args(argv)
    saved = SAVED / (args.name or args.work.resolve().name)
    if args.action == "save":
        n = save_results(args.work, saved)
        print(f"saved {n} changed result(s) of {args.work} to {saved}")
    else:
        n = restore_results(saved, args.work)
        print(f"restored {n} result(s) from {saved} to {args.work}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
