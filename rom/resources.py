"""Where the shipped data lives: lookup tables and OpenFOAM case templates.

Their sources are the top-level folders ``tables/`` and ``cfd_cases/`` of the
project. A wheel carries copies of both inside the package (``rom/_shipped/``,
made by the build step in ``setup.py``); a source checkout or an editable install
reads the top-level folders themselves. This module is the one place that knows
both, so every reader of shipped data calls it.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent
_SHIPPED_DIR = _PACKAGE_DIR / "_shipped"

#: the folder names, the same in the source tree and inside a wheel
TABLES = "tables"
CFD_CASES = "cfd_cases"


def shipped_dir(name: str) -> Path:
    """The folder ``name`` (``"tables"`` or ``"cfd_cases"``) of this installation.

    Raises
    ------
    FileNotFoundError
        Neither an installed copy nor the source folder exists (a broken install).
    """
    if name not in (TABLES, CFD_CASES):
        raise ValueError(f"shipped folder {name!r}: allowed {TABLES!r} or {CFD_CASES!r}")
    for candidate in (_SHIPPED_DIR / name, _PACKAGE_DIR.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f"shipped folder {name!r} is missing: looked in {_SHIPPED_DIR / name} (wheel) and "
        f"{_PACKAGE_DIR.parent / name} (source checkout); reinstall flapper-rom"
    )


def tables_dir() -> Path:
    """The shipped lookup tables (``@tables/`` in a scene file)."""
    return shipped_dir(TABLES)


def case_template_dir(kind: str) -> Path:
    """The OpenFOAM template folder of a CFD case kind (``axisymmetric``, ``flapper3d``)."""
    path = shipped_dir(CFD_CASES) / kind / "template"
    if not path.is_dir():
        raise FileNotFoundError(f"case template of kind {kind!r} is missing: {path}")
    return path
