"""A stalled steady run's means as the point's value: the LTS-mean rule of a CFD batch.

A steady (local time stepping) run that ends unconverged is continued in physical time
and averaged (:mod:`rom.cfd.time_average`), which costs 10-60 times the steady run on
the corner-refined meshes (the 3D half model at 0.02 mm: about 2 h of CPU for 0.3 ms at
0.58 s per step, against 25 min for the 2000 LTS iterations). The table stores only the
inlet mass flow (alpha), the reed force (c_pv) and the pressure on the reed; where the
steady run stalls in its residuals and outlet flux while the inlet flow and the force
are flat, their means over the flatness window (the last 10 % of iterations,
:func:`rom.cfd.convergence.flatness_tail`) stand for the point instead.

Evidence (``tools/lts_mean_vs_time_average.py``, docs/cfd_tables.md): at the 107
time-averaged points of the 3.8 mm valve's axisymmetric batch and its 0.707 mesh study,
the steady run's means lie within 2.7 % (inlet flow) and 2.5 % (force) of the accepted
time averages (medians 0.6 and 0.3 %), below the table's mesh uncertainty (3.5 % alpha,
4.5 % c_pv); at the 85 points whose relative spreads of both over the window are at most
0.01, within 2.7 % and 2.5 % too (43 points at 1e-3: 1.3 % and 1.1 %). The inlet flow
is biased low (-0.5 % on average). So the rule is opt-in (``flapper tables build
--lts-mean-max-spread S``, :attr:`rom.cfd.averaging.TimeAveraging.lts_mean_max_spread`),
at most :data:`MAX_SPREAD_ALLOWED`, and the points it accepts are listed in the table
(``lts_mean_points``), as time-averaged ones are. The pressure on the reed is the last
iteration's (the only one written); with the force flat to S its integral moves by
less than S over the window.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["MAX_SPREAD_ALLOWED", "MIN_ITER_ALLOWED", "accepts", "balance",
           "check_max_spread", "check_min_iter", "reason"]

MAX_SPREAD_ALLOWED = 0.03
"""Largest ``--lts-mean-max-spread``: the evidence above covers spreads up to 0.03 (96
of the 107 points, within 2.7 % and 2.5 %); beyond it the run is not flat."""


def check_max_spread(value: float | None) -> None:
    """Refuse a rule outside ``(0, MAX_SPREAD_ALLOWED]`` (None: no rule).

    Raises
    ------
    ValueError
        Naming the value and what is allowed.
    """
    if value is None:
        return
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not (math.isfinite(value) and 0 < value <= MAX_SPREAD_ALLOWED)):
        raise ValueError(f"lts_mean_max_spread {value!r}: allowed a relative spread in "
                         f"(0, {MAX_SPREAD_ALLOWED:g}] (rom.cfd.lts_mean), or None")


MIN_ITER_ALLOWED = 400
"""Fewest iterations ``lts_mean_min_iter`` may stop at: after the cold start's 200
(:data:`rom.cfd.settings.COLD_START_ITERATIONS`) and twice them, so that the flatness
window (the last tenth) lies wholly after the switch of Courant number."""


def check_min_iter(value: int | None, max_spread: float | None) -> None:
    """Refuse an early stop of fewer than :data:`MIN_ITER_ALLOWED` iterations, or one
    without the rule's spread.

    Raises
    ------
    ValueError
        Naming the value and what is allowed.
    """
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, int) or value < MIN_ITER_ALLOWED:
        raise ValueError(f"lts_mean_min_iter {value!r}: allowed an integer >= "
                         f"{MIN_ITER_ALLOWED} (rom.cfd.lts_mean), or None")
    if max_spread is None:
        raise ValueError(f"lts_mean_min_iter {value!r}: needs lts_mean_max_spread (the "
                         "spread the run must be flat to)")


def balance(post: Any) -> float:
    """|inlet - outlet| / inlet of the window means (inf where either is missing)."""
    m_in = post.mdot_in_tail_kg_s
    m_out = getattr(post, "mdot_out_tail_kg_s", math.nan)
    if not (math.isfinite(m_in) and math.isfinite(m_out) and m_in > 0):
        return math.inf
    return abs(m_in - m_out) / m_in


def accepts(post: Any, max_spread: float) -> bool:
    """Whether an unconverged steady run's means may stand for its point: the inlet flow
    and the force flat to ``max_spread`` over the flatness window, with finite means,
    and inlet and outlet flow balanced over the window to a converged run's tolerance
    (:data:`rom.cfd.convergence.BALANCE_TOL`).

    Why the balance: a stalled run can sit in a state that is no solution with a flat
    inlet flux (seen on the disk at 0.02-0.07 mm and 1.4 bar, started from rest: the
    outlet carried 100-490 times the inlet's flow, both flat); its means are no point.

    ``post``: a :class:`rom.cfd.post.CasePost` (its ``spreads``, ``mdot_in_tail_kg_s``,
    ``mdot_out_tail_kg_s``, ``force_tail_n``)."""
    from rom.cfd.convergence import BALANCE_TOL

    s_m, s_f = post.spreads.get("mdot_in", math.inf), post.spreads.get("force", math.inf)
    m, f = post.mdot_in_tail_kg_s, post.force_tail_n
    return (math.isfinite(m) and math.isfinite(f) and m > 0
            and s_m <= max_spread and s_f <= max_spread and balance(post) <= BALANCE_TOL)


def reason(post: Any, max_spread: float, steady_reason: str) -> str:
    """The point's ``reason``: the rule, its spreads, and how the steady run ended."""
    # how long the run was (an early stop, lts_mean_min_iter, ends before max_iter)
    n = getattr(post, "iterations", None)
    of = f"of its {n} iterations" if n else "of iterations"
    return (f"LTS mean: inlet flow and force over the last 10 % {of}, spreads "
            f"{post.spreads['mdot_in']:.1e} / {post.spreads['force']:.1e} <= "
            f"{max_spread:g}, in/out {balance(post):.1e} (steady run: {steady_reason})")
