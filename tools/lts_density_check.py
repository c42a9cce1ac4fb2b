"""Density predictor of the next LTS iteration of a case, from its written fields.

    python tools/lts_density_check.py CASE_DIR [--n 5]

rhoPimpleFoam with local time stepping first solves the continuity equation
``(rho1 - rho) rDeltaT V + sum(phi) = 0`` with the face fluxes of the previous iteration;
where a cell's net outflow exceeds ``rho V rDeltaT`` the predicted density is negative
and the next equation that divides by it (the viscosity mu / rho of the momentum
equation) fails.  This prints the smallest predicted densities, from the latest written
time's ``rho``, ``phi`` and ``rDeltaT`` and the cell volumes of ``constant/polyMesh``
(divergence theorem over the quad faces the flapper3d mesh writer writes).  Used on the
3.8 mm valve's 0.02 mm 3D case (docs/cfd_tables.md, "flapper3d of the 3.8 mm valve"):
run with ``writeInterval 1`` to the iteration before the crash.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import numpy as np
from foamlib import FoamCase


def _body(path: Path) -> str:
    """The list between the header's closing brace and the file's final parenthesis."""
    txt = path.read_text()
    i = txt.index("\n(\n", txt.index("}"))
    return txt[i + 3:txt.rindex("\n)")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("case_dir", type=Path)
    ap.add_argument("--n", type=int, default=5, help="cells to print")
    args = ap.parse_args()
    pm = args.case_dir / "constant" / "polyMesh"
    pts = np.array([ln.strip("()").split() for ln in _body(pm / "points").split("\n")], float)
    faces = np.array([re.findall(r"\d+", ln)[1:] for ln in _body(pm / "faces").split("\n")],
                     np.int64)
    owner = np.array(_body(pm / "owner").split(), np.int64)
    nei = np.array(_body(pm / "neighbour").split(), np.int64)
    quad = pts[faces]
    centre = quad.mean(axis=1)
    area = 0.5 * np.cross(quad[:, 2] - quad[:, 0], quad[:, 3] - quad[:, 1])
    n_cells = int(owner.max()) + 1
    vol = np.zeros(n_cells)
    xs = (centre * area).sum(axis=1) / 3.0
    np.add.at(vol, owner, xs)
    np.add.at(vol, nei, -xs[:nei.size])
    t = FoamCase(args.case_dir)[-1]
    phi = t["phi"]
    internal = np.asarray(phi.internal_field, float)
    div = np.zeros(n_cells)
    np.add.at(div, owner[:internal.size], internal)
    np.add.at(div, nei, -internal)
    boundary = (pm / "boundary").read_text()
    for name, n, start in re.findall(r"(\w+)\s*\{[^}]*?nFaces\s+(\d+);\s*startFace\s+(\d+);",
                                     boundary):
        patch = phi.boundary_field[name]
        if "value" not in patch:
            continue
        values = np.broadcast_to(np.asarray(patch["value"], float), (int(n),))
        np.add.at(div, owner[int(start):int(start) + int(n)], values)
    rho = np.asarray(t["rho"].internal_field, float)
    rdt = np.asarray(t["rDeltaT"].internal_field, float)
    rho1 = rho - div / (rdt * vol)
    print(f"time {t.time:g}: {n_cells} cells, volume {vol.sum():.6e} m^3; predicted rho "
          f"min {rho1.min():.4g} kg/m^3, {int((rho1 <= 0).sum())} cells <= 0, "
          f"{int((rho1 < 0.5 * rho).sum())} below half their density")
    first_face = {int(c): i for i, c in reversed(list(enumerate(owner)))}
    for i in np.argsort(rho1)[:args.n]:
        x = centre[first_face[int(i)]]
        print(f"  cell {i}: rho {rho[i]:.4f} -> {rho1[i]:.4f} kg/m^3, local dt "
              f"{1 / rdt[i]:.3e} s, net outflow {div[i] / vol[i]:.3e} kg/(m^3 s), "
              f"a face centre at ({x[0] * 1e3:.3f}, {x[1] * 1e3:.3f}, {x[2] * 1e6:.1f} um)")


if __name__ == "__main__":
    main()
