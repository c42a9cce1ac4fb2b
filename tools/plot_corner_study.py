"""Plot alpha and c_pv of finished axisymmetric cases against their gap-corner cell size.

    python tools/plot_corner_study.py --png docs/corner_study_0.038mm.png CASE_DIR...

Every CASE_DIR is one run of the same (lift, dp) with a different mesh (``land_cells``,
``corner_cell_ratio``, ``resolution``, ``gap_cells``).  The corner cell size is the radial
size of the cells at the bore edge and seat edge (``MeshLayout.corner_cell_m``), given
relative to the lift.  alpha and c_pv are means over the last third of the iterations (at
most 500) of the inlet mass flow and the reed force, so that a run whose plenum did not
settle still shows what its gap flow gives; open markers are runs that did not meet the
convergence criteria.  A table of the values is printed as well.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mesh_independence import window_stats  # tools/ is on sys.path when run as a script

from rom.cfd.axisymmetric_mesh import mesh_layout
from rom.cfd.batch.coefficients import flow_coefficients
from rom.cfd.batch.factory import load_case
from rom.cfd.batch.records import read_result
from rom.cfd.monitors import read_series
from rom.scene import load_scene


def case_values(case_dir: Path, gas: str) -> dict:
    """Mesh description, window-mean alpha and c_pv, and convergence of one case."""
    case = load_case(case_dir)
    result = read_result(case_dir)
    layout = mesh_layout(case)
    mdot, sd, force, _ = window_stats(case_dir, case.force_scale, case.force_component,
                                      max_window=500)
    alpha, c_pv = flow_coefficients(mdot, force, case.lift_m, case.dp_pa,
                                    bore_diameter_m=case.bore_diameter_m,
                                    p1_pa=case.p1_pa, T0_K=case.T0_K, gas=gas)
    n_iter = read_series(case_dir / "postProcessing" / "mdotIn" / "0"
                         / "surfaceFieldValue.dat").shape[0]
    return {
        "dir": case_dir.name, "case": case, "cells": layout.n_cells,
        "corner_rel": layout.corner_cell_m / case.lift_m, "alpha": float(alpha),
        "c_pv": float(c_pv), "sd": sd,
        "converged": bool(result and result.converged), "iterations": int(n_iter),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case_dirs", nargs="+", type=Path)
    ap.add_argument("--png", required=True)
    ap.add_argument("--scene", default="discharge-60bar", help="scene whose gas the cases use")
    args = ap.parse_args(argv)
    gas = load_scene(args.scene).gas.fluid
    rows = sorted((case_values(d, gas) for d in args.case_dirs), key=lambda r: -r["corner_rel"])
    print(f"{'case':60s} {'cells':>6s} {'corner/h':>8s} {'alpha':>7s} {'c_pv':>7s} "
          f"{'sd':>7s} {'conv':>5s} {'its':>6s}")
    for r in rows:
        print(f"{r['dir'][:60]:60s} {r['cells']:6d} {r['corner_rel']:8.3f} {r['alpha']:7.4f} "
              f"{r['c_pv']:7.4f} {r['sd'] * 100:6.2f}% {r['converged']!s:>5s} "
              f"{r['iterations']:6d}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rom.atomic import atomic_path

    case0 = rows[0]["case"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for ax, key in ((axes[0], "alpha"), (axes[1], "c_pv")):
        for r in rows:
            c = r["case"]
            series = ("uniform land (land_cells)" if c.corner_cell_ratio is None
                      else "corner refinement")
            color = "C0" if c.corner_cell_ratio is None else "C1"
            marker = {1: "o", 2: "s", 3: "^"}.get(c.resolution, "o")
            if c.gap_cells != 8:
                marker, color = "D", "C2"
            if c.scheme != case0.scheme:
                marker, color = "x", "C3"
            ax.plot(r["corner_rel"], r[key], marker, color=color,
                    mfc=color if r["converged"] else "none", label=series)
            tag = (f"land {c.land_cells}" if c.corner_cell_ratio is None
                   else f"{c.corner_cell_ratio:g}h")
            tag += f" res{c.resolution}" if c.resolution > 1 else ""
            tag += f" gap{c.gap_cells}" if c.gap_cells != 8 else ""
            tag += f" {c.scheme}" if c.scheme != case0.scheme else ""
            ax.annotate(tag, (r["corner_rel"], r[key]), fontsize=7,
                        textcoords="offset points", xytext=(4, 4))
        ax.set_xscale("log")
        ticks = sorted({round(r["corner_rel"], 3) for r in rows})
        ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
        ax.minorticks_off()
        ax.invert_xaxis()
        ax.set_xlabel("corner cell size / lift (finer to the right)")
        ax.set_ylabel(key)
        ax.grid(True, which="both", lw=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    uniq = dict(zip(labels, handles, strict=True))
    axes[0].legend(uniq.values(), uniq.keys(), fontsize=7,
                   title="open: not converged (window mean)", title_fontsize=7)
    fig.suptitle(f"axisymmetric, lift {case0.lift_m * 1e3:.3f} mm, dp {case0.dp_pa / 1e5:.2f} "
                 f"bar, {case0.scheme}: gap-corner resolution")
    with atomic_path(Path(args.png)) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    print(f"plot: {args.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
