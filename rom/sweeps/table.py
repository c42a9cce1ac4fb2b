"""The sweep's output: one table, a row per scene, as HDF5 or Parquet, and its journal.

Columns, in order: ``index`` (the row's place in the plan), ``key`` (hash of its complete
scene), ``scene`` (as named), ``overrides`` (JSON object), one column per key the
rows override (its value: float where every value is a number, else the value as
JSON text; NaN or "" where a row does not set it), the figures of
:data:`rom.sweeps.worker.FIGURES`, ``status`` ("ok" or "failed"), ``error`` and
``worker``.  Only finished rows are in the table, in plan order.

The file (by its suffix: ``.h5``/``.hdf5`` through h5py, ``.parquet`` through pyarrow)
is replaced atomically (:mod:`rom.atomic`) from time to time and at the end.  Between
those writes every finished row is appended to a journal beside it,
``OUT.partial.jsonl`` (flushed and fsynced per row), so a killed sweep loses only the
scenes that were running; a rerun reads both, and the journal is removed once the
complete table is written.  The file records the plan's fingerprint: a rerun with a
different plan is refused (:func:`check_plan`), never merged.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rom import __version__
from rom.atomic import atomic_path
from rom.sweeps.plan import SweepError, SweepRow
from rom.sweeps.worker import FIGURES

__all__ = ["SCHEMA_VERSION", "SweepTable", "check_out_file", "columns", "journal_path",
           "read_table_rows"]

SCHEMA_VERSION = 3  # 2: energy_residual_rel; 3: open_at_end
FORMAT = "flapper-sweep"
SUFFIXES = {".h5": "hdf5", ".hdf5": "hdf5", ".parquet": "parquet"}
_INT_COLUMNS = {"index", "open_at_end", "impacts", "seat_impacts", "retainer_impacts",
                "n_steps", "n_intervals"}
_TEXT_COLUMNS = {"key", "scene", "overrides", "phases", "status", "error", "worker"}


def check_out_file(out: str | Path) -> tuple[Path, str]:
    """The output file and its format; refused before any work when it cannot be written.

    Raises
    ------
    SweepError
        Unknown suffix, a folder, Parquet without pyarrow, or a folder that cannot be
        written.
    """
    from rom.output_paths import check_file_target

    p = Path(out)
    fmt = SUFFIXES.get(p.suffix.lower())
    if fmt is None:
        raise SweepError(f"--out {str(p)!r}: allowed a file ending in "
                         f"{', '.join(SUFFIXES)} (HDF5 or Parquet)")
    if fmt == "parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise SweepError(f"--out {str(p)!r}: Parquet needs pyarrow (pip install "
                             "pyarrow), or write HDF5 (.h5)") from None
    check_file_target(p, "--out")
    return p, fmt


def journal_path(out: Path) -> Path:
    """The journal of finished rows beside the table."""
    return out.with_name(out.name + ".partial.jsonl")


def input_keys(rows: Sequence[SweepRow]) -> list[str]:
    """The keys any row overrides, in order of first appearance."""
    keys: dict[str, None] = {}
    for r in rows:
        for k, _ in r.overrides:
            keys.setdefault(k)
    return list(keys)


def _numeric(values: list[Any]) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)


def columns(plan: Sequence[SweepRow], done: Sequence[dict[str, Any]]
            ) -> dict[str, list[Any]]:
    """The table's columns (name -> values, finished rows in plan order)."""
    by_index = {r.index: r for r in plan}
    done = sorted(done, key=lambda d: int(d["index"]))
    out: dict[str, list[Any]] = {
        "index": [int(d["index"]) for d in done],
        "key": [str(d["key"]) for d in done],
        "scene": [by_index[int(d["index"])].scene_ref for d in done],
        "overrides": [by_index[int(d["index"])].overrides_json() for d in done],
    }
    for k in input_keys(plan):
        vals = [dict(r.overrides).get(k) for r in plan if k in dict(r.overrides)]
        numeric = _numeric(vals)
        col = []
        for d in done:
            ov = dict(by_index[int(d["index"])].overrides)
            if k not in ov:
                col.append(math.nan if numeric else "")
            else:
                col.append(float(ov[k]) if numeric else json.dumps(ov[k]))
        out[k] = col
    for c in (*FIGURES, "status", "error", "worker"):
        if c in _INT_COLUMNS:
            out[c] = [int(d[c]) for d in done]
        elif c in _TEXT_COLUMNS:
            out[c] = [str(d[c]) for d in done]
        else:
            out[c] = [float(d[c]) for d in done]
    return out


