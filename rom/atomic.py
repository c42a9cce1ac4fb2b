"""Atomic file writes: finished work is never lost to a crash mid-write.

The one writer every file of the project goes through (results, plots, lookup tables,
CFD batch records): write to a temporary file beside the target, fsync it, rename it
over the target, fsync the directory.  The temporary file is created like ``open()``
creates files, with mode ``0o666 & ~umask``, so results are as readable as any other
file the user makes (``tempfile.mkstemp`` would give 0600).
"""

from __future__ import annotations

import json
import os
import secrets
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

__all__ = ["atomic_path"]

_ATTEMPTS = 100  # name collisions of 32 random bits are rare; this only bounds the loop


def _create_temp(path: Path) -> Path:
    """Create an empty, new file beside ``path``, mode ``0o666 & ~umask``.

    ``O_EXCL`` makes the name ours (no other writer, no symlink planted there); the
    kernel applies the umask, as for ``open()``, without touching the process-wide
    umask (reading it with ``os.umask`` would race with other threads).
    """
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    for _ in range(_ATTEMPTS):
        tmp = path.parent / f".{path.name}.{secrets.token_hex(4)}.tmp"
        try:
            fd = os.open(tmp, flags, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        return tmp
    raise FileExistsError(f"{path}: no free temporary name after {_ATTEMPTS} attempts")


def _fsync_directory(directory: Path) -> None:
    """Make a rename in ``directory`` durable; best effort (not every OS can)."""
    try:
        fd = os.open(directory, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # the file itself is complete and in place; only durability of the rename
    finally:
        os.close(fd)


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temp path beside ``path``; on success fsync it and rename it over ``path``.

    A crash or exception leaves any earlier file at ``path`` untouched and no temp file.
    The file gets mode ``0o666 & ~umask`` (0644 under the usual umask 022).

    Parameters
    ----------
    path : str or os.PathLike
        Target file; parent directories are created.

    Raises
    ------
    IsADirectoryError
        ``path`` is a folder (checked before anything is written).

    Yields
    ------
    Path
        The temporary file (exists, empty) to write; the caller closes it before the
        ``with`` block ends.
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"{str(path)!r} is a folder; expected a file name")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _create_temp(path)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_directory(path.parent)


def write_json(path: str | os.PathLike[str], data: Any) -> Path:
    """Write ``data`` as indented JSON, atomically (see :func:`atomic_path`).

    Returns
    -------
    Path
        ``path``.
    """
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2) + "\n")
    return Path(path)


def nearest_existing(path: str | os.PathLike[str]) -> Path:
    """``path`` itself or its nearest ancestor that exists."""
    p = Path(path).absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def can_write_in(folder: str | os.PathLike[str]) -> bool:
    """Whether a file can really be made in the existing ``folder``.

    Tested by making and removing a temporary file there: permission bits say nothing
    for root, a read-only file system or a pseudo file system such as /proc.
    """
    folder = Path(folder)
    if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        return False
    try:
        fd, name = tempfile.mkstemp(prefix=".flapper-probe.", dir=folder)
    except OSError:
        return False
    os.close(fd)
    os.unlink(name)
    return True
