"""The FSI reference's case from a scene, and the levels of its time-step and mesh study.

The scene (``rom/scenes/fsi-disk.toml``) holds the physics both the OpenFOAM case and
the ROM run: geometry, gas and ambient state (through the steady cases' factory,
:func:`rom.cfd.batch.factory.case_factory`, so the tables' mesh generator and settings),
the disk's mass and spring (``rigid_disk``), the initial lift (``initial.bore_lift_m``,
where the spring is unloaded) and the pressure step (``source.kind = "prescribed"``
with a constant p0).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from rom.cfd.axisymmetric import AxisymmetricCase
from rom.cfd.axisymmetric_mesh import mesh_layout
from rom.cfd.batch.factory import case_factory
from rom.cfd.fsi.case import FsiDiskCase
from rom.cfd.settings import Scheme, Turbulence
from rom.scene import Scene, SceneError

__all__ = ["LEVELS", "REFERENCE_LEVEL", "REFERENCE_OUTER_CORRECTORS", "REFERENCE_SCHEME",
           "FsiLevel", "fsi_case", "reference_corner_cell_m", "step_dp_pa"]


@dataclass(frozen=True)
class FsiLevel:
    """Numerical settings of one level of the study.

    ``turbulence`` and ``scheme`` replace the steady cases' (None: keep them);
    ``n_outer_correctors`` and ``ddt_scheme`` are the FSI case's; ``corner_cell_ratio``
    refines the gap's entry and exit corners as the steady tables' corner-refined meshes
    do (:attr:`rom.cfd.axisymmetric.AxisymmetricCase.corner_cell_ratio`: cells of
    ``corner_cell_ratio * initial lift / resolution`` at the bore and seat edges; None:
    the unrefined mesh).
    """

    resolution: float
    max_co: float
    n_outer_correctors: int = 1
    ddt_scheme: str = "Euler"
    turbulence: Turbulence | None = None
    scheme: Scheme | None = None
    corner_cell_ratio: float | None = None


REFERENCE_SCHEME: Scheme = "linearUpwind"
"""Convection scheme of U and h of the reference and its study.  First-order upwind
damped the disk too little on every mesh (its numerical viscosity |U| dx / 2, hundreds
of times the gas's where the flow turns into and out of the gap, smears the flow's
response to the motion): the damping ratio rose by
+0.0029, +0.0021, +0.0018 on the meshes 0.7, 1, 1.4, 2, while linearUpwind gives the
finest upwind mesh's figures on the coarsest (docs/openfoam_fsi.md)."""

REFERENCE_OUTER_CORRECTORS: int = 2
"""PIMPLE outer correctors of the reference and its study: with one the disk's spring
lags a time step (:mod:`rom.cfd.fsi.coupling_lag`, damping ratio -omega dt / 2)."""


def _level(resolution: float, max_co: float = 2.0,
           corner_cell_ratio: float | None = None) -> FsiLevel:
    return FsiLevel(resolution=resolution, max_co=max_co,
                    n_outer_correctors=REFERENCE_OUTER_CORRECTORS, scheme=REFERENCE_SCHEME,
                    corner_cell_ratio=corner_cell_ratio)


def _upwind(resolution: float, max_co: float = 2.0, n_outer: int = 1,
            turbulence: Turbulence | None = None) -> FsiLevel:
    return FsiLevel(resolution=resolution, max_co=max_co, n_outer_correctors=n_outer,
                    scheme="upwind", turbulence=turbulence)


LEVELS: dict[str, FsiLevel] = {
    "base": _level(1.0),
    "dt": _level(1.0, max_co=1.0),    # time step halved
    "mesh": _level(0.7),              # cells 0.7x in each direction
    "fine": _level(1.4),              # cells 1.4x in each direction
    "finer": _level(2.0),             # cells 2x in each direction
    # the gap's entry and exit corners refined (the jet separating at the seat edge, where
    # the unrefined levels' damping moves with the mesh): corner cells a quarter of the
    # initial lift (the shipped steady reference table's ratio), then an eighth, then
    # the quarter at resolution 1.4
    "corner": _level(1.0, corner_cell_ratio=0.25),
    "corner-half": _level(1.0, corner_cell_ratio=0.125),
    "corner-fine": _level(1.4, corner_cell_ratio=0.25),
    # the quarter at resolution 2: with corner and corner-fine a triplet at a constant
    # refinement ratio of about 1.4 in every cell, corner cells included (for a GCI)
    "corner-finer": _level(2.0, corner_cell_ratio=0.25),
    # the diagnosis of the damping's resolution dependence (docs/openfoam_fsi.md): the
    # previous reference's settings (upwind, one outer corrector) and one change each
    "upwind-o1-mesh": _upwind(0.7),
    "upwind-o1-base": _upwind(1.0),
    "upwind-o1-dt": _upwind(1.0, max_co=1.0),
    "upwind-o1-fine": _upwind(1.4),
    "upwind-o1-finer": _upwind(2.0),
    "upwind-mesh": _upwind(0.7, n_outer=2),
    "upwind-base": _upwind(1.0, n_outer=2),
    "laminar-mesh": _upwind(0.7, n_outer=2, turbulence="laminar"),
    "laminar-base": _upwind(1.0, n_outer=2, turbulence="laminar"),
    # the turbulence model's share at the reference's settings (coarse mesh)
    "laminar-lu-mesh": FsiLevel(resolution=0.7, max_co=2.0,
                                n_outer_correctors=REFERENCE_OUTER_CORRECTORS,
                                scheme=REFERENCE_SCHEME, turbulence="laminar"),
}
"""The reference (``base``: the steady tables' mesh, resolution 1) and its study: the
time step halved (Courant number 1), a coarser mesh (resolution 0.7, the steady batch's
mesh-study level) and finer ones (1.4, 2), so that the mesh study has levels at a
constant refinement ratio of about 1.4; then the diagnosis levels."""


