"""Work-precision benchmark: ROM and the published 1D baseline in one process.

Times the transient core of each model level (best of ``repeat``; setup and
JIT compilation excluded and reported separately), and measures error against a
reference: the modal ROM at 10x tighter tolerance with three times the reed
modes (``reference_modes=0``: all modes, the unreduced finite-element model,
~300x slower). Errors are the maximum lift error over the run and the error of
the total mass, side by side with run time.
"""

from __future__ import annotations

import time

import numpy as np

from rom.results.result_file import summary
from rom.scene import Scene
from rom.transient.simulate import assemble, run_assembled


def _lift_error(ref_t: np.ndarray, ref_x: np.ndarray, t: np.ndarray, x: np.ndarray) -> float:
    return float(np.max(np.abs(np.interp(ref_t, t, x) - ref_x)))


def run_bench(scene: Scene, repeat: int = 3, reference_modes: int | None = None
              ) -> dict[str, dict[str, float]]:
    from rom.baseline.model1d import simulate_1d

    t0 = time.perf_counter()
    asm = assemble(scene)
    setup_rom = time.perf_counter() - t0
    run_assembled(asm)  # compile / warm
    rom_times, res = [], None
    for _ in range(repeat):
        res = run_assembled(asm)
        rom_times.append(res.wall_time_s)
    if reference_modes is None:
        reference_modes = 3 * asm.structure.n_reed_modes
    ref_scene = scene.with_changes({"run.rtol": scene.run.rtol / 10,
                                    "fidelity.reed_modes": reference_modes,
                                    "run.atol_lift_m": scene.run.atol_lift_m / 10})
    ref = run_assembled(assemble(ref_scene))
    one_d = scene.with_changes({"fidelity.model": "1d"})
    d_times, r1 = [], None
    for _ in range(repeat):
        r1 = simulate_1d(one_d)
        d_times.append(r1.wall_time_s)
    rows = {}
    for name, r, tt in (("modal ROM", res, min(rom_times)), ("1D Radau", r1, min(d_times))):
        rows[name] = {
            "time_s": tt,
            "lift_err_m": _lift_error(ref.t_s, ref.lift_m, r.t_s, r.lift_m),
            "mass_err_rel": abs(r.mass_kg[-1] / ref.mass_kg[-1] - 1.0),
            "steps": summary(r)["n_steps"],
        }
    print(f"bench {scene.name}: {scene.run.duration_s * 1e3:g} ms simulated, best of {repeat}; "
          f"reference = modal ROM, {ref.modal_reed.shape[1]} reed modes, rtol/10 "
          f"({ref.wall_time_s:.2f} s); ROM setup {setup_rom:.2f} s")
    print(f"  {'model':12s} {'time/s':>8s} {'max lift err/um':>16s} {'mass err':>9s} {'steps':>7s}")
    for name, r in rows.items():
        print(f"  {name:12s} {r['time_s']:8.3f} {r['lift_err_m'] * 1e6:16.2f} "
              f"{r['mass_err_rel'] * 100:8.2f}% {r['steps']:7d}")
    ratio = rows["1D Radau"]["time_s"] / rows["modal ROM"]["time_s"]
    print(f"  speed ratio 1D Radau / modal ROM = {ratio:.2f} (>1: the ROM is faster)")
    rows["ratio"] = {"radau_over_rom": ratio}
    return rows
