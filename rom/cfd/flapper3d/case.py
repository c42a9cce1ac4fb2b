"""Parametric 3D half-model CFD case of the real flapper (``--case flapper3d``).

First step of the CFD-to-table pipeline for the 3D case, the counterpart of
:mod:`rom.cfd.axisymmetric` (axisymmetric): one steady compressible gas case at one valve
lift and one pressure difference, with the same gas, solver set-up, function objects and
convergence criteria (:mod:`rom.cfd.post`), rendered from ``cfd_cases/flapper3d/template``
plus a hexahedral polyMesh written by :mod:`rom.cfd.flapper3d.polymesh`.

Geometry: valve plate with the bore, the raised seat land and the recess (as in the
axisymmetric case), the reed tongue (neck + round head) over the bore, deflected in its
lift-dependent bending shape, and a box plenum around the head; half model with a
symmetry plane y = 0 through the reed axis.  The bending shape is the structural model's
static equilibrium under a bore-axis load with rigid retainer contact at that lift
(:func:`rom.structure.statics.shape_at_lift`), so above x/x_max = 2/3 the reed wraps the retainer as
in the ROM.  The retainer is not part of the flow domain (as in the reference FSI).

Coordinates: x = s along the reed from the clamp, y across, z normal to the plate.
Forces are taken on the half model and doubled; ``pressure_star`` is sampled on a grid
``s_m`` x ``y_m`` (half width) just below the reed's lower face, the table's ``reed_s``
pressure axis.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from pathlib import Path
from typing import ClassVar

import numpy as np

from rom.atomic import atomic_path
from rom.cfd.flapper3d.corner import check_corner_ratio
from rom.cfd.flapper3d.geometry import Flapper3DGeometry, reed_lower_z
from rom.cfd.flapper3d.polymesh import write_mesh
from rom.cfd.gas import check_fluid, fluid_note
from rom.cfd.settings import (
    DEFAULT_SCHEME,
    MIN_RESOLUTION,
    CaseKind,
    Scheme,
    SolverSettings,
    check_finite,
    check_int,
    resolution_text,
    wall_function_note,
)
from rom.cfd.template import read_template, rendered_case_dir, solver_values, write_template
from rom.resources import case_template_dir

__all__ = [
    "REED_SHAPE_NOTE",
    "TEMPLATE_DIR",
    "Flapper3DCase",
    "render_case",
    "sample_grid",
]

TEMPLATE_DIR: Path = case_template_dir("flapper3d")
"""Template case (string.Template ``$name`` placeholders) rendered by :func:`render_case`."""
_TEMPLATE_FILES = read_template(TEMPLATE_DIR)  # read once: see rom.cfd.template.read_template

REED_SHAPE_NOTE: str = "reed shape: static bore-load equilibrium with rigid retainer contact"
"""How the reed's bending shape was found, in a case's provenance.  Free of module paths,
so that moving code does not make earlier batches' records look like another batch's
(earlier texts named the function; :func:`rom.cfd.batch.records.current_provenance`
reads them as this one)."""

N_SAMPLE_S: int = 81
"""Stations along the reed of the table's pressure grid (from the box's upstream end).

81 x 19 stations (0.16 x 0.25 mm): the bilinear grid integrates to the reed force within
0.7 % on the 3D table (p* falls from 1 to the land value within 1 mm at the bore edge);
41 x 10 gave up to 1.4 %."""

N_SAMPLE_Y: int = 19
"""Stations across the half width of the table's pressure grid (0 .. head radius)."""