REFERENCE_LEVEL: str = "corner-fine"
"""The level of the shipped reference (``tables/reference/openfoam-fsi-disk.h5``) and of
its ROM's steady table (``tables/fsi_disk_axisymmetric_corner_fine.h5``, meshed with
:func:`reference_corner_cell_m`): the middle of the corner triplet, on which the damping
ratio is within 5 % of the finest level's (docs/openfoam_fsi.md); the finest one's steady
table would cost about three times as much."""


def reference_corner_cell_m(scene: Scene, level: str = REFERENCE_LEVEL) -> float:
    """The corner cell size [m] of a corner level's mesh, which its moving mesh keeps at
    every lift (``corner_cell_ratio * initial lift / resolution``): the steady table's
    ``--corner-cell-m`` that meshes its cases as this level. Read from the level's own
    mesh layout, so it is the size that mesh has.

    Raises
    ------
    ValueError
        ``level`` has no corner refinement.
    """
    if LEVELS[level].corner_cell_ratio is None:
        raise ValueError(f"FSI level {level!r} has no corner refinement (allowed: "
                         + ", ".join(k for k, v in LEVELS.items() if v.corner_cell_ratio)
                         + ")")
    return mesh_layout(fsi_case(scene, level).base).corner_cell_m


def step_dp_pa(scene: Scene) -> float:
    """The pressure step dp = p0 - p1 of a prescribed, constant-p0 scene [Pa].

    Raises
    ------
    SceneError
        The source is not prescribed, its p0 is not constant, or dp <= 0.
    """
    from rom.sources.prescribed import prescribed_csv_path, read_pressure_csv

    if scene.source.kind != "prescribed":
        raise SceneError(f"source.kind = {scene.source.kind!r}: the FSI case needs "
                         "'prescribed' with a constant p0 (a pressure step at t = 0)")
    _, p0 = read_pressure_csv(prescribed_csv_path(scene))
    if np.ptp(p0) > 0.0:
        raise SceneError(f"source.csv = '{scene.source.csv}': p0 varies "
                         f"({p0.min():g}..{p0.max():g} Pa); the FSI case needs it constant")
    dp = float(p0[0]) - scene.gas.ambient_pressure_pa
    if dp <= 0.0:
        raise SceneError(f"source.csv = '{scene.source.csv}': p0 = {p0[0]:g} Pa is not above "
                         f"gas.ambient_pressure_pa = {scene.gas.ambient_pressure_pa:g} Pa")
    return dp


def fsi_case(scene: Scene, level: str | FsiLevel = "base") -> FsiDiskCase:
    """The FSI case of ``scene`` at a study level.

    Parameters
    ----------
    scene : Scene
        With ``fidelity.model = "rigid_disk"`` physics: ``rigid_disk`` section,
        ``initial.bore_lift_m`` equal to ``rigid_disk.rest_lift_m``, a prescribed
        constant p0.
    level : str or FsiLevel
        A key of :data:`LEVELS` or the settings themselves.

    Returns
    -------
    FsiDiskCase
        Ending at ``run.duration_s``.

    Raises
    ------
    SceneError
        The scene does not describe a case the FSI template can run.
    """
    lvl = LEVELS[level] if isinstance(level, str) else level
    rd = scene.rigid_disk
    x0 = scene.initial.bore_lift_m
    if x0 != rd.rest_lift_m:
        raise SceneError(f"initial.bore_lift_m = {x0!r} must equal rigid_disk.rest_lift_m = "
                         f"{rd.rest_lift_m!r}: the FSI disk starts at rest on its unloaded "
                         "spring")
    if scene.initial.bore_velocity_m_s != 0.0:
        raise SceneError("initial.bore_velocity_m_s must be 0 for the FSI case (at rest)")
    make = case_factory("axisymmetric", scene, resolution=lvl.resolution)
    base = make(x0, step_dp_pa(scene))
    assert isinstance(base, AxisymmetricCase)  # the "axisymmetric" factory's kind
    if lvl.turbulence is not None:
        base = replace(base, turbulence=lvl.turbulence)
    if lvl.scheme is not None:
        base = replace(base, scheme=lvl.scheme)
    if lvl.corner_cell_ratio is not None:
        base = replace(base, corner_cell_ratio=lvl.corner_cell_ratio)
    return FsiDiskCase(base=base, disk_mass_kg=rd.mass_kg,
                       spring_stiffness_n_m=rd.stiffness_n_m,
                       end_time_s=scene.run.duration_s, max_co=lvl.max_co,
                       n_outer_correctors=lvl.n_outer_correctors,
                       ddt_scheme=lvl.ddt_scheme,
                       write_interval_s=min(1.0e-4, scene.run.duration_s))
