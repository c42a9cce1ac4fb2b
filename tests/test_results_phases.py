"""The six surge phases (rom.results.phases) on synthetic series with known phases.

Each synthetic surge is built from piecewise-linear knots of the mean lift, the
peak-to-trough amplitude and the frequency of an oscillation riding on it, with contact
counts and a retainer deflection where the reed lies on the retainer, and a smooth dp
pulse. The knots are the phases' true boundaries.

Tolerance of a boundary: a boundary the interval analysis sets is the end (a lift
maximum) of the last interval of a phase. The true boundary lies somewhere in the
interval that straddles it; whether that interval is counted in or out moves the end
by less than one period either way, and the trend rule may decide one interval early
or late (its significance changes by one point at a time), so a found boundary lies
within two local periods of the true one. A boundary set by contact, a threshold on a
ramp or a pressure peak is within the clear time T1 / 4 (the resolution of a contact
span) plus the time the ramp takes to cross the threshold e (well below a period here).
"""

from __future__ import annotations

import numpy as np
import pytest

from rom.results.phases import (
    LIFT_REPRODUCIBILITY,
    PHASE_NAMES,
    PhaseCriteria,
    PhaseSeries,
    find_phases,
)

DT = 1e-5  # the default output interval
X_MAX = 0.642e-3  # reference retainer lift at the bore axis
T1 = 1.0 / 829.0  # reference mounted first mode
CRIT = PhaseCriteria(max_lift_m=X_MAX, first_mode_period_s=T1, cutoff_hz=6250.0)
E = CRIT.equal_m
DP_MAX = 3.4e5
DEFL_MAX = 25e-6  # retainer deflection at the dp peak
MS = 1e-3
T_END = 0.16


def _dp(t: np.ndarray, t0: float = 6 * MS, tp: float = 27 * MS) -> np.ndarray:
    # s^2 exp(2 (1 - s)): zero at t0, peak 1 at tp, 2e-4 of the peak at 160 ms
    s = np.clip((t - t0) / (tp - t0), 0.0, None)
    return DP_MAX * s**2 * np.exp(2.0 * (1.0 - s))


def _surge(mean: list[tuple[float, float]], amp: list[tuple[float, float]],
           freq: list[tuple[float, float]], lying: tuple[float, float] | None = None,
           touching: tuple[float, float] | None = None, seat: tuple[float, float] | None = None,
           touch_gap_m: float = 0.0, dp_end_fraction: float | None = None) -> PhaseSeries:
    """A surge from knots (time in ms, value in m or Hz).

    ``lying``: the reed lies on the deflected retainer (gap zero, 4 contact points);
    ``touching``: it touches the retainer (6 points) with the bore axis ``touch_gap_m``
    below it; ``seat``: (end of the first seat contact, start of the last), in ms.
    """
    t = np.arange(0.0, T_END + DT / 2, DT)
    tm = t / MS

    def knots(k: list[tuple[float, float]]) -> np.ndarray:
        return np.interp(tm, [a for a, _ in k], [b for _, b in k])

    f = knots(freq)
    a = knots(amp)
    phi = 2 * np.pi * np.cumsum(f) * DT
    # the oscillation starts at zero phase wherever its amplitude leaves zero, so the
    # lift is continuous
    start = np.flatnonzero((a[1:] > 0) & (a[:-1] == 0)) + 1
    for i in start:
        phi[i:] -= phi[i]
    dp = _dp(t)
    if dp_end_fraction is not None:  # a chamber that does not empty: dp levels off
        dp = np.maximum(dp, np.where(t > 27 * MS, dp_end_fraction * DP_MAX, 0.0))
    lift = knots(mean) + 0.5 * a * np.sin(phi)
    ret = np.zeros_like(t)
    ret_pts = np.zeros(t.size, dtype=np.int32)
    for span, gap, pts in ((lying, 0.0, 4), (touching, touch_gap_m, 6)):
        if span is not None:
            on = (tm >= span[0]) & (tm < span[1])
            ret[on] = DEFL_MAX * dp[on] / DP_MAX
            lift[on] = X_MAX + ret[on] - gap
            ret_pts[on] = pts
    seat_pts = np.zeros(t.size, dtype=np.int32)
    if seat is not None:
        seat_pts[(tm < seat[0]) | (tm >= seat[1])] = 6
    return PhaseSeries(t, lift, ret, seat_pts, ret_pts, dp)


def _noisy(s: PhaseSeries, seed: int) -> PhaseSeries:
    # noise at the 1 % level: white, standard deviation 1 % of the maximum lift on lift and
    # retainer deflection (each sample: far more than the reproducibility of a whole
    # surge) and 1 % of the maximum dp on dp
    rng = np.random.default_rng(seed)
    u = LIFT_REPRODUCIBILITY * X_MAX
    return PhaseSeries(s.t_s, s.lift_m + rng.normal(0, u, s.t_s.size),
                       s.retainer_deflection_m + rng.normal(0, u, s.t_s.size),
                       s.seat_contact_points, s.retainer_contact_points,
                       s.dp_pa + rng.normal(0, 0.01 * DP_MAX, s.t_s.size))


