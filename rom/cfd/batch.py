"""CFD batch: one steady case per (lift, dp), run concurrently, resumable, into a table.

Layout of a batch work folder (default ``runs/<table name>/``)::

    L00_dp00/            one OpenFOAM case (rendered from cfd_cases/<kind>/template)
    L00_dp00/result.json the post-processed outcome, written atomically when it ends

A case with a ``result.json`` is finished and never rerun, so a killed batch
loses nothing that finished; a case folder without one was interrupted and is
cleared and rerun. Cases run through foamlib (:mod:`rom.cfd.run`) in one asyncio
event loop: ``jobs`` cases at a time, each on ``n_procs`` MPI ranks, locally or
as Slurm jobs. Each lift is a chain over increasing dp, every
level started from the converged lower one (continuation in dp, the route to
the choked levels); chains of different lifts run concurrently (``jobs``).
Unconverged, crashed and failed cases (a meshing, mapping or post-processing error)
get a ``result.json`` too, recorded as such and marked ``converged = false`` in the
table, never silently used; a finished case from a different batch (other lift, dp,
kind or settings) is refused, not reused.

With a :class:`rom.cfd.time_average.TimeAveraging` (``flapper tables build
--time-average-s T``), a case whose steady (LTS) run ends unconverged but did not crash
is continued in physical time in ``<case>/time_average/`` and its means over the window
are used if :func:`rom.cfd.time_average.acceptance` passes: on corner-refined meshes
the plenum jet stays unsteady and the pseudo-time run never settles.  Such points are
recorded as time-averaged (``CaseResult.time_averaged``, the table attribute
``time_averaged_points``), and the next dp level starts from the time-accurate fields.
A resumed batch time-averages the unconverged cases an earlier run left.
"""

from __future__ import annotations

import asyncio
import json
import math
import shutil
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from itertools import count, takewhile
from pathlib import Path
from typing import Any

import numpy as np

from rom.atomic import atomic_path
from rom.tables.lookup import LookupTable, write_table

S_GRID_M = np.linspace(0.0, 5.0e-3, 51)  # radius grid of the table's pressure_star


class BatchError(ValueError):
    """A batch request is malformed (lift or dp list, case kind, options)."""


def parse_levels(text: str, name: str) -> np.ndarray:
    """Parse ``a,b,c`` or ``geom:START:STOP:N`` / ``lin:START:STOP:N`` (SI units)."""
    try:
        if text.startswith(("geom:", "lin:")):
            kind, a, b, n = text.split(":")
            fn = np.geomspace if kind == "geom" else np.linspace
            vals = fn(float(a), float(b), int(n))
        else:
            vals = np.array([float(v) for v in text.split(",") if v.strip()])
    except ValueError:
        raise BatchError(f"--{name} {text!r}: expected comma-separated numbers in SI units "
                         f"or geom:START:STOP:N") from None
    if vals.size == 0:
        raise BatchError(f"--{name} {text!r}: no values")
    if not np.all(np.isfinite(vals)) or np.any(vals <= 0):
        raise BatchError(f"--{name} {text!r}: every value must be finite and > 0")
    if np.any(np.diff(vals) <= 0):
        i = int(np.flatnonzero(np.diff(vals) <= 0)[0])
        raise BatchError(f"--{name} {text!r}: values must increase strictly "
                         f"({vals[i]:g} is followed by {vals[i + 1]:g})")
    return vals


@dataclass(frozen=True)
class CaseResult:
    """What a finished case leaves in its ``result.json``."""

    lift_m: float
    dp_pa: float
    converged: bool
    reason: str
    mdot_kg_s: float
    mdot_in_kg_s: float
    mdot_out_kg_s: float
    force_n: float
    pressure_star: list[float]
    n_cells: int
    wall_time_s: float
    log_tail: str = ""
    n_procs: int = 1
    kind: str = ""
    provenance: str = ""
    initial_from: str = ""
    time_averaged: bool = False
    averaging: str = ""
    tried_from: list[str] = field(default_factory=list)
    """Cases earlier attempts of this one started from (``--retry-failed`` history)."""


TIME_AVERAGE_DIR = "time_average"
"""Sub-folder of a case that holds its time-accurate continuation."""


def fields_dir(case_dir: Path, res: CaseResult) -> Path:
    """The folder whose latest fields stand for ``res`` (continuation starts there)."""
    return case_dir / TIME_AVERAGE_DIR if res.time_averaged else case_dir


def case_name(i: int, j: int) -> str:
    return f"L{i:02d}_dp{j:02d}"


def read_result(case_dir: Path) -> CaseResult | None:
    f = case_dir / "result.json"
    if not f.exists():
        return None
    record = json.loads(f.read_text())
    known = {fl.name for fl in fields(CaseResult)}
    try:
        return CaseResult(**{k: v for k, v in record.items() if k in known})
    except TypeError:
        return None  # an older layout missing fields: rerun the case


