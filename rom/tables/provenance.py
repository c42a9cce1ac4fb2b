"""What a written table records about its origin: schema version, time, code revision.

The writer completes a table's attributes with these before validating it, so every
file says when, by which revision of this project and under which coefficient
definitions it was made.
"""

from __future__ import annotations

import dataclasses
import subprocess
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from rom.tables.schema import AUTO_ATTRS, DEFINITIONS, SCHEMA_VERSION, LookupTable

__all__ = ["completed", "project_revision"]

_REPO = Path(__file__).resolve().parents[2]


def project_revision() -> str:
    """``git describe --always --dirty`` of this project, or ``"unknown"`` outside git."""
    try:
        out = subprocess.run(
            ["git", "-C", str(_REPO), "describe", "--always", "--dirty"],
            capture_output=True, text=True, timeout=10, check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"  # an installed copy has no repository: the file still gets written
    return out.stdout.strip() or "unknown"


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
