"""Where on the disk the gas damps it: each pressure probe's part in phase with the velocity.

    PYTHONPATH=$PWD python tools/fsi_probe_split.py runs/fsi/base runs/fsi/corner \
        [--from 4e-4 --to 1.2e-3]

The ``reedPressure`` probes (:func:`rom.cfd.fsi.case.reed_probe_points`) sample the disk's
lower face under the bore, on the land and over the recess (the rim), and its upper
face.  Each probe's pressure is fitted as ``p = a + b (x - mean x) + e v`` over the window
(the same least squares as :func:`rom.cfd.fsi.history.gas_force_fit`) and its damping
``c = -e A`` (lower face, the force pushes up) or ``+e A`` (upper face) taken over its
annulus ``A`` (midpoints between probes; the lower face's annuli end at the bore and
seat radii).  Summed by region and compared with the gas-force fit's c_gas; a coarse
quadrature of 9 probes per face, so the sum agrees with c_gas only roughly.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

from rom.cfd.fsi.history import gas_force_fit, read_history


def _probes(folder: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(radii (n,), y (n,), rows (t, p...)) of the reedPressure probes, restarts spliced."""
    parts = sorted((folder / "postProcessing" / "reedPressure").iterdir(),
                   key=lambda d: float(d.name))
    head = (parts[0] / "p").read_text()
    pos = np.array([[float(a), float(b)] for a, b in
                    re.findall(r"# Probe \d+ \((\S+) (\S+) \S+\)", head)])
    rows = []
    for d in parts:
        data = np.loadtxt(d / "p", comments="#")
        if rows:
            data = data[data[:, 0] > rows[-1][-1, 0]]
        rows.append(data)
    return pos[:, 0], pos[:, 1], np.concatenate(rows)


def _edges(r: np.ndarray, lo: float, hi: float) -> np.ndarray:
    mid = 0.5 * (r[1:] + r[:-1])
    return np.concatenate([[lo], mid, [hi]])


def split(folder: Path, t0: float, t1: float) -> dict[str, float]:
    hist = read_history(folder)
    b = hist.record["base"]
    r_b, r_s, r_h = (0.5 * float(b[k]) for k in
                     ("bore_diameter_m", "seat_outer_diameter_m", "head_diameter_m"))
    r, y, rows = _probes(folder)
    t = rows[:, 0]
    sel = (t >= t0) & (t <= t1)
    x = np.interp(t[sel], hist.t_s, hist.lift_m)
    v = np.interp(t[sel], hist.t_s, hist.velocity_m_s)
    a = np.column_stack([np.ones_like(x), x - x.mean(), v])
    lower = y < y.max() - 1e-9
    out = {"bore": 0.0, "land": 0.0, "rim": 0.0, "upper": 0.0}
    areas = np.zeros(r.size)
    lr = r[lower]
    for lo, hi in ((0.0, r_b), (r_b, r_s), (r_s, r_h)):
        m = (lr > lo) & (lr < hi)
        e = _edges(lr[m], lo, hi)
        idx = np.flatnonzero(lower)[m]
        areas[idx] = np.pi * (e[1:] ** 2 - e[:-1] ** 2)
    up = np.flatnonzero(~lower)
    e = _edges(r[up], 0.0, r_h)
    areas[up] = np.pi * (e[1:] ** 2 - e[:-1] ** 2)
    for i in range(r.size):
        coef = np.linalg.lstsq(a, rows[sel, 1 + i], rcond=None)[0]
        if lower[i]:
            c = -coef[2] * areas[i]
            region = "bore" if r[i] < r_b else "land" if r[i] < r_s else "rim"
        else:
            c = coef[2] * areas[i]
            region = "upper"
        out[region] += float(c)
    out["sum"] = sum(out[k] for k in ("bore", "land", "rim", "upper"))
    out["c_gas_fit"] = gas_force_fit(hist, t0, t1)[0]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", type=Path, nargs="+")
    ap.add_argument("--from", dest="t0", type=float, default=4e-4)
    ap.add_argument("--to", dest="t1", type=float, default=1.2e-3)
    args = ap.parse_args(argv)
    print(f"damping c / (N s/m), {args.t0 * 1e3:g}-{args.t1 * 1e3:g} ms")
    print(f"{'case':>24} " + " ".join(f"{k:>9}" for k in
                                      ("bore", "land", "rim", "upper", "sum", "c_gas_fit")))
    for case in args.cases:
        s = split(case, args.t0, args.t1)
        print(f"{case.name:>24} " + " ".join(f"{s[k]:9.4f}" for k in
                                             ("bore", "land", "rim", "upper", "sum",
                                              "c_gas_fit")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
