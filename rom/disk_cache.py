"""On-disk cache of expensive, deterministic set-up (gas tables, equation-of-state states).

A run of the default scene used to spend most of its time making the same gas tables
from CoolProp (about 1.4e4 flashes) and importing CoolProp to do it. Those tables are
a pure function of a few numbers, the code that builds them and the libraries it
calls, so they are kept on disk under a key made of all of these: ``kind`` (which
builder), the builder's ``fields`` (fluid, temperature, pressure range, grid ...), a
hash of the builder's source files (a changed builder never reuses a stale entry) and
the versions of the libraries it names (CoolProp, ...), plus the platform.

Where: ``$FLAPPER_CACHE_DIR`` if set, else platformdirs' user cache folder for
``flapper-rom`` if platformdirs is installed, else ``$XDG_CACHE_HOME/flapper-rom`` or
``~/.cache/flapper-rom``; entries in its ``data/`` folder, one ``.npz`` file each,
named by a hash of the key.

Trust: nothing in a file is believed. An entry is used only if it opens as a plain
``.npz`` (no pickles), its recorded key equals the requested key character for
character, and a SHA-256 over every stored value matches the one recorded; anything
else (truncated, corrupt, another key's file, another format) is ignored and the
value rebuilt and written again. Writes are atomic (:mod:`rom.atomic`), so a reader
never sees half a file; a cache that cannot be written (read-only home, full disk)
only costs the rebuild, it never fails a run.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
import math
import os
import platform
import sys
from collections.abc import Callable, Iterable, Mapping
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from rom.atomic import atomic_path

__all__ = ["CACHE_ENV", "FORMAT", "Value", "cache_root", "cached", "clear", "entries",
           "entry_path", "key_of", "load", "source_digest", "store"]

CACHE_ENV = "FLAPPER_CACHE_DIR"
"""Environment variable naming the cache folder (overrides the user cache folder)."""
FORMAT = 1
"""Layout of an entry; part of every key, so a new layout never reads an old file."""

Value = np.ndarray | float | int | str
"""What an entry holds per name: an array (any numeric dtype), a number or a text."""
KeyField = str | int | float | bool

_PACKAGE_DIR = Path(__file__).resolve().parent
_META = "__meta__"


def cache_root() -> Path:
    """The cache folder (not created here): see the module docstring for the order."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env)
    try:
        import platformdirs
    except ImportError:
        xdg = os.environ.get("XDG_CACHE_HOME")
        return (Path(xdg) if xdg else Path.home() / ".cache") / "flapper-rom"
    return Path(platformdirs.user_cache_dir("flapper-rom", appauthor=False))


def source_digest(files: Iterable[str]) -> str:
    """SHA-256 of the named files of the ``rom`` package (relative paths), text and name.

    The code version of a builder: any change to any of its files changes it.
    """
    h = hashlib.sha256()
    for name in sorted(files):
        data = (_PACKAGE_DIR / name).read_bytes()
        h.update(f"{name} {len(data)}\n".encode())
        h.update(data)
    return h.hexdigest()


@functools.cache
def _library_version(name: str) -> str:
    """The installed version of distribution ``name`` (importing nothing).

    ``importlib.metadata.version`` scans every distribution on the path (tens of ms,
    paid for every key); the ``.dist-info`` folder beside the package, found with
    ``find_spec``, names the version directly. Other layouts fall back to the scan.
    """
    spec = importlib.util.find_spec(name) if name.isidentifier() else None
    if spec is not None and spec.origin:
        pkg_dir = Path(spec.origin).parent
        site = pkg_dir.parent if spec.submodule_search_locations else pkg_dir
        want = name.lower().replace("-", "_")
        found = [d.name[:-len(".dist-info")].split("-", 1)
                 for d in site.glob("*.dist-info")
                 if d.name.lower().replace("-", "_").startswith(want + "_")]
        versions = {v for n, v in found if n.lower().replace("-", "_") == want}
        if len(versions) == 1:
            return versions.pop()
    try:
        return version(name)
    except PackageNotFoundError:
        return "not installed"


def _field(value: KeyField) -> str | int | bool:
    """A key field as exact JSON: floats by their hex form (repr could round-trip, but
    hex makes equal keys equal texts by construction)."""
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"cache key field {value!r}: allowed a finite float")
        return float.hex(value)
    if isinstance(value, (bool, int, str)):
        return value
    raise TypeError(f"cache key field {value!r}: allowed str, int, float or bool")