def sample_grid(geometry: Flapper3DGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Stations (s_m, y_m) of the table's pressure grid for ``geometry`` [m].

    s from the box's upstream end (x_b - upstream extent) to the reed tip, y from the
    symmetry plane to the head radius.  p* is interpolated there from the reed's face
    values (:func:`rom.cfd.post.read_reed_faces`); stations off the reed outline are
    filled from the nearest faces and ignored by the ROM's load projection (it
    integrates over the planform only).
    """
    x_b = geometry.bore_axis_s_m
    r_h = 0.5 * geometry.head_diameter_m
    s = np.linspace(x_b - geometry.upstream_extent_m + 1e-5, x_b + r_h - 1e-5, N_SAMPLE_S)
    y = np.linspace(0.0, r_h - 1e-5, N_SAMPLE_Y)
    return s, y


@dataclass(frozen=True, kw_only=True)
class Flapper3DCase(SolverSettings):
    """One steady 3D half-model case: geometry, reed shape, operating point, settings.

    Parameters
    ----------
    lift_m : float
        Bore-axis lift of the reed's lower face [m]; must equal ``shape_w_m`` at the bore
        axis (``shape_w_m`` is the full deflection at this lift).
    dp_pa : float
        Pressure difference p0 - p1 [Pa], > 0.
    shape_s_m, shape_w_m : tuple of float
        Reed bending shape at this lift: stations along the reed [m] (increasing) and
        deflections [m] (:func:`rom.structure.statics.shape_at_lift`).
    geometry : Flapper3DGeometry
        Valve, reed and box geometry.
    p1_pa, T0_K : float
        Ambient pressure [Pa] and total temperature [K].
    fluid : str
        CoolProp name of the gas, one of :data:`rom.cfd.gas.PERFECT_GASES`
        (``scene.gas.fluid``); default ``"Nitrogen"``.
    resolution : float
        Mesh resolution factor in [0.25, 4] (1 = about 31k cells; 2 = about 8x); counts
        scale with it in all three directions (rounded at a fractional factor), cell size
        goes as ``1 / resolution``.
    gap_cells : int
        Cells across the seat-reed gap at resolution 1.
    max_iter, max_co, transonic, n_correctors, rdt_smoothing, n_outer_correctors,
    turbulence, wall_function
        Solver settings (:class:`rom.cfd.settings.SolverSettings`).
    scheme : Scheme
        Convection scheme of U and h; default :data:`rom.cfd.settings.DEFAULT_SCHEME`
        (first order: the 3D runs converge with it).
    corner_cell_ratio : float or None
        Corner refinement (:mod:`rom.cfd.flapper3d.corner`), as the axisymmetric case's:
        the cells on both sides of the bore edge (gap entry) and the seat edge (gap exit)
        are this fraction of the local seat-reed gap in size (radially, and in the recess
        layers half that), at most the uniform land cell, growing by at most 1.15 per
        cell to it (at resolution 1); cell counts follow.  None (default) = uniform rings,
        the mesh of every earlier flapper3d batch.  In [0.05, 4].  checkMesh's aspect
        ratio limit (1000) holds while ratio x lift >= about 3.5 um (0.25 at 0.02 mm:
        698), because the thinnest corner columns run up through the tall top layers;
        below it rendering fails (:func:`rom.cfd.flapper3d.polymesh.write_mesh`).
    """

    lift_m: float
    dp_pa: float
    shape_s_m: tuple[float, ...]
    shape_w_m: tuple[float, ...]
    geometry: Flapper3DGeometry = Flapper3DGeometry()
    p1_pa: float = 101325.0
    T0_K: float = 293.15
    fluid: str = "Nitrogen"
    resolution: float = 1
    gap_cells: int = 6
    scheme: Scheme = DEFAULT_SCHEME
    corner_cell_ratio: float | None = None

    kind: ClassVar[CaseKind] = "flapper3d"
    force_component: ClassVar[int] = 2

    def __post_init__(self) -> None:
        check_finite("resolution", self.resolution, positive=False)
        check_int("gap_cells", self.gap_cells)
        super().__post_init__()
        check_fluid(self.fluid)
        check_corner_ratio(self.corner_cell_ratio)
        for name in ("lift_m", "dp_pa", "p1_pa", "T0_K"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if not 1.0e-6 <= self.lift_m <= 2.0e-3:
            raise ValueError(f"lift_m must be in [1e-6, 2e-3] m, got {self.lift_m!r}")
        s = np.asarray(self.shape_s_m, float)
        w = np.asarray(self.shape_w_m, float)
        if s.ndim != 1 or s.shape != w.shape or s.size < 4:
            raise ValueError("shape_s_m and shape_w_m must be 1-D of equal length >= 4, got "
                             f"{s.shape} and {w.shape}")
        w_b = float(reed_lower_z(self.geometry.bore_axis_s_m, self.geometry, s, w))
        if abs(w_b - self.lift_m) > 1e-3 * self.lift_m:
            raise ValueError(f"shape_w_m gives {w_b!r} m at the bore axis; it must equal "
                             f"lift_m={self.lift_m!r} m (within 0.1 %)")
        if not MIN_RESOLUTION <= self.resolution <= 4:
            raise ValueError(f"resolution must be in [{MIN_RESOLUTION:g}, 4], got "
                             f"{self.resolution!r}")

    # --- the interface the batch runner and post-processing use -----------------------
    @property
    def p0_pa(self) -> float:
        """Upstream total pressure p1 + dp [Pa]."""
        return self.p1_pa + self.dp_pa

    @property
    def bore_diameter_m(self) -> float:
        """Bore diameter [m] (of the geometry)."""
        return self.geometry.bore_diameter_m

    @property
    def head_diameter_m(self) -> float:
        """Reed head diameter [m] (of the geometry)."""
        return self.geometry.head_diameter_m

    @property
    def is_transonic(self) -> bool:
        """Whether the PIMPLE transonic formulation is used (as the axisymmetric case)."""
        return self.uses_transonic(self.p0_pa, self.p1_pa)

    @property
    def force_scale(self) -> float:
        """Half model: forces and mass flows are doubled."""
        return 2.0

    @property
    def n_pressure_samples(self) -> int:
        """Length of the flattened (s, y) ``pressure_star`` of one case."""
        return N_SAMPLE_S * N_SAMPLE_Y

    def pressure_grid(self) -> tuple[np.ndarray, np.ndarray]:
        """The table's (s, y) p* stations [m] (:func:`sample_grid`)."""
        return sample_grid(self.geometry)

    def provenance(self) -> str:
        """One-line record of the numerical settings (for a table's ``provenance``)."""
        return (
            self.solver_provenance(self.is_transonic)
            + f" flapper3d resolution={resolution_text(self.resolution)} "
            f"gap_cells={self.gap_cells} max_iter={self.max_iter}"
            # only when set, so that unrefined cases keep their provenance (resume checks)
            + ("" if self.corner_cell_ratio is None
               else f" corner_cell_ratio={self.corner_cell_ratio:g}")
            + f"; {REED_SHAPE_NOTE}"
            + wall_function_note(self.wall_function) + fluid_note(self.fluid)
        )

    def render(self, dest: Path) -> Path:
        """Write this case into ``dest`` (see :func:`render_case`)."""
        return render_case(self, dest)


