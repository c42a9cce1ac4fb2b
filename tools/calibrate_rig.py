"""Calibrate the test rig on the 60 bar surge; the other test pressures are predictions.

Published (valve_facts.md): test pressure 10/30/60/120 bar -> max dp
0.47/1.4/3.4/7.6 bar; the surge starts at about 6 ms. The rig is a chain of
physical orifices and volumes with an energy balance (rom.sources.rig): nothing in
it depends on the test pressure. Two of its parameters are fitted, by least squares
with the full modal ROM of the scene, to two figures of the 60 bar surge only: the
solenoid's area to its max dp (3.4 bar) and the line volume to the time of its
pressure peak (27 ms: the published FSI stopped at 30 ms "just past maximum lift",
and maximum lift comes with the pressure peak). The chamber volume and the
decompression valve's area stay the scene's choices. The max dp at 10, 30 and 120
bar are then predictions; the script prints their errors.

    python tools/calibrate_rig.py [--scene discharge-60bar] [--set KEY=VALUE] [--no-fit]
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.optimize import least_squares

from rom import load_scene, simulate
from rom.scene import parse_override

TEST_BAR = np.array([10.0, 30.0, 60.0, 120.0])
DP_MAX_BAR = np.array([0.47, 1.4, 3.4, 7.6])
T_PEAK_60_S = 0.027
T_OPEN_S = 0.006


def surge_peak(scene, test_bar: float, a_sol: float, v_line: float,
               duration_s: float = 0.06) -> tuple[float, float]:
    """Max dp [bar] and the time of the (2 ms averaged) pressure peak [s] of one test pressure."""
    sc = scene.with_changes({
        "source.test_pressure_bar": float(test_bar), "source.solenoid_area_m2": float(a_sol),
        "source.line_volume_m3": float(v_line),
        "run.duration_s": duration_s, "run.output_interval_s": 5e-5,
    })
    res = simulate(sc)
    # the time of the pressure peak on dp averaged over 2 ms: with a small chamber dp
    # oscillates with the reed while it opens, and the raw maximum jumps between swings
    n = max(1, int(round(2e-3 / (res.t_s[1] - res.t_s[0]))))
    smooth = np.convolve(res.dp_pa, np.ones(n) / n, mode="same")
    i = int(np.argmax(smooth[: len(smooth) - n]))
    return float(res.dp_pa.max()) / 1e5, float(res.t_s[i])


def fit_rig(scene, log: bool = False) -> tuple[float, float]:
    """Solenoid area [m^2] and line volume [m^3] fitted to the 60 bar max dp and pressure
    peak time, from the scene's values; ``log`` prints every evaluation."""
    s = scene.source
    x = np.log([s.solenoid_area_m2, s.line_volume_m3])

    def resid(z: np.ndarray) -> np.ndarray:
        dp, tp = surge_peak(scene, 60.0, *np.exp(z))
        if log:
            print(f"  A_sol={np.exp(z[0]):.4g} V_line={np.exp(z[1]):.4g} -> 60 bar dp_max "
                  f"{dp:.3f} bar at {tp * 1e3:.2f} ms", flush=True)
        return np.array([np.log(dp / 3.4),
                         np.log((tp - T_OPEN_S) / (T_PEAK_60_S - T_OPEN_S))])

    # within a factor 10 of the start: where the pressure peak falls outside the
    # 60 ms window (a large chamber) the time residual is flat, the Jacobian
    # singular, and an unbounded step went to a solenoid area of 18 m^2
    x = least_squares(resid, x, diff_step=1e-3, xtol=1e-5, max_nfev=40,
                      bounds=(x - np.log(10.0), x + np.log(10.0))).x
    a_sol, v_line = np.exp(x)
    return float(a_sol), float(v_line)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="discharge-60bar")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="scene override before the fit (e.g. source.chamber_volume_m3=1e-5)")
    ap.add_argument("--no-fit", action="store_true",
                    help="only print the predictions of the scene's parameters")
    args = ap.parse_args(argv)
    # the CLI's own parser: numbers, booleans and strings as `flapper run --set` reads them
    overrides = dict(parse_override(item) for item in args.set)
    scene = load_scene(args.scene, overrides)
    s = scene.source
    a_sol, v_line = ((s.solenoid_area_m2, s.line_volume_m3) if args.no_fit
                     else fit_rig(scene, log=True))
    print(f"solenoid_area_m2 = {a_sol:.4g}\nline_volume_m3 = {v_line:.4g}")
    for p, target in zip(TEST_BAR, DP_MAX_BAR, strict=True):
        dp, tp = surge_peak(scene, p, a_sol, v_line)
        # the shipped scene's rig was fitted to the 60 bar surge: with --no-fit too, its
        # 60 bar figure is a calibration check, not a prediction
        role = "calibration target" if p == 60.0 else "predicted"
        print(f"  {p:5.0f} bar: dp_max {dp:.3f} bar at {tp * 1e3:.1f} ms (published {target}),"
              f" {100 * (dp / target - 1):+.1f} % ({role})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