# The published 60 bar surge: (i) 6-10 ms, amplitude 200 -> 40 um at 2 kHz while the
# lift rises; (ii) 10-16 ms, lift 0.45 -> 0.56 mm and frequency 2 -> 3 kHz at 40 um;
# lying on the retainer 16.5-50 ms with the dp peak at 27 ms ((iii) 16.5-27, (iv) 27-50);
# (v) 50-70 ms, amplitude 0 -> 150 um while the frequency falls 2.5 -> 1.5 kHz; the
# oscillation then dies out and the reed is back on the seat at 85.5 ms ((vi) to the end).


def _sixty_mean(top_m: float) -> list[tuple[float, float]]:
    # the lift knots, reaching top_m where the reed comes to the retainer at 16.5 ms
    # and leaves it at 50 ms
    return [(0, 0), (6.0, 0), (6.5, 0.30e-3), (10, 0.45e-3), (16, 0.56e-3), (16.5, top_m),
            (50, top_m), (51, 0.50e-3), (70, 0.25e-3), (85, 0.10e-3), (85.5, 0), (160, 0)]


SIXTY = {
    "mean": _sixty_mean(X_MAX),
    "amp": [(0, 0), (6.499, 0), (6.5, 200e-6), (10, 40e-6), (15.9, 40e-6), (16, 0),
            (50, 0), (70, 150e-6), (84, 0), (160, 0)],
    "freq": [(0, 2000), (10, 2000), (16, 3000), (50, 2500), (70, 1500), (160, 1500)],
    "seat": (6.0, 85.5),
}
# Where a phase ends with a change of amplitude, its end is found where the remaining
# change falls below e: the tolerance adds the time the amplitude takes to change by e
# (the third entry: local frequency; the fourth: the amplitude's rate there, m/s).
SIXTY_TRUE = {"i": (6.0, 10.0, 2000, 160e-6 / 3.5e-3), "ii": (10.0, 16.0, 3000, 40e-6 / 0.1e-3),
              "iii": (16.5, 27.0, None, None), "iv": (27.0, 50.0, None, None),
              "v": (50.0, 70.0, 1500, 150e-6 / 20e-3), "vi": (85.5, 160.0, None, None)}

# 30 bar: as 60 bar, but the reed only touches the retainer near its land, the bore axis
# 50 um below it (more than e), so it never lies on it: no (iii), (iv). Phase (v) then
# starts with its first interval, where the growing amplitude reaches e:
# 50 + 20 * e / 150 um ms.
THIRTY = {**SIXTY, "mean": _sixty_mean(X_MAX - 50e-6), "touch_gap_m": 50e-6}
THIRTY_TRUE = {"i": SIXTY_TRUE["i"], "ii": SIXTY_TRUE["ii"],
               "v": (50.0 + 20.0 * E / 150e-6, 70.0, 1500, 150e-6 / 20e-3),
               "vi": SIXTY_TRUE["vi"]}

# 10 bar: the opening oscillation decays (i, 6.5-10 ms) and then goes on at constant
# amplitude and frequency while the lift rises slowly to its maximum at 35 ms (no ii);
# then the amplitude grows 30 -> 120 um and the frequency falls 1500 -> 1000 Hz (v,
# 35-45 ms, 9 um/ms: clearly above the e per 3 T1 = 5 um/ms a trend needs), the
# oscillation dies out and the reed closes at 67 ms.
TEN = {
    "mean": [(0, 0), (6.0, 0), (6.5, 0.15e-3), (10, 0.20e-3), (35, 0.25e-3), (45, 0.18e-3),
             (66.5, 0.06e-3), (67, 0), (160, 0)],
    "amp": [(0, 0), (6.499, 0), (6.5, 120e-6), (10, 30e-6), (35, 30e-6), (45, 120e-6),
            (65, 0), (160, 0)],
    "freq": [(0, 1500), (35, 1500), (45, 1000), (160, 1000)],
    "seat": (6.0, 67.0),
}
TEN_TRUE = {"i": (6.0, 10.0, 1500, 90e-6 / 3.5e-3), "v": (35.0, 45.0, 1000, 90e-6 / 10e-3),
            "vi": (67.0, 160.0, None, None)}


def _tolerance_s(hz: float | None, rate_m_s: float | None) -> float:
    if hz is None:
        return 0.25 * T1 + 0.1 * MS  # a contact span's resolution; threshold crossings
    return 2.0 / hz + (E / rate_m_s if rate_m_s else 0.0)


