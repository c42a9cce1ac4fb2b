"""Calibrate the test-rig source against the published maximum pressure differences.

Published (valve_facts.md): test pressure 10/30/60/120 bar -> max dp
0.47/1.4/3.4/7.6 bar. The decompression-valve area is fixed (a plausible
choice); the solenoid area, its throttling exponent, the line volume and the
chamber volume are fitted, to the four maxima and to the time of the 60 bar
peak (27 ms: the published FSI stopped at 30 ms just past maximum lift), by least
squares on log(dp_max) with the full modal ROM of the default scene, so the
calibration holds for the model that uses it. Prints the parameters to put in
the scenes and the residuals.

    python tools/calibrate_rig.py [--scene discharge-60bar]
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.optimize import least_squares

from rom import load_scene, simulate

TEST_BAR = np.array([10.0, 30.0, 60.0, 120.0])
DP_MAX_BAR = np.array([0.47, 1.4, 3.4, 7.6])
# The published FSI run was stopped at 0.03 s "just past maximum lift", and maximum
# lift comes with the pressure peak: we take the 60 bar peak at 27 ms.
T_PEAK_60_S = 0.027
T_OPEN_S = 0.006


def dp_max_bar(scene, params: np.ndarray, duration_s: float = 0.06
               ) -> tuple[np.ndarray, float]:
    """Max dp (bar) at the four test pressures and the time of the 60 bar peak."""
    a_sol, v_line, v_ch = np.exp(params[[0, 2, 3]])
    expo = params[1]
    out = []
    t_peak = float("nan")
    for p in TEST_BAR:
        sc = scene.with_changes({
            "source.test_pressure_bar": float(p), "source.solenoid_area_m2": float(a_sol),
            "source.throttle_exponent": float(expo), "source.chamber_volume_m3": float(v_ch),
            "source.line_volume_m3": float(v_line),
            "run.duration_s": duration_s, "run.output_interval_s": 5e-5,
        })
        res = simulate(sc)
        out.append(float(np.max(res.dp_pa)) / 1e5)
        if p == 60.0:
            t_peak = float(res.t_s[np.argmax(res.dp_pa)])
    return np.array(out), t_peak


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="discharge-60bar")
    args = ap.parse_args(argv)
    scene = load_scene(args.scene)
    s = scene.source
    x0 = np.array([np.log(s.solenoid_area_m2), s.throttle_exponent, np.log(s.line_volume_m3),
                   np.log(s.chamber_volume_m3)])

    def resid(x: np.ndarray) -> np.ndarray:
        dp, tp = dp_max_bar(scene, x)
        r = np.log(dp / DP_MAX_BAR)
        rt = np.log((tp - T_OPEN_S) / (T_PEAK_60_S - T_OPEN_S))
        print(f"  A_sol={np.exp(x[0]):.4g} n={x[1]:.4g} V_line={np.exp(x[2]):.4g}"
              f" V_ch={np.exp(x[3]):.4g} -> dp err {np.round(np.expm1(r) * 100, 2)} %,"
              f" t_peak {tp * 1e3:.1f} ms", flush=True)
        return np.append(r, rt)

    fit = least_squares(resid, x0, diff_step=1e-3, xtol=1e-6, max_nfev=60)
    a_sol, expo, v_line, v_ch = np.exp(fit.x[0]), fit.x[1], np.exp(fit.x[2]), np.exp(fit.x[3])
    dp, tp = dp_max_bar(scene, fit.x)
    print(f"solenoid_area_m2 = {a_sol:.4g}\nthrottle_exponent = {expo:.4g}\n"
          f"line_volume_m3 = {v_line:.4g}\nchamber_volume_m3 = {v_ch:.4g}\n"
          f"60 bar peak at {tp * 1e3:.1f} ms (target {T_PEAK_60_S * 1e3:.0f} ms)")
    for p, d, t in zip(TEST_BAR, dp, DP_MAX_BAR, strict=True):
        print(f"  {p:5.0f} bar: dp_max {d:.3f} bar (published {t}), {100 * (d / t - 1):+.1f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
