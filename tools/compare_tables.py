"""Compare two lookup tables point by point: the change of alpha and c_pv from A to B.

    python tools/compare_tables.py A.h5 B.h5 [--png change.png]

For every (lift, dp) that both tables hold and both converged, prints alpha and c_pv of
A and B and the relative change B / A - 1, then the largest change per lift, and
optionally plots the changes against lift per dp level.  Lifts and dp levels are matched
by value (relative tolerance 1e-9); a point only one table holds, or that either marks
unconverged, is listed as such, never compared.  Used for mesh studies of whole tables
(e.g. the shipped table against the corner-refined batch, docs/cfd_tables.md).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rom.tables.table_file import LookupTable, read_table


def _match(a: np.ndarray, b: np.ndarray) -> list[tuple[int, int]]:
    """Index pairs (i in a, k in b) of equal values."""
    return [(i, int(k[0])) for i, v in enumerate(a)
            if (k := np.flatnonzero(np.isclose(b, v, rtol=1e-9, atol=0.0))).size]


def compare(a: LookupTable, b: LookupTable) -> list[dict]:
    """One row per (lift, dp) held by both: values, changes, or why not compared."""
    rows = []
    for i, ib in _match(a.lift_m, b.lift_m):
        for j, jb in _match(a.dp_pa, b.dp_pa):
            row = {"lift_m": float(a.lift_m[i]), "dp_pa": float(a.dp_pa[j])}
            ok_a, ok_b = bool(a.converged[i, j]), bool(b.converged[ib, jb])
            if ok_a and ok_b:
                row.update(alpha_a=float(a.alpha[i, j]), alpha_b=float(b.alpha[ib, jb]),
                           c_pv_a=float(a.c_pv[i, j]), c_pv_b=float(b.c_pv[ib, jb]))
                row["d_alpha"] = row["alpha_b"] / row["alpha_a"] - 1.0
                row["d_c_pv"] = row["c_pv_b"] / row["c_pv_a"] - 1.0
            else:
                row["skip"] = " and ".join(n for n, ok in (("A", ok_a), ("B", ok_b)) if not ok)
            rows.append(row)
    return rows


def plot(rows: list[dict], path: Path, title: str) -> None:
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rom.atomic import atomic_path

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for dp in sorted({r["dp_pa"] for r in rows}):
        sel = [r for r in rows if r["dp_pa"] == dp and "skip" not in r]
        if not sel:
            continue
        x = [r["lift_m"] * 1e3 for r in sel]
        for ax, key in ((axes[0], "d_alpha"), (axes[1], "d_c_pv")):
            ax.plot(x, [100 * r[key] for r in sel], "o-", ms=3, label=f"{dp / 1e5:.2f} bar")
    for ax, name in ((axes[0], "alpha"), (axes[1], "c_pv")):
        ax.axhline(0.0, color="k", lw=0.6)
        for lim in (-2.0, 2.0):
            ax.axhline(lim, color="grey", lw=0.6, ls=":")
        ax.set(xlabel="lift x / mm", ylabel=f"{name}: B / A - 1 / %", xscale="log")
        ticks = [0.02, 0.05, 0.1, 0.2, 0.5, 1.0]
        ax.xaxis.set_major_locator(matplotlib.ticker.FixedLocator(ticks))
        ax.xaxis.set_major_formatter(matplotlib.ticker.FixedFormatter([f"{t:g}" for t in ticks]))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    axes[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", help="reference table (HDF5)")
    ap.add_argument("b", help="table compared with it (HDF5)")
    ap.add_argument("--png", default="", help="also plot the changes into this PNG")
    args = ap.parse_args(argv)
    a = read_table(args.a, allow_unconverged=True)
    b = read_table(args.b, allow_unconverged=True)
    rows = compare(a, b)
    if not rows:
        print(f"{args.a} and {args.b} share no (lift, dp) point")
        return 1
    print(f"A = {args.a}\nB = {args.b}")
    print(f"{'lift/mm':>8s} {'dp/bar':>6s} {'alpha A':>8s} {'alpha B':>8s} {'d_alpha':>8s} "
          f"{'c_pv A':>7s} {'c_pv B':>7s} {'d_c_pv':>7s}")
    for r in rows:
        head = f"{r['lift_m'] * 1e3:8.4f} {r['dp_pa'] / 1e5:6.2f}"
        if "skip" in r:
            print(f"{head}   not compared: unconverged in {r['skip']}")
        else:
            print(f"{head} {r['alpha_a']:8.4f} {r['alpha_b']:8.4f} {100 * r['d_alpha']:+7.1f}% "
                  f"{r['c_pv_a']:7.4f} {r['c_pv_b']:7.4f} {100 * r['d_c_pv']:+6.1f}%")
    done = [r for r in rows if "skip" not in r]
    print(f"{len(done)} of {len(rows)} shared points compared; largest |change| per lift:")
    for lift in sorted({r["lift_m"] for r in done}):
        sel = [r for r in done if r["lift_m"] == lift]
        da = max(sel, key=lambda r: abs(r["d_alpha"]))
        dc = max(sel, key=lambda r: abs(r["d_c_pv"]))
        print(f"  {lift * 1e3:.4f} mm: alpha {100 * da['d_alpha']:+.1f} % "
              f"({da['dp_pa'] / 1e5:.2f} bar), c_pv {100 * dc['d_c_pv']:+.1f} % "
              f"({dc['dp_pa'] / 1e5:.2f} bar), {len(sel)} dp levels")
    if args.png:
        plot(rows, Path(args.png), f"B = {Path(args.b).name} against A = {Path(args.a).name}")
        print(f"plot: {args.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
