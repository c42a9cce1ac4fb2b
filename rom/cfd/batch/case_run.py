"""One case of a batch: render, run, post-process, and rescue by a time average.

Every outcome is written to the case's ``result.json`` (:mod:`rom.cfd.batch.records`)
atomically: a converged solution, an unconverged one, a crash or an error.  With a
:class:`rom.cfd.averaging.TimeAveraging`, a case whose steady (LTS) run ends
unconverged but did not crash is continued in physical time in
``<case>/time_average/`` and its means over the window are used if
:func:`rom.cfd.averaging.acceptance` passes: on corner-refined meshes the plenum jet
stays unsteady and the pseudo-time run never settles.

The OpenFOAM steps are looked up on their modules at call time (``cfd_run.run_case_async``,
``cfd_post.post_process``, ...), so tests can stand in for them.
"""

from __future__ import annotations

import asyncio
import shutil
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from rom.cfd import lts_mean
from rom.cfd.averaging import TimeAverage, TimeAveraging, acceptance
from rom.cfd.batch.identity import case_identity
from rom.cfd.batch.records import (
    TIME_AVERAGE_DIR,
    CaseResult,
    CaseStatus,
    case_provenance,
    log_tail,
    lts_rule_text,
    no_result,
    start_name,
    wants_average,
    write_result,
)
from rom.cfd.commands import SlurmMissing
from rom.cfd.foam import OpenFoamMissing
from rom.cfd.kind import CfdCase

__all__ = ["judge_average", "lts_mean_of_finished", "lts_mean_result", "post_fields",
           "reaccept_average", "reevaluate_case", "run_one", "run_one_async", "steady_part",
           "time_average_async"]


def post_fields(post: Any) -> dict[str, Any]:
    """The :class:`CaseResult` fields that come from a :class:`rom.cfd.post.CasePost`."""
    converged = bool(post.converged)
    return {
        "converged": converged,
        "status": CaseStatus.CONVERGED if converged else CaseStatus.UNCONVERGED,
        "mdot_kg_s": 0.5 * (post.mdot_in_kg_s + post.mdot_out_kg_s),
        "mdot_in_kg_s": post.mdot_in_kg_s, "mdot_out_kg_s": post.mdot_out_kg_s,
        "force_n": post.force_n,
        "pressure_star": [float(v) for v in np.asarray(post.pressure_star).ravel()],
    }


async def run_one_async(case: CfdCase, case_dir: Path, initial_from: Path | None,
                        timeout_s: float, *, n_procs: int = 1, slurm: bool = False,
                        averaging: TimeAveraging | None = None,
                        tried_from: Sequence[str] = ()) -> CaseResult:
    """Render, run and post-process one case; write ``result.json`` atomically.

    A ``case_dir`` without ``result.json`` (an interrupted run) is cleared first.  With
    ``averaging`` an unconverged steady run is continued in physical time, see
    :func:`time_average_async`.  ``tried_from`` (case names) is recorded as the starts of
    earlier attempts.

    Raises
    ------
    rom.cfd.foam.OpenFoamMissing, rom.cfd.commands.SlurmMissing
        The machine, not the case, cannot run it (the batch stops); every other error
        is recorded as a ``failed`` result.
    """
    from rom.cfd import post as cfd_post
    from rom.cfd import run as cfd_run

    if case_dir.exists():
        shutil.rmtree(case_dir)
    record: dict[str, Any] = {
        "kind": getattr(case, "kind", ""), "provenance": case_provenance(case),
        "identity": case_identity(case),
        "initial_from": start_name(initial_from), "n_procs": n_procs,
        "tried_from": list(tried_from)}
    try:
        case.render(case_dir)
        stop = flat_stop(averaging)
        run = await cfd_run.run_case_async(case_dir, initial_from=initial_from,
                                           timeout_s=timeout_s, n_procs=n_procs, slurm=slurm,
                                           flat_stop=stop)
        post = cfd_post.post_process(case_dir, case) if run.ok else None
    except (OpenFoamMissing, SlurmMissing):
        raise
    except Exception as exc:  # noqa: BLE001 - a failing case must not end the batch
        res = no_result(case, CaseStatus.FAILED,
                        f"failed: {type(exc).__name__}: {str(exc)[:300]}",
                        log_tail=log_tail(case_dir) if case_dir.exists() else "", **record)
        write_result(case_dir, res)
        return res
    if post is not None:
        res = CaseResult(
            lift_m=case.lift_m, dp_pa=case.dp_pa, reason=post.reason, **post_fields(post),
            n_cells=int(run.n_cells or 0), wall_time_s=run.wall_time_s,
            log_tail="" if post.converged else log_tail(case_dir), **record)
    else:
        status = CaseStatus.TIMED_OUT if run.timed_out else CaseStatus.CRASHED
        why = "timed out" if run.timed_out else f"solver exit code {run.solver_returncode}"
        res = no_result(case, status, f"crashed: {why}", n_cells=int(run.n_cells or 0),
                        wall_time_s=run.wall_time_s, log_tail=log_tail(case_dir), **record)
    write_result(case_dir, res)
    if averaging is not None and wants_average(res):
        flat = _lts_mean_if_flat(case_dir, res, post, averaging)
        if flat is not None:
            return flat
        res = await time_average_async(case, case_dir, res, averaging, timeout_s,
                                       slurm=slurm, n_procs=n_procs)
    return res