def _log_tail(case_dir: Path, n: int = 15) -> str:
    logs = sorted(case_dir.glob("log.*"), key=lambda p: p.stat().st_mtime)
    if not logs:
        return ""
    lines = logs[-1].read_text(errors="replace").splitlines()
    return f"{logs[-1].name}:\n" + "\n".join(lines[-n:])


def _post_fields(post: Any) -> dict[str, Any]:
    """The :class:`CaseResult` fields that come from a :class:`rom.cfd.post.CasePost`."""
    return {
        "converged": bool(post.converged),
        "mdot_kg_s": 0.5 * (post.mdot_in_kg_s + post.mdot_out_kg_s),
        "mdot_in_kg_s": post.mdot_in_kg_s, "mdot_out_kg_s": post.mdot_out_kg_s,
        "force_n": post.force_n,
        "pressure_star": [float(v) for v in np.asarray(post.pressure_star).ravel()],
    }


def _no_result(case: Any, reason: str, **kw: Any) -> CaseResult:
    """An unconverged :class:`CaseResult` without values (failed, crashed or not run)."""
    kw.setdefault("n_cells", 0)
    kw.setdefault("wall_time_s", 0.0)
    return CaseResult(
        lift_m=case.lift_m, dp_pa=case.dp_pa, converged=False, reason=reason,
        mdot_kg_s=math.nan, mdot_in_kg_s=math.nan, mdot_out_kg_s=math.nan, force_n=math.nan,
        pressure_star=[math.nan] * case.n_pressure_samples, **kw)


async def run_one_async(case: Any, case_dir: Path, initial_from: Path | None,
                        timeout_s: float, *, n_procs: int = 1, slurm: bool = False,
                        averaging: Any = None, tried_from: Sequence[str] = ()
                        ) -> CaseResult:
    """Render, run and post-process one case; write ``result.json`` atomically.

    A ``case_dir`` without ``result.json`` (an interrupted run) is cleared first.  With
    ``averaging`` (a :class:`rom.cfd.time_average.TimeAveraging`) an unconverged steady
    run is continued in physical time, see :func:`time_average_async`. ``tried_from``
    (case names) is recorded as the starts of earlier attempts.
    """
    from rom.cfd import post as cfd_post
    from rom.cfd import run as cfd_run

    if case_dir.exists():
        shutil.rmtree(case_dir)
    record = {"kind": getattr(case, "kind", ""), "provenance": _provenance(case),
              "initial_from": _start_name(initial_from),
              "n_procs": n_procs, "tried_from": list(tried_from)}
    try:
        case.render(case_dir)
        run = await cfd_run.run_case_async(case_dir, initial_from=initial_from,
                                           timeout_s=timeout_s, n_procs=n_procs, slurm=slurm)
        post = cfd_post.post_process(case_dir, case) if run.ok else None
    except (cfd_run.OpenFoamMissing, cfd_run.SlurmMissing):
        raise  # the machine, not the case: stop the batch
    except Exception as exc:  # noqa: BLE001 - a failing case must not end the batch
        res = _no_result(case, f"failed: {type(exc).__name__}: {str(exc)[:300]}",
                         log_tail=_log_tail(case_dir) if case_dir.exists() else "", **record)
        write_result(case_dir, res)
        return res
    if post is not None:
        res = CaseResult(
            lift_m=case.lift_m, dp_pa=case.dp_pa, reason=post.reason, **_post_fields(post),
            n_cells=int(run.n_cells or 0), wall_time_s=run.wall_time_s,
            log_tail="" if post.converged else _log_tail(case_dir), **record)
    else:
        why = "timed out" if run.timed_out else f"solver exit code {run.solver_returncode}"
        res = _no_result(case, f"crashed: {why}", n_cells=int(run.n_cells or 0),
                         wall_time_s=run.wall_time_s, log_tail=_log_tail(case_dir), **record)
    write_result(case_dir, res)
    if averaging is not None and wants_average(res):
        res = await time_average_async(case, case_dir, res, averaging, timeout_s,
                                       slurm=slurm, n_procs=n_procs)
    return res


def _start_name(initial_from: Path | None) -> str:
    """``L03_dp01`` or ``L03_dp01/time_average``: the start a case was mapped from."""
    if initial_from is None:
        return ""
    if initial_from.name == TIME_AVERAGE_DIR:
        return f"{initial_from.parent.name}/{TIME_AVERAGE_DIR}"
    return initial_from.name


