"""Calibrate the reed's mounting and print the first modes it predicts.

Published (valve_facts.md, discharge reed 0.25 mm, 0.642 mm retainer): free first
mode measured 366 Hz, FEA 400 Hz; mounted FEA 829 Hz. The FEA figures are
rigid-clamp figures: the free length (400 Hz) and the land length (829 Hz) are
calibrated with a rigid clamp, then the clamp's effective length l_c
(k_theta = E I / l_c) to the measured 366 Hz (rom.structure.mounting). Prints the
calibrated values, what the scene's rounded values give, and the first modes free
and mounted for the 0.20 / 0.25 / 0.30 mm reeds and the coated 0.20 mm reed (10 %
more mass, no stiffness) with

* the scene's clamp model, k_theta = E I / l_c with l_c fixed (the clamp's
  compliance grows with the reed's own bending flexibility);
* the alternative, a constant k_theta (the 0.25 mm reed's), i.e. l_c scaled with
  E I, so l_c = l_c(0.25 mm) (t / 0.25 mm)^3;
* a rigid clamp (the FEA's limit).

    python tools/calibrate_mount.py [--scene discharge-60bar]
"""

from __future__ import annotations

import argparse

from rom import load_scene
from rom.structure.mounting import (
    FEA_FREE_HZ,
    FEA_MOUNTED_HZ,
    MEASURED_FREE_HZ,
    calibrate_clamp_length,
    calibrate_free_length,
    calibrate_land_length,
    first_mode_hz,
)

REEDS = (("0.20 mm", 0.20e-3, 0.0), ("0.25 mm", 0.25e-3, 0.0), ("0.30 mm", 0.30e-3, 0.0),
         ("0.20 mm coated", 0.20e-3, 0.10))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="discharge-60bar")
    args = ap.parse_args(argv)
    scene = load_scene(args.scene)
    r = scene.reed
    rigid = scene.with_changes({"reed.clamp_effective_length_m": 0.0})
    length = calibrate_free_length(scene)
    land = calibrate_land_length(scene)
    l_c = calibrate_clamp_length(scene)
    print(f"scene {scene.name} (reed {r.thickness_m * 1e3:.3g} mm)")
    print(f"  free length  {length * 1e3:.5f} mm for {FEA_FREE_HZ:g} Hz, rigid clamp; scene "
          f"{r.free_length_m * 1e3:.5g} mm gives {first_mode_hz(rigid, mounted=False):.2f} Hz")
    print(f"  land length  {land * 1e3:.5f} mm for {FEA_MOUNTED_HZ:g} Hz, rigid clamp; scene "
          f"{scene.retainer.land_length_m * 1e3:.5g} mm gives "
          f"{first_mode_hz(rigid, mounted=True):.2f} Hz")
    print(f"  clamp l_c    {l_c * 1e3:.5f} mm for {MEASURED_FREE_HZ:g} Hz; scene "
          f"{r.clamp_effective_length_m * 1e3:.5g} mm gives "
          f"{first_mode_hz(scene, mounted=False):.2f} Hz free, "
          f"{first_mode_hz(scene, mounted=True):.2f} Hz mounted")
    l_ref, t_ref = r.clamp_effective_length_m, r.thickness_m
    print("\n  first mode / Hz     clamp l_c fixed    k_theta fixed      rigid clamp")
    print("  reed                free    mounted    free    mounted    free    mounted")
    for name, t, coat in REEDS:
        row = []
        for l_var in (l_ref, l_ref * (t / t_ref) ** 3, 0.0):
            sc = scene.with_changes({"reed.thickness_m": t, "reed.coating_mass_ratio": coat,
                                     "reed.clamp_effective_length_m": l_var})
            row += [first_mode_hz(sc, mounted=False), first_mode_hz(sc, mounted=True)]
        print(f"  {name:16s}" + "".join(f"{f:8.1f}{g:10.1f} " for f, g in zip(row[::2], row[1::2],
                                                                             strict=True)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