def flat_stop(averaging: TimeAveraging | None) -> tuple[int, float] | None:
    """The runner's early stop for the LTS-mean rule, ``(min iterations, spread)``, or
    None (no rule, or no ``lts_mean_min_iter``)."""
    if averaging is None or averaging.lts_mean_min_iter is None:
        return None
    assert averaging.lts_mean_max_spread is not None  # TimeAveraging checks the pair
    return averaging.lts_mean_min_iter, averaging.lts_mean_max_spread


def _lts_mean_if_flat(case_dir: Path, res: CaseResult, post: Any,
                      averaging: TimeAveraging) -> CaseResult | None:
    """The unconverged steady ``res`` accepted by the LTS-mean rule (written), or None
    where the rule is off, ``post`` is missing or the run is not flat."""
    rule = averaging.lts_mean_max_spread
    if post is None or rule is None or not lts_mean.accepts(post, rule):
        return None
    new = lts_mean_result(res, post, rule)
    write_result(case_dir, new)
    return new


def lts_mean_of_finished(case: CfdCase, case_dir: Path, res: CaseResult,
                         averaging: TimeAveraging) -> CaseResult | None:
    """The LTS-mean rule on a steady run an earlier batch left unconverged and not yet
    averaged (a resumed batch): its monitors read again; the accepted result (written),
    or None where the rule is off or does not accept it (it is then averaged)."""
    from rom.cfd import post as cfd_post

    if averaging.lts_mean_max_spread is None:
        return None  # no rule: nothing to read
    return _lts_mean_if_flat(case_dir, res, cfd_post.post_process(case_dir, case), averaging)


def lts_mean_result(res: CaseResult, post: Any, max_spread: float) -> CaseResult:
    """The unconverged steady ``res`` accepted by the LTS-mean rule (:mod:`rom.cfd.lts_mean`):
    the inlet flow and force are their means over the flatness window (the table takes
    the inlet's, as for a time average: the outlet's carries the plenum's storage)."""
    return replace(res, converged=True, lts_mean=True, status=CaseStatus.LTS_MEAN,
                   lts_rule=lts_rule_text(max_spread),
                   mdot_kg_s=post.mdot_in_tail_kg_s, mdot_in_kg_s=post.mdot_in_tail_kg_s,
                   force_n=post.force_tail_n, log_tail="",
                   reason=lts_mean.reason(post, max_spread, res.reason))


def run_one(case: CfdCase, case_dir: Path, initial_from: Path | None, timeout_s: float, *,
            n_procs: int = 1, slurm: bool = False,
            averaging: TimeAveraging | None = None) -> CaseResult:
    """Synchronous :func:`run_one_async` (one case, its own event loop)."""
    return asyncio.run(run_one_async(case, case_dir, initial_from, timeout_s,
                                     n_procs=n_procs, slurm=slurm, averaging=averaging))


async def time_average_async(case: CfdCase, case_dir: Path, res: CaseResult,
                             averaging: TimeAveraging, timeout_s: float, *,
                             slurm: bool = False, n_procs: int = 1) -> CaseResult:
    """Continue an unconverged steady case in physical time; use its means if acceptable.

    The continuation runs in ``case_dir/time_average`` (:mod:`rom.cfd.time_average`) on
    ``n_procs`` MPI ranks, as Slurm jobs with ``slurm``.  If
    :func:`rom.cfd.averaging.acceptance` finds nothing wrong and the time-mean reed
    pressure was sampled, the point takes the window means of mass flow, force and p*
    and counts as converged (status ``TIME_AVERAGED``); otherwise it stays unconverged
    with the reasons.  ``result.json`` is rewritten atomically either way.
    """
    from rom.cfd import time_average as cfd_ta

    steady = f"steady run: {res.reason}"
    ta_dir = case_dir / TIME_AVERAGE_DIR
    label = averaging.label()
    try:
        avg = await cfd_ta.run_time_averaged_async(
            case_dir, ta_dir, duration_s=averaging.duration_s,
            discard_s=averaging.discard_s, force_component=case.force_component,
            force_scale=case.force_scale, max_co=averaging.max_co, timeout_s=timeout_s,
            slurm=slurm, n_procs=n_procs)
    except Exception as exc:  # noqa: BLE001 - a failing case must not end the batch
        new = replace(res, averaging=label, status=CaseStatus.AVERAGE_FAILED,
                      reason=f"time average failed: {type(exc).__name__}: "
                      f"{str(exc)[:300]} ({steady})", log_tail=log_tail(ta_dir))
        write_result(case_dir, new)
        return new
    return judge_average(case, case_dir, res, avg, label, steady, res.wall_time_s)