def wants_average(res: CaseResult) -> bool:
    """Whether a finished case is one a time average may rescue (steady run unconverged,
    not crashed or failed, not yet averaged)."""
    return (not res.converged and not res.averaging
            and not res.reason.startswith(("crashed", "failed", "not run")))


async def time_average_async(case: Any, case_dir: Path, res: CaseResult, averaging: Any,
                             timeout_s: float, *, slurm: bool = False, n_procs: int = 1
                             ) -> CaseResult:
    """Continue an unconverged steady case in physical time; use its means if acceptable.

    The continuation runs in ``case_dir/time_average`` (:mod:`rom.cfd.time_average`) on
    ``n_procs`` MPI ranks, as Slurm jobs with ``slurm``.  If
    :func:`rom.cfd.time_average.acceptance` finds nothing wrong and the time-mean reed
    pressure was sampled, the point takes the window means of mass flow, force and p*
    and counts as converged (``time_averaged = True``); otherwise it stays unconverged
    with the reasons.  ``result.json`` is rewritten atomically either way.
    """

    from rom.cfd import post as cfd_post
    from rom.cfd.time_average import MEAN_FIELD, acceptance, run_time_averaged_async

    steady = f"steady run: {res.reason}"
    ta_dir = case_dir / TIME_AVERAGE_DIR
    label = averaging.label()
    try:
        avg = await run_time_averaged_async(
            case_dir, ta_dir, duration_s=averaging.duration_s,
            discard_s=averaging.discard_s, force_component=case.force_component,
            force_scale=case.force_scale, max_co=averaging.max_co, timeout_s=timeout_s,
            slurm=slurm, n_procs=n_procs)
    except Exception as exc:  # noqa: BLE001 - a failing case must not end the batch
        new = replace(res, averaging=label,
                      reason=f"time average failed: {type(exc).__name__}: "
                      f"{str(exc)[:300]} ({steady})", log_tail=_log_tail(ta_dir))
        write_result(case_dir, new)
        return new
    reasons = acceptance(avg)
    p_star = cfd_post.reed_pressure_star(ta_dir, case, field=MEAN_FIELD)
    if not np.all(np.isfinite(p_star)):
        reasons.append("no time-mean reed pressure sampled")
    stats = (f"window {averaging.discard_s:g}-{averaging.duration_s:g} s, {avg.n_steps} steps,"
             f" drift mdot_in {avg.mdot_in_rel_drift:+.1e} force {avg.force_rel_drift:+.1e},"
             f" in/out {avg.balance:.1e}")
    wall = res.wall_time_s + avg.wall_time_s
    if reasons:
        new = replace(res, averaging=label, wall_time_s=wall,
                      reason=f"time average not accepted: {'; '.join(reasons)} ({stats}; "
                      f"{steady})", log_tail=_log_tail(ta_dir))
    else:
        new = replace(
            res, converged=True, time_averaged=True, averaging=label,
            reason=f"time-averaged: {stats} ({steady})", log_tail="",
            # the valve's flow is the inlet's: the plenum downstream of the gap stores
            # mass over the window (counted in the balance), the bore upstream does not
            mdot_kg_s=avg.mdot_in_kg_s,
            mdot_in_kg_s=avg.mdot_in_kg_s, mdot_out_kg_s=avg.mdot_out_kg_s,
            force_n=avg.force_n, pressure_star=[float(v) for v in np.ravel(p_star)],
            wall_time_s=wall)
    write_result(case_dir, new)
    return new


def _reevaluate(res: CaseResult, case: Any, case_dir: Path) -> CaseResult:
    """Post-process a finished case again with the current criteria; rewrite its result."""
    from rom.cfd import post as cfd_post

    post = cfd_post.post_process(case_dir, case)
    new = replace(
        res, **_post_fields(post),
        reason=f"re-evaluated: {post.reason} (was: {res.reason.removeprefix('re-evaluated: ')})")
    write_result(case_dir, new)
    return new


def _provenance(case: Any) -> str:
    prov = getattr(case, "provenance", None)
    return prov() if callable(prov) else ""


def write_result(case_dir: Path, res: CaseResult) -> None:
    """Write ``res`` to ``case_dir/result.json`` atomically (the case counts as finished)."""
    case_dir.mkdir(parents=True, exist_ok=True)
    with atomic_path(case_dir / "result.json") as tmp:
        tmp.write_text(json.dumps(asdict(res), indent=1))


