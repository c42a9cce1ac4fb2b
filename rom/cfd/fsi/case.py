"""Two-way coupled FSI case: the reed head as a rigid disk on a linear spring in the
axisymmetric wedge, the gas solved time-accurately (rhoPimpleFoam on a moving mesh).

The fluid domain, mesh generator, gas, turbulence model and boundary pressures are those
of the steady table cases (:class:`rom.cfd.axisymmetric.AxisymmetricCase`, held as
``base`` at the disk's initial lift ``base.lift_m`` and the pressure step ``base.dp_pa``),
so the quasi-steady tables of the ROM and this reference come from one mesh generator at
one geometry.  What is added (template ``cfd_cases/axisymmetric_fsi/template``):

* the disk's three walls are one patch ``reed`` moved by OpenFOAM's
  ``sixDoFRigidBodyDisplacement`` point condition: mass ``disk_mass_kg``, a
  ``linearSpring`` restraint of stiffness ``spring_stiffness_n_m`` with zero force at
  the initial lift, a line constraint along the valve axis and a fixed orientation;
  the wedge carries ``wedge_deg / 360`` of the disk, so mass and stiffness are scaled
  by that fraction (the forces OpenFOAM integrates are the sector's);
* the interior points follow a Laplacian of the point displacement
  (``displacementLaplacian``, uniform diffusivity): across the thin seat gap the
  displacement is linear, so every gap layer stretches by the same factor and a gap
  that opens from ``lift_m`` keeps ``gap_cells`` layers of equal height;
* the inlet holds total pressure p1 + dp from t = 0 on a domain at rest at p1 (a
  pressure step), the outlet p1;
* Euler time stepping with ``adjustTimeStep`` at Courant number ``max_co``.

:func:`render_case` writes the case; :mod:`rom.cfd.fsi.run` runs it and
:mod:`rom.cfd.fsi.history` reads the motion and flow histories.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

from rom.atomic import atomic_path
from rom.cfd.axisymmetric import AxisymmetricCase, template_values
from rom.cfd.axisymmetric_mesh import block_mesh_text, mesh_layout
from rom.cfd.settings import check_finite, check_int
from rom.cfd.template import format_float, read_template, rendered_case_dir, write_template
from rom.resources import case_template_dir

__all__ = ["DDT_SCHEMES", "PROBE_RADII_REL", "TEMPLATE_DIR", "FsiDiskCase", "fsi_template_values",
           "reed_probe_points", "render_case"]

TEMPLATE_DIR: Path = case_template_dir("axisymmetric_fsi")
"""Template of the moving-disk case (string.Template ``$name`` placeholders)."""

_TEMPLATE_FILES = read_template(TEMPLATE_DIR)

DDT_SCHEMES: tuple[str, ...] = ("Euler", "backward", "CrankNicolson 0.9")
"""Allowed time schemes of the gas (``ddtSchemes default``)."""

_SPRING_LENGTH_M: float = 0.01
"""Length of the spring line (anchor below the disk): long against the disk's travel, so
the spring's direction stays the axis; its force is ``-k (x - x0)`` either way (both
ends on the axis)."""


@dataclass(frozen=True, kw_only=True)
class FsiDiskCase:
    """A moving-disk FSI case: the steady case's domain plus the disk's dynamics.

    Parameters
    ----------
    base : AxisymmetricCase
        Geometry, mesh, gas and boundary pressures; ``base.lift_m`` is the disk's
        initial lift (the spring's unloaded position) and ``base.dp_pa`` the pressure
        step.  Its ``max_co`` and ``n_outer_correctors`` are not used (see below).
    disk_mass_kg : float
        Mass of the whole disk [kg] (> 0).
    spring_stiffness_n_m : float
        Stiffness of the whole disk's spring [N/m] (> 0).
    end_time_s : float
        Simulated time [s], in (0, 0.1].
    max_co : float
        Courant number of the adjustable time step, in (0, 5].
    n_outer_correctors : int
        PIMPLE outer correctors per time step, 1..10.
    write_interval_s : float
        Interval of the written fields [s] (the points a stopped run resumes from);
        the histories are written every time step regardless.
    diffusivity : str
        Mesh-motion diffusivity of ``displacementLaplacian`` (OpenFOAM text), default
        ``uniform``.
    ddt_scheme : str
        Time scheme of the gas, one of :data:`DDT_SCHEMES` (default ``"Euler"``).

    Notes
    -----
    With ``n_outer_correctors > 1`` the mesh is moved again in every outer corrector
    (``moveMeshOuterCorrectors yes``), so the disk's Newmark step is iterated with the
    spring and the gas force at the new time.  With one corrector it is not: the
    ``sixDoFRigidBodyMotion`` library evaluates the restraint (the spring) at the disk's
    old position, a one-step lag of the whole restoring force that adds a damping ratio
    of ``-omega dt / 2`` (negative: a numerical energy input).
    """

    base: AxisymmetricCase
    disk_mass_kg: float
    spring_stiffness_n_m: float
    end_time_s: float = 2.0e-3
    max_co: float = 2.0
    n_outer_correctors: int = 1
    write_interval_s: float = 1.0e-4
    diffusivity: str = "uniform"
    ddt_scheme: str = "Euler"

    def __post_init__(self) -> None:
        for name in ("disk_mass_kg", "spring_stiffness_n_m", "end_time_s", "max_co",
                     "write_interval_s"):
            check_finite(name, getattr(self, name))
        check_int("n_outer_correctors", self.n_outer_correctors)
        if not 0.0 < self.end_time_s <= 0.1:
            raise ValueError(f"end_time_s must be in (0, 0.1] s, got {self.end_time_s!r}")
        if not 0.0 < self.max_co <= 5.0:
            raise ValueError(f"max_co must be in (0, 5], got {self.max_co!r}")
        if not 1 <= self.n_outer_correctors <= 10:
            raise ValueError(f"n_outer_correctors must be in 1..10, got "
                             f"{self.n_outer_correctors!r}")
        if not 0.0 < self.write_interval_s <= self.end_time_s:
            raise ValueError(f"write_interval_s must be in (0, end_time_s], got "
                             f"{self.write_interval_s!r}")
        if self.ddt_scheme not in DDT_SCHEMES:
            raise ValueError(f"ddt_scheme must be one of {list(DDT_SCHEMES)}, got "
                             f"{self.ddt_scheme!r}")
        if self.base.lift_m < 2.0e-5:
            raise ValueError(
                f"base.lift_m (the initial lift) must be >= 2e-5 m: the moving mesh keeps "
                f"gap_cells layers across the gap, got {self.base.lift_m!r}")

    @property
    def sector_fraction(self) -> float:
        """Share of the full disk in the wedge (wedge_deg / 360)."""
        return self.base.wedge_deg / 360.0

    @property
    def natural_frequency_hz(self) -> float:
        """Undamped natural frequency of disk and spring in vacuum [Hz]."""
        return math.sqrt(self.spring_stiffness_n_m / self.disk_mass_kg) / (2.0 * math.pi)

    @property
    def centre_y_m(self) -> float:
        """Initial axial position of the disk's centre of mass [m]."""
        return self.base.lift_m + 0.5 * self.base.reed_thickness_m

    def record(self) -> dict[str, object]:
        """Everything the case was made from, with the mesh size (``case.json``)."""
        base = asdict(self.base)
        layout = mesh_layout(self.base)
        return {
            "kind": "axisymmetric_fsi",
            "base": base,
            "disk_mass_kg": self.disk_mass_kg,
            "spring_stiffness_n_m": self.spring_stiffness_n_m,
            "natural_frequency_hz": self.natural_frequency_hz,
            "sector_fraction": self.sector_fraction,
            "end_time_s": self.end_time_s,
            "max_co": self.max_co,
            "n_outer_correctors": self.n_outer_correctors,
            "write_interval_s": self.write_interval_s,
            "diffusivity": self.diffusivity,
            "ddt_scheme": self.ddt_scheme,
            "n_cells": layout.n_cells,
            "n_gap": layout.n_gap,
            "mesh_commands": [["blockMesh"], ["extrudeMesh"]],
        }


PROBE_RADII_REL: tuple[float, ...] = (0.1, 0.4, 0.7, 0.95, 1.05, 1.15, 1.25, 1.35)
"""Radii of the disk's lower-face pressure probes, relative to the bore radius (bore
and seat land; the land of the reference geometry ends at 4/3)."""


def reed_probe_points(case: FsiDiskCase) -> list[tuple[float, float]]:
    """(r, y) [m] of the pressure probes on the disk at its initial position: the lower
    face at :data:`PROBE_RADII_REL` of the bore radius and at the rim, between seat and
    rim, then the upper face at the same radii and the rim.

    Returns
    -------
    list of (float, float)
    """
    b = case.base
    r_b, r_s, r_h = 0.5 * b.bore_diameter_m, 0.5 * b.seat_outer_diameter_m, 0.5 * b.head_diameter_m
    radii = [f * r_b for f in PROBE_RADII_REL if f * r_b < r_s]
    radii += [r_s + 0.25 * (r_h - r_s), r_s + 0.75 * (r_h - r_s)]
    lower = [(r, b.lift_m) for r in radii]
    upper = [(r, b.lift_m + b.reed_thickness_m) for r in radii]
    return lower + upper


def fsi_template_values(case: FsiDiskCase) -> dict[str, str]:
    """Values of every ``$name`` placeholder of the FSI template (pure function).

    Parameters
    ----------
    case : FsiDiskCase

    Returns
    -------
    dict of str to str
    """
    base = case.base
    values = template_values(base)
    values.update(block_mesh_text(mesh_layout(base), merge_reed=True))
    frac = case.sector_fraction
    r_h = 0.5 * base.head_diameter_m
    # a solid disk's inertia about a diameter; rotation is locked, any valid value works
    inertia = case.disk_mass_kg * frac * (0.25 * r_h**2 + base.reed_thickness_m**2 / 12.0)
    # first step: a thousandth of the acoustic time of one gap cell, grown by
    # adjustTimeStep; the largest step a hundredth of the natural period (before the
    # pressure wave sets the gas moving the flow's Courant number does not limit it)
    gap_cell = base.lift_m / mesh_layout(base).n_gap
    values.update({
        "sector_fraction": f"{frac:.6g}",
        "sector_mass": format_float(case.disk_mass_kg * frac),
        "sector_stiffness": format_float(case.spring_stiffness_n_m * frac),
        "sector_inertia": format_float(inertia),
        "centre_y": format_float(case.centre_y_m),
        "anchor_y": format_float(case.centre_y_m - _SPRING_LENGTH_M),
        "spring_length": format_float(_SPRING_LENGTH_M),
        "end_time": format_float(case.end_time_s),
        "first_dt": format_float(1.0e-3 * gap_cell / 350.0),
        "max_dt": format_float(0.01 / case.natural_frequency_hz),
        "max_co": format_float(case.max_co),
        "write_interval": format_float(case.write_interval_s),
        "n_outer_correctors": str(case.n_outer_correctors),
        "diffusivity": case.diffusivity,
        "reed_probes": "\n".join(f"            ({format_float(r)} {format_float(y)} 0)"
                                 for r, y in reed_probe_points(case)),
        "ddt_scheme": case.ddt_scheme,
        "move_mesh_outer": "yes" if case.n_outer_correctors > 1 else "no",
    })
    return values


def render_case(case: FsiDiskCase, dest: Path) -> Path:
    """Write the FSI case into ``dest``, atomically (complete or absent).

    Parameters
    ----------
    case : FsiDiskCase
    dest : Path
        Case directory to create (it may exist as an empty folder).

    Returns
    -------
    Path
        ``dest``.

    Raises
    ------
    FileExistsError
        If ``dest`` is not empty.
    KeyError
        If a template placeholder has no value.
    """
    dest = Path(dest)
    values = fsi_template_values(case)
    with rendered_case_dir(dest) as tmp:
        write_template(_TEMPLATE_FILES, values, tmp)
        with atomic_path(tmp / "case.json") as f:
            f.write_text(json.dumps(case.record(), indent=2) + "\n")
    return dest
