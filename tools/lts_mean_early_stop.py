"""Could a stalled steady (LTS) run stop before its last iteration and keep its means?

For every point of one or more CFD batch folders whose steady run ran to its last
iteration without converging (status ``unconverged``, or ``lts-mean``: accepted by the
LTS-mean rule, :mod:`rom.cfd.lts_mean`), and apart for those that converged later (the
stop, which looks at flatness alone, would cut them short), the inlet mass flow and the reed force
averaged over the last 10 % of the first N iterations (the window of the flatness
criterion) against the same means at the run's end, where N is the first iteration
count of at least N_min (each of ``--n-min``) at which both relative spreads (max - min
over mean) over that window are at most 0.8 S (S: the rule's ``--lts-mean-max-spread``;
0.8: the live check's margin, :data:`rom.cfd.convergence.LIVE_MARGIN`): what a run
stopped there would have kept. Why: on the 3D half model a stalled
point's 2000 iterations cost 15-25 min of CPU at 0.02-0.05 mm, and most of a table's
small-lift points stall.

    python tools/lts_mean_early_stop.py FOLDER [FOLDER ...]
        [--n-min 400,600,800,1000,1200,1500] [--max-spread 0.01] [--points]
"""

from __future__ import annotations

import argparse
import json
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


def tail_stats(mdot: np.ndarray, force: np.ndarray, n: int) -> tuple[float, float, float, float]:
    """Means and relative spreads of both series over the flatness window of the first n
    iterations (:func:`rom.cfd.convergence.flatness_tail`, as the batch's post-processing
    takes it, ``rom.cfd.post``)."""
    k = flatness_tail(n, MIN_TAIL)
    m, f = mdot[n - k:n], force[n - k:n]
    return (float(m.mean()), float(f.mean()), relative_spread(m), relative_spread(f))


def first_stop(mdot: np.ndarray, force: np.ndarray, n_min: int, max_spread: float
               ) -> int | None:
    """The first iteration count n >= n_min at which both spreads over the last 10 % of
    the first n iterations are at most ``LIVE_MARGIN * max_spread``: where the runner's
    live check (:func:`rom.cfd.convergence.live_flat`), polling every iteration, would
    ask the solver to stop (a real poll comes a few iterations later); None if never."""
    limit = LIVE_MARGIN * max_spread
    for n in range(n_min, min(len(mdot), len(force)) + 1):
        _, _, sm, sf = tail_stats(mdot, force, n)
        if sm <= limit and sf <= limit:
            return n
    return None


def point_rows(folder: Path, n_mins: list[int], max_spread: float) -> list[dict]:
    """One row per stalled point of ``folder``: where it would stop for each N_min, and
    its means there against those at the end."""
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
        m_end, f_end, _, _ = tail_stats(m, f, n)
        k = flatness_tail(n, MIN_TAIL)
        balance = abs(m_end - float(np.mean(m_out[n - k:n]))) / abs(m_end)
        row: dict = {"point": f"{folder.name}/{rj.parent.name}", "lift_mm": r["lift_m"] * 1e3,
                     "dp_bar": r["dp_pa"] / 1e5, "n": n, "stop": {},
                     "stalled": r["status"] in STALLED, "balance": balance}
        for n_min in n_mins:
            k = first_stop(m, f, n_min, max_spread) if n_min < n else None
            if k is not None and k < n:
                mm, ff, _, _ = tail_stats(m, f, k)
                row["stop"][n_min] = (k, mm / m_end - 1.0, ff / f_end - 1.0)
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", type=Path, help="CFD batch folders")
    ap.add_argument("--n-min", default="400,600,800,1000,1200,1500",
                    help="fewest iterations before a stop (comma-separated values to try)")
    ap.add_argument("--max-spread", type=float, default=0.01,
                    help="the spread both series must be within to stop")
    ap.add_argument("--points", action="store_true", help="also print every point")
    args = ap.parse_args(argv)
    n_mins = sorted(int(x) for x in args.n_min.split(","))
    s = args.max_spread
    rows = [row for folder in args.folders
            for row in point_rows(folder, n_mins, s)]
    if not rows:
        print("no point with a steady history")
        return 1
    if args.points:
        for r in rows:
            cells = "; ".join(f">={n_min}: stop {k}, {100 * dm:+.2f} / {100 * df:+.2f} %"
                              for n_min, (k, dm, df) in r["stop"].items())
            print(f"{r['point']:36s} {r['lift_mm']:.4f} mm {r['dp_bar']:5.2f} bar "
                  f"{r['n']} it | {cells or 'never flat'}")
    unbalanced = [r for r in rows if r["stalled"] and not r["balance"] <= BALANCE_TOL]
    print(f"{len(unbalanced)} stalled points left out: inlet and outlet flow differ by more "
          f"than {BALANCE_TOL:g} over the window (the rule refuses them, rom.cfd.lts_mean): "
          + ", ".join(f"{r['point']} ({r['balance']:.1e})" for r in unbalanced))
    for stalled, what in ((True, "balanced stalled points (unconverged or LTS means)"),
                          (False, "points that converged later (the stop would cut them "
                                  "short)")):
        group = [r for r in rows if r["stalled"] is stalled and r not in unbalanced]
        total = sum(r["n"] for r in group)
        print(f"\n{len(group)} {what}, {total} iterations; stopped at the first iteration "
              f">= N_min where both spreads <= {LIVE_MARGIN:g} x {s:g}: means against "
              "the full run's")
        if not group:
            continue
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
            print(f"| {n_min} | {len(hits)} of {len(group)} | {saved} "
                  f"({100 * saved / total:.0f} %) | {100 * max(dm):.2f} / "
                  f"{100 * float(np.median(dm)):.2f} % | {100 * max(df):.2f} / "
                  f"{100 * float(np.median(df)):.2f} % |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
