"""checkMesh of an FSI run's moving mesh: every written time, and the run's extreme lifts.

    PYTHONPATH=$PWD python tools/fsi_mesh_check.py runs/fsi/corner [--json FILE]

The run writes its moved points only every ``write_interval_s``, which misses the lift's
extremes.  The mesh at an extreme lift is made from the written time with the largest
disk displacement: ``displacementLaplacian`` with uniform diffusivity solves a linear
equation whose only non-zero boundary value is the disk's displacement, so the interior
displacement is that field times (lift - initial lift) / (its lift - initial lift).  The
scaling is checked where it can be: scaled to another written time's lift, it must give
that time's points (the largest point difference is printed, against the smallest cell).
Every mesh is checked in a scratch copy (the run's folder is not written to).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from rom.cfd.foam import openfoam_env
from rom.cfd.fsi.history import read_history

_NUM = r"([-+0-9.eE]+)"


def read_points(path: Path) -> tuple[str, np.ndarray, str]:
    """(header, points (n, 3), trailer) of an ascii OpenFOAM points file."""
    text = path.read_text()
    m = re.search(r"\n(\d+)\n\(\n", text)
    if m is None:
        raise ValueError(f"{path}: not an ascii vectorField")
    n = int(m.group(1))
    body_start = m.end()
    end = text.index("\n)\n", body_start)
    rows = re.findall(rf"\({_NUM} {_NUM} {_NUM}\)", text[body_start:end])
    pts = np.array(rows, dtype=float)
    if pts.shape != (n, 3):
        raise ValueError(f"{path}: {n} points declared, {pts.shape[0]} read")
    return text[:body_start], pts, text[end:]


def write_points(path: Path, header: str, pts: np.ndarray, trailer: str) -> None:
    body = "\n".join(f"({x:.12g} {y:.12g} {z:.12g})" for x, y, z in pts)
    path.write_text(header + body + trailer)


def check_mesh(case: Path, pts: np.ndarray, env: dict[str, str]) -> dict[str, object]:
    """checkMesh of ``case``'s mesh with its points replaced by ``pts`` (scratch copy)."""
    with tempfile.TemporaryDirectory(prefix="fsi_mesh_") as tmp:
        t = Path(tmp)
        shutil.copytree(case / "system", t / "system")
        shutil.copytree(case / "constant" / "polyMesh", t / "constant" / "polyMesh")
        header, _, trailer = read_points(case / "constant" / "polyMesh" / "points")
        write_points(t / "constant" / "polyMesh" / "points", header, pts, trailer)
        out = subprocess.run(["checkMesh", "-case", str(t)], capture_output=True, text=True,
                             env=env, check=False).stdout

    def grab(pattern: str) -> float:
        m = re.search(pattern, out)
        return float(m.group(1).rstrip(".")) if m else float("nan")

    failed = re.search(r"Failed (\d+) mesh checks", out)
    return {
        "mesh_ok": "Mesh OK." in out,
        "failed_checks": int(failed.group(1)) if failed else 0,
        "max_non_orthogonality_deg": grab(rf"Mesh non-orthogonality Max: {_NUM}"),
        "max_skewness": grab(rf"Max skewness = {_NUM}"),
        "max_aspect_ratio": grab(rf"Max aspect ratio = {_NUM}"),
        "min_volume_m3": grab(rf"Min volume = {_NUM}"),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", type=Path)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    env = openfoam_env()
    case: Path = args.case
    hist = read_history(case)
    x0 = float(hist.record["base"]["lift_m"])
    _, p0, _ = read_points(case / "constant" / "polyMesh" / "points")
    written = sorted((d for d in case.iterdir()
                      if re.fullmatch(r"[0-9.eE+-]+", d.name)
                      and (d / "polyMesh" / "points").is_file()),
                     key=lambda d: float(d.name))
    results: dict[str, dict[str, object]] = {}
    disp = {}
    for d in written:
        t = float(d.name)
        lift = float(np.interp(t, hist.t_s, hist.lift_m))
        _, p, _ = read_points(d / "polyMesh" / "points")
        disp[d.name] = (lift, p - p0)
        results[f"t={d.name}"] = {"lift_m": lift, **check_mesh(case, p, env)}
    ref_name = max(disp, key=lambda k: abs(disp[k][0] - x0))
    ref_lift, ref_d = disp[ref_name]
    scale_m = ref_d[:, 1].max() - ref_d[:, 1].min()
    # the linearity the extremes rest on, tried on every other written time
    lin_err = max((float(np.abs(p_d - (lift - x0) / (ref_lift - x0) * ref_d).max())
                   for k, (lift, p_d) in disp.items() if k != ref_name and abs(lift - x0) > 0),
                  default=float("nan"))
    small = float(hist.record.get("n_gap", 8))
    print(f"reference time {ref_name} (lift {ref_lift * 1e3:.4f} mm); largest point error of "
          f"the scaled displacement at the other written times {lin_err:.3g} m "
          f"(largest displacement {scale_m:.3g} m; a gap cell at x0 {x0 / small:.3g} m)")
    for label, lift in (("min lift", float(hist.lift_m.min())),
                        ("max lift", float(hist.lift_m.max()))):
        pts = p0 + (lift - x0) / (ref_lift - x0) * ref_d
        results[label] = {"lift_m": lift, **check_mesh(case, pts, env)}
    for name, r in results.items():
        verdict = "Mesh OK" if r["mesh_ok"] else f"FAILED {r['failed_checks']} checks"
        print(f"{name:>14}: lift {r['lift_m'] * 1e3:.4f} mm, {verdict}, "
              f"non-orth {r['max_non_orthogonality_deg']:.3g} deg, skewness "
              f"{r['max_skewness']:.3g}, aspect {r['max_aspect_ratio']:.3g}, min volume "
              f"{r['min_volume_m3']:.3g} m3")
    if args.json is not None:
        args.json.write_text(json.dumps({"linearity_error_m": lin_err, **results}, indent=2)
                             + "\n")
    return 0 if all(r["mesh_ok"] for r in results.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