def check_result(res: CaseResult, case: Any, case_dir: Path, averaging: Any = None
                 ) -> None:
    """Refuse to reuse a finished case that belongs to a different batch.

    Raises
    ------
    BatchError
        If lift, dp, case kind or numerical settings (provenance) differ from ``case``
        (results written before kind and provenance were recorded are checked on lift
        and dp only), or if the case was time-averaged with other settings than
        ``averaging`` (a :class:`rom.cfd.time_average.TimeAveraging` or None).
    """
    problems = []
    if not math.isclose(res.lift_m, case.lift_m, rel_tol=1e-9):
        problems.append(f"lift {res.lift_m!r} m, this batch {case.lift_m!r} m")
    if not math.isclose(res.dp_pa, case.dp_pa, rel_tol=1e-9):
        problems.append(f"dp {res.dp_pa!r} Pa, this batch {case.dp_pa!r} Pa")
    kind = getattr(case, "kind", "")
    if res.kind and res.kind != kind:
        problems.append(f"case kind {res.kind!r}, this batch {kind!r}")
    if res.provenance and res.provenance != _provenance(case):
        problems.append(f"settings {res.provenance!r}, this batch {_provenance(case)!r}")
    wanted = averaging.label() if averaging is not None else ""
    if res.averaging and res.averaging != wanted:
        problems.append(f"{res.averaging!r}, this batch {wanted or 'no time average'!r}")
    if problems:
        raise BatchError(f"{case_dir / 'result.json'} belongs to a different batch ("
                         + "; ".join(problems) + "): use another --work folder or delete it")


def run_one(case: Any, case_dir: Path, initial_from: Path | None, timeout_s: float, *,
            n_procs: int = 1, slurm: bool = False, averaging: Any = None) -> CaseResult:
    """Synchronous :func:`run_one_async` (one case, its own event loop)."""
    return asyncio.run(run_one_async(case, case_dir, initial_from, timeout_s,
                                     n_procs=n_procs, slurm=slurm, averaging=averaging))


def _keep_names(case_dir: Path) -> Iterator[Path]:
    """``<case>.unconverged``, ``<case>.unconverged.2``, ...: where earlier attempts go."""
    yield case_dir.with_name(case_dir.name + ".unconverged")
    yield from (case_dir.with_name(f"{case_dir.name}.unconverged.{k}") for k in count(2))


def _keep_dirs(case_dir: Path) -> list[Path]:
    """Folders of earlier attempts of a case, oldest first (they are never removed)."""
    return list(takewhile(Path.exists, _keep_names(case_dir)))


def _keep_dir(case_dir: Path) -> Path:
    """Where the current attempt of a case goes before a retry (never over an older one)."""
    return next(p for p in _keep_names(case_dir) if not p.exists())


def _start_case(start: str) -> str:
    """The case a recorded start names: ``L03_dp01/time_average`` -> ``L03_dp01``."""
    return start.split("/")[0]


def _starts_tried(res: CaseResult) -> list[str]:
    """Cases ``res`` and its recorded earlier attempts started from, in order, once each."""
    out: list[str] = []
    for name in (*res.tried_from, res.initial_from):
        if name and _start_case(name) not in out:
            out.append(_start_case(name))
    return out


def attempt_history(case_dir: Path, res: CaseResult) -> list[str]:
    """Case names every earlier attempt of ``res`` started from, oldest first.

    ``res.tried_from`` plus the starts recorded in the kept attempts
    (``<case>.unconverged*``), so that results written before ``tried_from`` existed, and
    cases ``--rerun-errors`` cleared, still never repeat a start.
    """
    names = [name for keep in _keep_dirs(case_dir)
             if (old := read_result(keep)) is not None for name in _starts_tried(old)]
    return list(dict.fromkeys([*names, *filter(None, map(_start_case, res.tried_from))]))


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
    tried = set(_starts_tried(res))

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