def key_of(kind: str, fields: Mapping[str, KeyField], sources: Iterable[str],
           libraries: Iterable[str] = ()) -> str:
    """The full key of an entry, as canonical JSON text.

    Parameters
    ----------
    kind : str
        Which builder (also the file name's prefix).
    fields : mapping
        The builder's arguments.
    sources : iterable of str
        The builder's files, relative to the ``rom`` package (:func:`source_digest`).
    libraries : iterable of str
        Distributions whose version the result depends on (e.g. ``"CoolProp"``).
    """
    key = {"format": FORMAT, "kind": kind,
           "fields": {k: _field(v) for k, v in sorted(fields.items())},
           "code": source_digest(sources),
           "libraries": {n: _library_version(n) for n in sorted(libraries)},
           "numpy": np.__version__, "python": sys.version.split()[0],
           "platform": f"{sys.platform}-{platform.machine()}"}
    return json.dumps(key, sort_keys=True, separators=(",", ":"))


def entry_path(key: str) -> Path:
    """Where the entry of ``key`` lives."""
    kind = json.loads(key)["kind"]
    return cache_root() / "data" / f"{kind}-{hashlib.sha256(key.encode()).hexdigest()[:32]}.npz"


def _digest(arrays: Mapping[str, np.ndarray], scalars: Mapping[str, object]) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = arrays[name]
        h.update(f"{name} {a.dtype.str} {a.shape}\n".encode())
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(json.dumps(scalars, sort_keys=True).encode())
    return h.hexdigest()


def _encode_scalar(value: float | int | str) -> list[str]:
    if isinstance(value, float):
        return ["float", float.hex(value)]
    if isinstance(value, bool) or not isinstance(value, (int, str)):
        raise TypeError(f"cache value {value!r}: allowed an array, float, int or str")
    return ["int", str(value)] if isinstance(value, int) else ["str", value]


def _decode_scalar(code: list[str]) -> float | int | str:
    kind, text = code
    if kind == "float":
        return float.fromhex(text)
    if kind == "int":
        return int(text)
    if kind == "str":
        return text
    raise ValueError(f"unknown scalar kind {kind!r}")


def load(key: str) -> dict[str, Value] | None:
    """The entry of ``key``, or None when there is none that can be trusted."""
    try:
        with np.load(entry_path(key), allow_pickle=False) as npz:
            meta = json.loads(bytes(npz[_META]).decode())
            arrays = {n: npz[n] for n in npz.files if n != _META}
        if meta["key"] != key or set(meta["arrays"]) != set(arrays):
            return None
        if _digest(arrays, meta["scalars"]) != meta["sha256"]:
            return None
        values: dict[str, Value] = {n: _decode_scalar(c) for n, c in meta["scalars"].items()}
    except Exception:  # any unreadable or foreign file is a miss, never a crash
        return None
    values.update(arrays)
    return values


def store(key: str, values: Mapping[str, Value]) -> Path | None:
    """Write the entry of ``key`` atomically; None when the cache cannot be written."""
    arrays = {n: np.asarray(v) for n, v in values.items() if isinstance(v, np.ndarray)}
    scalars = {n: _encode_scalar(v) for n, v in values.items() if not isinstance(v, np.ndarray)}
    meta = {"key": key, "arrays": sorted(arrays), "scalars": scalars,
            "sha256": _digest(arrays, scalars)}
    payload = {**arrays, _META: np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)}
    path = entry_path(key)
    try:
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, **payload)  # type: ignore[arg-type]
    except OSError:
        return None  # no cache: the value was built and is returned all the same
    return path


def cached(key: str, build: Callable[[], Mapping[str, Value]]) -> dict[str, Value]:
    """The entry of ``key`` from disk, or ``build()`` stored under ``key`` and returned.

    A hit returns exactly what ``build()`` returned when the entry was written (arrays
    bit for bit, with their dtypes; floats exactly). ``build`` raising stores nothing.
    """
    hit = load(key)
    if hit is not None:
        return hit
    values = dict(build())
    store(key, values)
    return values


def entries() -> list[Path]:
    """Every entry file in the cache folder (any key, any version), sorted by name."""
    folder = cache_root() / "data"
    return sorted(folder.glob("*.npz")) if folder.is_dir() else []


def clear() -> int:
    """Delete every entry (the next run rebuilds what it needs); returns how many."""
    n = 0
    for path in entries():
        path.unlink(missing_ok=True)
        n += 1
    return n
