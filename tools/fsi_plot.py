"""Overlay of the quasi-steady rigid-disk ROM and the OpenFOAM FSI reference: lift, fluid
force on the disk, mass flow into the valve (docs/openfoam_fsi_disk.png).

    PYTHONPATH=$PWD python tools/fsi_plot.py [--out docs/openfoam_fsi_disk.png]
"""

from __future__ import annotations

import argparse
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from rom import api  # noqa: E402
from rom.compare.against import resolve_reference  # noqa: E402
from rom.compare.reference import read_reference  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="fsi-disk")
    ap.add_argument("--reference", default="openfoam-fsi-disk")
    ap.add_argument("--out", default="docs/openfoam_fsi_disk.png")
    args = ap.parse_args(argv)
    ref = read_reference(resolve_reference(args.reference))
    res = api.simulate(api.as_scene(args.scene, None))
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    rows = [(res.lift_m * 1e3, ref.lift_m * 1e3, "lift / mm"),
            (res.fluid_force_n, ref.force_n, "fluid force on the disk / N"),
            (res.mdot_kg_s * 1e3, None if ref.mdot_kg_s is None else ref.mdot_kg_s * 1e3,
             "mass flow into the valve / (g/s)")]
    for ax, (rom_y, ref_y, label) in zip(axes, rows, strict=True):
        if ref_y is not None:
            ax.plot(ref.t_s * 1e3, ref_y, "C1", lw=0.8, label=f"OpenFOAM FSI ({ref.name})")
        ax.plot(res.t_s * 1e3, rom_y, "C0", lw=1.2, label="quasi-steady ROM (rigid_disk)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower right", fontsize=8)
    axes[-1].set_xlabel("t / ms")
    fig.suptitle(f"{res.scene.name}: rigid disk on a spring after a 0.5 bar pressure step")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
