"""The batch scheduler: every (lift, dp) case, concurrently, resumable, with retries.

Cases run through foamlib (:mod:`rom.cfd.run`) in one asyncio event loop: ``jobs``
cases at a time, each on ``n_procs`` MPI ranks, locally or as Slurm jobs.  Each lift is
a chain over increasing dp, every level started from the converged lower one
(continuation in dp, the route to the choked levels); the chains of the lifts run
one after another, ``jobs`` chains at a time, largest lift first (depth-first).  A
case with a ``result.json`` is finished and never rerun, so a killed batch loses nothing
that finished; a case folder without one was interrupted and is cleared and rerun.
Unconverged, crashed and failed cases get a ``result.json`` too
(:mod:`rom.cfd.batch.records`), marked ``converged = false`` in the table, never
silently used; a finished case from a different batch (other lift, dp, kind or
settings) is refused, not reused.

With a :class:`rom.cfd.averaging.TimeAveraging` an unconverged (not crashed or
failed) steady case is continued in physical time (:mod:`rom.cfd.batch.case_run`); a
resumed batch time-averages the unconverged cases an earlier run left (where their
fields are here; results restored from another machine, :mod:`rom.cfd.batch.persist`,
that still wanted their average are run again), and the next dp level starts from the
time-accurate fields.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from rom.cfd.averaging import TimeAveraging
from rom.cfd.batch.case_run import (
    lts_mean_of_finished,
    reaccept_average,
    reevaluate_case,
    run_one_async,
    time_average_async,
)
from rom.cfd.batch.extension import extend_average_async, extension_source
from rom.cfd.batch.persist import start_fields
from rom.cfd.batch.records import (
    BatchError,
    CaseResult,
    CaseStatus,
    attempt_history,
    case_name,
    check_result,
    is_error,
    keep_dir,
    no_result,
    read_result,
    starts_tried,
    wants_average,
)
from rom.cfd.kind import CaseFactory

__all__ = ["retry_source", "run_batch"]


def retry_source(results: Sequence[Sequence[CaseResult | None]], i: int, j: int, *,
                 across_lifts: bool) -> tuple[int, int] | None:
    """The converged point a retry of the unconverged point (i, j) starts from, or None.

    Candidates, in order: the nearest converged higher dp level of the same lift
    (continuation downwards: the forward pass came from below), the nearest converged
    lower one, and with ``across_lifts`` the same dp level of the next larger lift,
    then of the next smaller one (``mapFields -consistent`` interpolates between the two
    meshes; a wider gap mapped onto a narrower one leaves no gap cell unmapped, hence
    larger first).  A start that this case or an earlier attempt of it began from
    (``initial_from``, ``tried_from``) is skipped, so reruns never repeat a start.

    Parameters
    ----------
    results : sequence of sequence of CaseResult or None
        Results indexed [lift][dp]; None where a case has not finished.
    i, j : int
        Lift and dp index of the point to retry.
    across_lifts : bool
        Also consider the neighbouring lifts at the same dp.
    """
    res = results[i][j]
    if res is None:
        return None
    tried = set(starts_tried(res))

    def converged(a: int, b: int) -> bool:
        r = results[a][b]
        return r is not None and r.converged

    m = len(results[i])
    # only the nearest converged level each way: a start further off is a larger jump
    # in dp than one already tried
    higher = [k for k in range(j + 1, m) if converged(i, k)]
    lower = [k for k in range(j) if converged(i, k)]
    candidates = [(i, k) for k in (higher[:1] + lower[-1:])]
    if across_lifts:
        candidates += [(a, j) for a in (i + 1, i - 1)
                       if 0 <= a < len(results) and j < len(results[a]) and converged(a, j)]
    for src in candidates:
        if case_name(*src) not in tried:
            return src
    return None


def run_batch(make_case: CaseFactory, lifts_m: Sequence[float] | np.ndarray,
              dps_pa: Sequence[float] | np.ndarray, work_dir: Path, *, jobs: int = 1,
              n_procs: int = 1, slurm: bool = False, timeout_s: float = 1800.0,
              progress: bool = True, retry_failed: bool = False, assemble_only: bool = False,
              reevaluate: bool = False, averaging: TimeAveraging | None = None,
              rerun_errors: bool = False, chain_start: int = 0,
              on_result: Callable[[], object] | None = None) -> list[list[CaseResult]]:
    """Run (or resume) every (lift, dp) case; returns results indexed [lift][dp].

    With ``retry_failed``, a point whose time average was rejected for its drift alone
    (also in an earlier attempt) is first continued to a longer window
    (:mod:`rom.cfd.batch.extension`, up to ``averaging.max_window_factor`` times the
    window).  Then, after a lift's chain every unconverged level (not a "failed:"
    error) is run again from the nearest converged higher level of the same lift (same
    mesh, ``mapFields -consistent``: continuation downwards), or from a converged lower
    level it was not started from.  Once every chain has finished, a second pass takes
    each point still unconverged once more, from the first start of
    :func:`retry_source` it has not tried (its own lift's nearest levels, then the same
    dp level of the next larger or smaller lift).  Earlier attempts are kept as
    ``<case>.unconverged``, ``<case>.unconverged.2``, ...; no point is started twice
    from the same case (``CaseResult.tried_from``, :func:`attempt_history`).

    Parameters
    ----------
    make_case : callable
        ``(lift_m, dp_pa) -> case`` (an object with ``render(dir)``, ``lift_m``, ``dp_pa``
        and ``n_pressure_samples``, e.g. :class:`rom.cfd.axisymmetric.AxisymmetricCase`).
    lifts_m, dps_pa : sequence of float
        Levels; each lift is a chain over increasing dp.
    chain_start : int
        Index of the dp level each lift's chain starts from (from rest); the chain runs
        up from it, then down from it (each lower level from the nearest converged level
        above: continuation downwards). 0, the default: upwards from the lowest level.
        Why: the flapper3d cases at the lowest dp, 0.3 bar, diverged from rest (SIGFPE
        after 300-1100 LTS iterations) where the next levels started from rest converge.
    work_dir : Path
        Batch folder (one case folder per point, see the module docstring).
    jobs : int
        Cases running at the same time (>= 1).
    n_procs : int
        MPI ranks per case (>= 1).
    slurm : bool
        Run the OpenFOAM commands as Slurm jobs (foamlib ``AsyncSlurmFoamCase``).
    timeout_s : float
        Wall-time limit per solver run [s].
    progress : bool
        Show a progress bar (cases finished of all).
    retry_failed : bool
        Retry unconverged levels from a converged sibling (see above).
    assemble_only : bool
        Run nothing: collect the finished cases, and mark the others ``converged =
        false`` with reason "not run" (a table of what a batch has done so far).
    reevaluate : bool
        Judge every finished, unconverged (not crashed or failed) case again from its
        outputs with the current criteria of :mod:`rom.cfd.post` (after a change of the
        criteria); its reason then starts with "re-evaluated".  Such cases are those of
        status ``UNCONVERGED`` (:class:`rom.cfd.batch.records.CaseStatus`).  A case of
        status ``AVERAGE_REJECTED`` whose window completed is judged again by
        :func:`rom.cfd.averaging.acceptance` from its stored means
        (:func:`rom.cfd.batch.case_run.reaccept_average`), without a run.
    averaging : rom.cfd.averaging.TimeAveraging or None
        Continue every unconverged (not crashed or failed) steady case in physical time
        and use its window means if they pass the acceptance criteria (see the module
        docstring); also applied to such cases an earlier run of the batch left.
    rerun_errors : bool
        Clear and run again, as a first run would, every finished case of this batch
        that ended in an error rather than a solution
        (:func:`rom.cfd.batch.records.is_error`: rendering,
        meshing or a tool error, a timeout of the steady run or of its time average).
        Crashed and unconverged solutions are kept (the same settings would repeat
        them; see ``retry_failed``).
    on_result : callable or None
        Called with no arguments each time a case's result is recorded (e.g. to save the
        results elsewhere, :func:`rom.cfd.batch.persist.save_results`).
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise BatchError(f"--jobs {jobs!r}: allowed an integer >= 1")
    if isinstance(n_procs, bool) or not isinstance(n_procs, int) or n_procs < 1:
        raise BatchError(f"--np {n_procs!r}: allowed an integer >= 1")
    for name, levels in (("lifts", lifts_m), ("dp", dps_pa)):
        # the dp chains and the retries' "next larger lift" rely on the order
        if len(levels) == 0 or np.any(np.diff(np.asarray(levels, dtype=float)) <= 0):
            raise BatchError(f"--{name} {list(levels)!r}: allowed a non-empty, strictly "
                             f"increasing list")
    if not 0 <= chain_start < len(dps_pa):
        raise BatchError(f"chain_start = {chain_start!r} (--chain-start-dp): allowed the index "
                         f"of one of the {len(dps_pa)} dp levels, 0 to {len(dps_pa) - 1}")
    return asyncio.run(_run_batch_async(make_case, [float(x) for x in lifts_m],
                                        [float(x) for x in dps_pa], work_dir,
                                        jobs=jobs, n_procs=n_procs, slurm=slurm,
                                        timeout_s=timeout_s, progress=progress,
                                        retry_failed=retry_failed,
                                        assemble_only=assemble_only, reevaluate=reevaluate,
                                        averaging=averaging, rerun_errors=rerun_errors,
                                        chain_start=chain_start, on_result=on_result))


