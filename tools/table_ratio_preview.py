"""A PREVIEW table: the disk table with its coefficients scaled by the 3D table's ratio
where the (partial) 3D table has converged points, to see what the real reed's
coefficients would change in a scene before the 3D table is complete (issue 13 item 3).

    python tools/table_ratio_preview.py DISK.h5 PARTIAL_3D.h5 --out PREVIEW.h5
    flapper run discharge-60bar --set tables.file=PREVIEW.h5 --no-plots --out out/p60

At every lift of the disk table that the 3D table also holds: alpha (and the raw mass
flow) times alpha_3D / alpha_disk, c_pv (and the force) times c_pv_3D / c_pv_disk, the
ratio taken at the same dp level, or where the 3D point is not converged at the row's
nearest converged dp level; at lifts the 3D table has no converged point: unchanged
(ratio 1). The disk's pressure distributions are kept (the ROM scales each to its
force), so the *shape* of the real reed's load is not in it, and the ratio jumps
between the last 3D lift and the next disk lift below (the ROM's bilinear lookup
blends them over that interval). Not a table of any valve: its provenance says so, and
it is never shipped. Prints the ratio grid.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

from rom.tables.table_file import read_table, write_table


def ratio_grid(disk, part, q: str) -> np.ndarray:  # noqa: ANN001
    """part.q / disk.q on the disk's grid (1 where the 3D table has no converged row)."""
    k = np.ones_like(np.asarray(getattr(disk, q), float))
    for i, x in enumerate(disk.lift_m):
        hit = np.flatnonzero(np.isclose(part.lift_m, x, rtol=1e-9, atol=0.0))
        if hit.size == 0:
            continue
        ib = int(hit[0])
        ok = [jb for jb in range(part.dp_pa.size) if part.converged[ib, jb]]
        if not ok:
            continue
        for j, p in enumerate(disk.dp_pa):
            jb = min(ok, key=lambda jb: abs(np.log(part.dp_pa[jb] / p)))
            jd = int(np.argmin(np.abs(disk.dp_pa - part.dp_pa[jb])))
            k[i, j] = float(getattr(part, q)[ib, jb]) / float(getattr(disk, q)[i, jd])
    return k


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("disk", type=Path)
    ap.add_argument("part", type=Path, help="the partial 3D table (tables build --assemble-only)")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    disk = read_table(args.disk)
    part = read_table(args.part, allow_unconverged=True)
    k_a, k_c = ratio_grid(disk, part, "alpha"), ratio_grid(disk, part, "c_pv")
    attrs = dict(disk.attrs)
    attrs["provenance"] = (f"PREVIEW, not a table of any valve: {args.disk.name} with alpha "
                           f"and c_pv scaled by the ratio of the partial 3D table "
                           f"{args.part.name} (tools/table_ratio_preview.py); "
                           f"{attrs.get('provenance', '')}")
    out = replace(disk, alpha=disk.alpha * k_a, mdot_kg_s=disk.mdot_kg_s * k_a,
                  c_pv=disk.c_pv * k_c, force_n=disk.force_n * k_c, attrs=attrs,
                  uncertainty=None, path=None, file_sha256=None)
    write_table(args.out, out)
    print("dp / bar: " + " ".join(f"{p / 1e5:6.2f}" for p in disk.dp_pa))
    for name, k in (("alpha", k_a), ("c_pv", k_c)):
        print(f"{name} ratio 3D / disk:")
        for i, x in enumerate(disk.lift_m):
            if np.any(k[i] != 1.0):
                print(f"  {x * 1e3:6.3f} mm: " + " ".join(f"{v:6.3f}" for v in k[i]))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
