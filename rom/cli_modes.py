"""``flapper modes``: print the natural frequencies of reed and retainer and write the
mode-shape files (a thin layer over :func:`rom.api.modes` and
:func:`rom.api.write_modes`)."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["cmd_modes"]


def cmd_modes(args: argparse.Namespace) -> int:
    from rom import api, output_paths
    from rom.scene import load_scene

    scene = load_scene(args.scene, args.overrides)
    out = (Path(args.out) if args.out
           else output_paths.default_out_dir(f"{scene.name}-modes", args.overrides))
    if args.json:
        output_paths.check_file_target(args.json, "--json")
    if args.plot or args.vtk:
        output_paths.check_out_dir(out, scene, overwrite=True)
    m = api.modes(scene, n=args.n)
    print(f"scene {scene.name}")
    for name in ("reed_free_hz", "reed_mounted_hz", "retainer_hz"):
        values = getattr(m, name)
        print(f"  {name:16s} " + ("  ".join(f"{f:9.1f}" for f in values) if values
                                  else "none (no retainer)"))
    k_ret, t_ret = m.retainer_stiffness_n_m, m.retainer_thickness_m
    if k_ret is None or t_ret is None:
        print(f"  no retainer; reed mass {m.reed_mass_kg * 1e3:.4f} g")
    else:
        print(f"  retainer stiffness at bore axis {k_ret:.4g} N/m "
              f"(thickness {t_ret * 1e3:.3f} mm), reed mass {m.reed_mass_kg * 1e3:.4f} g")
    l_c = scene.reed.clamp_effective_length_m
    if m.clamp_free_n_m_rad is None:
        print("  reed clamp rigid (reed.clamp_effective_length_m = 0)")
    else:
        mounted = ("" if m.clamp_mounted_n_m_rad is None
                   else f", {m.clamp_mounted_n_m_rad:.4g} N m/rad at the end of the land")
        print(f"  reed clamp l_c = {l_c * 1e3:.4g} mm: k_theta {m.clamp_free_n_m_rad:.4g} "
              f"N m/rad at the valve-plate clamp{mounted}")
    for f in api.write_modes(scene, out=out, plot=args.plot, vtk=args.vtk, n=args.n,
                             json_file=args.json):
        print(f"  wrote {f}")
    return 0