async def _run_batch_async(make_case: CaseFactory, lifts_m: list[float],
                           dps_pa: list[float], work_dir: Path, *, jobs: int, n_procs: int,
                           slurm: bool, timeout_s: float, progress: bool,
                           retry_failed: bool = False, assemble_only: bool = False,
                           reevaluate: bool = False, averaging: TimeAveraging | None = None,
                           rerun_errors: bool = False, chain_start: int = 0,
                           on_result: Callable[[], object] | None = None
                           ) -> list[list[CaseResult]]:
    from foamlib import AsyncFoamCase
    from tqdm import tqdm

    # foamlib's CPU accounting: jobs cases of n_procs ranks (meshing steps take 1 each)
    AsyncFoamCase.max_cpus = jobs * n_procs
    work_dir.mkdir(parents=True, exist_ok=True)
    n, m = len(lifts_m), len(dps_pa)
    results: list[list[CaseResult | None]] = [[None] * m for _ in range(n)]
    label = averaging.label() if averaging is not None else ""
    lts_spread = averaging.lts_mean_max_spread if averaging is not None else None

    def recorded() -> None:
        if on_result is not None:
            on_result()

    def clears(r: CaseResult) -> bool:
        return rerun_errors and not assemble_only and is_error(r)

    def reevaluates(r: CaseResult) -> bool:
        # a rejected time average is judged again from its stored window (no run)
        return reevaluate and not r.converged and r.case_status in (
            CaseStatus.UNCONVERGED, CaseStatus.AVERAGE_REJECTED)

    def pending_without_case(r: CaseResult, d: Path) -> bool:
        """A restored result saved while its case was still going (its steady run
        written, its time average or LTS-mean judgement not yet) and without the case's
        fields here: the case runs again (``rom.cfd.batch.persist``)."""
        return (averaging is not None and not assemble_only and wants_average(r)
                and start_fields(d, r) is None)

    def reworked(r: CaseResult) -> bool:
        """Whether this run changes a stored result (the chain's decisions, in order)."""
        if assemble_only:
            return False
        return clears(r) or reevaluates(r) or (averaging is not None and wants_average(r))

    # cases a resumed batch finds finished count as done from the start, so that the rate
    # and time left reflect the cases run now
    done_before = sum(
        1 for i in range(n) for j in range(m)
        if (r := read_result(work_dir / case_name(i, j))) is not None and not reworked(r))
    bar = tqdm(total=n * m, initial=done_before, desc="CFD cases", unit="case",
               disable=not progress)
    slots = asyncio.Semaphore(jobs)
    running: dict[str, str] = {}

    def show_running(name: str, what: str | None) -> None:
        if what is None:
            running.pop(name, None)
        else:
            running[name] = what
        bar.set_postfix_str(", ".join(f"{k} {v}" for k, v in sorted(running.items())))

    async def chain(i: int) -> None:
        prev: Path | None = None
        for j in [*range(chain_start, m), *range(chain_start - 1, -1, -1)]:
            if j == chain_start - 1:  # turning downwards: from the nearest converged above
                above = [(k, r) for k in range(j + 1, m)
                         if (r := results[i][k]) is not None and r.converged]
                prev = start_fields(work_dir / case_name(i, above[0][0]), above[0][1]) \
                    if above else None
            d = work_dir / case_name(i, j)
            case = make_case(lifts_m[i], dps_pa[j])
            res = read_result(d)
            counted = res is not None and not reworked(res)
            if res is not None:
                # a folder of another batch is refused before anything clears it
                check_result(res, case, d, label, lts_spread)
            if res is not None and (clears(res) or pending_without_case(res, d)):
                res = None  # run_one_async clears the folder
            if res is not None:
                # a restored result (no case outputs here) is judged as it was
                if reevaluates(res) and start_fields(d, res) is not None:
                    res = (reaccept_average(res, case, d)
                           if res.case_status is CaseStatus.AVERAGE_REJECTED
                           else reevaluate_case(res, case, d))
                if averaging is not None and not assemble_only and wants_average(res):
                    res = lts_mean_of_finished(case, d, res, averaging) or res
                    if wants_average(res):
                        async with slots:
                            show_running(d.name, "time average")
                            res = await time_average_async(case, d, res, averaging,
                                                           timeout_s, slurm=slurm,
                                                           n_procs=n_procs)
                            show_running(d.name, None)
            elif assemble_only:
                res = no_result(case, CaseStatus.NOT_RUN, "not run")
            else:
                async with slots:
                    show_running(d.name, "running")
                    res = await run_one_async(case, d, prev, timeout_s, n_procs=n_procs,
                                              slurm=slurm, averaging=averaging)
                    show_running(d.name, None)
            results[i][j] = res
            recorded()
            if not counted:
                bar.update(1)
            if not res.converged:
                bar.write(f"  {case_name(i, j)} (lift {lifts_m[i] * 1e3:.3f} mm, dp "
                          f"{dps_pa[j] / 1e5:.2f} bar) not converged: {res.reason}\n"
                          f"{res.log_tail}")
            # Continue from the last converged level only.
            if res.converged:
                prev = start_fields(d, res)
        if retry_failed and not assemble_only:
            await retry_lift(i)

    async def extend(i: int, j: int) -> CaseResult | None:
        """Continue a drifting time average of the point (:mod:`rom.cfd.batch.extension`)."""
        res = results[i][j]
        if res is None or res.converged or averaging is None:
            return res
        d = work_dir / case_name(i, j)
        case = make_case(lifts_m[i], dps_pa[j])
        async with slots:
            if extension_source(case, d, res, averaging) is None:
                return res
            show_running(d.name, "longer time average")
            new = await extend_average_async(case, d, res, averaging, timeout_s,
                                             slurm=slurm, n_procs=n_procs)
            show_running(d.name, None)
        if new is None:
            return res
        results[i][j] = new
        recorded()
        bar.write(f"  {case_name(i, j)} time average continued to window "
                  f"{new.window_s}: {new.reason}")
        return new

    async def retry(i: int, j: int, *, across_lifts: bool) -> None:
        # a drifting average is continued first: a longer window of the same run costs
        # less than a new start, and needs no start to map from
        res = await extend(i, j)
        if res is None or res.converged or res.case_status is CaseStatus.FAILED:
            return
        d = work_dir / case_name(i, j)
        # the folder is renamed only once a slot is free: a queued retry leaves its
        # finished result in place if the batch is stopped while it waits
        async with slots:
            # starts of every earlier attempt, also of those recorded before tried_from
            # existed or before --rerun-errors cleared the case
            res = replace(res, tried_from=attempt_history(d, res))
            results[i][j] = res
            # a point restored without its fields is no start (rom.cfd.batch.persist)
            startable = [[r if r is not None and start_fields(work_dir / case_name(a, b), r)
                          else None for b, r in enumerate(row)]
                         for a, row in enumerate(results)]
            startable[i][j] = res
            src = retry_source(startable, i, j, across_lifts=across_lifts)
            if src is None:
                return
            src_case = work_dir / case_name(*src)
            src_dir = start_fields(src_case, results[src[0]][src[1]])  # type: ignore[arg-type]
            tried = starts_tried(res)
            d.rename(keep_dir(d))
            show_running(d.name, f"retry from {src_case.name}")
            new = await run_one_async(make_case(lifts_m[i], dps_pa[j]), d, src_dir,
                                      timeout_s, n_procs=n_procs, slurm=slurm,
                                      averaging=averaging, tried_from=tried)
            show_running(d.name, None)
        results[i][j] = new
        recorded()
        bar.write(f"  {case_name(i, j)} retried from {src_case.name}: "
                  f"{'converged' if new.converged else 'not converged: ' + new.reason}"
                  + ("" if new.converged else f"\n{new.log_tail}"))

    async def retry_lift(i: int) -> None:
        for j in range(m):
            await retry(i, j, across_lifts=False)

    lanes = asyncio.Semaphore(jobs)

    async def lane(i: int) -> None:
        async with lanes:
            await chain(i)

    try:
        # depth-first, largest lift first: a stopped batch leaves whole lifts done (their
        # continuation needs the fields, which a batch resumed on another machine from
        # its persisted results lacks), and the largest lifts have the fewest cells
        await asyncio.gather(*(lane(i) for i in reversed(range(n))))
        if retry_failed and not assemble_only:
            # what no level of its own lift could rescue: from the neighbouring lifts,
            # once every chain has finished (their results are then all known)
            await asyncio.gather(*(retry(i, j, across_lifts=True)
                                   for i in range(n) for j in range(m)))
    finally:
        bar.close()
    return [[r for r in row if r is not None] for row in results]
