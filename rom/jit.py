"""numba for the rest of rom: its on-disk cache keyed to every source it compiles.

numba's own cache is keyed to the file that holds the ``@njit`` function alone
(its path and modification time), so a compiled kernel goes stale when a
formula it inlines from another module (:mod:`rom.structure.area`,
:mod:`rom.sources.rig`, the slot numbers of :mod:`rom.transient.layout`, ...)
changes. Importing this module points ``NUMBA_CACHE_DIR`` (unless the user set
it) at a folder named by a hash of the text of all of :data:`NUMBA_SOURCES` and
numba's version, ``<user cache>/flapper-rom/numba/<hash>`` (``XDG_CACHE_HOME``
respected, else ``~/.cache``), before numba is imported: a change to any of those
sources gives a fresh folder, the same sources the same one.

Every rom module that compiles with numba imports :data:`njit` from here.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Mapping
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

NUMBA_SOURCES = (
    "structure/area.py",
    "flow/flux.py",
    "sources/codes.py",
    "sources/rig.py",
    "transient/contact.py",
    "transient/kernel.py",
    "transient/layout.py",
    "transient/lookup.py",
)
"""Files (relative to the ``rom`` package) whose functions numba compiles or inlines."""

_PACKAGE_DIR = Path(__file__).resolve().parent


def sources_key(texts: Mapping[str, bytes], numba_version: str) -> str:
    """Hash naming the cache folder: a pure function of the source texts and numba's version.

    Parameters
    ----------
    texts : mapping of str to bytes
        Source file name (as in :data:`NUMBA_SOURCES`) to its content.
    numba_version : str

    Returns
    -------
    str
        16 hex digits.
    """
    h = hashlib.sha256()
    h.update(f"numba {numba_version}\n".encode())
    for name in sorted(texts):
        data = texts[name]
        h.update(f"{name} {len(data)}\n".encode())
        h.update(data)
    return h.hexdigest()[:16]


def _numba_version() -> str:
    try:
        return version("numba")
    except PackageNotFoundError:  # not installed as a distribution: still a stable key
        return "unknown"


def numba_cache_dir() -> Path:
    """The cache folder for the installed sources and numba (not created here)."""
    texts = {name: (_PACKAGE_DIR / name).read_bytes() for name in NUMBA_SOURCES}
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "flapper-rom" / "numba" / sources_key(texts, _numba_version())


def configure_numba_cache() -> str:
    """Set ``NUMBA_CACHE_DIR`` to :func:`numba_cache_dir` unless it is set; return its value."""
    if not os.environ.get("NUMBA_CACHE_DIR"):
        os.environ["NUMBA_CACHE_DIR"] = str(numba_cache_dir())
    return os.environ["NUMBA_CACHE_DIR"]


configure_numba_cache()

from numba import njit  # noqa: E402  (after NUMBA_CACHE_DIR is set)

__all__ = ["NUMBA_SOURCES", "configure_numba_cache", "njit", "numba_cache_dir", "sources_key"]
