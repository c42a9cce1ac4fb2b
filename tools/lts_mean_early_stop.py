"""Could a stalled steady (LTS) run stop before its last iteration and keep its means?

For every point of one or more CFD batch folders whose steady run ran past N_min
iterations (a stalled one: to ``--max-iter``), the iteration count N >= N_min (each of
``--n-min``) at which the runner's live check (``--lts-mean-min-iter``,
:func:`rom.cfd.convergence.live_flat`) would first ask the solver to stop: inlet mass
flow and reed force flat to 0.8 S over the last tenth of the first N iterations (S: the
rule's ``--lts-mean-max-spread``; 0.8: :data:`rom.cfd.convergence.LIVE_MARGIN`), and
inlet and outlet flow balanced there to 0.8 x 0.5 %. Its means at N against the same
means at the run's end: what a run stopped there would have kept. Points are grouped:
stalled (status ``unconverged``, or ``lts-mean``, :mod:`rom.cfd.lts_mean`), and those
that converged later (the stop would cut them short). ``--flatness-only`` leaves the
balance out: how the means of any flat run evolve, balanced or not (the rule itself
refuses unbalanced ones). Why: on the 3D half model a stalled point's 2000 iterations
cost 15-25 min of CPU at 0.02-0.05 mm, and most of a table's small-lift points stall.

    python tools/lts_mean_early_stop.py FOLDER [FOLDER ...] [--n-min 400,600,1000]
        [--max-spread 0.01] [--max-iter 2000] [--flatness-only] [--points]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from rom.cfd.axisymmetric import AxisymmetricCase
from rom.cfd.convergence import BALANCE_TOL, LIVE_MARGIN, flatness_tail, relative_spread
from rom.cfd.flapper3d.case import Flapper3DCase
from rom.cfd.monitors import read_force_history, read_series

COMPONENT = {"axisymmetric": AxisymmetricCase.force_component,
             "flapper3d": Flapper3DCase.force_component}
MIN_TAIL = 2  # rom.cfd.post's: the window is the last tenth of the iterations
STALLED = ("unconverged", "lts-mean")
CONVERGED = ("converged",)  # a run the stop would also cut, before its convergence


def window(series: np.ndarray, n: int) -> np.ndarray:
    """The flatness window of the first n values (:func:`rom.cfd.convergence.flatness_tail`,
    as the batch's post-processing and the live check take it)."""
    return series[n - flatness_tail(n, MIN_TAIL):n]


def balance(m_in: np.ndarray, m_out: np.ndarray, n: int) -> float:
    """|inlet - outlet| / inlet of the window means (inf for a zero inlet)."""
    a, b = float(window(m_in, n).mean()), float(window(m_out, n).mean())
    return abs(a - b) / a if a > 0 else math.inf


def first_stop(m_in: np.ndarray, m_out: np.ndarray, force: np.ndarray, n_min: int,
               max_spread: float, *, with_balance: bool = True) -> int | None:
    """The first iteration count n >= n_min at which the live check would stop the run
    (polling every iteration; a real poll comes a few iterations later); None if never."""
    limit = LIVE_MARGIN * max_spread
    for n in range(n_min, min(len(m_in), len(m_out), len(force)) + 1):
        if (relative_spread(window(m_in, n)) <= limit
                and relative_spread(window(force, n)) <= limit
                and (not with_balance or balance(m_in, m_out, n) <= LIVE_MARGIN * BALANCE_TOL)):
            return n
    return None


def point_rows(folder: Path, n_mins: list[int], max_spread: float, *,
               with_balance: bool = True, max_iter: int = 2000) -> list[dict]:
    """One row per point of ``folder`` with a steady history: where it would stop for
    each N_min, and its means there against those at the end."""
    rows = []
    for rj in sorted(folder.glob("L*_dp*/result.json")):
        r = json.loads(rj.read_text())
        if r.get("status") not in STALLED + CONVERGED:
            continue
        pp = rj.parent / "postProcessing"
        try:
            kind = json.loads((rj.parent / "case.json").read_text())["kind"]
            m = -read_series(pp / "mdotIn" / "0" / "surfaceFieldValue.dat")[:, 1]
            m_out = read_series(pp / "mdotOut" / "0" / "surfaceFieldValue.dat")[:, 1]
            f = read_force_history(pp / "reedForces" / "0" / "force.dat",
                                   component=COMPONENT[kind])[:, 1]
        except (OSError, ValueError, IndexError, KeyError):
            continue  # no steady history kept
        n = min(len(m), len(f), len(m_out))
        if r["status"] in STALLED and n < max_iter:
            continue  # stopped early itself (--lts-mean-min-iter): no full run to compare
        m_end, f_end = float(window(m, n).mean()), float(window(f, n).mean())
        row: dict = {"point": f"{folder.name}/{rj.parent.name}", "lift_mm": r["lift_m"] * 1e3,
                     "dp_bar": r["dp_pa"] / 1e5, "n": n, "stop": {},
                     "stalled": r["status"] in STALLED, "balance": balance(m, m_out, n)}
        for n_min in n_mins:
            k = (first_stop(m, m_out, f, n_min, max_spread, with_balance=with_balance)
                 if n_min < n else None)
            if k is not None and k < n:
                row["stop"][n_min] = (k, float(window(m, k).mean()) / m_end - 1.0,
                                      float(window(f, k).mean()) / f_end - 1.0)
        rows.append(row)
    return rows


def _table(group: list[dict], n_mins: list[int]) -> None:
    total = sum(r["n"] for r in group)
    print("| N_min | points stopped early | iterations saved | mdot: max / median | "
          "force: max / median |")
    print("|---|---|---|---|---|")
    for n_min in n_mins:
        hits = [(r["n"], *r["stop"][n_min]) for r in group if n_min in r["stop"]]
        if not hits:
            print(f"| {n_min} | 0 of {len(group)} | 0 | | |")
            continue
        saved = sum(n - k for n, k, _, _ in hits)
        dm = [abs(h[2]) for h in hits]
        df = [abs(h[3]) for h in hits]
        print(f"| {n_min} | {len(hits)} of {len(group)} | {saved} ({100 * saved / total:.0f} %)"
              f" | {100 * max(dm):.2f} / {100 * float(np.median(dm)):.2f} % | "
              f"{100 * max(df):.2f} / {100 * float(np.median(df)):.2f} % |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", type=Path, help="CFD batch folders")
    ap.add_argument("--n-min", default="400,600,800,1000,1200,1500",
                    help="fewest iterations before a stop (comma-separated values to try)")
    ap.add_argument("--max-spread", type=float, default=0.01,
                    help="the rule's spread S (the stop needs 0.8 S)")
    ap.add_argument("--max-iter", type=int, default=2000,
                    help="the batch's --max-iter: a stalled run shorter than it stopped early "
                         "itself and is left out")
    ap.add_argument("--flatness-only", action="store_true",
                    help="stop on flatness alone (the balance left out)")
    ap.add_argument("--points", action="store_true", help="also print every point")
    args = ap.parse_args(argv)
    n_mins = sorted(int(x) for x in args.n_min.split(","))
    rows = [row for folder in args.folders
            for row in point_rows(folder, n_mins, args.max_spread,
                                  with_balance=not args.flatness_only,
                                  max_iter=args.max_iter)]
    if not rows:
        print("no point with a steady history")
        return 1
    if args.points:
        for r in rows:
            cells = "; ".join(f">={n_min}: stop {k}, {100 * dm:+.2f} / {100 * df:+.2f} %"
                              for n_min, (k, dm, df) in r["stop"].items())
            print(f"{r['point']:36s} {r['lift_mm']:.4f} mm {r['dp_bar']:5.2f} bar "
                  f"{r['n']} it, in/out {r['balance']:.1e} | {cells or 'no stop'}")
    how = "flatness alone" if args.flatness_only else "flatness and balance"
    for stalled, what in ((True, "stalled points (unconverged or LTS means)"),
                          (False, "points that converged later")):
        group = [r for r in rows if r["stalled"] is stalled]
        n_bal = sum(1 for r in group if r["balance"] <= BALANCE_TOL)
        print(f"\n{len(group)} {what} ({n_bal} balanced to {BALANCE_TOL:g} at their end), "
              f"{sum(r['n'] for r in group)} iterations; the live check's stop ({how}, "
              f"0.8 x S = {LIVE_MARGIN * args.max_spread:g}): means there against the "
              "full run's")
        if group:
            _table(group, n_mins)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
