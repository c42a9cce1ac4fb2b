"""The OpenFOAM installation: its environment, time directories and ``checkMesh``.

Everything here talks to OpenFOAM's files or binaries directly (no foamlib), so the
mesh tests and the runner share one definition of where OpenFOAM lives
(:data:`OPENFOAM_PROJECT_DIR`), which time directory is the latest and what checkMesh
reports.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from rom.errors import ToolMissing

__all__ = [
    "OPENFOAM_PROJECT_DIR",
    "CheckMeshResult",
    "OpenFoamMissing",
    "check_mesh",
    "foam_environ",
    "latest_time",
    "latest_time_dir",
    "openfoam_env",
    "parse_check_mesh",
    "use_openfoam_env",
    "write_minimal_system",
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


_MINIMAL_SYSTEM: dict[str, str] = {
    "controlDict": (
        "application     rhoPimpleFoam;\nstartFrom       startTime;\nstartTime       0;\n"
        "stopAt          endTime;\nendTime         1;\ndeltaT          1;\n"
        "writeControl    timeStep;\nwriteInterval   1;\n"
    ),
    "fvSchemes": (
        "ddtSchemes { default steadyState; }\ngradSchemes { default Gauss linear; }\n"
        "divSchemes { default none; }\nlaplacianSchemes { default Gauss linear corrected; }\n"
        "interpolationSchemes { default linear; }\nsnGradSchemes { default corrected; }\n"
    ),
    "fvSolution": "solvers {}\n",
}


def write_minimal_system(case_dir: Path) -> None:
    """Write a minimal ``system/`` (controlDict, fvSchemes, fvSolution) where missing.

    Enough for checkMesh; files that exist are left alone.
    """
    sysdir = Path(case_dir) / "system"
    sysdir.mkdir(parents=True, exist_ok=True)
    for name, body in _MINIMAL_SYSTEM.items():
        path = sysdir / name
        if not path.exists():
            path.write_text(
                "FoamFile\n{\n    version     2.0;\n    format      ascii;\n"
                f"    class       dictionary;\n    object      {name};\n}}\n\n{body}"
            )


@dataclass(frozen=True)
class CheckMeshResult:
    """Parsed ``checkMesh`` output.

    Attributes
    ----------
    ok : bool
        checkMesh printed ``Mesh OK.`` and returned 0.
    n_cells : int or None
        Cells.
    max_non_orthogonality_deg, max_skewness, max_aspect_ratio : float or None
        The reported maxima.
    log : str
        Full output.
    """

    ok: bool
    n_cells: int | None
    max_non_orthogonality_deg: float | None
    max_skewness: float | None
    max_aspect_ratio: float | None
    log: str


def parse_check_mesh(log: str, returncode: int = 0) -> CheckMeshResult:
    """Read a ``checkMesh`` log (``returncode``: the command's exit code).

    Parameters
    ----------
    log : str
        checkMesh's output.
    returncode : int
        Its exit code (``ok`` needs 0).

    Returns
    -------
    CheckMeshResult
        Verdict and figures (None where the log does not report them).
    """
    def grab(pattern: str) -> float | None:
        m = re.search(pattern, log, flags=re.M)
        return float(m.group(1)) if m else None

    cells = grab(r"^\s*cells:\s+(\d+)")
    return CheckMeshResult(
        ok=returncode == 0 and "Mesh OK." in log,
        n_cells=None if cells is None else int(cells),
        max_non_orthogonality_deg=grab(r"Mesh non-orthogonality Max:\s*([-+0-9.eE]+)"),
        max_skewness=grab(r"Max skewness\s*=\s*([-+0-9.eE]+)"),
        max_aspect_ratio=grab(r"Max aspect ratio\s*=\s*([-+0-9.eE]+)"),
        log=log,
    )


def check_mesh(case_dir: Path, *, timeout_s: float = 600.0) -> CheckMeshResult:
    """Run OpenFOAM ``checkMesh -constant`` in ``case_dir`` (log ``log.checkMesh``).

    A minimal ``system/`` is written first where missing (:func:`write_minimal_system`).

    Parameters
    ----------
    case_dir : Path
        Case with ``constant/polyMesh``.
    timeout_s : float
        Time limit [s].

    Returns
    -------
    CheckMeshResult
        Verdict and figures.

    Raises
    ------
    FileNotFoundError
        If ``checkMesh`` is not on PATH.
    """
    case_dir = Path(case_dir).resolve()
    if shutil.which("checkMesh") is None:
        raise FileNotFoundError("checkMesh not on PATH (install OpenFOAM v1912: apt openfoam)")
    write_minimal_system(case_dir)
    env = foam_environ()
    env["PWD"] = str(case_dir)
    proc = subprocess.run(
        ["checkMesh", "-constant"], cwd=case_dir, env=env, capture_output=True, text=True,
        timeout=timeout_s, check=False,
    )
    log = proc.stdout + proc.stderr
    (case_dir / "log.checkMesh").write_text(log)
    return parse_check_mesh(log, proc.returncode)
