"""The six phases of a pressure surge, found in a run's series.

The phases are the published ones of a 60 bar surge (valve_facts.md, "What happens in a
60 bar surge"): (i) opening, an oscillation of decreasing amplitude; (ii) lift and
frequency rising steadily, a pressure-forced oscillation; (iii) the reed lying on the
retainer without oscillation up to the pressure peak; (iv) still lying on it while the
pressure falls; (v) detached, the amplitude growing while the frequency falls; (vi) back
on the seat, the pressure at ambient. At 10 and 30 bar the published reed has no (iii)
and (iv), at 10 bar no (ii) either. :func:`find_phases` is a pure function of the series;
:func:`run_phases` applies it to a :class:`~rom.results.result.Result`.

Scales (every threshold is one of these)
----------------------------------------
- ``x_max``: the retainer's lift at the bore axis (0.642 mm for the reference valve).
- ``u = 1 % x_max``: the published reproducibility of the lift, taken as the standard
  uncertainty of one lift reading (6.4 um).
- ``e = 2 sqrt(2) u``: two readings differ significantly (coverage factor 2, about 95 %)
  when by more than this (18.2 um). An amplitude (peak minus trough), a gap (reed lift
  minus retainer position) and a lift change are each a difference of two readings, so
  ``e`` is the smallest amplitude that is an oscillation, the largest gap at which the
  reed lies on a surface, and the smallest change that is a trend.
- ``T1``: period of the reed's mounted first mode (1.21 ms), its longest natural
  period; "a few periods" is ``3 T1``; contact breaks shorter than ``T1 / 4`` (the
  impact module's minimum clear time) are chatter and do not end a contact.
- The lift, retainer deflection and dp are low-passed (zero phase, 4th-order
  Butterworth, run forward and back) at the reed's second mounted mode (6.25 kHz): the
  surge oscillation is the first-mode family of the wrapping reed (1.6-3.3 kHz in the
  shipped runs), whose amplitude it keeps within 1 % (gain 1 / (1 + 0.53^8) at 3.3 kHz);
  what is above is higher-mode ringing or noise.

Measured quantities
-------------------
- Oscillation intervals: :func:`rom.results.oscillation.oscillation_intervals` on the
  low-passed lift, with maxima above ``e``, prominence ``e`` and peak-to-trough amplitude
  at least ``e``; each has a frequency, an amplitude and the mean lift over it. A run is
  a sequence of intervals without a missing one between them. The prominence is the
  lift's own, so an oscillation of amplitude ``A`` on a lift that rises or falls by more
  than ``A - e`` in half a period is not counted (a prominence of ``e / 2`` lets noise at
  the 1 % level split intervals; maxima of a detrended lift include the corner where the
  reed arrives on the retainer).
- A trend of a quantity over intervals is a least-squares line through them, at least
  3 intervals, whose slope has the stated sign at one-sided significance 0.05 (t test of
  the slope), and whose fitted change over the intervals reaches ``e`` for amplitude and
  lift, and ``e / x_max`` (2.8 %) of the mean for frequency (a frequency reading taken to
  be reproducible like a lift reading, to 1 %: none is published).
- The part of a run over which the amplitude falls (grows) is its leading part up to the
  first interval from which no line fitted to the amplitudes over ``3 T1`` (2 intervals
  or more), starting within the next ``3 T1``, falls (grows) by ``e`` in ``3 T1``: where
  the change stops being measurable for a few periods (a change slower than ``e`` per
  ``3 T1``, 5 um/ms for the reference valve, is not one; one noisy window does not end
  it). Its end is located to within the time the amplitude takes to change by ``e``,
  plus the interval that straddles it.
- Lift-off: the start of the first span of at least ``3 T1`` with lift above ``e``.
- Lying on the retainer: retainer contact points touching and the bore-axis gap to the
  deflected retainer at most ``e``, continuously for at least ``3 T1``. Contact alone is
  not enough: a reed touching the retainer near its land with the bore axis well below
  it has not its minimum bending length (at 10 and 30 bar the published reed "never lies
  fully on the retainer"). Detachment: the end of that span, before the series ends.
- On the seat: seat contact points touching, or the lift at most ``e`` (the model has
  no preload: under a residual dp the reed hovers at its static lift without a contact
  force).
- Peak times of dp and lift: the vertex of a parabola fitted to the low-passed series
  where it lies within ``e`` (dp: 2 sqrt(2) % of its maximum, the lift's relative
  uncertainty, since the transducer's is not published) of its maximum.

The phases
----------
- (i) the first run of intervals after lift-off; its leading part with a falling
  amplitude. From lift-off to the end of that part.
- (ii) the opening intervals after (i) (all of them without (i)), at least 3, with
  rising lift and rising frequency. From the first to the end of the last. Opening
  intervals end before (iii) starts, or, without (iii), before the time of maximum lift.
- (iii) lying on the retainer at the dp peak: from the later of the start of lying and
  the end of the last oscillation interval in it before the peak, to the dp peak.
- (iv) lying on the retainer after the dp peak (the span of (iii), or else the first
  that starts after the peak), without an oscillation interval: from the peak (or its
  start) to detachment or the first oscillation interval in it.
- (v) the first run of intervals starting after detachment (after the time of maximum
  lift where the reed never lay on the retainer); its leading part with a growing
  amplitude and a falling frequency. From detachment (or its first interval) to the end
  of that part.
- (vi) the series ends on the seat for at least ``3 T1`` with dp at the end (its mean
  over the last ``3 T1``) at most 1 % of its maximum: a dp whose static lift (in the
  spring's linear range proportional to dp) is at most 1 % of the lift under the maximum
  dp, closed by the summary's open-lift criterion. From the first sample on the seat
  after maximum lift (and after (v)) to the end of the series.

A phase whose criterion is not met is absent; without lift-off there are no phases.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rom.results.impacts import CLEAR_TIME_PERIODS, MIN_SEPARATION_M
from rom.results.result import Result
from rom.results.trends import (
    fitted_trend,
    interval_runs,
    leading_change,
    lowpass,
    measure_intervals,
    peak_time,
    spans,
)

#: the published lift reproducibility, relative to the maximum lift
LIFT_REPRODUCIBILITY = 0.01
#: coverage factor of a significant difference of two readings (about 95 %)
COVERAGE = 2.0
#: one-sided significance of a fitted trend
TREND_SIGNIFICANCE = 0.05
#: fewest intervals a trend is fitted to (a line through 2 has no residual to test)
MIN_TREND_INTERVALS = 3
#: "a few oscillation periods": in periods of the mounted first mode
MIN_SPAN_PERIODS = 3.0
#: dp at the end of a closed surge, relative to its maximum
CLOSED_DP_FRACTION = 0.01
#: phase names in their order
PHASE_NAMES = ("i", "ii", "iii", "iv", "v", "vi")


@dataclass(frozen=True)
class PhaseSeries:
    """The series the phases are found in (uniformly sampled, SI, equal lengths)."""

    t_s: np.ndarray
    lift_m: np.ndarray
    retainer_deflection_m: np.ndarray
    seat_contact_points: np.ndarray
    retainer_contact_points: np.ndarray
    dp_pa: np.ndarray


@dataclass(frozen=True)
class PhaseCriteria:
    """The scales of the criteria (module docstring).

    Attributes
    ----------
    max_lift_m : float
        ``x_max``: the retainer's lift at the bore axis.
    first_mode_period_s : float
        ``T1``: period of the reed's mounted first mode.
    cutoff_hz : float
        Low-pass frequency: the reed's second mounted mode.
    """

    max_lift_m: float
    first_mode_period_s: float
    cutoff_hz: float

    @property
    def equal_m(self) -> float:
        """``e``: the smallest significant difference of two lift readings."""
        return COVERAGE * math.sqrt(2.0) * LIFT_REPRODUCIBILITY * self.max_lift_m

    @property
    def min_span_s(self) -> float:
        return MIN_SPAN_PERIODS * self.first_mode_period_s

    @property
    def min_clear_s(self) -> float:
        return CLEAR_TIME_PERIODS * self.first_mode_period_s


@dataclass(frozen=True)
class Phase:
    """One phase found: ``name`` ("i" ... "vi"), start and end time [s]."""

    name: str
    start_s: float
    end_s: float

    def as_dict(self) -> dict[str, str | float]:
        return {"name": self.name, "start_s": self.start_s, "end_s": self.end_s}


def _check(s: PhaseSeries) -> None:
    n = s.t_s.size
    for name in ("lift_m", "retainer_deflection_m", "seat_contact_points",
                 "retainer_contact_points", "dp_pa"):
        if getattr(s, name).shape != (n,):
            raise ValueError(f"{name} has shape {getattr(s, name).shape}: must be ({n},) like t_s")
    if n >= 2:
        dt = np.diff(s.t_s)
        if dt[0] <= 0 or not np.allclose(dt, dt[0], rtol=1e-6, atol=0):
            raise ValueError("t_s must be uniformly sampled and increasing")


def find_phases(series: PhaseSeries, criteria: PhaseCriteria) -> list[Phase]:
    """The phases of a surge found in ``series`` (criteria: module docstring).

    Parameters
    ----------
    series : PhaseSeries
    criteria : PhaseCriteria

    Returns
    -------
    list of Phase
        In the order i ... vi; a phase not found is absent.

    Raises
    ------
    ValueError
        Series of unequal length, or not uniformly sampled.
    """
    _check(series)
    c, t = criteria, np.asarray(series.t_s, dtype=float)
    if t.size < 3:
        return []
    e = c.equal_m
    lift = lowpass(t, np.asarray(series.lift_m, dtype=float), c.cutoff_hz)
    ret = lowpass(t, np.asarray(series.retainer_deflection_m, dtype=float), c.cutoff_hz)
    dp = lowpass(t, np.asarray(series.dp_pa, dtype=float), c.cutoff_hz)
    off = spans(t, lift > e, c.min_clear_s, c.min_span_s)
    if not off:
        return []
    t_off = float(t[off[0][0]])
    iv = measure_intervals(t, lift, e)
    all_iv = np.flatnonzero(iv.start >= t_off)
    dp_max = float(np.max(dp))
    t_dp = peak_time(t, dp, e / c.max_lift_m * dp_max)
    t_lift = peak_time(t, lift, e)
    found: dict[str, tuple[float, float]] = {}

    def trend(t_s: np.ndarray, y: np.ndarray, sign: float, min_change: float) -> bool:
        return fitted_trend(t_s, y, sign, min_change, MIN_TREND_INTERVALS, TREND_SIGNIFICANCE)

    def freq_trend(r: np.ndarray, sign: float) -> bool:
        return trend(iv.end[r], iv.freq[r], sign, e / c.max_lift_m * float(np.mean(iv.freq[r])))

    def leading(run: np.ndarray, sign: float) -> np.ndarray:
        return leading_change(iv, run, sign, e, c.min_span_s)

    gap = c.max_lift_m + ret - lift
    lying = spans(t, (np.asarray(series.retainer_contact_points) > 0) & (gap <= e),
                  c.min_clear_s, c.min_span_s)
    at_peak = [sp for sp in lying if t[sp[0]] <= t_dp < t[sp[1] - 1]]
    after = [sp for sp in lying if t[sp[0]] > t_dp]
    span = at_peak[0] if at_peak else (after[0] if after else None)
    t_detach: float | None = None
    if span is not None:
        t_a, t_b = float(t[span[0]]), float(t[span[1] - 1])
        if at_peak:
            inside = all_iv[(iv.start[all_iv] < t_dp) & (iv.end[all_iv] > t_a)]
            t3 = float(max([t_a, *iv.end[inside]]))
            if t3 < t_dp:
                found["iii"] = (t3, t_dp)
        t4a = t_dp if at_peak else t_a
        later = all_iv[(iv.end[all_iv] > t4a) & (iv.start[all_iv] < t_b)]
        t4b = float(min([t_b, *iv.start[later]]))
        if t4b > t4a:
            found["iv"] = (t4a, t4b)
        if span[1] < t.size:
            t_detach = t_b

    t_open_end = found["iii"][0] if "iii" in found else t_lift
    opening = all_iv[iv.end[all_iv] <= t_open_end]
    runs = interval_runs(iv, opening)
    first = leading(runs[0], -1.0) if runs else None
    if first is not None and trend(iv.end[first], iv.amp[first], -1.0, e):
        found["i"] = (t_off, float(iv.end[first[-1]]))
        opening = opening[opening > first[-1]]
    if opening.size >= MIN_TREND_INTERVALS and trend(iv.end[opening], iv.lift[opening], 1.0, e) \
            and freq_trend(opening, 1.0):
        found["ii"] = (float(iv.start[opening[0]]), float(iv.end[opening[-1]]))

    closing = all_iv[iv.start[all_iv] >= (t_detach if t_detach is not None else t_lift)]
    if span is not None and t_detach is None:
        closing = closing[:0]  # the series ends with the reed on the retainer
    runs = interval_runs(iv, closing)
    if runs:
        v = leading(runs[0], 1.0)
        if trend(iv.end[v], iv.amp[v], 1.0, e) and freq_trend(v, -1.0):
            found["v"] = (t_detach if t_detach is not None else float(iv.start[v[0]]),
                          float(iv.end[v[-1]]))

    on_seat = (np.asarray(series.seat_contact_points) > 0) | (lift <= e)
    seat = spans(t, on_seat, c.min_clear_s, c.min_span_s)
    dp_end = float(np.mean(dp[t >= t[-1] - c.min_span_s]))
    if seat and seat[-1][1] == t.size and dp_end <= CLOSED_DP_FRACTION * dp_max:
        t_from = max(t_lift, found["v"][1] if "v" in found else t_off)
        back = np.flatnonzero(on_seat & (t >= t_from))
        if back.size:
            found["vi"] = (float(t[back[0]]), float(t[-1]))
    return [Phase(n, *found[n]) for n in PHASE_NAMES if n in found]


def criteria_of(res: Result) -> PhaseCriteria:
    """The criteria's scales for a run: retainer lift (the run's maximum lift without a
    retainer), the reed's first and second mounted modes (free without a retainer)."""
    from rom.results.impacts import min_clear_time_s
    from rom.structure.bodies import modes_summary

    sc = res.scene
    x_max = sc.retainer.lift_at_bore_m if sc.retainer.present else float(np.max(res.lift_m))
    t1 = min_clear_time_s(res) / CLEAR_TIME_PERIODS
    if res.model == "modal" and res.reed_omega_rad_s.size >= 2:
        f2 = float(res.reed_omega_rad_s[1]) / (2.0 * math.pi)
    else:
        m = modes_summary(sc, 2)
        f2 = (m.reed_mounted_hz if sc.retainer.present else m.reed_free_hz)[1]
    return PhaseCriteria(max(x_max, MIN_SEPARATION_M), t1, f2)


def series_of(res: Result) -> PhaseSeries:
    """The series of a run the phases are found in."""
    return PhaseSeries(res.t_s, res.lift_m, res.retainer_deflection_m,
                       res.seat_contact_points, res.retainer_contact_points, res.dp_pa)


def run_phases(res: Result) -> list[Phase]:
    """The phases of a run (:func:`find_phases` with :func:`criteria_of`)."""
    return find_phases(series_of(res), criteria_of(res))
