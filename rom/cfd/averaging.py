"""Time averages of a time-accurate continuation: settings, record, window statistics,
acceptance.

:class:`TimeAveraging` is what a batch asks for (``--time-average-s``), :class:`TimeAverage`
what a continuation (:mod:`rom.cfd.time_average`) measured, stored as ``average.json``;
:func:`acceptance` says whether it may stand for a table point.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    "AVERAGE_FILE",
    "BALANCE_TOL",
    "DRIFT_DEFECTS",
    "DRIFT_TOL",
    "MAX_WINDOW_FACTOR",
    "TIMED_OUT",
    "TimeAverage",
    "TimeAveraging",
    "acceptance",
    "defects",
    "extended_end_s",
    "read_average",
    "window_mean",
]

AVERAGE_FILE = "average.json"
"""File of a time-accurate case that holds its :class:`TimeAverage`."""

DRIFT_TOL = 1e-2
"""Largest accepted |drift| (mean of the window's second half over its first half, minus
1) of the inlet mass flow and of the reed force.

A statistically steady window drifts by its sampling noise only (0.04-0.3 % at 0.2 mm
with a 0.4 ms window).  A window that still relaxes leaves its mean off the stationary
value by about its drift d (the mean sits d/2 from the second half's, and the asymptote
a similar amount further on).  Counted as an uncertainty in quadrature with the table's
mesh uncertainty U, d <= U/3 raises the point's uncertainty by at most
sqrt(1 + 1/9) - 1 = 5 %.  U of the disk tables is 2.4-3.5 % in alpha and 0.7-4.5 % in
c_pv between 0.1 and 0.2 mm and 3.4 / 4.0 % at full lift (docs/cfd_tables.md, "Mesh
independence"), so U/3 = 1 %.  (It was 0.5 %, a share of the former 2 % mesh target
that the per-point mesh uncertainty replaced; the force drifts by 0.01-0.04 % at the
small lifts where the inlet flow drifts by 0.5-1 %.)"""

BALANCE_TOL = 5e-3
"""Largest accepted |mean inlet - mean outlet - d(stored mass)/dt| / mean inlet over the
window: the 0.5 % the steady criterion asks of a converged run, with the change of the
mass held in the domain counted.  At small lift the plenum holds some 60 ms of the valve's
mass flow, so the density it inherits from the pseudo-time start relaxes for far longer
than any affordable window (at 0.038 mm the raw window means differ by 12 %) while the
gap flow is steady; the storage term is measured (``domainMass``), not assumed."""

MAX_WINDOW_FACTOR = 4.0
"""Longest averaging window a retry may extend a drifting one to, in units of the
batch's window (``duration_s - discard_s``); the window doubles on each extension.

