"""How much the seat contact and film on the whole plate (as modelled) against the seat
land only (as the CFD valve has it) change a surge: an experiment, not a model.

    PYTHONPATH=$PWD python tools/seat_land_experiment.py [SCENE ...]

Replaces, for the second run of each scene, the plate fraction of each contact strip
(``rom.structure.strips.bore_chord_fraction``: the strip outside the bore) by its part
over the seat land (between the bore's and the seat's circles), for seat contact and
seat film alike, and prints both runs' figures. The split-land factor of the film is
left as it is (an approximation where a strip's land is one piece). Session 12: see
docs/surge_phases.md, "What is not done, and doubts".
"""

from __future__ import annotations

import sys
from collections.abc import Callable

import numpy as np

import rom.structure.strips as strips
from rom import load_scene, simulate
from rom.results.summary import summary

WHOLE_PLATE = strips.bore_chord_fraction


def land_only(seat_diameter_m: float) -> Callable[..., np.ndarray]:
    """A ``bore_chord_fraction`` for a plate recessed outside the seat's circle."""

    def fraction(s_m: np.ndarray, width_m: np.ndarray, bore_axis_s_m: float,
                 bore_diameter_m: float) -> np.ndarray:
        rb, rs = 0.5 * bore_diameter_m, 0.5 * seat_diameter_m
        d = np.asarray(s_m, float) - bore_axis_s_m
        cb = 2.0 * np.sqrt(np.maximum(rb * rb - d * d, 0.0))
        cs = 2.0 * np.sqrt(np.maximum(rs * rs - d * d, 0.0))
        w = np.maximum(np.asarray(width_m, float), 1e-30)
        return np.clip((np.minimum(w, cs) - np.minimum(w, cb)) / w, 0.0, 1.0)

    return fraction


def main(names: list[str]) -> None:
    for name in names:
        sc = load_scene(name)
        for label, fn in (("whole plate", WHOLE_PLATE),
                          ("land only", land_only(sc.valve.seat_outer_diameter_m))):
            strips.bore_chord_fraction = fn
            try:
                res = simulate(sc)
            finally:
                strips.bore_chord_fraction = WHOLE_PLATE
            s = summary(res)
            t10 = float(res.t_s[np.argmax(res.lift_m > 10e-6)])
            phases = [(p["name"], round(p["start_s"] * 1e3, 1), round(p["end_s"] * 1e3, 1))
                      for p in (s.get("phases") or [])]
            freqs = [round(f) for f in s.get("opening_interval_frequencies_hz", [])][:4]
            print(f"{name} {label}: max lift {s['max_lift_m'] * 1e3:.4f} mm, max dp "
                  f"{s['max_dp_pa'] / 1e5:.3f} bar, peak mdot {s['peak_mdot_kg_s'] * 1e3:.3f} "
                  f"g/s, 10 um lift at {t10 * 1e3:.2f} ms, phases {phases}, opening "
                  f"intervals {freqs} Hz, {res.stats['n_steps']} steps")


if __name__ == "__main__":
    main(sys.argv[1:] or ["discharge-60bar", "discharge-10bar"])