class SweepTable:
    """The output file of one plan: finished rows, the journal, the atomic writes."""

    def __init__(self, out: str | Path, plan: Sequence[SweepRow], fingerprint: str) -> None:
        self.path, self.fmt = check_out_file(out)
        self.plan = list(plan)
        self.fingerprint = fingerprint
        self.journal = journal_path(self.path)
        self.rows: dict[int, dict[str, Any]] = {}
        self._fh: Any = None

    def attrs(self) -> dict[str, Any]:
        return {"format": FORMAT, "schema_version": SCHEMA_VERSION,
                "plan_fingerprint": self.fingerprint, "n_rows_planned": len(self.plan),
                "flapper_version": __version__,
                "input_keys": json.dumps(input_keys(self.plan))}

    def load(self) -> int:
        """Read what an earlier run of this plan finished; returns how many rows.

        Raises
        ------
        SweepError
            The file or journal holds another plan, or is not a sweep table.
        """
        keys = {r.index: r.key for r in self.plan}
        if self.path.exists():
            attrs, rows = read_table_rows(self.path)
            check_plan(self.path, attrs.get("plan_fingerprint"), self.fingerprint)
            self.rows.update({int(d["index"]): d for d in rows})
        if self.journal.exists():
            data = self.journal.read_bytes()
            # a killed run may have torn its last line: cut it off (that row reruns), so
            # that the rows appended now start on a line of their own
            whole = data[:data.rfind(b"\n") + 1]
            if len(whole) != len(data):
                os.truncate(self.journal, len(whole))
            lines = whole.decode().splitlines()
            if not lines:  # killed before its header was complete: no rows in it
                self.journal.unlink()
                lines = []
            head = json.loads(lines[0]) if lines else {"plan_fingerprint": self.fingerprint}
            check_plan(self.journal, head.get("plan_fingerprint"), self.fingerprint)
            for line in lines[1:]:
                d = json.loads(line)
                self.rows[int(d["index"])] = d
        for i, d in self.rows.items():
            if keys.get(i) != d["key"]:  # cannot happen with an equal fingerprint
                raise SweepError(f"{self.path}: row {i} is of another scene; remove the file")
        return len(self.rows)

    def add(self, row: dict[str, Any]) -> None:
        """Keep a finished row and append it to the journal (flushed to disk)."""
        self.rows[int(row["index"])] = row
        if self._fh is None:
            new = not self.journal.exists()
            self._fh = open(self.journal, "a")  # noqa: SIM115 - held for the whole sweep
            if new:
                self._fh.write(json.dumps({"plan_fingerprint": self.fingerprint}) + "\n")
        self._fh.write(json.dumps(row) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def table_rows(self) -> list[dict[str, Any]]:
        """The finished rows as the table holds them (every column), in plan order."""
        cols = columns(self.plan, list(self.rows.values()))
        return [{k: v[i] for k, v in cols.items()} for i in range(len(cols["index"]))]

    def write(self, *, final: bool = False) -> Path:
        """Replace the table with every finished row; ``final`` also drops the journal."""
        cols = columns(self.plan, list(self.rows.values()))
        with atomic_path(self.path) as tmp:
            if self.fmt == "hdf5":
                _write_hdf5(tmp, cols, self.attrs())
            else:
                _write_parquet(tmp, cols, self.attrs())
        if final:
            self.close()
            self.journal.unlink(missing_ok=True)
        return self.path

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def check_plan(path: Path, found: Any, expected: str) -> None:
    """Refuse a file of another plan (a changed grid, list or base scene)."""
    if found != expected:
        raise SweepError(
            f"{path} holds a sweep of another plan (fingerprint {found!r}, this one "
            f"{expected!r}: the grid, the list, a scene or a file a scene reads, its table, "
            "changed). A sweep file is only resumed by the same sweep; choose another "
            "--out, or remove the file (and "
            f"{journal_path(path) if path.suffix != '.jsonl' else path}) to start again")


def _write_hdf5(tmp: Path, cols: dict[str, list[Any]], attrs: dict[str, Any]) -> None:
    import h5py
    import numpy as np

    with h5py.File(tmp, "w") as f:
        for k, v in attrs.items():
            f.attrs[k] = v
        g = f.create_group("rows")
        g.attrs["columns"] = json.dumps(list(cols))
        for name, values in cols.items():
            if values and isinstance(values[0], str) or (not values and name in _TEXT_COLUMNS):
                g.create_dataset(name, data=np.array(values, dtype=object),
                                 dtype=h5py.string_dtype("utf-8"))
            elif name in _INT_COLUMNS:
                g.create_dataset(name, data=np.array(values, dtype=np.int64))
            else:
                g.create_dataset(name, data=np.array(values, dtype=np.float64))


def _write_parquet(tmp: Path, cols: dict[str, list[Any]], attrs: dict[str, Any]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table(cols)
    meta = {FORMAT.encode(): json.dumps(attrs).encode()}
    pq.write_table(table.replace_schema_metadata(meta), tmp)


def read_table_rows(path: str | Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """A sweep table's attributes and rows (each row a dict of column -> value).

    Raises
    ------
    SweepError
        Not a sweep table of a known schema version.
    """
    p = Path(path)
    fmt = SUFFIXES.get(p.suffix.lower())
    try:
        if fmt == "parquet":
            import pyarrow.parquet as pq

            t = pq.read_table(p)
            raw = (t.schema.metadata or {}).get(FORMAT.encode())
            attrs = json.loads(raw) if raw else {}
            cols = t.to_pydict()
        else:
            import h5py

            with h5py.File(p, "r") as f:
                attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in f.attrs.items()}
                g = f["rows"]
                names = json.loads(g.attrs["columns"])
                cols = {n: [x.decode() if isinstance(x, bytes) else x.item()
                            for x in g[n][()]] for n in names}
    except (OSError, KeyError, ValueError) as exc:
        raise SweepError(f"{p}: not a readable sweep table ({exc})") from None
    if attrs.get("format") != FORMAT or attrs.get("schema_version") != SCHEMA_VERSION:
        raise SweepError(f"{p}: not a sweep table of schema version {SCHEMA_VERSION} "
                         f"(format {attrs.get('format')!r}, version "
                         f"{attrs.get('schema_version')!r})")
    n = len(cols.get("index", []))
    return attrs, [{k: v[i] for k, v in cols.items()} for i in range(n)]
