"""Re-sample p* of finished batch cases from their reed faces (foamlib read-back).

    python tools/resample_reed_pressure.py runs/refaxi2 [runs/ref3d ...]

Cases solved before the runner sampled the reed faces (``system/reedFaces``, run by
``rom.cfd.run.sample_reed_faces`` after every solve) carry a p* from an OpenFOAM point
set read with numpy.  For every case folder with a ``result.json`` and a solved time
directory this copies the template's ``system/reedFaces`` into the case, samples the
latest time, recomputes ``pressure_star`` with ``rom.cfd.post.reed_pressure_star`` and
rewrites ``result.json`` atomically (nothing else in it changes).  It prints the largest
change of p* per case.  Afterwards ``flapper tables build ... --assemble-only`` with the
batch's arguments writes the table again.  Reruns skip cases already re-sampled.
"""

from __future__ import annotations

import argparse
import math
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np

from rom.cfd.batch.factory import load_case
from rom.cfd.batch.records import read_result, write_result
from rom.cfd.foam import latest_time
from rom.cfd.post import read_reed_faces, reed_pressure_star
from rom.cfd.run import REED_FACES_DICT, sample_reed_faces

TEMPLATES = {
    "axisymmetric": Path(__file__).resolve().parents[1] / "cfd_cases" / "axisymmetric"
    / "template",
    "flapper3d": Path(__file__).resolve().parents[1] / "cfd_cases" / "flapper3d" / "template",
}


def resample(case_dir: Path) -> str:
    """Re-sample one case; return a one-line report."""
    res = read_result(case_dir)
    if res is None:
        return "no result.json: skipped"
    t = latest_time(case_dir)
    if t is None or float(t) == 0.0:
        return f"no solved time ({res.reason[:40]}): skipped"
    case = load_case(case_dir)
    if read_reed_faces(case_dir) is None:
        shutil.copy2(TEMPLATES[case.kind] / REED_FACES_DICT, case_dir / REED_FACES_DICT)
        sample_reed_faces(case_dir)
    new = reed_pressure_star(case_dir, case)
    old = np.asarray(res.pressure_star, dtype=float)
    write_result(case_dir, replace(res, pressure_star=[float(v) for v in new]))
    if old.shape != new.shape:
        return f"t={t}, {old.size} -> {new.size} stations, converged {res.converged}"
    change = float(np.nanmax(np.abs(new - old))) if np.isfinite(old).any() else math.nan
    return f"t={t}, max |dp*| {change:.4f}, converged {res.converged}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("work", nargs="+", help="batch work folders (runs/NAME)")
    args = ap.parse_args(argv)
    for work in args.work:
        for d in sorted(p for p in Path(work).iterdir() if (p / "case.json").is_file()):
            print(f"{d}: {resample(d)}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