def judge_average(case: CfdCase, case_dir: Path, res: CaseResult, avg: TimeAverage,
                  label: str, steady: str, steady_wall_s: float, note: str = "") -> CaseResult:
    """The result a time average ``avg`` of the steady case ``res`` gives; written
    atomically to ``case_dir/result.json``.

    ``steady`` says how the steady run ended (kept in the reason), ``steady_wall_s`` what
    it took; ``label`` is the averaging's
    :meth:`~rom.cfd.averaging.TimeAveraging.label`; ``note`` is added to the window's
    statistics in the reason.
    """
    from rom.cfd import post as cfd_post
    from rom.cfd import time_average as cfd_ta

    ta_dir = case_dir / TIME_AVERAGE_DIR
    reasons = acceptance(avg)
    p_star = cfd_post.reed_pressure_star(ta_dir, case, field=cfd_ta.MEAN_FIELD)
    if not np.all(np.isfinite(p_star)):
        reasons.append("no time-mean reed pressure sampled")
    continued = "".join(f", continued from {t:g} s" for t in avg.continued_from_s[-1:])
    stats = (f"window {avg.discard_s:g}-{avg.duration_s:g} s{continued}, {avg.n_steps} steps,"
             f" drift mdot_in {avg.mdot_in_rel_drift:+.1e} force {avg.force_rel_drift:+.1e},"
             f" in/out {avg.balance:.1e}{note}")
    wall = steady_wall_s + avg.wall_time_s
    window = list(avg.window_s) if avg.completed else []
    if reasons:
        status = (CaseStatus.AVERAGE_TIMED_OUT if avg.timed_out
                  else CaseStatus.AVERAGE_REJECTED)
        new = replace(res, averaging=label, wall_time_s=wall, status=status, window_s=window,
                      reason=f"time average not accepted: {'; '.join(reasons)} ({stats}; "
                      f"{steady})", log_tail=log_tail(ta_dir))
    else:
        new = replace(
            res, converged=True, time_averaged=True, averaging=label,
            status=CaseStatus.TIME_AVERAGED, window_s=window,
            reason=f"time-averaged: {stats} ({steady})", log_tail="",
            # the valve's flow is the inlet's: the plenum downstream of the gap stores
            # mass over the window (counted in the balance), the bore upstream does not
            mdot_kg_s=avg.mdot_in_kg_s,
            mdot_in_kg_s=avg.mdot_in_kg_s, mdot_out_kg_s=avg.mdot_out_kg_s,
            force_n=avg.force_n, pressure_star=[float(v) for v in np.ravel(p_star)],
            wall_time_s=wall)
    write_result(case_dir, new)
    return new


_STEADY_MARK = "; steady run: "


def steady_part(res: CaseResult) -> str | None:
    """How the steady run of a judged time average ended (``"steady run: ..."``, as
    :func:`judge_average` was given it), or None if its reason does not say."""
    if _STEADY_MARK not in res.reason:
        return None
    return "steady run: " + res.reason.rsplit(_STEADY_MARK, 1)[1].removesuffix(")")


def reaccept_average(res: CaseResult, case: CfdCase, case_dir: Path) -> CaseResult:
    """Judge a rejected time average again under the current
    :func:`rom.cfd.averaging.acceptance`, from its stored ``average.json`` and mean
    fields, without running anything; rewrite the result.

    Only a completed window can be judged again (a timed-out one lacks the end of its
    window); other results are returned unchanged.
    """
    from rom.cfd.averaging import read_average

    avg = read_average(case_dir / TIME_AVERAGE_DIR)
    steady = steady_part(res)
    if (res.case_status is not CaseStatus.AVERAGE_REJECTED or avg is None
            or not avg.completed or steady is None):
        return res
    return judge_average(case, case_dir, res, avg, res.averaging, steady,
                         res.wall_time_s - avg.wall_time_s)


def reevaluate_case(res: CaseResult, case: CfdCase, case_dir: Path) -> CaseResult:
    """Post-process a finished case again with the current criteria; rewrite its result."""
    from rom.cfd import post as cfd_post

    post = cfd_post.post_process(case_dir, case)
    new = replace(
        res, **post_fields(post), lts_mean=False,
        reason=f"re-evaluated: {post.reason} (was: {res.reason.removeprefix('re-evaluated: ')})")
    write_result(case_dir, new)
    return new
