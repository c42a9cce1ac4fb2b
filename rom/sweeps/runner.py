"""Running a sweep: every row on all cores (or a Dask cluster), resumable.

``jobs = 1`` runs the rows in this process; more jobs run them in a pool of worker
processes (forked from a forkserver that imported the rows' modules once, or spawned
where there is no forkserver: :func:`pool_context`; each warmed once by
:func:`rom.sweeps.worker.warm_up`: one compilation or cache load of the kernel per
worker); ``scheduler`` sends them to the workers of a Dask distributed cluster instead
(each warmed once through ``Client.run``), with nothing else changed.  Rows finish in
any order; the table keeps plan order (:mod:`rom.sweeps.table`).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Generator, Mapping, Sequence
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rom.errors import SolveFailed, ToolMissing
from rom.scene import Scene
from rom.sweeps.plan import (
    SweepError,
    SweepRow,
    build_rows,
    expand,
    parse_grid,
    plan_fingerprint,
    read_list_file,
)
from rom.sweeps.table import SweepTable, check_out_file

__all__ = ["SweepOutput", "check_jobs", "default_jobs", "plan_sweep", "run_rows", "sweep"]

#: what an executor yields per row: the row, its result (None if its worker died), why
_Rows = Generator[tuple[SweepRow, dict[str, Any] | None, str], None, None]

#: seconds to wait for a Dask scheduler to answer
CONNECT_TIMEOUT_S = 30.0
#: seconds between rewrites of the table while a sweep runs (the journal holds every
#: finished row in between)
WRITE_EVERY_S = 10.0


@dataclass(frozen=True)
class SweepOutput:
    """What :func:`sweep` produced.

    Attributes
    ----------
    out : Path
        The table written.
    rows : tuple of dict
        Every finished row of the plan, in plan order, as the table holds it (column ->
        value: :mod:`rom.sweeps.table`).
    n_planned, n_ran, n_resumed, n_failed : int
        Rows in the plan; run now; found finished in ``out`` and not run again; with
        ``status = "failed"`` (of all finished rows).
    elapsed_s : float
        Wall time of running the rows now (workers' start and warm-up included).
    write_s : float
        Of that, the time spent writing the journal and the table.
    ran : tuple of int
        The indices of the rows run now.
    """

    out: Path
    rows: tuple[dict[str, Any], ...]
    n_planned: int
    n_ran: int
    n_resumed: int
    n_failed: int
    elapsed_s: float
    write_s: float
    ran: tuple[int, ...] = ()

    @property
    def scenes_per_s(self) -> float:
        """Rows run now per second of :attr:`elapsed_s` (NaN when none ran)."""
        return self.n_ran / self.elapsed_s if self.n_ran and self.elapsed_s > 0 else math.nan


def default_jobs() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def check_jobs(jobs: int | None) -> int:
    """The number of worker processes: ``jobs``, or every core for None.

    Raises
    ------
    SweepError
        Not an integer >= 1.
    """
    if jobs is None:
        return default_jobs()
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise SweepError(f"--jobs {jobs!r}: allowed an integer >= 1")
    return jobs


def check_rows(rows: Sequence[SweepRow]) -> None:
    """What ``rom.api.check_scene`` checks (table, fluid, modes, source range), for every
    row before anything runs, cached over rows whose inputs for it are equal: a bad row
    past the first ran and became a failed row (review finding).

    Raises
    ------
    SceneError, rom.tables.TableError
        ``sweep row N: ...`` with the check's message (key, value, what is allowed).
    """
    from rom.scene import SceneError
    from rom.sweeps.setup_cache import SetupCache
    from rom.tables.schema import TableError

    cache = SetupCache()
    for row in rows:
        try:
            cache.check(row.scene)
        except (SceneError, TableError) as exc:
            raise type(exc)(f"sweep row {row.index} ({row.scene_ref}, overrides "
                            f"{row.overrides_json()}): {exc}") from None


def plan_sweep(scene: Scene | str | Path | None = None, *,
               grid: Mapping[str, Sequence[Any]] | Sequence[str] | None = None,
               list_file: str | Path | None = None,
               override_sets: Sequence[Mapping[str, Any]] | None = None) -> list[SweepRow]:
    """The validated rows of a sweep (see :func:`sweep`); runs nothing.

    Raises
    ------
    SceneError, SweepError
        A bad key or value (naming the row, key, value and what is allowed), a bad
        grid or list file, or no rows.
    """
    from rom.sweeps.plan import RowSpec

    listed = read_list_file(list_file) if list_file is not None else []
    listed += [RowSpec(None, tuple(s.items()), f"override set {i}")
               for i, s in enumerate(override_sets or ())]
    if isinstance(scene, Scene):
        # a Scene object: its own keys are the base; rows add their overrides to it
        base_changes = scene
        specs = expand(parse_grid(grid), listed)
        rows = []
        for i, spec in enumerate(specs):
            if spec.scene is not None:
                raise SweepError(f"sweep row {i} ({spec.origin}) names a scene file; with a "
                                 "Scene object as the base give override sets only")
            sc = base_changes.with_changes(dict(spec.overrides)) if spec.overrides else scene
            rows.append(SweepRow(i, scene.name, spec.overrides, sc, _key(sc)))
        return rows
    return build_rows(scene, expand(parse_grid(grid), listed))


def _key(scene: Scene) -> str:
    from rom.sweeps.plan import scene_key

    return scene_key(scene)


def _nothing() -> _Rows:
    yield from ()


def _local(rows: list[SweepRow]) -> _Rows:
    from rom.sweeps.worker import run_row, warm_up

    warm_up(rows[0].scene)
    for r in rows:
        yield r, run_row(r.index, r.key, r.scene), ""


#: what the pool's forkserver imports once, so that every worker forked from it starts
#: with them: a spawned worker imported them itself (numpy, numba, scipy.linalg, h5py:
#: about 0.5 s of CPU a worker, 1.0 of the 8.0 s of CPU of 16 default-scene rows on 2
#: jobs)
PRELOAD = ("rom.sweeps.worker", "rom.results.summary", "rom.transient.simulate",
           "rom.transient.expint")


def pool_context() -> Any:
    """The multiprocessing context of the local pool.

    ``forkserver`` where the platform has it (Linux, macOS): a single-threaded server
    process, started on the first pool of this process, imports :data:`PRELOAD` and
    forks every worker from itself, so workers start with those modules and no copy
    of this process's threads (``fork`` would copy a process that may run threads:
    tqdm's monitor, a notebook's, a Dask client's). Elsewhere ``spawn``. The workers
    take this process's environment when the pool starts
    (:func:`rom.sweeps.worker.adopt_environment`).
    """
    import multiprocessing

    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(list(PRELOAD))  # no effect once the server runs
        return ctx
    return multiprocessing.get_context("spawn")


def _pool(rows: list[SweepRow], jobs: int) -> _Rows:
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from rom.sweeps.worker import run_row, start_worker

    with ProcessPoolExecutor(max_workers=jobs, mp_context=pool_context(),
                             initializer=start_worker,
                             initargs=(rows[0].scene, dict(os.environ))) as ex:
        futs = {ex.submit(run_row, r.index, r.key, r.scene): r for r in rows}
        try:
            for fut in as_completed(futs):
                try:
                    yield futs[fut], fut.result(), ""
                except Exception as exc:  # noqa: BLE001 - the worker process died
                    yield futs[fut], None, f"{type(exc).__name__}: {exc}"
        finally:
            ex.shutdown(wait=True, cancel_futures=True)


def _dask(rows: list[SweepRow], address: str) -> _Rows:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ToolMissing("--scheduler: needs Dask distributed (pip install "
                          "'flapper-rom[cluster]')") from None
    from rom.sweeps.worker import run_row, warm_up

    try:
        client = Client(address, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError) as exc:
        raise SweepError(f"--scheduler {address!r}: no Dask scheduler answers there "
                         f"({exc}); allowed the address of a running scheduler, e.g. "
                         "tcp://HOST:8786") from None
    try:
        try:
            client.run(warm_up, rows[0].scene)  # once on every worker now connected
        except ImportError as exc:
            raise ToolMissing(f"--scheduler {address!r}: the Dask workers cannot import "
                              f"flapper-rom ({exc}); install it on them") from None
        futs = {client.submit(run_row, r.index, r.key, r.scene, pure=False,
                              key=f"flapper-sweep-{r.key}"): r for r in rows}
        for fut in as_completed(futs):
            try:
                yield futs[fut], fut.result(), ""
            except Exception as exc:  # noqa: BLE001 - a worker died (run_row catches the rest)
                yield futs[fut], None, f"{type(exc).__name__}: {exc}"
    finally:
        client.close()


def run_rows(rows: Sequence[SweepRow], out: str | Path, *, jobs: int | None = None,
             scheduler: str | None = None, progress: bool = True,
             rerun_failed: bool = False) -> SweepOutput:
    """Run (or resume) validated rows into ``out``; see :func:`sweep`."""
    from tqdm import tqdm

    jobs = check_jobs(jobs)
    rows = list(rows)
    table = SweepTable(out, rows, plan_fingerprint(rows))
    table.load()
    if rerun_failed:
        table.rows = {i: d for i, d in table.rows.items() if d["status"] == "ok"}
    pending = [r for r in rows if r.index not in table.rows]
    n_resumed = len(rows) - len(pending)
    bar = tqdm(total=len(rows), initial=n_resumed, desc="scenes", unit="scene",
               disable=not progress)
    lost: list[str] = []
    n_bad = 0
    t0 = time.perf_counter()
    write_s = 0.0
    last_write = t0
    it: _Rows = _nothing()
    if pending:
        it = (_dask(pending, scheduler) if scheduler is not None
              else _local(pending) if jobs == 1 or len(pending) == 1
              else _pool(pending, min(jobs, len(pending))))
    try:
        with closing(it):  # an interrupt stops the workers (cancels what has not started)
            for r, row, died in it:
                if row is None:
                    lost.append(f"row {r.index}: {died}")
                    continue
                tw = time.perf_counter()
                table.add(row)
                if tw - last_write > WRITE_EVERY_S:
                    table.write()
                    last_write = time.perf_counter()
                write_s += time.perf_counter() - tw
                bar.update(1)
                if row["status"] != "ok":
                    n_bad += 1
                    bar.set_postfix_str(f"{n_bad} failed")
                    bar.write(f"  row {r.index} ({r.overrides_json()}) failed: {row['error']}")
    finally:
        bar.close()
        tw = time.perf_counter()
        table.write(final=not lost and len(table.rows) == len(rows))
        table.close()
        write_s += time.perf_counter() - tw
    elapsed = time.perf_counter() - t0
    if lost:
        raise SolveFailed(f"{len(lost)} of {len(pending)} scenes did not finish: their worker "
                          f"died ({lost[0]}); the finished rows are in {table.path}: run the "
                          "same sweep again to resume")
    done = tuple(table.table_rows())
    return SweepOutput(table.path, done, len(rows), len(pending), n_resumed,
                       sum(1 for d in done if d["status"] != "ok"), elapsed, write_s,
                       tuple(r.index for r in pending))


def sweep(scene: Scene | str | Path | None = None, *,
          grid: Mapping[str, Sequence[Any]] | Sequence[str] | None = None,
          list_file: str | Path | None = None,
          override_sets: Sequence[Mapping[str, Any]] | None = None,
          out: str | Path, jobs: int | None = None, scheduler: str | None = None,
          progress: bool = True, rerun_failed: bool = False) -> SweepOutput:
    """Run many scenes into one table (``flapper sweep``).

    The rows are the product of the ``grid`` values, each combined with every row of
    ``list_file`` and ``override_sets`` when given (:mod:`rom.sweeps.plan`).  All rows are
    validated before any runs.  Rerunning with the same ``out`` skips the rows it
    finished (also those of a killed run: :mod:`rom.sweeps.table`); a different plan
    with the same ``out`` is refused.

    Parameters
    ----------
    scene : Scene, str or Path, optional
        The base scene (a shipped name or TOML file; default ``discharge-60bar``).
    grid : mapping of key to values, or list of "KEY=V1,V2,..."
        Scene keys (as for ``--set``) and their values; the rows are their product.
    list_file : str or Path, optional
        One row per line: ``[SCENE] [KEY=VALUE ...]``
        (:func:`rom.sweeps.plan.read_list_file`).
    override_sets : sequence of mapping, optional
        Rows as override mappings on the base scene.
    out : str or Path
        The table: ``.h5``/``.hdf5`` (HDF5) or ``.parquet`` (needs pyarrow).
    jobs : int, optional
        Worker processes (default: every core this process may use); ignored with
        ``scheduler``, whose workers set the parallelism.
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://HOST:8786``): run the rows on
        its workers (they need flapper-rom installed).
    progress : bool
        Show a progress bar.
    rerun_failed : bool
        Run again the rows an earlier run finished with ``status = "failed"``.

    Returns
    -------
    SweepOutput
        A failed scene is a row with ``status = "failed"`` and its error
        (``n_failed`` counts them); the other rows are kept.

    Raises
    ------
    SceneError, SweepError
        Before anything runs: a bad key or value, grid, list, output file or option.
    rom.errors.SolveFailed
        A worker process died: the rows it held did not finish (the others are written;
        rerun to resume).
    """
    check_out_file(out)
    check_jobs(jobs)
    rows = plan_sweep(scene, grid=grid, list_file=list_file, override_sets=override_sets)
    check_rows(rows)
    return run_rows(rows, out, jobs=jobs, scheduler=scheduler, progress=progress,
                    rerun_failed=rerun_failed)
