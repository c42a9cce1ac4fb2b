"""How far a ROM run is from a reference: lift, timing, oscillation frequency, mass.

Every figure compares the two on the common window: the reference's times within the
run's span (``window_s``; a run shorter than the reference is compared over its own span
only, and ``reference_span_s`` says what the reference covers):

* ``peak_lift_error_rel``: (ROM max lift - reference max lift) / reference max lift;
* ``lift_rms_error_rel``: RMS of the lift difference (ROM interpolated onto the
  reference's times) over the reference's maximum lift; the RMS is the time average
  (trapezoidal, :func:`time_rms`), so a reference sampled densely around its impacts and
  sparsely elsewhere (an adaptive FSI's time steps) weighs each time alike;
* ``opening_time_error_s`` / ``closing_time_error_s``: the difference of the first /
  last time the lift exceeds the open threshold (1 % of the maximum mechanical lift);
  NaN where either series is open at the window's first (opening) or last (closing)
  sample: that is no crossing, and both sides would give the window's edge;
* ``interval_frequency_error_rel``: RMS of the relative difference of the oscillation
  frequency per interval (:func:`rom.results.oscillation.oscillation_intervals`, the
  run summary's analysis), each reference interval against the ROM interval nearest in
  time; NaN where either has no interval;
* ``mass_error_rel``: difference of the mass through the valve over the window, over
  the reference's (needs the reference's mass flow; NaN without): on one window, also
  the relative error of the mean mass flow;
* ``frequency_hz_rom`` / ``frequency_hz_reference`` and ``damping_ratio_rom`` /
  ``damping_ratio_reference``: the damped frequency and the damping ratio of the lift
  oscillation of each over the window (:func:`damped_oscillation`: the logarithmic
  decrement of the swings between successive extrema), ``frequency_error_rel`` and
  ``damping_ratio_error`` (ROM minus reference, absolute) between them;
* ``force_rms_error_rel``: RMS of the difference of the fluid force on the valve over
  the reference's mean force, both time averages (needs the reference's force and the
  ROM's; NaN without).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rom.compare.reference import Reference, ReferenceError
from rom.results.oscillation import (
    DampedOscillation,
    Intervals,
    damped_oscillation,
    oscillation_intervals,
    turning_points,
)

__all__ = ["Comparison", "DampedOscillation", "compare", "damped_oscillation",
           "matched_frequency_error", "time_rms", "turning_points"]


@dataclass(frozen=True)
class Comparison:
    """The figures of :func:`compare` (module docstring); NaN where not defined."""

    peak_lift_error_rel: float
    lift_rms_error_rel: float
    opening_time_error_s: float
    closing_time_error_s: float
    interval_frequency_error_rel: float
    mass_error_rel: float
    rom_wall_s: float
    reference_wall_s: float
    frequency_hz_rom: float = float("nan")
    frequency_hz_reference: float = float("nan")
    frequency_error_rel: float = float("nan")
    damping_ratio_rom: float = float("nan")
    damping_ratio_reference: float = float("nan")
    damping_ratio_error: float = float("nan")
    force_rms_error_rel: float = float("nan")
    window_s: tuple[float, float] = (float("nan"), float("nan"))
    reference_span_s: tuple[float, float] = (float("nan"), float("nan"))


def time_rms(t_s: np.ndarray, x: np.ndarray) -> float:
    """Root of the time average of ``x^2`` over ``t_s`` (trapezoidal rule): the RMS of a
    series whatever its sampling (two samples at least, times increasing)."""
    t = np.asarray(t_s, dtype=float)
    if t.size < 2 or not np.all(np.diff(t) > 0.0):
        raise ValueError(f"time_rms: need at least two strictly increasing times, got "
                         f"{t.size} sample(s)")
    return float(np.sqrt(np.trapezoid(np.square(x), t) / (t[-1] - t[0])))


def _time_mean(t_s: np.ndarray, x: np.ndarray) -> float:
    return float(np.trapezoid(x, t_s) / (t_s[-1] - t_s[0]))


def _crossings(t: np.ndarray, x: np.ndarray, threshold: float) -> tuple[float, float]:
    """First and last time above the threshold; NaN where the window starts (opening) or
    ends (closing) above it: the valve opened before or closes after the window."""
    above = np.flatnonzero(x > threshold)
    if above.size == 0:
        return float("nan"), float("nan")
    first = float(t[above[0]]) if above[0] > 0 else float("nan")
    last = float(t[above[-1]]) if above[-1] < x.size - 1 else float("nan")
    return first, last


def matched_frequency_error(rom: Intervals, ref: Intervals) -> float:
    """RMS relative error of each reference interval's frequency against the ROM
    interval nearest in time (NaN when either has none)."""
    if rom.t_s.size == 0 or ref.t_s.size == 0:
        return float("nan")
    k = np.abs(rom.t_s[None, :] - ref.t_s[:, None]).argmin(axis=1)
    rel = rom.freq_hz[k] / ref.freq_hz - 1.0
    return float(np.sqrt(np.mean(rel**2)))


def compare(t_s: np.ndarray, lift_m: np.ndarray, mdot_kg_s: np.ndarray, reference: Reference,
            *, open_threshold_m: float, rom_wall_s: float = float("nan"),
            force_n: np.ndarray | None = None) -> Comparison:
    """Compare a ROM time series with a reference (figures of the module docstring).

    Parameters
    ----------
    t_s, lift_m, mdot_kg_s : numpy.ndarray
        The ROM run's time [s], bore lift [m] and mass flow [kg/s].
    reference : Reference
    open_threshold_m : float
        Lift above which the valve counts as open (for opening and closing times and
        the oscillation intervals).
    rom_wall_s : float
        The ROM's wall time, reported beside the reference's.
    force_n : numpy.ndarray, optional
        The ROM's fluid force on the valve [N], for ``force_rms_error_rel``.

    Returns
    -------
    Comparison
    """
    ref = reference
    window = (ref.t_s >= t_s[0]) & (ref.t_s <= t_s[-1])
    if window.sum() < 2:
        raise ReferenceError(f"reference {ref.name!r} covers {ref.t_s[0]:.6g}-{ref.t_s[-1]:.6g} s, "
                         f"the run {t_s[0]:.6g}-{t_s[-1]:.6g} s: allowed overlapping times")
    tr, xr = ref.t_s[window], ref.lift_m[window]
    xm = np.interp(tr, t_s, lift_m)
    peak_ref = float(np.max(xr))
    peak = float(np.max(lift_m[(t_s >= tr[0]) & (t_s <= tr[-1])]))
    open_m, close_m = _crossings(tr, xm, open_threshold_m)
    open_r, close_r = _crossings(tr, xr, open_threshold_m)
    # each series' own sampling for the interval analysis (the ROM's is uniform)
    in_run = (t_s >= tr[0]) & (t_s <= tr[-1])
    f_err = matched_frequency_error(
        oscillation_intervals(t_s[in_run], lift_m[in_run], open_threshold_m),
        oscillation_intervals(tr, xr, open_threshold_m))
    mass_err = float("nan")
    if ref.mdot_kg_s is not None:
        m_ref = float(np.trapezoid(ref.mdot_kg_s[window], tr))
        m_rom = float(np.trapezoid(np.interp(tr, t_s, mdot_kg_s), tr))
        mass_err = (m_rom - m_ref) / m_ref if m_ref != 0 else float("nan")
    force_err = float("nan")
    if ref.force_n is not None and force_n is not None:
        f_ref = ref.force_n[window]
        df = np.interp(tr, t_s, force_n) - f_ref
        force_err = time_rms(tr, df) / abs(_time_mean(tr, f_ref))
    osc_m = damped_oscillation(t_s[in_run], lift_m[in_run])
    osc_r = damped_oscillation(tr, xr)
    return Comparison(
        peak_lift_error_rel=(peak - peak_ref) / peak_ref,
        lift_rms_error_rel=time_rms(tr, xm - xr) / peak_ref,
        opening_time_error_s=open_m - open_r, closing_time_error_s=close_m - close_r,
        interval_frequency_error_rel=f_err, mass_error_rel=mass_err, rom_wall_s=rom_wall_s,
        reference_wall_s=float("nan") if ref.wall_time_s is None else ref.wall_time_s,
        frequency_hz_rom=osc_m.frequency_hz, frequency_hz_reference=osc_r.frequency_hz,
        frequency_error_rel=osc_m.frequency_hz / osc_r.frequency_hz - 1.0,
        damping_ratio_rom=osc_m.damping_ratio, damping_ratio_reference=osc_r.damping_ratio,
        damping_ratio_error=osc_m.damping_ratio - osc_r.damping_ratio,
        force_rms_error_rel=force_err, window_s=(float(tr[0]), float(tr[-1])),
        reference_span_s=(float(ref.t_s[0]), float(ref.t_s[-1])))