def render_case(case: Flapper3DCase, dest: Path) -> Path:
    """Write the OpenFOAM case (dictionaries, fields and polyMesh) into ``dest``, atomically.

    The case is rendered into a temporary sibling folder and renamed to ``dest``
    (:func:`rom.cfd.template.rendered_case_dir`): ``dest`` is complete or absent.

    Parameters
    ----------
    case : Flapper3DCase
        The case.
    dest : Path
        Case directory to create (it may exist as an empty folder).

    Returns
    -------
    Path
        ``dest``.

    Raises
    ------
    FileExistsError
        If ``dest`` already contains a ``system`` directory, or is not an empty folder.
    ValueError
        If the case's fluid cannot be modelled as a perfect gas at its state.
    """
    dest = Path(dest)
    values = solver_values(case)
    with rendered_case_dir(dest) as tmp:
        write_template(_TEMPLATE_FILES, values, tmp)
        info = write_mesh(case.geometry, np.asarray(case.shape_s_m),
                          np.asarray(case.shape_w_m), tmp, resolution=case.resolution,
                          gap_cells=case.gap_cells, corner_cell_ratio=case.corner_cell_ratio)
        record = {f.name: getattr(case, f.name) for f in fields(case) if f.name != "geometry"}
        record["geometry"] = {f.name: getattr(case.geometry, f.name)
                              for f in fields(case.geometry)}
        record.update(
            kind=case.kind, n_cells=info.n_cells, n_gap=info.n_gap,
            smallest_gap_m=info.smallest_gap_m, corner_cell_m=info.corner_cell_m,
            transonic_used=case.is_transonic,
            provenance=case.provenance(), mesh_commands=[list(c) for c in info.commands],
        )
        with atomic_path(tmp / "case.json") as f:
            f.write_text(json.dumps(record, indent=2) + "\n")
    return dest
