"""The OpenFOAM installation: its environment, and a case's time directories.

Everything here reads OpenFOAM's files or the environment directly (no foamlib), so
every module shares one definition of where OpenFOAM lives (:data:`OPENFOAM_PROJECT_DIR`)
and which time directory is the latest.  checkMesh is :mod:`rom.cfd.checkmesh`.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from rom.errors import ToolMissing

__all__ = [
    "OPENFOAM_PROJECT_DIR",
    "OpenFoamMissing",
    "foam_environ",
    "latest_time",
    "latest_time_dir",
    "openfoam_env",
    "use_openfoam_env",
]

OPENFOAM_PROJECT_DIR: str = "/usr/share/openfoam"
"""``WM_PROJECT_DIR`` of the Debian OpenFOAM v1912 package."""

_SOLVER_COMMANDS: tuple[str, ...] = ("blockMesh", "extrudeMesh", "rhoPimpleFoam")


class OpenFoamMissing(ToolMissing):
    """OpenFOAM is not installed or not usable (commands or etc/controlDict missing)."""


def foam_environ() -> dict[str, str]:
    """A copy of ``os.environ`` with ``WM_PROJECT_DIR`` set if it was missing and, when
    running as root, Open MPI's ``OMPI_ALLOW_RUN_AS_ROOT`` confirmations (no checks)."""
    env = dict(os.environ)
    env.setdefault("WM_PROJECT_DIR", OPENFOAM_PROJECT_DIR)
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    return env


def openfoam_env() -> dict[str, str]:
    """Environment for OpenFOAM commands, checked to be usable.

    Returns
    -------
    dict of str to str
        :func:`foam_environ`.

    Raises
    ------
    OpenFoamMissing
        If blockMesh, extrudeMesh or rhoPimpleFoam is not on PATH, or no OpenFOAM
        ``etc/controlDict`` can be found for ``WM_PROJECT_DIR``.
    """
    env = foam_environ()
    missing = [c for c in _SOLVER_COMMANDS if not shutil.which(c)]
    if missing:
        raise OpenFoamMissing(
            f"OpenFOAM commands not on PATH: {', '.join(missing)}; install OpenFOAM v1912 "
            "(Debian: apt-get install openfoam) or put its binaries on PATH"
        )
    etc = Path(env["WM_PROJECT_DIR"]) / "etc" / "controlDict"
    if not etc.is_file():
        raise OpenFoamMissing(
            f"WM_PROJECT_DIR={env['WM_PROJECT_DIR']!r} has no etc/controlDict; set "
            "WM_PROJECT_DIR to the OpenFOAM installation (Debian: /usr/share/openfoam)"
        )
    return env


def use_openfoam_env() -> None:
    """Put :func:`openfoam_env` into ``os.environ`` (foamlib passes ``os.environ`` on)."""
    for key, value in openfoam_env().items():
        os.environ.setdefault(key, value)


def latest_time_dir(parent: Path) -> Path | None:
    """Subdirectory of ``parent`` with the largest numeric name (None if none, or if
    ``parent`` is not a directory): a case's latest time, or a function object's."""
    parent = Path(parent)
    if not parent.is_dir():
        return None
    best: tuple[float, Path] | None = None
    for d in parent.iterdir():
        if d.is_dir():
            try:
                t = float(d.name)
            except ValueError:
                continue
            if best is None or t > best[0]:
                best = (t, d)
    return None if best is None else best[1]


def latest_time(case_dir: Path) -> str | None:
    """Name of the latest numeric time directory in ``case_dir`` (None if none)."""
    d = latest_time_dir(case_dir)
    return None if d is None else d.name
