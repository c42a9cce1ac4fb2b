"""What a sweep runs: rows of scenes from a grid of keys and/or a list file, validated.

A row is a scene (a shipped name or a TOML file; the sweep's base scene when none is
named) and a set of overrides (the dotted keys of ``--set``).  ``--grid KEY=V1,V2,...``
options give the product of their values; a list file gives rows one per line; with
both, every list row is combined with every grid point.  Every row is loaded and
validated through :mod:`rom.scene` before anything runs, so a bad key or value stops
the sweep at once with a message naming the row, the key, the value and what is
allowed.

A row's identity (:attr:`SweepRow.key`) is a hash of its complete, validated scene
(every key with its default filled in), so a finished row is recognised on a rerun
whatever way it was spelled; the plan's identity (:func:`plan_fingerprint`) is the
ordered list of those hashes.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import shlex
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rom.scene import Scene, SceneError, load_scene, parse_override

__all__ = ["SweepError", "SweepRow", "build_rows", "parse_grid", "plan_fingerprint",
           "read_list_file"]


class SweepError(ValueError):
    """A sweep option, list file or output file is not allowed (nothing has run)."""


@dataclass(frozen=True)
class RowSpec:
    """One row as asked for, before validation.

    Attributes
    ----------
    scene : str or None
        Shipped scene name or TOML file; None for the sweep's base scene.
    overrides : tuple of (str, value)
        Dotted keys and their values, in the order given.
    origin : str
        Where the row came from, for messages (``"grid point 3"``, ``"runs.txt:4"``).
    """

    scene: str | None
    overrides: tuple[tuple[str, Any], ...]
    origin: str


@dataclass(frozen=True)
class SweepRow:
    """One validated row of a sweep.

    Attributes
    ----------
    index : int
        Position in the plan (the output table's order).
    scene_ref : str
        The scene as named (base scene, shipped name or file).
    overrides : tuple of (str, value)
        The row's overrides on that scene.
    scene : Scene
        The validated scene the row runs.
    key : str
        Hash of the complete scene (:func:`scene_key`): the row's identity on a rerun.
    """

    index: int
    scene_ref: str
    overrides: tuple[tuple[str, Any], ...]
    scene: Scene
    key: str

    def overrides_json(self) -> str:
        """The overrides as a JSON object (the table's ``overrides`` column)."""
        return json.dumps(dict(self.overrides), sort_keys=True)


def parse_grid(items: Sequence[str] | Mapping[str, Sequence[Any]] | None
               ) -> list[tuple[str, list[Any]]]:
    """Grid axes from ``KEY=V1,V2,...`` texts (values in TOML syntax) or a mapping.

    Raises
    ------
    SweepError
        An item without ``=``, with no value, or a key given twice.
    """
    if not items:
        return []
    if isinstance(items, Mapping):
        pairs = [(str(k), list(v) if isinstance(v, list | tuple) else [v])
                 for k, v in items.items()]
    else:
        pairs = []
        for text in items:
            if "=" not in text:
                raise SweepError(f"--grid {text!r}: expected KEY=V1,V2,..., e.g. "
                                 "source.test_pressure_bar=30,60,120")
            key, raw = text.split("=", 1)
            items_ = raw.split(",")
            if raw.strip() and any(v.strip() == "" for v in items_):
                raise SweepError(f"--grid {text!r}: an empty value between commas; allowed "
                                 "comma-separated values, e.g. 30,60,120")
            values = [parse_override(f"{key}={v}")[1] for v in items_ if v.strip() != ""]
            pairs.append((key.strip(), values))
    seen: set[str] = set()
    for key, values in pairs:
        if not values:
            raise SweepError(f"--grid {key}=: allowed one or more comma-separated values")
        if key in seen:
            raise SweepError(f"--grid {key}: given twice; allowed once per key, with all "
                             "its values")
        seen.add(key)
    return pairs


def read_list_file(path: str | Path) -> list[RowSpec]:
    """Rows of a list file: one per line, ``[SCENE] [KEY=VALUE ...]``.

    A line's first word is a scene (a shipped name or a TOML file, relative to the list
    file's folder) unless it holds ``=``; the words after it are overrides (quote a value
    with spaces, as in a shell).  A line of overrides only runs the sweep's base scene.
    Blank lines and lines starting with ``#`` are skipped.

    Raises
    ------
    SweepError
        The file cannot be read, has no rows, or a line cannot be split into words.
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise SweepError(f"--list {str(p)!r}: cannot be read ({exc.strerror})") from None
    rows = []
    for n, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        try:
            words = shlex.split(line, comments=True)
        except ValueError as exc:
            raise SweepError(f"{p.name}:{n}: {exc}: {line!r}") from None
        scene: str | None = None
        if words and "=" not in words[0]:
            scene = words.pop(0)
            cand = p.parent / scene
            if Path(scene).suffix == ".toml" and not Path(scene).is_absolute():
                scene = str(cand.resolve())
        overrides = tuple(parse_override(w) for w in words)
        twice = sorted({k for k, _ in overrides if [o[0] for o in overrides].count(k) > 1})
        if twice:
            raise SweepError(f"{p.name}:{n}: {twice[0]} is set twice; allowed once per line")
        rows.append(RowSpec(scene, overrides, f"{p.name}:{n}"))
    if not rows:
        raise SweepError(f"--list {str(p)!r}: no rows (one scene or KEY=VALUE set per line)")
    return rows


def expand(grid: list[tuple[str, list[Any]]], listed: Sequence[RowSpec] | None
           ) -> list[RowSpec]:
    """Every list row (or the base scene alone) with every point of the grid's product."""
    bases = list(listed) if listed else [RowSpec(None, (), "")]
    keys = [k for k, _ in grid]
    points = list(itertools.product(*(v for _, v in grid))) if grid else [()]
    out = []
    for b in bases:
        both = sorted({k for k, _ in b.overrides} & set(keys))
        if both:
            raise SweepError(f"{b.origin}: {both[0]} is set by the list row and by --grid; "
                             "allowed in one of them")
    for b, point in itertools.product(bases, points):
        where = [b.origin] if b.origin else []
        if grid:
            where.append(", ".join(f"{k}={v!r}" for k, v in zip(keys, point, strict=True)))
        out.append(RowSpec(b.scene, (*b.overrides, *zip(keys, point, strict=True)),
                           "; ".join(where) or "the base scene"))
    return out


@functools.lru_cache(maxsize=256)
def _file_sha256(path: str, mtime_ns: int, size: int) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def input_file_hashes(scene: Scene) -> dict[str, str]:
    """sha256 of the files the scene reads (its table; a prescribed source's CSV), by key;
    a file that does not exist is left out (the row's checks refuse it)."""
    files = {"tables.file": scene.tables_path()}
    if scene.source.kind == "prescribed":
        from rom.sources.prescribed import prescribed_csv_path

        files["source.csv"] = prescribed_csv_path(scene)
    out = {}
    for key, path in files.items():
        try:  # not a readable file: the row's checks refuse it with its key named
            st = path.stat()
            out[key] = _file_sha256(str(path.resolve()), st.st_mtime_ns, st.st_size)
        except OSError:
            continue
    return out


def scene_key(scene: Scene) -> str:
    """Hash of the complete scene: every key, defaults filled in, and the content of the
    files it reads (16 hex digits). With the files' content, a sweep resumed after its
    table was rebuilt in place is another sweep (refused) instead of keeping the old
    table's rows beside new ones."""
    data = scene.to_dict()
    data["base_dir"] = str(scene.base_dir)
    data["input_files_sha256"] = input_file_hashes(scene)
    text = json.dumps(data, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def build_rows(scene: str | Path | None, specs: Sequence[RowSpec]) -> list[SweepRow]:
    """Load and validate every row; the first bad one raises, naming row, key and value.

    Parameters
    ----------
    scene : str or Path or None
        The base scene (rows that name none run it); default ``discharge-60bar``.
    specs : sequence of RowSpec
        From :func:`expand`.

    Raises
    ------
    SceneError
        ``sweep row N (ORIGIN): ...`` with the scene module's message (key, value,
        what is allowed).
    SweepError
        No rows, or two rows that are the same scene.
    """
    if not specs:
        raise SweepError("the sweep has no rows: give --grid KEY=V1,V2,... or --list FILE")
    base = str(scene) if scene is not None else None
    rows: list[SweepRow] = []
    seen: dict[str, int] = {}
    for i, spec in enumerate(specs):
        ref = spec.scene if spec.scene is not None else base
        try:
            sc = load_scene(ref, dict(spec.overrides))
        except SceneError as exc:
            raise SceneError(f"sweep row {i} ({spec.origin}): {exc}") from None
        key = scene_key(sc)
        if key in seen:
            raise SweepError(f"sweep row {i} ({spec.origin}) is the same scene as row "
                             f"{seen[key]}: allowed each scene once")
        seen[key] = i
        rows.append(SweepRow(i, ref or sc.name, spec.overrides, sc, key))
    return rows


def plan_fingerprint(rows: Sequence[SweepRow]) -> str:
    """Identity of a plan: the hash of its rows' keys in order (16 hex digits)."""
    return hashlib.sha256("\n".join(r.key for r in rows).encode()).hexdigest()[:16]