What drifts at the shipped batch's 0.05 mm points (5.5 and 9 bar) is an oscillation of
the inlet mass flow (the force stays flat to 0.1 %).  For a steady oscillation of
amplitude A and period P the means of a window's halves differ by at most
4 A P / (pi W): the 0.2 ms window holds about one period (+-1-1.5 %, 1.1-1.8 % drift),
four windows bound the difference at about 0.5 %, inside :data:`DRIFT_TOL`.  A window
that still drifts at four is not such an oscillation, and its point stays rejected:
at 9 bar the oscillation grows to about +-15 % and saturates only from about 0.6 ms,
so [0.1, 0.9] ms drifts by 1.35 % (docs/cfd_tables.md).  The cost is bounded too: a
point's continuation costs at most (discard + 4 windows) / (discard + 1 window) = 3
times its first run (0.9 / 0.3 ms)."""

TIMED_OUT = "timed out"
"""Start of ``TimeAverage.stop_reason`` when the run reached its wall-time limit."""


@dataclass(frozen=True)
class TimeAveraging:
    """Settings of a time-accurate continuation
    (:func:`rom.cfd.time_average.run_time_averaged`).

    Parameters
    ----------
    duration_s : float
        Physical time to simulate [s], > 0.
    discard_s : float
        Start-up time left out of the means [s], 0 <= discard_s < duration_s.
    max_co : float
        Flow Courant number of ``adjustTimeStep``, 0 < max_co <= 1.
    max_window_factor : float
        Longest window a ``--retry-failed`` extension of a drifting average may reach,
        in units of this window (``duration_s - discard_s``), >= 1 (1: never extended);
        see :data:`MAX_WINDOW_FACTOR`.  Not part of :meth:`label`: it bounds a retry,
        and the window a point actually used is recorded with the point.
    lts_mean_max_spread : float or None
        The LTS-mean rule (:mod:`rom.cfd.lts_mean`): an unconverged steady run whose
        inlet flow and force are flat to this relative spread over its last 10 % of
        iterations takes their means instead of a time average; None (default): every
        unconverged run is averaged.  Not part of :meth:`label` either: the points it
        accepts say so themselves.
    lts_mean_min_iter : int or None
        With the rule: a steady run stops as soon as it has run at least this many
        iterations and its inlet flow and force are flat to ``lts_mean_max_spread``
        over its last 10 % (:func:`rom.cfd.convergence.live_flat`), instead of running
        to ``max_iter``; its means are then the point's.  None (default): no such stop.
        At least :data:`rom.cfd.lts_mean.MIN_ITER_ALLOWED`.
    """

    duration_s: float
    discard_s: float
    max_co: float = 1.0
    max_window_factor: float = MAX_WINDOW_FACTOR
    lts_mean_max_spread: float | None = None
    lts_mean_min_iter: int | None = None

    def __post_init__(self) -> None:
        from rom.cfd.lts_mean import check_max_spread, check_min_iter

        check_max_spread(self.lts_mean_max_spread)
        check_min_iter(self.lts_mean_min_iter, self.lts_mean_max_spread)
        if not (isinstance(self.duration_s, (int, float)) and self.duration_s > 0):
            raise ValueError(f"time average duration_s {self.duration_s!r}: allowed > 0 s")
        if not (isinstance(self.discard_s, (int, float))
                and 0 <= self.discard_s < self.duration_s):
            raise ValueError(f"time average discard_s {self.discard_s!r}: allowed "
                             f"0 <= discard_s < duration_s = {self.duration_s!r} s")
        if not (isinstance(self.max_co, (int, float)) and 0 < self.max_co <= 1):
            raise ValueError(f"time average max_co {self.max_co!r}: allowed (0, 1]")
        if not (isinstance(self.max_window_factor, (int, float))
                and not isinstance(self.max_window_factor, bool)
                and math.isfinite(self.max_window_factor) and self.max_window_factor >= 1):
            raise ValueError(f"time average max_window_factor {self.max_window_factor!r}: "
                             "allowed a finite number >= 1")

    @property
    def window_length_s(self) -> float:
        """Length of the averaging window [s] (``TimeAverage.window_s`` is a run's
        (start, end))."""
        return self.duration_s - self.discard_s

    def label(self) -> str:
        """Short description, recorded with every time-averaged table point."""
        return (f"time average {self.discard_s:g}-{self.duration_s:g} s, Euler, "
                f"maxCo {self.max_co:g}")


@dataclass(frozen=True)
class TimeAverage:
    """Physical-time means of a time-accurate continuation.

    Attributes
    ----------
    case_dir : str
        The time-accurate case.
    steady_from : str
        The steady case (and its time directory) the run started from.
    duration_s, discard_s : float
        Simulated physical time, and the start-up part left out of the means [s].
    n_steps : int
        Time steps in the averaging window.
    mean_dt_s : float
        Mean time step in the window [s].
    mdot_in_kg_s, mdot_out_kg_s : float
        Mean mass flow through inlet and outlet (positive): the modelled sector's times
        the run's ``force_scale`` (the full valve where the caller passes the case's).
    force_n : float
        Mean reed force component (the case's ``force_component``), scaled the same way.
    mdot_in_rel_sd, force_rel_sd : float
        Time-weighted standard deviation in the window over the mean.
    mdot_in_rel_drift, force_rel_drift : float
        Mean of the second half of the window over the mean of the first half, minus 1:
        a window that still drifts is not a statistically steady average.
    wall_time_s : float
        Solver wall time [s].
    completed : bool
        The solver reached ``duration_s`` (False: timed out or failed; the means then
        cover what was simulated).
    storage_kg_s : float
        Mean rate of change of the mass in the domain over the window (sector value
        times ``force_scale``, as the mass flows); NaN for runs made before it was
        recorded.
    stop_reason : str
        Why the run ended early ("" if it did not).
    continued_from_s : list of float
        End times of the earlier, shorter windows this run was continued from (a
        drifting window extended by :mod:`rom.cfd.time_average_extension`); empty for a
        run made in one piece.  ``wall_time_s`` covers every piece.
    """

    case_dir: str
    steady_from: str
    duration_s: float
    discard_s: float
    n_steps: int
    mean_dt_s: float
    mdot_in_kg_s: float
    mdot_out_kg_s: float
    force_n: float
    mdot_in_rel_sd: float
    force_rel_sd: float
    mdot_in_rel_drift: float
    force_rel_drift: float
    wall_time_s: float
    completed: bool
    storage_kg_s: float = float("nan")
    stop_reason: str = ""
    continued_from_s: list[float] = field(default_factory=list)

    @property
    def window_s(self) -> tuple[float, float]:
        """The averaging window (start, end) [s]."""
        return (self.discard_s, self.duration_s)

    @property
    def timed_out(self) -> bool:
        """Whether the run ended early at its wall-time limit.

        Read from ``stop_reason``, which this module writes starting with
        :data:`TIMED_OUT`, so that ``average.json`` files of earlier versions (which
        recorded only the reason) answer the same."""
        return not self.completed and self.stop_reason.startswith(TIMED_OUT)

    @property
    def balance(self) -> float:
        """|mean inlet - mean outlet| / mean inlet."""
        return abs(self.mdot_in_kg_s - self.mdot_out_kg_s) / self.mdot_in_kg_s

    @property
    def storage_balance(self) -> float:
        """|mean inlet - mean outlet - d(stored mass)/dt| / mean inlet (NaN if unknown)."""
        return abs(self.mdot_in_kg_s - self.mdot_out_kg_s - self.storage_kg_s) / (
            self.mdot_in_kg_s)


DRIFT_DEFECTS: frozenset[str] = frozenset({"mdot_in drift", "force drift"})
"""Keys of :func:`defects` that a longer window may cure (:func:`extended_end_s`)."""


def defects(avg: TimeAverage, *, min_steps: int = 200) -> dict[str, str]:
    """Why a time average cannot stand for a table point, by criterion (empty: it can).

    Keys: ``"incomplete"``, ``"steps"``, ``"means"``, ``"mdot_in drift"``,
    ``"force drift"``, ``"storage"``, ``"balance"``; values say why in words.  It must
    have reached its end time, hold at least ``min_steps`` steps in the window, drift by
    less than :data:`DRIFT_TOL` in inlet mass flow and force, and balance the inlet mean
    against the outlet mean plus the change of stored mass within :data:`BALANCE_TOL`.
    """
    found: dict[str, str] = {}
    if not avg.completed:
        why = f" ({avg.stop_reason})" if avg.stop_reason else ""
        found["incomplete"] = f"time-accurate run did not reach its end time{why}"
    if avg.n_steps < min_steps:
        found["steps"] = f"only {avg.n_steps} steps in the window (< {min_steps})"
    values = (avg.mdot_in_kg_s, avg.mdot_out_kg_s, avg.force_n, avg.mdot_in_rel_drift,
              avg.force_rel_drift)
    if not all(np.isfinite(v) for v in values) or avg.mdot_in_kg_s == 0:
        found["means"] = "non-finite or zero means"
        return found
    for name, drift in (("mdot_in", avg.mdot_in_rel_drift), ("force", avg.force_rel_drift)):
        if not abs(drift) < DRIFT_TOL:
            found[f"{name} drift"] = (f"{name} drifts by {drift:+.2e} over the window "
                                      f"(|drift| >= {DRIFT_TOL:.0e})")
    if not np.isfinite(avg.storage_kg_s):
        found["storage"] = "no record of the domain's mass (storage term unknown)"
    elif not avg.storage_balance < BALANCE_TOL:
        found["balance"] = (f"mean inlet - outlet - storage is {avg.storage_balance:.2e} of "
                            f"the inlet (>= {BALANCE_TOL:.0e})")
    return found


def acceptance(avg: TimeAverage, *, min_steps: int = 200) -> list[str]:
    """Why a time average cannot stand for a table point (empty list: it can): the
    values of :func:`defects`, in its order."""
    return list(defects(avg, min_steps=min_steps).values())


def extended_end_s(avg: TimeAverage, averaging: TimeAveraging) -> float | None:
    """End time [s] of the longer window a drifting average is continued to, or None.

    Only a completed average whose sole defects are drifts (:data:`DRIFT_DEFECTS`) is
    extended, and only one of ``averaging``'s settings (same ``discard_s``): the window
    ``[discard_s, end]`` doubles, up to ``averaging.max_window_factor`` times
    ``averaging.window_length_s``.  None if it passes, fails on anything else, or already
    has the longest window.  The acceptance criteria are the same for every window.
    """
    found = defects(avg)
    if not found or not set(found) <= DRIFT_DEFECTS:
        return None
    if not math.isclose(avg.discard_s, averaging.discard_s, rel_tol=1e-9):
        return None
    start, end = avg.window_s
    window = end - start
    longest = averaging.max_window_factor * averaging.window_length_s
    if window >= longest * (1 - 1e-9):
        return None
    return avg.discard_s + min(2.0 * window, longest)


def window_mean(series: np.ndarray, t_a: float) -> tuple[float, float, float, int]:
    """Trapezoid mean, relative sd and half-window drift of ``series`` for t >= t_a.

    ``series`` is (n, 2) (time [s], value); returns (mean, sd / |mean|, mean of the
    second half over the first minus 1, samples).  RuntimeError if fewer than 3 samples
    lie in the window.
    """
    t, v = series[:, 0], series[:, 1]
    keep = t >= t_a
    t, v = t[keep], v[keep]
    if t.size < 3:
        raise RuntimeError(f"only {t.size} samples after t = {t_a:g} s: nothing to average")
    span = t[-1] - t[0]
    mean = float(np.trapezoid(v, t) / span)
    sd = float(np.sqrt(np.trapezoid((v - mean) ** 2, t) / span))
    mid = 0.5 * (t[0] + t[-1])
    first, second = t <= mid, t >= mid
    m1 = np.trapezoid(v[first], t[first]) / (t[first][-1] - t[first][0])
    m2 = np.trapezoid(v[second], t[second]) / (t[second][-1] - t[second][0])
    return mean, sd / abs(mean), float(m2 / m1 - 1.0), int(t.size)


def read_average(case_dir: Path) -> TimeAverage | None:
    """The :class:`TimeAverage` stored in ``case_dir``, or None."""
    path = Path(case_dir) / AVERAGE_FILE
    if not path.is_file():
        return None
    return TimeAverage(**json.loads(path.read_text()))
