"""A batch's finished results kept apart from its case folders, to resume elsewhere.

A batch work folder (:mod:`rom.cfd.batch.records`) holds each case's OpenFOAM fields
beside its ``result.json``; the fields are large (the flapper3d cases: tens of MB each)
and live on the machine that ran them.  The results alone are what a table is assembled
from, and what a resumed batch skips.  :func:`save_results` copies every ``result.json``
of a work folder (also those of earlier attempts, ``<case>.unconverged*``, which keep a
retry from repeating a start, and of its mesh-study batches, ``mesh_res*/``) into a
small folder that can be kept under version control; :func:`restore_results` puts them
into a new work folder.  A batch resumed there runs only the points without a result;
a case that would continue from a restored point has no fields to map from and starts
from rest instead (:func:`start_fields`), and a retry passes over it to the next start
it may take.  A case folder that exists in the work folder without a result (a run
in progress, killed, or a retry's new attempt) is never restored into: its fields
belong to that run, not to the saved record (:func:`kept_here` lists those).  An
unreadable saved or work result (a merge conflict in a JSON file) does not stop the
others: they are copied, then the unreadable ones are named in a
:class:`~rom.cfd.batch.records.BatchError`.
"""

from __future__ import annotations

import filecmp
from pathlib import Path

from rom.atomic import atomic_path
from rom.cfd.batch.records import BatchError, CaseResult, fields_dir, read_result

__all__ = ["kept_here", "restore_results", "save_results", "start_fields"]

RESULT = "result.json"


def start_fields(case_dir: Path, res: CaseResult) -> Path | None:
    """:func:`rom.cfd.batch.records.fields_dir` if it holds a solution time (a numbered
    folder after 0), else None: a point restored without its fields is no start."""
    d = fields_dir(case_dir, res)
    return d if d.is_dir() and any(_is_solution_time(t) for t in d.iterdir()) else None


def _is_solution_time(path: Path) -> bool:
    try:
        return path.is_dir() and float(path.name) > 0
    except ValueError:
        return False


def _copy(src: Path, dst: Path) -> bool:
    if dst.exists() and filecmp.cmp(src, dst, shallow=False):
        return False
    dst.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(dst) as tmp:
        tmp.write_bytes(src.read_bytes())
    return True


def _result_files(folder: Path) -> tuple[list[Path], list[str]]:
    """The results of the batch in ``folder`` and of its mesh-study batches (``mesh_res*/``,
    :func:`rom.cfd.batch.mesh_study.mesh_study_dir`): the readable ones, and the errors
    of the unreadable (a layout too old to use is neither: that case runs again)."""
    found = sorted([*folder.glob(f"*/{RESULT}"), *folder.glob(f"mesh_res*/*/{RESULT}")])
    ok, bad = [], []
    for f in found:
        try:
            if read_result(f.parent) is not None:
                ok.append(f)
        except BatchError as exc:
            bad.append(str(exc))
        except FileNotFoundError:  # a retry renamed its folder meanwhile: the next save
            pass
    return ok, bad


def _copy_present(src: Path, dst: Path) -> bool:
    """:func:`_copy`, False where ``src`` vanished since it was listed (a study batch
    beside the table's renamed the case for a retry; the next save takes it)."""
    try:
        return _copy(src, dst)
    except FileNotFoundError:
        if src.exists():
            raise
        return False


def _raise_unreadable(bad: list[str], done: str) -> None:
    if bad:
        raise BatchError(f"{done}; {len(bad)} result(s) not readable: " + "; ".join(bad))


def save_results(work_dir: Path, dest: Path) -> int:
    """Copy every readable ``result.json`` of ``work_dir`` to ``dest/<case>/result.json``
    (atomically, changed files only); returns how many were written.

    Raises
    ------
    FileNotFoundError
        If ``work_dir`` is not a folder.
    BatchError
        Naming the unreadable results of ``work_dir``, after the others were saved.
    """
    if not work_dir.is_dir():
        raise FileNotFoundError(f"batch work folder {work_dir}: not a folder")
    ok, bad = _result_files(work_dir)
    n = sum(_copy_present(f, dest / f.relative_to(work_dir)) for f in ok)
    _raise_unreadable(bad, f"saved {n} changed result(s) to {dest}")
    return n


def kept_here(src: Path, work_dir: Path) -> list[str]:
    """The saved results of ``src`` that :func:`restore_results` leaves out: their case
    folder exists in ``work_dir`` without a result (run here, running, or killed), so
    that case runs again here (relative paths, e.g. ``L05_dp02``)."""
    if not src.is_dir():
        return []
    out = []
    for f in _result_files(src)[0]:
        dst = work_dir / f.relative_to(src)
        if not dst.exists() and dst.parent.is_dir():
            out.append(str(dst.parent.relative_to(work_dir)))
    return out


def restore_results(src: Path, work_dir: Path) -> int:
    """Copy the saved results of ``src`` into ``work_dir`` where the case has no folder
    yet (a result there is never replaced; nor is a folder without one, which holds a
    run's own fields: :func:`kept_here`); returns how many.

    Raises
    ------
    FileNotFoundError
        If ``src`` is not a folder.
    BatchError
        Naming the unreadable saved results, after the others were restored.
    """
    if not src.is_dir():
        raise FileNotFoundError(f"saved batch results {src}: not a folder")
    ok, bad = _result_files(src)
    n = 0
    for f in ok:
        dst = work_dir / f.relative_to(src)
        if not dst.parent.exists():
            n += _copy(f, dst)
    _raise_unreadable(bad, f"restored {n} result(s) from {src}")
    return n
