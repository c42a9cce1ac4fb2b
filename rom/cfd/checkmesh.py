"""OpenFOAM ``checkMesh``: the step that runs it, and what its log reports.

The runner (:func:`rom.cfd.run.run_case`) runs :data:`CHECK_MESH_STEP` through foamlib
after meshing and reads the cell count with :func:`read_check_mesh`; :func:`check_mesh`
runs the same step on its own (a mesh written without a case, e.g. by
:func:`rom.cfd.flapper3d.polymesh.write_mesh`), so checkMesh is run one way only.
"""

from __future__ import annotations

import asyncio
import re
from dataclasses import dataclass
from pathlib import Path

from rom.atomic import atomic_path

__all__ = [
    "CHECK_MESH_STEP",
    "CheckMeshResult",
    "check_mesh",
    "parse_check_mesh",
    "read_check_mesh",
    "write_minimal_system",
]

CHECK_MESH_STEP: tuple[str, list[str]] = ("checkMesh", ["checkMesh", "-constant"])
"""(step name, command) of checkMesh for :func:`rom.cfd.commands.run_steps`; its log is
``log.checkMesh``."""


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


def read_check_mesh(case_dir: Path, returncode: int = 0) -> CheckMeshResult:
    """:func:`parse_check_mesh` of ``case_dir/log.checkMesh`` (written by
    :data:`CHECK_MESH_STEP`)."""
    log = (Path(case_dir) / f"log.{CHECK_MESH_STEP[0]}").read_text(errors="replace")
    return parse_check_mesh(log, returncode)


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

    Enough for checkMesh; files that exist are left alone.  Each file is written
    atomically (:func:`rom.atomic.atomic_path`).

    Parameters
    ----------
    case_dir : Path
        Case folder (``system/`` is created).
    """
    sysdir = Path(case_dir) / "system"
    sysdir.mkdir(parents=True, exist_ok=True)
    for name, body in _MINIMAL_SYSTEM.items():
        path = sysdir / name
        if not path.exists():
            with atomic_path(path) as tmp:
                tmp.write_text(
                    "FoamFile\n{\n    version     2.0;\n    format      ascii;\n"
                    f"    class       dictionary;\n    object      {name};\n}}\n\n{body}"
                )


def check_mesh(case_dir: Path, *, slurm: bool = False) -> CheckMeshResult:
    """Run :data:`CHECK_MESH_STEP` in ``case_dir`` as the runner does (foamlib, log
    ``log.checkMesh``) and read its log.

    A minimal ``system/`` is written first where missing (:func:`write_minimal_system`).

    Parameters
    ----------
    case_dir : Path
        Case with ``constant/polyMesh``.
    slurm : bool
        Run it as a Slurm job (as :func:`rom.cfd.run.run_case` with ``slurm``).

    Returns
    -------
    CheckMeshResult
        Verdict and figures.

    Raises
    ------
    rom.cfd.foam.OpenFoamMissing
        If OpenFOAM is not installed or not usable.
    RuntimeError
        If checkMesh exits with an error (with the log's tail).
    """
    from rom.cfd.commands import foam_case, run_steps
    from rom.cfd.foam import use_openfoam_env

    case_dir = Path(case_dir).resolve()
    use_openfoam_env()
    write_minimal_system(case_dir)
    foam = foam_case(case_dir, slurm)
    asyncio.run(run_steps(foam, case_dir, [CHECK_MESH_STEP], slurm=slurm))
    return read_check_mesh(case_dir)