def _check(found: list, truth: dict) -> None:
    names = [p.name for p in found]
    assert names == [n for n in PHASE_NAMES if n in truth], (names, found)
    for p in found:
        a, b, hz, rate = truth[p.name]
        tol = _tolerance_s(hz, rate)
        # a phase's start is its predecessor's end: the tolerance of the boundary there
        assert abs(p.start_s - a * MS) <= max(tol, _start_tolerance(p.name, truth)), p
        assert abs(p.end_s - b * MS) <= tol, p


def _start_tolerance(name: str, truth: dict) -> float:
    i = PHASE_NAMES.index(name)
    before = [n for n in PHASE_NAMES[:i] if n in truth]
    return _tolerance_s(*truth[before[-1]][2:]) if before else 0.0


@pytest.mark.parametrize(("spec", "truth"), [(SIXTY, SIXTY_TRUE), (THIRTY, THIRTY_TRUE),
                                             (TEN, TEN_TRUE)], ids=["60bar", "30bar", "10bar"])
def test_synthetic_surges_give_exactly_their_phases(spec: dict, truth: dict) -> None:
    s = _surge(spec["mean"], spec["amp"], spec["freq"],
               lying=(16.5, 50.0) if spec is SIXTY else None,
               touching=(16.5, 50.0) if spec is THIRTY else None,
               seat=spec["seat"], touch_gap_m=spec.get("touch_gap_m", 0.0))
    _check(find_phases(s, CRIT), truth)


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize(("spec", "truth"), [(SIXTY, SIXTY_TRUE), (THIRTY, THIRTY_TRUE),
                                             (TEN, TEN_TRUE)], ids=["60bar", "30bar", "10bar"])
def test_phases_are_robust_to_noise_at_the_1_percent_level(spec: dict, truth: dict,
                                                           seed: int) -> None:
    s = _surge(spec["mean"], spec["amp"], spec["freq"],
               lying=(16.5, 50.0) if spec is SIXTY else None,
               touching=(16.5, 50.0) if spec is THIRTY else None,
               seat=spec["seat"], touch_gap_m=spec.get("touch_gap_m", 0.0))
    _check(find_phases(_noisy(s, seed), CRIT), truth)


def test_no_surge_phases_in_a_valve_that_never_opens_or_only_opens() -> None:
    # never opens: the reed stays on the seat under a pressure pulse
    closed = _surge([(0, 0), (160, 0)], [(0, 0), (160, 0)], [(0, 1000), (160, 1000)],
                    seat=(0.0, 0.0))
    assert find_phases(closed, CRIT) == []
    # opens smoothly to 0.3 mm without oscillation, touches nothing, never closes (the
    # shipped runs' 10 bar surge): lift 0.07 mm at the end
    smooth = _surge([(0, 0), (6, 0), (35, 0.3e-3), (160, 0.07e-3)], [(0, 0), (160, 0)],
                    [(0, 1000), (160, 1000)], seat=(6.0, 1e9))
    assert find_phases(smooth, CRIT) == []
    assert find_phases(_noisy(smooth, 4), CRIT) == []


@pytest.mark.parametrize(("dp_end", "closed"), [(0.005, True), (0.03, False)])
def test_return_to_the_seat_needs_the_pressure_back_at_ambient(dp_end: float,
                                                               closed: bool) -> None:
    # The 60 bar surge with a chamber that stops emptying at dp_end of the maximum dp: the
    # reed is on the seat either way, but (vi) needs dp within 1 % of the maximum.
    s = _surge(SIXTY["mean"], SIXTY["amp"], SIXTY["freq"], lying=(16.5, 50.0),
               seat=SIXTY["seat"], dp_end_fraction=dp_end)
    names = [p.name for p in find_phases(s, CRIT)]
    assert ("vi" in names) is closed
    assert names[:5] == ["i", "ii", "iii", "iv", "v"]


def test_lying_needs_contact_and_the_bore_axis_on_the_retainer() -> None:
    # The same lift as the 60 bar surge, but no retainer contact point touches: a reed
    # hovering within e of the retainer is not lying on it (no iii, iv); with contact and
    # the gap just above e it is not either.
    s = _surge(SIXTY["mean"], SIXTY["amp"], SIXTY["freq"], lying=(16.5, 50.0),
               seat=SIXTY["seat"])
    hover = PhaseSeries(s.t_s, s.lift_m, s.retainer_deflection_m, s.seat_contact_points,
                        np.zeros_like(s.retainer_contact_points), s.dp_pa)
    assert {p.name for p in find_phases(hover, CRIT)} & {"iii", "iv"} == set()
    wide = _surge(SIXTY["mean"], SIXTY["amp"], SIXTY["freq"], touching=(16.5, 50.0),
                  seat=SIXTY["seat"], touch_gap_m=1.1 * E)
    assert {p.name for p in find_phases(wide, CRIT)} & {"iii", "iv"} == set()
    near = _surge(SIXTY["mean"], SIXTY["amp"], SIXTY["freq"], touching=(16.5, 50.0),
                  seat=SIXTY["seat"], touch_gap_m=0.9 * E)
    assert {"iii", "iv"} <= {p.name for p in find_phases(near, CRIT)}