def run_batch(make_case: Callable[[float, float], Any], lifts_m: Sequence[float],
              dps_pa: Sequence[float], work_dir: Path, *, jobs: int = 1, n_procs: int = 1,
              slurm: bool = False, timeout_s: float = 1800.0, progress: bool = True,
              retry_failed: bool = False, assemble_only: bool = False,
              reevaluate: bool = False, averaging: Any = None,
              rerun_errors: bool = False) -> list[list[CaseResult]]:
    """Run (or resume) every (lift, dp) case; returns results indexed [lift][dp].

    With ``retry_failed``, after a lift's chain every unconverged level (not a "failed:"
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
        criteria); its reason then starts with "re-evaluated".
    averaging : rom.cfd.time_average.TimeAveraging or None
        Continue every unconverged (not crashed or failed) steady case in physical time
        and use its window means if they pass the acceptance criteria (see the module
        docstring); also applied to such cases an earlier run of the batch left.
    rerun_errors : bool
        Clear and run again, as a first run would, every finished case of this batch
        that ended in an error rather than a solution (:func:`is_error`: rendering,
        meshing or a tool error, a timeout of the steady run or of its time average).
        Crashed and unconverged solutions are kept (the same settings would repeat
        them; see ``retry_failed``).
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
    return asyncio.run(_run_batch_async(make_case, list(lifts_m), list(dps_pa), work_dir,
                                        jobs=jobs, n_procs=n_procs, slurm=slurm,
                                        timeout_s=timeout_s, progress=progress,
                                        retry_failed=retry_failed,
                                        assemble_only=assemble_only, reevaluate=reevaluate,
                                        averaging=averaging, rerun_errors=rerun_errors))


_ERROR_REASONS: tuple[str, ...] = (
    "failed:", "crashed: timed out", "time average failed:",
    "time average not accepted: time-accurate run did not reach its end time (timed out",
)


_REEVALUATED: tuple[str, ...] = ("residual", "mdot", "force", "inlet", "re-evaluated")
"""Reasons of finished, unconverged (not crashed or failed) cases ``reevaluate`` judges."""


def is_error(res: CaseResult) -> bool:
    """Whether a case ended in an error rather than a solution (see ``rerun_errors``).

    Errors: a "failed:" reason (rendering, meshing, a tool error), a steady run or a time
    average that timed out, and a time average that failed with an error. A rerun
    repeats the whole case (steady run, then its time average)."""
    return res.reason.startswith(_ERROR_REASONS)


async def _run_batch_async(make_case: Callable[[float, float], Any], lifts_m: list[float],
                           dps_pa: list[float], work_dir: Path, *, jobs: int, n_procs: int,
                           slurm: bool, timeout_s: float, progress: bool,
                           retry_failed: bool = False, assemble_only: bool = False,
                           reevaluate: bool = False, averaging: Any = None,
                           rerun_errors: bool = False) -> list[list[CaseResult]]:
    from foamlib import AsyncFoamCase
    from tqdm import tqdm

    # foamlib's CPU accounting: jobs cases of n_procs ranks (meshing steps take 1 each)
    AsyncFoamCase.max_cpus = jobs * n_procs
    work_dir.mkdir(parents=True, exist_ok=True)
    n, m = len(lifts_m), len(dps_pa)
    results: list[list[CaseResult | None]] = [[None] * m for _ in range(n)]
    def clears(r: CaseResult) -> bool:
        return rerun_errors and not assemble_only and is_error(r)

    def reevaluates(r: CaseResult) -> bool:
        return reevaluate and not r.converged and r.reason.startswith(_REEVALUATED)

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
        for j in range(m):
            d = work_dir / case_name(i, j)
            case = make_case(lifts_m[i], dps_pa[j])
            res = read_result(d)
            counted = res is not None and not reworked(res)
            if res is not None:
                # a folder of another batch is refused before anything clears it
                check_result(res, case, d, averaging)
            if res is not None and clears(res):
                res = None  # run_one_async clears the folder
            if res is not None:
                if reevaluates(res):
                    res = _reevaluate(res, case, d)
                if averaging is not None and not assemble_only and wants_average(res):
                    async with slots:
                        show_running(d.name, "time average")
                        res = await time_average_async(case, d, res, averaging, timeout_s,
                                                       slurm=slurm, n_procs=n_procs)
                        show_running(d.name, None)
            elif assemble_only:
                res = _no_result(case, "not run")
            else:
                async with slots:
                    show_running(d.name, "running")
                    res = await run_one_async(case, d, prev, timeout_s, n_procs=n_procs,
                                              slurm=slurm, averaging=averaging)
                    show_running(d.name, None)
            results[i][j] = res
            if not counted:
                bar.update(1)
            if not res.converged:
                bar.write(f"  {case_name(i, j)} (lift {lifts_m[i] * 1e3:.3f} mm, dp "
                          f"{dps_pa[j] / 1e5:.2f} bar) not converged: {res.reason}\n"
                          f"{res.log_tail}")
            # Continue from the last converged level only.
            if res.converged:
                prev = fields_dir(d, res)
        if retry_failed and not assemble_only:
            await retry_lift(i)

    async def retry(i: int, j: int, *, across_lifts: bool) -> None:
        res = results[i][j]
        if res is None or res.converged or res.reason.startswith("failed:"):
            return
        d = work_dir / case_name(i, j)
        # the folder is renamed only once a slot is free: a queued retry leaves its
        # finished result in place if the batch is stopped while it waits
        async with slots:
            # starts of every earlier attempt, also of those recorded before tried_from
            # existed or before --rerun-errors cleared the case
            res = replace(res, tried_from=attempt_history(d, res))
            results[i][j] = res
            src = retry_source(results, i, j, across_lifts=across_lifts)
            if src is None:
                return
            src_case = work_dir / case_name(*src)
            src_dir = fields_dir(src_case, results[src[0]][src[1]])  # type: ignore[arg-type]
            tried = _starts_tried(res)
            d.rename(_keep_dir(d))
            show_running(d.name, f"retry from {src_case.name}")
            new = await run_one_async(make_case(lifts_m[i], dps_pa[j]), d, src_dir,
                                      timeout_s, n_procs=n_procs, slurm=slurm,
                                      averaging=averaging, tried_from=tried)
            show_running(d.name, None)
        results[i][j] = new
        bar.write(f"  {case_name(i, j)} retried from {src_case.name}: "
                  f"{'converged' if new.converged else 'not converged: ' + new.reason}"
                  + ("" if new.converged else f"\n{new.log_tail}"))

    async def retry_lift(i: int) -> None:
        for j in range(m):
            await retry(i, j, across_lifts=False)

    try:
        await asyncio.gather(*(chain(i) for i in range(n)))
        if retry_failed and not assemble_only:
            # what no level of its own lift could rescue: from the neighbouring lifts,
            # once every chain has finished (their results are then all known)
            await asyncio.gather(*(retry(i, j, across_lifts=True)
                                   for i in range(n) for j in range(m)))
    finally:
        bar.close()
    return [[r for r in row if r is not None] for row in results]


def flow_coefficients(mdot_kg_s: np.ndarray | float, force_n: np.ndarray | float,
                      lift_m: np.ndarray | float, dp_pa: np.ndarray | float, *,
                      bore_diameter_m: float, p1_pa: float, T0_K: float, gas: str
                      ) -> tuple[np.ndarray, np.ndarray]:
    """alpha and c_pv from raw mass flow and reed force (``rom.tables.lookup.DEFINITIONS``).

    ``alpha = mdot / (A_flow sqrt(2 dp rho0))`` with ``A_flow = min(pi d x, pi d^2/4)`` and
    rho0 the upstream density at (p1 + dp, T0) from CoolProp; ``c_pv = F / (A_bore dp)``.
    For tables, ``mdot_kg_s`` and ``force_n`` are (n, m) over ``lift_m`` (n,) x
    ``dp_pa`` (m,); scalars give one point.
    """
    from CoolProp.CoolProp import PropsSI

    lifts = np.asarray(lift_m, dtype=float)
    dps = np.asarray(dp_pa, dtype=float)
    a_b = math.pi / 4 * bore_diameter_m**2
    a_flow = np.minimum(math.pi * bore_diameter_m * lifts, a_b)
    rho0 = np.array([PropsSI("D", "P", p1_pa + dp, "T", T0_K, gas) for dp in dps.ravel()])
    rho0 = rho0.reshape(dps.shape)
    if lifts.ndim == 1 and dps.ndim == 1:  # table: lifts down, dp across
        a_flow, dps, rho0 = a_flow[:, None], dps[None, :], rho0[None, :]
    alpha = np.asarray(mdot_kg_s) / (a_flow * np.sqrt(2 * dps * rho0))
    c_pv = np.asarray(force_n) / (a_b * dps)
    return alpha, c_pv


def assemble_table(results: list[list[CaseResult]], *, geometry: dict[str, Any], gas: str,
                   T0_K: float, p1_pa: float, solver: str, openfoam_version: str,
                   provenance: str, s_m: np.ndarray = S_GRID_M, y_m: np.ndarray | None = None,
                   pressure_axis: str = "radius") -> LookupTable:
    """Coefficients from raw mdot and force (definitions in rom.tables.lookup.DEFINITIONS).

    ``s_m`` (and ``y_m``) are the pressure grid the cases sampled (flattened s-major in
    ``CaseResult.pressure_star``): the radius grid of the axisymmetric case, or stations
    along the reed and across its half width (``pressure_axis="reed_s"``) for flapper3d.
    """
    lifts = np.array([row[0].lift_m for row in results])
    dps = np.array([r.dp_pa for r in results[0]])
    # time-averaged points: the inlet's mean (results written before this rule kept the
    # mean of inlet and outlet, which the plenum's stored mass biases)
    mdot = np.array([[r.mdot_in_kg_s if r.time_averaged else r.mdot_kg_s for r in row]
                     for row in results])
    force = np.array([[r.force_n for r in row] for row in results])
    conv = np.array([[r.converged for r in row] for row in results])
    p_shape = (s_m.size,) if y_m is None else (s_m.size, y_m.size)
    pstar = np.array([[np.reshape(r.pressure_star, p_shape) for r in row] for row in results])
    alpha, c_pv = flow_coefficients(mdot, force, lifts, dps,
                                    bore_diameter_m=float(geometry["bore_diameter_m"]),
                                    p1_pa=p1_pa, T0_K=T0_K, gas=gas)
    # Unconverged points keep finite placeholders (the reader refuses them unless asked)
    # so the file stays valid; their raw values are in the case folders.
    # a converged point whose pressure samples were not all written is not usable either
    p_ok = np.isfinite(pstar).all(axis=tuple(range(2, pstar.ndim)))
    bad = ~conv | ~np.isfinite(alpha) | ~np.isfinite(c_pv) | ~p_ok
    conv = conv & ~bad
    for arr in (alpha, c_pv, mdot, force):
        arr[bad] = 0.0
    pstar[bad] = 0.0
    cells = sorted({r.n_cells for row in results for r in row if r.n_cells > 0})
    averaged = [[i, j] for i, row in enumerate(results) for j, r in enumerate(row)
                if r.time_averaged and conv[i, j]]
    extra: dict[str, str] = {}
    if averaged:
        # which points are physical-time means, and how they were taken
        extra["time_averaged_points"] = json.dumps(averaged)
        extra["time_averaging"] = "; ".join(sorted(
            {r.averaging for row in results for r in row if r.time_averaged})) + (
            "; mdot of these points is the inlet's window mean")
    return LookupTable(
        lift_m=lifts, dp_pa=dps, alpha=alpha, c_pv=c_pv, mdot_kg_s=mdot, force_n=force,
        converged=conv, pressure_star=pstar, s_m=np.asarray(s_m), y_m=y_m,
        pressure_axis=pressure_axis,
        geometry=geometry, gas=gas, T0_K=T0_K, p1_pa=p1_pa,
        attrs={"solver": solver, "openfoam_version": openfoam_version,
               "mesh_cells": json.dumps({"per_case": cells}), "provenance": provenance,
               **extra})


CASE_KINDS: tuple[str, ...] = ("axisymmetric", "flapper3d")
"""Case kinds of ``flapper tables build --case``."""


def case_factory(kind: str, scene: Any, *, resolution: int = 1, scheme: str = "upwind",
                 land_cells: int = 10, gap_cells: int | None = None,
                 turbulence: str = "kOmegaSST", max_iter: int | None = None,
                 corner_cell_ratio: float | None = None, max_co: float | None = None,
                 n_outer_correctors: int | None = None, wall_function: str | None = None
                 ) -> Callable[[float, float], Any]:
    """``(lift_m, dp_pa) -> case`` of ``kind`` built from the scene's valve geometry.

    Parameters
    ----------
    kind : str
        ``"axisymmetric"`` (:class:`rom.cfd.axisymmetric.AxisymmetricCase`) or ``"flapper3d"``
        (:class:`rom.cfd.flapper3d.case.Flapper3DCase`, reed bent in the scene's structural
        model's static shape at each lift, :func:`rom.structure.statics.shape_at_lift`).
    scene : rom.scene.Scene
        Bore, seat, reed planform and thickness, gas and ambient state come from here.
    resolution, scheme, land_cells, gap_cells, turbulence, max_iter, corner_cell_ratio
        Mesh and solver settings (``land_cells`` and ``corner_cell_ratio`` are axisymmetric
        only; ``gap_cells`` and ``max_iter`` None = the case kind's default).
    max_co, n_outer_correctors
        LTS Courant number and PIMPLE outer correctors (None = the case kind's default).
    wall_function
        Wall treatment of nut, a key of :data:`rom.cfd.axisymmetric.WALL_FUNCTIONS` (None = the
        case kind's default).

    Raises
    ------
    BatchError
        If ``kind`` is not one of :data:`CASE_KINDS`.
    """
    v, r, g = scene.valve, scene.reed, scene.gas
    # settings left None keep the case kind's defaults (and so earlier batches' provenance)
    given = {"gap_cells": gap_cells, "max_iter": max_iter, "max_co": max_co,
             "n_outer_correctors": n_outer_correctors, "wall_function": wall_function}
    extra: dict[str, Any] = {k: val for k, val in given.items() if val is not None}
    if kind == "axisymmetric":
        from rom.cfd.axisymmetric import AxisymmetricCase

        if corner_cell_ratio is not None:
            extra["corner_cell_ratio"] = corner_cell_ratio

        def make_axi(lift_m: float, dp_pa: float) -> AxisymmetricCase:
            return AxisymmetricCase(
                lift_m=float(lift_m), dp_pa=float(dp_pa), bore_diameter_m=v.bore_diameter_m,
                seat_outer_diameter_m=v.seat_outer_diameter_m,
                head_diameter_m=r.head_diameter_m, reed_thickness_m=r.thickness_m,
                p1_pa=g.ambient_pressure_pa, T0_K=g.temperature_k, resolution=resolution,
                scheme=scheme, land_cells=land_cells, turbulence=turbulence, **extra)

        return make_axi
    if kind == "flapper3d":
        from rom.cfd.flapper3d.case import Flapper3DCase
        from rom.cfd.flapper3d.mesh import Flapper3DGeometry
        from rom.structure.bodies import build_structure
        from rom.structure.statics import shape_at_lift

        geom = Flapper3DGeometry(
            bore_diameter_m=v.bore_diameter_m, seat_outer_diameter_m=v.seat_outer_diameter_m,
            head_diameter_m=r.head_diameter_m, neck_width_m=r.neck_width_m,
            bore_axis_s_m=r.free_length_m - 0.5 * r.head_diameter_m,
            reed_thickness_m=r.thickness_m)
        structure = build_structure(scene)
        s_shape = np.linspace(0.0, r.free_length_m, 85)
        shapes: dict[float, np.ndarray] = {}  # the bisection per lift runs once

        def make_3d(lift_m: float, dp_pa: float) -> Flapper3DCase:
            if float(lift_m) not in shapes:
                shapes[float(lift_m)] = shape_at_lift(structure, float(lift_m), s_shape)
            w = shapes[float(lift_m)]
            return Flapper3DCase(
                lift_m=float(lift_m), dp_pa=float(dp_pa), shape_s_m=tuple(s_shape),
                shape_w_m=tuple(float(x) for x in w), geometry=geom,
                p1_pa=g.ambient_pressure_pa, T0_K=g.temperature_k, resolution=resolution,
                scheme=scheme, turbulence=turbulence, **extra)

        return make_3d
    raise BatchError(f"--case {kind!r}: allowed {', '.join(CASE_KINDS)}")


def load_case(case_dir: Path) -> Any:
    """Rebuild the case object a rendered case directory was written from (``case.json``).

    Parameters
    ----------
    case_dir : Path
        A case rendered by :meth:`AxisymmetricCase.render` or :meth:`Flapper3DCase.render`.

    Returns
    -------
    AxisymmetricCase or Flapper3DCase

    Raises
    ------
    BatchError
        If ``case.json`` is missing, unreadable or of an unknown kind.
    """
    from dataclasses import fields

    path = Path(case_dir) / "case.json"
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise BatchError(f"{path}: cannot read the case record ({exc})") from exc
    # records written before flapper3d existed carry no kind: they are axisymmetric
    kind = record.get("kind", "axisymmetric")
    if kind == "axisymmetric":
        from rom.cfd.axisymmetric import AxisymmetricCase as cls
    elif kind == "flapper3d":
        from rom.cfd.flapper3d.case import Flapper3DCase as cls
        from rom.cfd.flapper3d.mesh import Flapper3DGeometry

        record["geometry"] = Flapper3DGeometry(**record["geometry"])
        for key in ("shape_s_m", "shape_w_m"):
            record[key] = tuple(record[key])
    else:
        raise BatchError(f"{path}: case kind {kind!r} is not one of {CASE_KINDS}")
    names = {f.name for f in fields(cls)}
    return cls(**{k: v for k, v in record.items() if k in names})


def table_metadata(case: Any, scene: Any, work_dir: Path, openfoam_version: str
                   ) -> dict[str, Any]:
    """Keyword arguments of :func:`assemble_table` for a batch of cases like ``case``."""
    v, r, g = scene.valve, scene.reed, scene.gas
    geometry: dict[str, Any] = {
        "name": scene.name, "bore_diameter_m": v.bore_diameter_m,
        "seat_outer_diameter_m": v.seat_outer_diameter_m,
        "reed_head_diameter_m": r.head_diameter_m, "reed_thickness_m": r.thickness_m,
        "case": case.kind, "resolution": case.resolution,
    }
    grid: dict[str, Any] = {}
    if case.kind == "flapper3d":
        from rom.cfd.flapper3d.case import sample_grid

        geometry.update({"reed_neck_width_m": r.neck_width_m,
                         "bore_axis_s_m": case.geometry.bore_axis_s_m,
                         "box": {f: getattr(case.geometry, f) for f in (
                             "upstream_extent_m", "downstream_extent_m", "half_width_m",
                             "top_height_m", "recess_depth_m", "bore_length_m")}})
        s, y = sample_grid(case.geometry)
        grid = {"s_m": s, "y_m": y, "pressure_axis": "reed_s"}
    return {
        "geometry": geometry, "gas": g.fluid, "T0_K": g.temperature_k,
        "p1_pa": g.ambient_pressure_pa,
        "solver": f"rhoPimpleFoam (LTS), {case.turbulence}",
        "openfoam_version": openfoam_version,
        "provenance": f"CFD batch '{case.kind}' ({work_dir}): {case.provenance()}; "
                      "transonic where p0/p1 > 1.5",
        **grid,
    }


def build_table(path: Path, table: LookupTable) -> Path:
    """Write the assembled table atomically (see :func:`rom.tables.lookup.write_table`)."""
    return write_table(path, table)
