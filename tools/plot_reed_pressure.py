"""Overlay the reed pressure p*(r) of several solved axisymmetric cases (mesh studies).

    python tools/plot_reed_pressure.py --png docs/reed_pressure_0.192mm.png \\
        "R 0.25=runs/refaxi-corner0.25-ta/L07_dp00/time_average" "R 0.125=runs/..." ...

Each argument is ``LABEL=CASE_DIR``. A time-average folder (``rom.cfd.time_average``) is
read with its mean field pMean, any other case with p; p* = (p - p1) / (p0 - p1) on the
reed's lower faces (``rom.cfd.post.read_reed_faces``). The left panel shows the whole
head, the right one the bore edge and the land, where meshes differ. The printed c_pv is
the integral of p* over the head disk, so it shows what part of the force each mesh moves.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rom.cfd.averaging import AVERAGE_FILE
from rom.cfd.batch.factory import load_case
from rom.cfd.post import read_reed_faces
from rom.cfd.time_average import MEAN_FIELD


def profile(case_dir: Path) -> tuple[np.ndarray, np.ndarray, object]:
    """Sorted face radii [m] and p* of one case, and the case."""
    case_dir = Path(case_dir)
    field = MEAN_FIELD if (case_dir / AVERAGE_FILE).is_file() else "p"
    case = load_case(case_dir)
    out = read_reed_faces(case_dir, field=field)
    if out is None:
        raise SystemExit(f"{case_dir}: no sampled reed faces (field {field})")
    centres, p = out
    r = np.hypot(centres[:, 0], centres[:, 2])
    order = np.argsort(r)
    return r[order], (p[order] - case.p1_pa) / (case.p0_pa - case.p1_pa), case


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="+", help="LABEL=CASE_DIR")
    ap.add_argument("--png", required=True)
    args = ap.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_all, ax_edge) = plt.subplots(1, 2, figsize=(11, 4.2))
    case = None
    for item in args.cases:
        label, sep, path = item.partition("=")
        if not sep:
            raise SystemExit(f"argument {item!r}: expected LABEL=CASE_DIR")
        r, ps, case = profile(Path(path))
        r_head = case.head_diameter_m / 2
        inside = r <= r_head
        c_pv = np.trapezoid(ps[inside] * 2 * np.pi * r[inside], r[inside]) / (
            np.pi / 4 * case.bore_diameter_m**2)
        print(f"{label:24s} c_pv from p* {c_pv:.4f}  min p* {ps.min():+.3f} at "
              f"r = {r[np.argmin(ps)] * 1e3:.2f} mm")
        for ax in (ax_all, ax_edge):
            ax.plot(r * 1e3, ps, label=f"{label} (c_pv {c_pv:.3f})", lw=1.2)
    # the cases share the lift, dp and geometry of a mesh study: label with the last one
    r_bore_mm, r_seat_mm = case.bore_diameter_m * 500, case.seat_outer_diameter_m * 500
    ax_edge.set_xlim(r_bore_mm - 0.3, r_seat_mm + 0.2)
    for ax in (ax_all, ax_edge):
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xlabel("r on the reed's lower face [mm]")
        ax.grid(alpha=0.3)
    ax_all.set_ylabel("p* = (p - p1) / (p0 - p1)")
    ax_edge.set_title("bore edge and land")
    ax_edge.legend(fontsize=8)
    fig.suptitle(f"lift {case.lift_m * 1e3:.3f} mm, dp {case.dp_pa / 1e5:.2f} bar; bore edge "
                 f"{r_bore_mm:.1f} mm, seat edge {r_seat_mm:.1f} mm")
    fig.tight_layout()
    fig.savefig(args.png, dpi=120)
    print(f"plot: {args.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