def test_a_short_opening_transient_is_phase_i() -> None:
    # As at 120 bar in the shipped runs: the opening oscillation at 2.5 kHz decays below e
    # within a few intervals (knots 110, 80, 60, 45, 30, 15 um at 0.5 ms steps: 5
    # intervals above e) and the reed then lies on the retainer from 9.5 ms; it leaves it
    # at 50 ms and closes without oscillating. Phase (i) ends where the amplitude falls
    # below e (by the knots, at 8.89 ms), within two periods plus e over the amplitude's
    # rate there (30 um/ms). With only 3 intervals above e the trend test has one degree
    # of freedom: then 1 % noise hides (i) in about a quarter of the draws (11 of 40).
    mean = [(0, 0), (6.0, 0), (6.5, 0.56e-3), (9.2, 0.60e-3), (9.5, X_MAX), (50, X_MAX),
            (51, 0.50e-3), (85, 0.10e-3), (85.5, 0), (160, 0)]
    amp = [(0, 0), (6.499, 0), (6.5, 110e-6), (7.0, 80e-6), (7.5, 60e-6), (8.0, 45e-6),
           (8.5, 30e-6), (9.0, 15e-6), (9.2, 0), (160, 0)]
    s = _surge(mean, amp, [(0, 2500), (160, 2500)], lying=(9.5, 50.0), seat=(6.0, 85.5))
    truth = {"i": (6.0, 8.5 + 0.5 * (30e-6 - E) / 15e-6, 2500, 30e-6 / 1e-3),
             "iii": (9.5, 27.0, None, None), "iv": (27.0, 50.0, None, None),
             "vi": (85.5, 160.0, None, None)}
    _check(find_phases(s, CRIT), truth)
    for seed in (1, 2, 3):
        _check(find_phases(_noisy(s, seed), CRIT), truth)


def test_oscillations_below_e_are_no_phases() -> None:
    # The 60 bar surge with every amplitude scaled to 0.9 e at most: no (i), (ii), (v)
    scale = 0.9 * E / 200e-6
    amp = [(a, v * scale) for a, v in SIXTY["amp"]]
    s = _surge(SIXTY["mean"], amp, SIXTY["freq"], lying=(16.5, 50.0), seat=SIXTY["seat"])
    assert [p.name for p in find_phases(s, CRIT)] == ["iii", "iv", "vi"]


def test_series_must_match_and_be_uniform() -> None:
    s = _surge(SIXTY["mean"], SIXTY["amp"], SIXTY["freq"], seat=SIXTY["seat"])
    with pytest.raises(ValueError, match="dp_pa"):
        find_phases(PhaseSeries(s.t_s, s.lift_m, s.retainer_deflection_m,
                                s.seat_contact_points, s.retainer_contact_points,
                                s.dp_pa[:-1]), CRIT)
    t = s.t_s.copy()
    t[5] += 0.5 * DT
    with pytest.raises(ValueError, match="uniformly"):
        find_phases(PhaseSeries(t, s.lift_m, s.retainer_deflection_m, s.seat_contact_points,
                                s.retainer_contact_points, s.dp_pa), CRIT)


@pytest.mark.slow
def test_criteria_of_a_run_are_the_reeds_modes_for_both_models() -> None:
    # The modal ROM takes T1 and the cut-off from the modes it ran with, the 1D model from
    # an eigen-solve of the same reed beam (rom.structure.bodies.modes_summary): the same
    # generalised eigenproblem, so equal to its solver's precision (1e-6 is far above it
    # and far below any difference a criterion could see).
    from rom import load_scene, simulate
    from rom.results.phases import criteria_of

    scene = load_scene("discharge-60bar").with_changes({"run.duration_s": 0.005})
    modal = criteria_of(simulate(scene))
    one_d = criteria_of(simulate(scene.with_changes({"fidelity.model": "1d"})))
    assert modal.max_lift_m == one_d.max_lift_m == scene.retainer.lift_at_bore_m
    assert modal.first_mode_period_s == pytest.approx(one_d.first_mode_period_s, rel=1e-6)
    assert modal.cutoff_hz == pytest.approx(one_d.cutoff_hz, rel=1e-6)
    assert modal.cutoff_hz > 2.0 / modal.first_mode_period_s  # the second mode, not the first
