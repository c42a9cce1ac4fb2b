"""What a written table records about its origin: schema version, time, code revision.

The writer completes a table's attributes with these before validating it, so every
file says when, by which revision of this project and under which coefficient
definitions it was made.
"""

from __future__ import annotations

import dataclasses
import subprocess
import tomllib
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from rom import __version__
from rom.tables.schema import AUTO_ATTRS, DEFINITIONS, SCHEMA_VERSION, LookupTable

__all__ = ["PROJECT_NAME", "completed", "is_project_checkout", "project_revision"]

PROJECT_NAME: str = "flapper-rom"
"""The distribution name (``pyproject.toml`` ``[project] name``)."""

_REPO = Path(__file__).resolve().parents[2]
"""The folder above the package: the project's checkout in a source tree, the
``site-packages`` folder's parent in an installed wheel."""


def is_project_checkout(root: Path) -> bool:
    """Whether ``root`` is a git checkout of this project.

    It is one when it has ``.git`` and a ``pyproject.toml`` whose ``[project] name`` is
    :data:`PROJECT_NAME`; an installed copy's folder (``site-packages``' parent, maybe
    inside some other repository) is not.

    Parameters
    ----------
    root : Path
        Folder above the ``rom`` package.

    Returns
    -------
    bool
        True only for this project's own checkout.
    """
    root = Path(root)
    if not (root / ".git").exists():
        return False
    try:
        with open(root / "pyproject.toml", "rb") as fh:
            name = tomllib.load(fh).get("project", {}).get("name")
    except (OSError, tomllib.TOMLDecodeError):
        return False
    return name == PROJECT_NAME


def project_revision(root: Path | None = None) -> str:
    """The code revision a table records.

    Parameters
    ----------
    root : Path or None
        Folder above the ``rom`` package; None = this package's.

    Returns
    -------
    str
        ``git describe --always --dirty`` when ``root`` is this project's own checkout
        (:func:`is_project_checkout`), else (an installed copy, or git unusable)
        ``"flapper-rom <version>"``.
    """
    root = _REPO if root is None else Path(root)
    installed = f"{PROJECT_NAME} {__version__}"
    if not is_project_checkout(root):
        return installed  # never the revision of a repository the install happens to sit in
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "describe", "--always", "--dirty"],
            capture_output=True, text=True, timeout=10, check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return installed
    return out.stdout.strip() or installed


def completed(table: LookupTable, path: Path) -> LookupTable:
    """``table`` with the missing :data:`~rom.tables.schema.AUTO_ATTRS` filled in.

    Parameters
    ----------
    table : LookupTable
        Table about to be written; attributes it has are kept.
    path : Path
        Target file, recorded as the result's ``path`` (``file_sha256`` is cleared).

    Returns
    -------
    LookupTable
        A new table with ``schema_version``, ``created_utc`` (now, UTC),
        ``project_revision`` and the ``def_*`` texts present.
    """
    attrs = dict(table.attrs)
    defaults: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        **DEFINITIONS,
    }
    for key in AUTO_ATTRS:
        if key not in attrs:
            # git only when needed: a table that already has its revision keeps it
            attrs[key] = defaults[key] if key != "project_revision" else project_revision()
    return dataclasses.replace(table, attrs=attrs, path=path, file_sha256=None)
