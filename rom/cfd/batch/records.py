"""The record a finished case of a batch leaves: ``result.json``, its status and history.

Layout of a batch work folder (default ``runs/<table name>/``)::

    L00_dp00/            one OpenFOAM case (rendered from cfd_cases/<kind>/template)
    L00_dp00/result.json the post-processed outcome (:class:`CaseResult`), written
                         atomically when the case ends
    L00_dp00.unconverged, L00_dp00.unconverged.2, ...
                         earlier attempts of a retried case (never removed)

A case's outcome is a :class:`CaseStatus`; ``reason`` says in words why.  Older results
get their status from their reason (:func:`legacy_status`) and their provenance in
today's wording (:func:`current_provenance`), so old batches resume unchanged.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field, fields
from enum import StrEnum
from itertools import count, takewhile
from pathlib import Path
from typing import Any

from rom.atomic import atomic_path
from rom.cfd.batch.identity import case_identity
from rom.cfd.kind import CfdCase

__all__ = [
    "ERROR_STATUSES",
    "TIME_AVERAGE_DIR",
    "BatchError",
    "CaseResult",
    "CaseStatus",
    "attempt_history",
    "case_name",
    "check_result",
    "current_provenance",
    "fields_dir",
    "is_error",
    "keep_dir",
    "keep_dirs",
    "legacy_status",
    "legacy_window",
    "log_tail", "lts_rule_text",
    "no_result",
    "read_result",
    "start_case",
    "start_name",
    "starts_tried",
    "wants_average",
    "write_result",
]


class BatchError(ValueError):
    """A batch request is malformed (lift or dp list, case kind, options), or a work
    folder belongs to another batch."""


class CaseStatus(StrEnum):
    """How a case of a batch ended."""

    CONVERGED = "converged"
    """The steady run met every criterion of :mod:`rom.cfd.convergence`."""
    TIME_AVERAGED = "time-averaged"
    """Unconverged steady run rescued by an accepted time average."""
    LTS_MEAN = "lts-mean"
    """Unconverged steady run, inlet flow and force flat: their means (rom.cfd.lts_mean)."""
    UNCONVERGED = "unconverged"
    """The steady run ended normally and was post-processed; a criterion failed."""
    CRASHED = "crashed"
    """The solver exited with an error code."""
    TIMED_OUT = "timed out"
    """The steady solver reached its wall-time limit."""
    FAILED = "failed"
    """Rendering, meshing, mapping, a tool or the post-processing raised."""
    AVERAGE_FAILED = "time average failed"
    """The time-accurate continuation raised."""
    AVERAGE_REJECTED = "time average not accepted"
    """The time average ran but :func:`rom.cfd.averaging.acceptance` refused it."""
    AVERAGE_TIMED_OUT = "time average timed out"
    """The time average did not reach its end time within the wall-time limit."""
    NOT_RUN = "not run"
    """Not run yet (``assemble_only``)."""


ERROR_STATUSES: frozenset[CaseStatus] = frozenset({
    CaseStatus.FAILED, CaseStatus.TIMED_OUT, CaseStatus.AVERAGE_FAILED,
    CaseStatus.AVERAGE_TIMED_OUT,
})
"""Statuses of a case that ended in an error rather than a solution (:func:`is_error`)."""

_LEGACY_PREFIXES: tuple[tuple[str, CaseStatus], ...] = (
    ("failed:", CaseStatus.FAILED),
    ("crashed: timed out", CaseStatus.TIMED_OUT),
    ("crashed", CaseStatus.CRASHED),
    ("not run", CaseStatus.NOT_RUN),
    ("time average failed:", CaseStatus.AVERAGE_FAILED),
    ("time average not accepted: time-accurate run did not reach its end time (timed out",
     CaseStatus.AVERAGE_TIMED_OUT),
    ("time average not accepted", CaseStatus.AVERAGE_REJECTED),
)


def legacy_status(converged: bool, time_averaged: bool, reason: str) -> CaseStatus:
    """The status of a result written before statuses were recorded, from its reason.

    Only for reading such ``result.json`` files: the earlier versions wrote these exact
    reason prefixes, and nothing else told the outcomes apart.
    """
    if converged:
        return CaseStatus.TIME_AVERAGED if time_averaged else CaseStatus.CONVERGED
    for prefix, status in _LEGACY_PREFIXES:
        if reason.startswith(prefix):
            return status
    return CaseStatus.UNCONVERGED


_NUMBER = r"[0-9.]+(?:e[-+]?[0-9]+)?"
_LABEL_WINDOW = re.compile(rf"^time average ({_NUMBER})-({_NUMBER}) s")


def legacy_window(averaging: str) -> list[float]:
    """The window (start, end) [s] of a :meth:`rom.cfd.averaging.TimeAveraging.label`
    (empty if it names none).

    Only for results written before ``window_s`` was recorded: until then no window
    was extended, so a point's window was its setting's."""
    m = _LABEL_WINDOW.match(averaging)
    return [float(m.group(1)), float(m.group(2))] if m else []


@dataclass(frozen=True)
class CaseResult:
    """What a finished case leaves in its ``result.json``.

    ``status`` None (a record of an earlier version) is filled from the reason by
    :func:`legacy_status`; a string is converted to :class:`CaseStatus`.
    """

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
    status: CaseStatus | None = None
    """How the case ended (always set after construction)."""
    window_s: list[float] = field(default_factory=list)
    """The averaging window (start, end) [s] the point's time average used: that of
    ``averaging`` unless a retry extended a drifting one
    (:mod:`rom.cfd.batch.extension`); empty without a finished average.  Records written
    before it existed get it from ``averaging`` (:func:`legacy_window`)."""
    continues: str = ""
    """The kept attempt (``<case>.unconverged[.N]``) whose time average this one
    continues (:mod:`rom.cfd.batch.extension`); "" if none."""
    lts_mean: bool = False
    """The point's values are its steady run's means (:data:`CaseStatus.LTS_MEAN`)."""
    identity: str = ""
    """Geometry and gas (:func:`rom.cfd.batch.identity.case_identity`); "" before it existed."""
    lts_rule: str = ""  # an LTS mean's rule (lts_rule_text); "" before it was recorded

    def __post_init__(self) -> None:
        if self.status is None:
            status = legacy_status(self.converged, self.time_averaged, self.reason)
        else:
            try:
                status = CaseStatus(self.status)
            except ValueError:
                raise ValueError(f"status {self.status!r}: allowed "
                                 f"{', '.join(s.value for s in CaseStatus)}") from None
        object.__setattr__(self, "status", status)
        if not self.window_s and status in _WINDOW_STATUSES:
            object.__setattr__(self, "window_s", legacy_window(self.averaging))

    @property
    def case_status(self) -> CaseStatus:
        """``status``, typed as set (never None after construction)."""
        assert self.status is not None
        return self.status


_WINDOW_STATUSES = frozenset({CaseStatus.TIME_AVERAGED, CaseStatus.AVERAGE_REJECTED})
"""Statuses of a result whose time average ran to the end of its window."""

TIME_AVERAGE_DIR = "time_average"
"""Sub-folder of a case that holds its time-accurate continuation."""


def fields_dir(case_dir: Path, res: CaseResult) -> Path:
    """The folder whose latest fields stand for ``res`` (continuation starts there)."""
    return case_dir / TIME_AVERAGE_DIR if res.time_averaged else case_dir


def case_name(i: int, j: int) -> str:
    """Folder name of the case at lift index ``i`` and dp index ``j``."""
    return f"L{i:02d}_dp{j:02d}"


def read_result(case_dir: Path) -> CaseResult | None:
    """The :class:`CaseResult` in ``case_dir/result.json``; None if there is none, or it
    is of an older layout missing fields (the case is then rerun); BatchError if not JSON."""
    f = case_dir / "result.json"
    if not f.exists():
        return None
    known = {fl.name for fl in fields(CaseResult)}
    try:
        return CaseResult(**{k: v for k, v in json.loads(f.read_text()).items() if k in known})
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise BatchError(f"{f}: not a readable result ({exc}); repair it, or delete it "
                         "to run the case again") from None
    except TypeError:
        return None


def write_result(case_dir: Path, res: CaseResult) -> None:
    """Write ``res`` to ``case_dir/result.json`` atomically (the case counts as finished)."""
    case_dir.mkdir(parents=True, exist_ok=True)
    with atomic_path(case_dir / "result.json") as tmp:
        tmp.write_text(json.dumps(asdict(res), indent=1))


def log_tail(case_dir: Path, n: int = 15) -> str:
    """The last ``n`` lines of the newest ``log.*`` of ``case_dir`` ("" if none)."""
    logs = sorted(case_dir.glob("log.*"), key=lambda p: p.stat().st_mtime)
    if not logs:
        return ""
    lines = logs[-1].read_text(errors="replace").splitlines()
    return f"{logs[-1].name}:\n" + "\n".join(lines[-n:])


def no_result(case: CfdCase, status: CaseStatus, reason: str, **kw: Any) -> CaseResult:
    """An unconverged :class:`CaseResult` without values (failed, crashed or not run)."""
    kw.setdefault("n_cells", 0)
    kw.setdefault("wall_time_s", 0.0)
    return CaseResult(
        lift_m=case.lift_m, dp_pa=case.dp_pa, converged=False, reason=reason,
        mdot_kg_s=math.nan, mdot_in_kg_s=math.nan, mdot_out_kg_s=math.nan, force_n=math.nan,
        pressure_star=[math.nan] * case.n_pressure_samples, status=status, **kw)


def is_error(res: CaseResult) -> bool:
    """Whether a case ended in an error rather than a solution (see ``rerun_errors``).

    Errors (:data:`ERROR_STATUSES`): rendering, meshing or a tool failed, a steady run or
    a time average timed out, or a time average failed with an error.  A rerun repeats
    the whole case (steady run, then its time average)."""
    return res.case_status in ERROR_STATUSES


def wants_average(res: CaseResult) -> bool:
    """Whether a finished case is one a time average may rescue (steady run ended
    normally but unconverged, not yet averaged)."""
    return (not res.converged and not res.averaging
            and res.case_status is CaseStatus.UNCONVERGED)


def start_name(initial_from: Path | None) -> str:
    """``L03_dp01`` or ``L03_dp01/time_average``: the start a case was mapped from."""
    if initial_from is None:
        return ""
    if initial_from.name == TIME_AVERAGE_DIR:
        return f"{initial_from.parent.name}/{TIME_AVERAGE_DIR}"
    return initial_from.name


def case_provenance(case: CfdCase) -> str:
    """``case.provenance()``, or "" for a stand-in case without one."""
    prov = getattr(case, "provenance", None)
    return prov() if callable(prov) else ""


_LEGACY_PROVENANCE: tuple[tuple[str, str], ...] = (
    # flapper3d, until the package restructure (rom.statics -> rom.structure.statics), then
    # until the note lost its module path
    ("with rigid retainer contact (rom.statics.shape_at_lift)", "with rigid retainer contact"),
    ("with rigid retainer contact (rom.structure.statics.shape_at_lift)",
     "with rigid retainer contact"),
)
"""Texts earlier versions wrote into a case's provenance -> today's text for the same
settings (:func:`current_provenance`); only wording changed, not the numerics."""


def current_provenance(provenance: str) -> str:
    """A recorded provenance in today's wording, so earlier batches still resume.

    The one legacy normalisation of provenance texts (like :func:`legacy_status` for
    statuses): every pair of :data:`_LEGACY_PROVENANCE` is rewritten to today's text.
    A text written by the current version comes back unchanged.

    Parameters
    ----------
    provenance : str
        A ``result.json`` ``provenance`` (or a table's).

    Returns
    -------
    str
        The same settings as today's :meth:`provenance` methods word them.
    """
    for old, new in _LEGACY_PROVENANCE:
        provenance = provenance.replace(old, new)
    return provenance


def lts_rule_text(max_spread: float | None) -> str:
    """The LTS-mean rule as recorded with a point it accepted ("" without a rule)."""
    return "" if max_spread is None else f"spread <= {max_spread:g}"


def check_result(res: CaseResult, case: CfdCase, case_dir: Path,
                 averaging_label: str = "", lts_max_spread: float | None = None) -> None:
    """Refuse to reuse the finished case ``res`` (in ``case_dir``) for ``case`` where it
    belongs to a different batch: BatchError if lift, dp, case kind, numerical settings
    (provenance, read in today's wording by :func:`current_provenance`), geometry and gas
    (``identity``) or the time average (``averaging_label``,
    :meth:`rom.cfd.averaging.TimeAveraging.label`, "" without) differ, or an LTS mean's
    rule is not this batch's (``lts_max_spread``). What a result recorded before a field
    existed lacks is not checked."""
    problems = []
    if not math.isclose(res.lift_m, case.lift_m, rel_tol=1e-9):
        problems.append(f"lift {res.lift_m!r} m, this batch {case.lift_m!r} m")
    if not math.isclose(res.dp_pa, case.dp_pa, rel_tol=1e-9):
        problems.append(f"dp {res.dp_pa!r} Pa, this batch {case.dp_pa!r} Pa")
    kind = getattr(case, "kind", "")
    if res.kind and res.kind != kind:
        problems.append(f"case kind {res.kind!r}, this batch {kind!r}")
    ours = case_provenance(case)
    if res.provenance and current_provenance(res.provenance) != current_provenance(ours):
        problems.append(f"settings {res.provenance!r}, this batch {ours!r}")
    if res.identity and (ident := case_identity(case)) and res.identity != ident:
        problems.append(f"geometry or gas {res.identity}, this batch {ident}")
    if res.lts_mean and res.lts_rule and res.lts_rule != lts_rule_text(lts_max_spread):
        problems.append(f"an LTS mean at {res.lts_rule}, this batch "
                        f"{lts_rule_text(lts_max_spread) or 'no LTS-mean rule'}")
    if res.averaging and res.averaging != averaging_label:
        problems.append(f"{res.averaging!r}, this batch {averaging_label or 'no time average'!r}")
    if problems:
        raise BatchError(f"{case_dir / 'result.json'} belongs to a different batch ("
                         + "; ".join(problems) + "): use another --work folder or delete it")


def _keep_names(case_dir: Path) -> Iterator[Path]:
    """``<case>.unconverged``, ``<case>.unconverged.2``, ...: where earlier attempts go."""
    yield case_dir.with_name(case_dir.name + ".unconverged")
    yield from (case_dir.with_name(f"{case_dir.name}.unconverged.{k}") for k in count(2))


def keep_dirs(case_dir: Path) -> list[Path]:
    """Folders of earlier attempts of a case, oldest first (they are never removed)."""
    return list(takewhile(Path.exists, _keep_names(case_dir)))


def keep_dir(case_dir: Path) -> Path:
    """Where the current attempt of a case goes before a retry (never over an older one)."""
    return next(p for p in _keep_names(case_dir) if not p.exists())


def start_case(start: str) -> str:
    """The case a recorded start names: ``L03_dp01/time_average`` -> ``L03_dp01``."""
    return start.split("/")[0]


def starts_tried(res: CaseResult) -> list[str]:
    """Cases ``res`` and its recorded earlier attempts started from, in order, once each."""
    out: list[str] = []
    for name in (*res.tried_from, res.initial_from):
        if name and start_case(name) not in out:
            out.append(start_case(name))
    return out


def attempt_history(case_dir: Path, res: CaseResult) -> list[str]:
    """Case names every earlier attempt of ``res`` started from, oldest first.

    ``res.tried_from`` plus the starts recorded in the kept attempts
    (``<case>.unconverged*``), so that results written before ``tried_from`` existed, and
    cases ``--rerun-errors`` cleared, still never repeat a start.
    """
    names = [name for keep in keep_dirs(case_dir)
             if (old := read_result(keep)) is not None for name in starts_tried(old)]
    return list(dict.fromkeys([*names, *filter(None, map(start_case, res.tried_from))]))
