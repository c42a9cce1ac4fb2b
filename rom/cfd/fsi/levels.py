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
from rom.cfd.batch.factory import case_factory
from rom.cfd.fsi.case import FsiDiskCase
from rom.cfd.settings import Scheme, Turbulence
from rom.scene import Scene, SceneError

__all__ = ["LEVELS", "FsiLevel", "fsi_case", "step_dp_pa"]


@dataclass(frozen=True)
class FsiLevel:
    """Numerical settings of one level of the study.

    ``turbulence`` and ``scheme`` replace the steady cases' (None: keep them);
    ``n_outer_correctors`` and ``ddt_scheme`` are the FSI case's.
    """

    resolution: float
    max_co: float
    n_outer_correctors: int = 1
    ddt_scheme: str = "Euler"
    turbulence: Turbulence | None = None
    scheme: Scheme | None = None


LEVELS: dict[str, FsiLevel] = {
    "base": FsiLevel(resolution=1.0, max_co=2.0),
    "dt": FsiLevel(resolution=1.0, max_co=1.0),       # time step halved
    "mesh": FsiLevel(resolution=0.7, max_co=2.0),     # cells 0.7x in each direction
    "fine": FsiLevel(resolution=1.4, max_co=2.0),     # cells 1.4x in each direction
    "finer": FsiLevel(resolution=2.0, max_co=2.0),    # cells 2x in each direction
    # the diagnosis of the damping's mesh dependence (docs/openfoam_fsi.md)
    "base-o2": FsiLevel(resolution=1.0, max_co=2.0, n_outer_correctors=2),
    "mesh-o2": FsiLevel(resolution=0.7, max_co=2.0, n_outer_correctors=2),
    "base-lam": FsiLevel(resolution=1.0, max_co=2.0, n_outer_correctors=2,
                         turbulence="laminar"),
    "mesh-lam": FsiLevel(resolution=0.7, max_co=2.0, n_outer_correctors=2,
                         turbulence="laminar"),
    "base-lu": FsiLevel(resolution=1.0, max_co=2.0, n_outer_correctors=2,
                        scheme="linearUpwind"),
    "mesh-lu": FsiLevel(resolution=0.7, max_co=2.0, n_outer_correctors=2,
                        scheme="linearUpwind"),
}
"""The reference (``base``: the steady tables' mesh, resolution 1) and its study: the
time step halved (Courant number 1), a coarser mesh (resolution 0.7, the steady batch's
mesh-study level) and finer ones (1.4, 2), so that the mesh study has levels at a
constant refinement ratio of about 1.4 (``finer`` was run over the first 1 ms only)."""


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
    return FsiDiskCase(base=base, disk_mass_kg=rd.mass_kg,
                       spring_stiffness_n_m=rd.stiffness_n_m,
                       end_time_s=scene.run.duration_s, max_co=lvl.max_co,
                       n_outer_correctors=lvl.n_outer_correctors,
                       ddt_scheme=lvl.ddt_scheme,
                       write_interval_s=min(1.0e-4, scene.run.duration_s))
