"""Case templates: reading them, and the placeholder values both case kinds share.

A template case (``cfd_cases/<kind>/template``) is an OpenFOAM case whose files hold
``string.Template`` ``$name`` placeholders.  :func:`solver_values` gives the values every
kind needs (gas, operating point, solver settings); each case kind adds its mesh values
and writes the files with :func:`write_template`, inside :func:`rendered_case_dir`, so
that a case folder is either complete or absent (never half-rendered).
"""

from __future__ import annotations

import math
import os
import secrets
import shutil
import string
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from rom.cfd.gas import perfect_gas
from rom.cfd.kind import CfdCase
from rom.cfd.settings import SCHEMES, WALL_FUNCTIONS

__all__ = [
    "TemplateFiles",
    "format_float",
    "read_template",
    "rendered_case_dir",
    "solver_values",
    "write_template",
]

TemplateFiles = tuple[tuple[Path, string.Template], ...]
"""Every file of a template case as (path relative to the template, template)."""

_P_SOLVER_SYM = "        solver          GAMG;\n        smoother        GaussSeidel;"
# the transonic p equation has a convection term (div(phid,p)): asymmetric matrix
_P_SOLVER_ASYM = "        solver          PBiCGStab;\n        preconditioner  DILU;"


def read_template(directory: Path) -> TemplateFiles:
    """Every file of a template case as (path relative to ``directory``, template).

    The case modules read their templates once, at import, so that a running batch keeps
    rendering the templates that match the code it loaded, even when the working tree
    changes under it (an edited template with a new placeholder made every later case of
    a running batch fail with a KeyError)."""
    return tuple((src.relative_to(directory), string.Template(src.read_text()))
                 for src in sorted(Path(directory).rglob("*")) if src.is_file())


_RENDER_ATTEMPTS = 100  # name collisions of 32 random bits are rare; this only bounds the loop


@contextmanager
def rendered_case_dir(dest: Path) -> Iterator[Path]:
    """Render a case folder atomically: yield a new temporary sibling folder of ``dest``
    to write the case into; on success it is renamed to ``dest``.

    An error (or a crash) while rendering leaves no ``dest``: a case folder is either
    complete or does not exist.  The files are fsynced before the rename, so a rename
    that survives a power loss names complete files; one that does not leaves no case
    (a batch then renders it again).  A crash may leave a hidden
    ``.<name>.<random>.rendering`` sibling (never read; safe to delete).

    Parameters
    ----------
    dest : Path
        The case folder to create; it may exist only as an empty folder.

    Yields
    ------
    Path
        The temporary folder (exists, empty).

    Raises
    ------
    FileExistsError
        If ``dest`` already contains an OpenFOAM case (a ``system`` folder), or is
        anything but an empty folder (also when it appears while rendering).
    """
    dest = Path(dest)
    if (dest / "system").exists():
        raise FileExistsError(f"{dest} already contains an OpenFOAM case")
    if dest.exists() and (not dest.is_dir() or any(dest.iterdir())):
        raise FileExistsError(f"{dest} exists and is not an empty folder")
    dest.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(_RENDER_ATTEMPTS):
        tmp = dest.parent / f".{dest.name}.{secrets.token_hex(4)}.rendering"
        try:
            tmp.mkdir()
        except FileExistsError:
            continue
        break
    else:
        raise FileExistsError(f"{dest}: no free temporary name after {_RENDER_ATTEMPTS} "
                              "attempts")
    try:
        yield tmp
        for f in tmp.rglob("*"):
            if f.is_file():
                with open(f, "rb") as fh:
                    os.fsync(fh.fileno())
        try:
            os.rename(tmp, dest)  # replaces an empty folder, never a non-empty one
        except OSError as exc:
            raise FileExistsError(f"{dest} appeared while the case was rendered "
                                  f"({exc.strerror})") from exc
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_template(files: TemplateFiles, values: dict[str, str], dest: Path) -> None:
    """Substitute ``values`` into every template file and write it under ``dest``.

    Plain writes: a case kind calls this inside :func:`rendered_case_dir`, which makes
    the folder appear whole."""
    for rel, template in files:
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(template.substitute(values))


def format_float(x: float) -> str:
    """Float in OpenFOAM-friendly round-trip notation."""
    return repr(float(x))


def solver_values(case: CfdCase) -> dict[str, str]:
    """Template values shared by every case kind: gas, operating point, solver settings.

    Parameters
    ----------
    case : CfdCase
        The case; its gas is ``case.fluid`` at (``T0_K``, ``p1_pa``),
        :func:`rom.cfd.gas.perfect_gas`.

    Returns
    -------
    dict of str to str
        Placeholder name -> text.

    Raises
    ------
    ValueError
        If the case's fluid cannot be modelled as a perfect gas.
    """
    gas = perfect_gas(case.fluid, case.T0_K, case.p1_pa)
    r_gas = gas.r_j_kg_k
    # inlet turbulence: 5 % intensity, mixing length 10 % of the bore radius
    u_ref = math.sqrt(2.0 * case.dp_pa / (case.p0_pa / (r_gas * case.T0_K)))
    u_ref = min(u_ref, 300.0)
    k_init = max(1.5 * (0.05 * 0.1 * u_ref) ** 2, 1e-4)
    length = 0.1 * case.bore_diameter_m / 2.0
    omega_init = math.sqrt(k_init) / (0.09**0.25 * length)
    k_amb = 1e-4
    omega_amb = math.sqrt(k_amb) / (0.09**0.25 * 1e-3)
    transonic = case.is_transonic
    return {
        "mol_weight": format_float(gas.mol_weight_kg_kmol),
        "cp": format_float(gas.cp_j_kg_k),
        "mu": format_float(gas.mu_pa_s),
        "pr": format_float(gas.pr),
        "gamma": f"{gas.gamma:.6f}",
        "p0": format_float(case.p0_pa),
        "p1": format_float(case.p1_pa),
        "p_init": format_float(case.p1_pa),
        "T0": format_float(case.T0_K),
        "k_init": f"{k_init:.6g}",
        "k_amb": f"{k_amb:.6g}",
        "omega_init": f"{omega_init:.6g}",
        "omega_amb": f"{omega_amb:.6g}",
        "turb_intensity": "0.05",
        "mixing_length": format_float(length),
        "end_time": str(case.max_iter),
        "write_interval": str(case.max_iter),
        "transonic": "yes" if transonic else "no",
        "n_correctors": str(case.n_correctors),
        "p_min": format_float(0.05 * case.p1_pa),
        "p_max": format_float(2.0 * case.p0_pa),
        "p_solver": _P_SOLVER_ASYM if transonic else _P_SOLVER_SYM,
        "max_co": format_float(case.max_co),
        "rdt_smoothing": format_float(case.rdt_smoothing),
        "rdt_damping": "0.5",
        "nut_wall": WALL_FUNCTIONS[case.wall_function],
        "div_u": SCHEMES[case.scheme].format(f="U"),
        "div_h": SCHEMES[case.scheme].format(f="h"),
        "n_outer_correctors": str(case.n_outer_correctors),
        "simulation_type": "laminar" if case.turbulence == "laminar" else "RAS",
        "provenance": case.provenance(),
    }
