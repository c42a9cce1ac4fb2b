"""Work-precision benchmark: ROM and the published 1D baseline in one process.

Times the transient core of each model level (best of ``repeat``; setup and
JIT compilation excluded and reported separately), and measures error against a
converged reference: the modal ROM with three times the reed modes, twice the
retainer modes, at least 128 contact points (four times the scene's where that is
more) and 100x tighter tolerances (for the default scene the 24-mode, 6-retainer-mode,
128-point reference of issue 15; ``reference_modes=0``: all reed modes, the unreduced
finite-element model). Errors are the lift RMS error relative to the reference's
maximum lift, the maximum lift error over the run and the error of the total mass,
side by side with run time.
"""

from __future__ import annotations

import time

import numpy as np

from rom.results.summary import summary
from rom.scene import Scene
from rom.transient.assembly import assemble
from rom.transient.simulate import run_assembled


def _lift_error(ref_t: np.ndarray, ref_x: np.ndarray, t: np.ndarray, x: np.ndarray) -> float:
    return float(np.max(np.abs(np.interp(ref_t, t, x) - ref_x)))


def _lift_rms_rel(ref_t: np.ndarray, ref_x: np.ndarray, t: np.ndarray, x: np.ndarray) -> float:
    return float(np.sqrt(np.mean((np.interp(ref_t, t, x) - ref_x) ** 2)) / np.max(ref_x))


def reference_overrides(scene: Scene, reference_modes: int | None = None) -> dict:
    """The converged reference's scene changes (module docstring)."""
    f = scene.fidelity
    return {"run.rtol": scene.run.rtol / 100, "run.atol_lift_m": scene.run.atol_lift_m / 100,
            "fidelity.reed_modes": 3 * f.reed_modes if reference_modes is None
            else reference_modes,
            "fidelity.retainer_modes": 2 * f.retainer_modes,
            "fidelity.contact_points": max(128, 4 * f.contact_points)}


def run_bench(scene: Scene, repeat: int = 3, reference_modes: int | None = None
              ) -> dict[str, dict]:
    """Time both model levels and measure their error against the reference; print a table.

    Parameters
    ----------
    scene : Scene
    repeat : int, optional
        Timed runs per model level (the best counts); at least 1.
    reference_modes : int, optional
        Reed modes of the reference run; default three times the scene's, 0 = all.

    Returns
    -------
    dict
        Per model level ``time_s``, ``lift_err_m``, ``lift_rms_err_rel``,
        ``mass_err_rel``, ``steps``; ``ratio`` with ``radau_over_rom``; and ``figures``
        (what ``flapper bench --json`` writes): ``rom_wall_s`` (the scene's transient
        core, best of ``repeat``), ``baseline_1d_radau_wall_s``, ``rom_lift_rms_error_rel``
        (against the reference), ``rom_steps``, ``reference_wall_s`` and ``reference``
        (its scene changes).

    Raises
    ------
    ValueError
        ``repeat`` is not an integer >= 1.
    rom.errors.SolveFailed
        Any of the runs (timed, reference or 1D) failed: propagated, nothing is printed
        for a failed solve.
    """
    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        raise ValueError(f"repeat = {repeat!r}: must be an integer >= 1 (timed runs per "
                         "model level, the best counts)")
    from rom.baseline.model1d import simulate_1d

    t0 = time.perf_counter()
    asm = assemble(scene)
    setup_rom = time.perf_counter() - t0
    res = run_assembled(asm)  # compile / warm; not timed
    rom_times = []
    for _ in range(repeat):
        res = run_assembled(asm)
        rom_times.append(res.wall_time_s)
    ref_changes = reference_overrides(scene, reference_modes)
    ref = run_assembled(assemble(scene.with_changes(ref_changes)))
    one_d = scene.with_changes({"fidelity.model": "1d"})
    r1 = simulate_1d(one_d)
    d_times = [r1.wall_time_s]
    for _ in range(repeat - 1):
        r1 = simulate_1d(one_d)
        d_times.append(r1.wall_time_s)
    rows: dict[str, dict] = {}
    for name, r, tt in (("modal ROM", res, min(rom_times)), ("1D Radau", r1, min(d_times))):
        rows[name] = {
            "time_s": tt,
            "lift_err_m": _lift_error(ref.t_s, ref.lift_m, r.t_s, r.lift_m),
            "lift_rms_err_rel": _lift_rms_rel(ref.t_s, ref.lift_m, r.t_s, r.lift_m),
            "mass_err_rel": abs(r.mass_kg[-1] / ref.mass_kg[-1] - 1.0),
            "steps": summary(r)["n_steps"],
        }
    print(f"bench {scene.name}: {scene.run.duration_s * 1e3:g} ms simulated, best of {repeat}; "
          f"reference = modal ROM, {ref.modal_reed.shape[1]} reed modes, "
          f"{ref.modal_retainer.shape[1]} retainer modes, "
          f"{ref_changes['fidelity.contact_points']} contact points, tolerances/100 "
          f"({ref.wall_time_s:.2f} s); ROM setup {setup_rom:.2f} s")
    print(f"  {'model':12s} {'time/s':>8s} {'lift rms/max':>13s} {'max lift err/um':>16s} "
          f"{'mass err':>9s} {'steps':>7s}")
    for name, row in rows.items():
        print(f"  {name:12s} {row['time_s']:8.3f} {row['lift_rms_err_rel']:13.2e} "
              f"{row['lift_err_m'] * 1e6:16.2f} {row['mass_err_rel'] * 100:8.2f}% "
              f"{row['steps']:7d}")
    ratio = rows["1D Radau"]["time_s"] / rows["modal ROM"]["time_s"]
    print(f"  speed ratio 1D Radau / modal ROM = {ratio:.2f} (>1: the ROM is faster)")
    rows["ratio"] = {"radau_over_rom": ratio}
    rows["figures"] = {
        "rom_wall_s": rows["modal ROM"]["time_s"],
        "baseline_1d_radau_wall_s": rows["1D Radau"]["time_s"],
        "rom_lift_rms_error_rel": rows["modal ROM"]["lift_rms_err_rel"],
        "rom_steps": rows["modal ROM"]["steps"],
        "reference_wall_s": float(ref.wall_time_s),
        "reference": dict(ref_changes),
    }
    return rows
