"""Does the mean of a stalled steady (LTS) run stand in for its time average?

For every time-averaged point of one or more CFD batch folders (the table's own and
the mesh study's ``mesh_res*`` folders alike), the steady run's inlet mass flow and reed
force, averaged over its last 10 % of iterations (the window of the batch's flatness
criterion, :func:`rom.cfd.convergence.evaluate_criteria`), against the accepted time
average of the same point (``result.json``). Why: a time average costs 10-60 times a
steady point (3D at the smallest lifts: about 2 h of CPU for 3e-4 s of physical time at
0.58 s per step), and the table stores only the inlet flow (alpha) and the force (c_pv)
and the pressure on the reed. If the stalled run's mean is close enough, most time
averages can be skipped. The table is grouped by the relative spread (max - min over
mean) of both quantities over that window: the rule a batch would apply before deciding.

    python tools/lts_mean_vs_time_average.py /work/cfd_runs/reference_valve_axisymmetric \\
        /work/cfd_runs/reference_valve_axisymmetric/mesh_res0.707 [--kind axisymmetric]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from rom.cfd.axisymmetric import AxisymmetricCase
from rom.cfd.flapper3d.case import Flapper3DCase
from rom.cfd.monitors import read_force_history, read_series

# the cases' own force_scale (the wedge's default 5 deg; the half model) and axis
SCALE = {"axisymmetric": 360.0 / AxisymmetricCase.wedge_deg, "flapper3d": 2.0}
COMPONENT = {"axisymmetric": AxisymmetricCase.force_component,
             "flapper3d": Flapper3DCase.force_component}
TAIL = 0.1                                          # the flatness criterion's window
SPREADS = (1e-3, 3e-3, 1e-2, 3e-2, np.inf)


def compare(folder: Path, kind: str) -> list[dict[str, float | str]]:
    """One row per time-averaged point of ``folder``: spreads and relative differences."""
    rows: list[dict[str, float | str]] = []
    for rj in sorted(folder.glob("L*_dp*/result.json")):
        r = json.loads(rj.read_text())
        if not (r.get("converged") and r.get("time_averaged")):
            continue
        pp = rj.parent / "postProcessing"
        try:
            m = read_series(pp / "mdotIn" / "0" / "surfaceFieldValue.dat")
            f = read_force_history(pp / "reedForces" / "0" / "force.dat",
                                   component=COMPONENT[kind])
        except (OSError, ValueError, IndexError):
            continue  # no steady history kept (a point continued from another's average)
        k = max(int(min(len(m), len(f)) * TAIL), 10)
        mdot = -m[-k:, 1] * SCALE[kind]
        force = f[-k:, 1] * SCALE[kind]
        rows.append({
            "point": f"{folder.name}/{rj.parent.name}", "lift_mm": r["lift_m"] * 1e3,
            "dp_bar": r["dp_pa"] / 1e5,
            "spread_mdot": float(np.ptp(mdot) / abs(mdot.mean())),
            "spread_force": float(np.ptp(force) / abs(force.mean())),
            "dmdot_rel": float(mdot.mean() / r["mdot_in_kg_s"] - 1.0),
            "dforce_rel": float(force.mean() / r["force_n"] - 1.0),
        })
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", type=Path, help="CFD batch folders")
    ap.add_argument("--kind", choices=sorted(SCALE), default="axisymmetric")
    ap.add_argument("--points", action="store_true", help="also print every point")
    args = ap.parse_args(argv)
    rows = [row for folder in args.folders for row in compare(folder, args.kind)]
    if not rows:
        print("no time-averaged point with a steady history")
        return 1
    if args.points:
        for r in rows:
            print(f"{r['point']:40s} {r['lift_mm']:.4f} mm {r['dp_bar']:5.2f} bar  spread "
                  f"{r['spread_mdot']:.1e} / {r['spread_force']:.1e}  mdot "
                  f"{100 * float(r['dmdot_rel']):+6.2f} %  force "
                  f"{100 * float(r['dforce_rel']):+6.2f} %")
    sm = np.array([float(r["spread_mdot"]) for r in rows])
    sf = np.array([float(r["spread_force"]) for r in rows])
    dm = np.array([float(r["dmdot_rel"]) for r in rows])
    df = np.array([float(r["dforce_rel"]) for r in rows])
    print(f"{len(rows)} time-averaged points; the steady run's mean over its last "
          f"{TAIL:.0%} of iterations against the time average:")
    print("| spread of mdot_in and force <= | points | mdot: max / median / mean | "
          "force: max / median / mean |")
    print("|---|---|---|---|")
    for s in SPREADS:
        sel = (sm <= s) & (sf <= s)
        if not sel.any():
            print(f"| {s:g} | 0 | | |")
            continue
        print(f"| {s:g} | {int(sel.sum())} | {100 * np.abs(dm[sel]).max():.2f} / "
              f"{100 * np.median(np.abs(dm[sel])):.2f} / {100 * dm[sel].mean():+.2f} % | "
              f"{100 * np.abs(df[sel]).max():.2f} / {100 * np.median(np.abs(df[sel])):.2f} / "
              f"{100 * df[sel].mean():+.2f} % |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
