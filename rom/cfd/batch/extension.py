"""``--retry-failed`` for a time average that only drifts: continue it, do not rerun it.

A time average rejected by :func:`rom.cfd.averaging.acceptance` for nothing but the
drift of its window (:func:`rom.cfd.averaging.extended_end_s`) has a finished, balanced
window whose halves still differ: more physical time, not another start, is what it
lacks.  The retry continues that same run from its latest time to a window twice as
long (:mod:`rom.cfd.time_average_extension`), judges it again by the same criteria, and
repeats until it passes or reaches ``TimeAveraging.max_window_factor`` times the
batch's window.  The window used is recorded in ``result.json`` (``window_s``, and the
reason) and in the table (``time_average_windows``).

Why a retry and not every first average: the extension is the cheapest rescue of such a
point, and it should not change the points an earlier batch accepted with one window;
it runs where a rerun would otherwise start the point again from another level.

The attempt continued is the case's current one if it qualifies, else the qualifying
earlier attempt (``<case>.unconverged*``) with the smallest drift: then the current
attempt is kept as the next ``<case>.unconverged.N`` and the earlier one copied back in
its place (kept attempts are never changed).  That is the route of the shipped
axisymmetric table's 0.05 mm points, whose last attempts failed in mapFields after
their drifting averages.
"""

from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np

from rom.cfd.averaging import TimeAverage, TimeAveraging, extended_end_s, read_average
from rom.cfd.batch.case_run import judge_average, steady_part
from rom.cfd.batch.records import (
    TIME_AVERAGE_DIR,
    CaseResult,
    CaseStatus,
    attempt_history,
    keep_dir,
    keep_dirs,
    legacy_window,
    log_tail,
    read_result,
    starts_tried,
    write_result,
)
from rom.cfd.kind import CfdCase

__all__ = ["extend_average_async", "extendable", "extension_source"]


def extendable(case: CfdCase, case_dir: Path, res: CaseResult | None,
               averaging: TimeAveraging) -> tuple[TimeAverage, float] | None:
    """The stored average of the attempt in ``case_dir`` and the end [s] of the longer
    window it is to be continued to, or None if it is not one to continue.

    It must be a rejected time average of this batch's averaging (same label), with its
    steady part in the reason, its time-mean reed pressure sampled, and no defect but
    drift within the longest window (:func:`rom.cfd.averaging.extended_end_s`).
    """
    from rom.cfd import post as cfd_post
    from rom.cfd import time_average as cfd_ta

    if (res is None or res.case_status is not CaseStatus.AVERAGE_REJECTED
            or res.averaging != averaging.label() or steady_part(res) is None):
        return None
    ta_dir = case_dir / TIME_AVERAGE_DIR
    avg = read_average(ta_dir)
    if avg is None:
        return None
    end = extended_end_s(avg, averaging)
    if end is None:
        return None
    p_star = cfd_post.reed_pressure_star(ta_dir, case, field=cfd_ta.MEAN_FIELD)
    if not np.all(np.isfinite(p_star)):
        return None
    return avg, end


def _was_continued(res: CaseResult) -> bool:
    """Whether the attempt of ``res`` continued a time average (its own or a kept one)."""
    return bool(res.continues) or (bool(res.averaging) and len(res.window_s) == 2
                                   and res.window_s != legacy_window(res.averaging))


def extension_source(case: CfdCase, case_dir: Path, res: CaseResult,
                     averaging: TimeAveraging) -> Path | None:
    """The attempt folder whose average a retry continues, or None.

    ``case_dir`` if its attempt qualifies (:func:`extendable`).  Else, if no attempt of
    the point has been continued yet, the qualifying kept attempt with the smallest
    largest |drift| (the earliest of equals).  One continued attempt per point: kept
    attempts are never changed, so the one continued before still qualifies, and the
    others are runs of the same window from other starts (at 0.05 mm and 5.5 bar three
    starts gave the same means within 0.005 %).
    """
    if extendable(case, case_dir, res, averaging) is not None:
        return case_dir
    kept = [(keep, read_result(keep)) for keep in keep_dirs(case_dir)]
    if any(_was_continued(r) for r in [res, *(r for _, r in kept if r is not None)]):
        return None
    best: tuple[float, int, Path] | None = None
    for k, (keep, kept_res) in enumerate(kept):
        found = extendable(case, keep, kept_res, averaging)
        if found is None:
            continue
        avg = found[0]
        score = max(abs(avg.mdot_in_rel_drift), abs(avg.force_rel_drift))
        if best is None or (score, k) < best[:2]:
            best = (score, k, keep)
    return None if best is None else best[2]


def _promote(case_dir: Path, res: CaseResult, src: Path) -> CaseResult:
    """Keep the current attempt, copy the earlier attempt ``src`` in its place; its
    result, with every start any attempt tried."""
    current = replace(res, tried_from=attempt_history(case_dir, res))
    case_dir.rename(keep_dir(case_dir))
    shutil.copytree(src, case_dir, symlinks=True)
    kept = read_result(case_dir)
    assert kept is not None  # src qualified, so it has a result
    new = replace(kept, tried_from=list(dict.fromkeys(
        [*current.tried_from, *starts_tried(current)])), continues=src.name)
    write_result(case_dir, new)
    return new


async def extend_average_async(case: CfdCase, case_dir: Path, res: CaseResult,
                               averaging: TimeAveraging, timeout_s: float, *,
                               slurm: bool = False, n_procs: int = 1) -> CaseResult | None:
    """Continue the drifting time average of ``res`` (or of a kept attempt, see the
    module docstring) until it is accepted or its window is the longest allowed.

    Each longer window is judged by :func:`rom.cfd.batch.case_run.judge_average` and
    its result written atomically, so a stopped batch resumes from the last one.  A
    continuation that raises leaves status ``AVERAGE_FAILED`` (an error
    ``--rerun-errors`` repeats).

    Returns
    -------
    CaseResult or None
        The result of the last window; None if no attempt of the case qualifies
        (nothing was run or changed).
    """
    from rom.cfd import time_average_extension as cfd_ext

    src = extension_source(case, case_dir, res, averaging)
    if src is None:
        return None
    origin = ""
    if src != case_dir:
        res = _promote(case_dir, res, src)
        origin = f", continues the average of {src.name}"
    first = extendable(case, case_dir, res, averaging)
    steady = steady_part(res)
    assert first is not None and steady is not None  # src qualified
    # the steady run's share of the wall time; the averages' records add up their pieces
    steady_wall = res.wall_time_s - first[0].wall_time_s
    found: tuple[TimeAverage, float] | None = first
    while found is not None:
        end = found[1]
        try:
            avg = await cfd_ext.extend_time_averaged_async(
                case_dir / TIME_AVERAGE_DIR, end_s=end, force_component=case.force_component,
                force_scale=case.force_scale, timeout_s=timeout_s, slurm=slurm,
                n_procs=n_procs)
        except Exception as exc:  # noqa: BLE001 - a failing case must not end the batch
            new = replace(res, status=CaseStatus.AVERAGE_FAILED,
                          reason=f"time average failed: continuation to {end:g} s: "
                          f"{type(exc).__name__}: {str(exc)[:300]}{origin} ({steady})",
                          log_tail=log_tail(case_dir / TIME_AVERAGE_DIR))
            write_result(case_dir, new)
            return new
        res = judge_average(case, case_dir, res, avg, res.averaging, steady, steady_wall,
                            note=origin)
        found = extendable(case, case_dir, res, averaging)
    return res
