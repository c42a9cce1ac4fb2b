"""Parametric axisymmetric radial-diffuser CFD case of the reference discharge valve.

First step of the CFD-to-table pipeline: one steady compressible gas case at one
valve lift and one pressure difference, rendered from the OpenFOAM v1912 template in
``cfd_cases/axisymmetric/template`` and run with ``rhoPimpleFoam`` in local-time-stepping
(LTS, ``ddtSchemes default localEuler``) pseudo-steady mode.

Geometry (SI; x = radius r, y = axial coordinate z, valve-plate face at z = 0)::

      z
      ^            outlet (ambient static pressure p1, T0)
      |  +-----------------------------------------------+  z = plenum_height
      |  |                                               |
      |  |   above the reed                              | outlet
      |  +=============== reed head disk ====+           |  z = lift + thickness
      |  +=============== (wall) ============+           |  z = lift
      |  |   gap: n_gap cells across         |           |
      |  +------+#####seat land#####+        |           |  z = 0
      |  | bore |                   | recess |           |  z = -recess_depth
      |  |      |                   +--------+-----------+
      |  | inlet (total pressure p0 = p1 + dp, T0)
      +--+------+-------------------+--------+-----------+--> r
         0     r_b                 r_s      R_h       plenum_radius

* bore radius r_b = bore_diameter_m / 2, bore (inlet) length ``bore_length_m``;
* seat land r_b..r_s (r_s = seat_outer_diameter_m / 2) at the valve-plate face z = 0;
  beyond r_s the plate is recessed by ``recess_depth_m`` so that the seat land, not the
  whole plate, forms the narrow gap (without a recess the seat diameter would not matter);
* reed head disk radius R_h = head_diameter_m / 2, wall on all faces, lower face at
  z = lift, thickness ``reed_thickness_m``; the retainer is not in the domain;
* outlet plenum to r = ``plenum_radius_m`` and z = ``plenum_height_m``.

The mesh (block layout, plenum fan, wedge extrusion) is :mod:`rom.cfd.axisymmetric_mesh`.

Gas: the scene's (``fluid``, default nitrogen) as a calorically perfect gas
(hePsiThermo, const transport, :mod:`rom.cfd.gas`).  Turbulence: kOmegaSST with wall
functions.  Solver settings: :class:`rom.cfd.settings.SolverSettings`.

Use :func:`render_case` to write a case directory and :func:`rom.cfd.run.run_case` to mesh and solve
it; :mod:`rom.cfd.post` evaluates the result.

Convergence recipe found so far (coarse mesh, resolution 1; every level started with
``initial_from`` the converged lower level, never an unconverged one):

* lift 0.2 mm: ``scheme="upwind"`` converges at every level 0.8 -> 1.0 -> 1.4 -> 2.0 ->
  3.4 -> 7.6 bar in 460-700 iterations (6-12 s each); ``"linearUpwind"`` converges to
  0.6 bar and above that stalls with residuals 1e-4 .. 1e-2 (smaller ``max_co`` is worse);
  first and second order differ by about 5 % in mdot at 0.8 bar on this mesh.
* lift 0.7 mm, 0.3 bar: only ``scheme="upwind"`` converges.
* lift 0.02 mm: ``land_cells=40`` is needed (land_cells 10 under-resolves the land:
  mdot 30 % low); before the plenum fan (above) the gap flow converged but the plenum
  did not; with the fan it still misses at 0.3 bar (land_cells 10: inlet mdot spread
  9e-3; land_cells 40: inlet 1.5e-2, outlet 5e-2 after 3000 iterations).
* lift-scaled corner refinement (``corner_cell_ratio``), 0.038 mm, 0.3 bar: with
  ``corner_cell_ratio=0.5`` (3608 cells) the gap flow flips between two states every
  few iterations at maxCo 0.5 with 1 outer corrector (and at 0.3/1, 0.2/1); at maxCo 0.2
  with ``n_outer_correctors=2`` the inlet mass flow is flat to 1e-5 after 4000
  iterations and the plenum (outlet mdot, h residual) settles after about 7200: alpha
  0.4668, c_pv 1.1341, converged (land_cells 10 unrefined: 0.3622 / 1.1119).
The scheme is part of the case (``case.json``, :meth:`AxisymmetricCase.provenance`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from pathlib import Path
from typing import ClassVar

import numpy as np

from rom.atomic import atomic_path
from rom.cfd.axisymmetric_mesh import block_mesh_text, mesh_layout
from rom.cfd.gas import check_fluid, fluid_note
from rom.cfd.settings import (
    MIN_RESOLUTION,
    CaseKind,
    SolverSettings,
    check_finite,
    check_int,
    resolution_text,
    wall_function_note,
)
from rom.cfd.template import (
    format_float,
    read_template,
    rendered_case_dir,
    solver_values,
    write_template,
)
from rom.resources import case_template_dir
from rom.tables.schema import RADIAL_S_M

__all__ = [
    "TEMPLATE_DIR",
    "AxisymmetricCase",
    "render_case",
    "template_values",
]

TEMPLATE_DIR: Path = case_template_dir("axisymmetric")
"""Template case (string.Template ``$name`` placeholders) rendered by :func:`render_case`."""


_TEMPLATE_FILES = read_template(TEMPLATE_DIR)

_REAL_FIELDS: tuple[str, ...] = (
    "lift_m", "dp_pa", "bore_diameter_m", "seat_outer_diameter_m", "head_diameter_m",
    "reed_thickness_m", "bore_length_m", "recess_depth_m", "plenum_radius_m",
    "plenum_height_m", "p1_pa", "T0_K", "wedge_deg",
)

@dataclass(frozen=True, kw_only=True)
class AxisymmetricCase(SolverSettings):
    """One steady axisymmetric case: geometry, operating point, mesh and solver settings.

    Parameters
    ----------
    lift_m : float
        Valve lift (reed lower face above the valve-plate face) [m], 1e-6 .. 2e-3.
    dp_pa : float
        Pressure difference p0 - p1 [Pa], > 0 (inlet total pressure p0 = p1 + dp).
    bore_diameter_m, seat_outer_diameter_m, head_diameter_m : float
        Bore, seat-land outer and reed-head diameters [m]; must increase strictly.
    reed_thickness_m : float
        Reed head disk thickness [m].
    bore_length_m : float
        Length of the bore (inlet channel) upstream of the valve-plate face [m].
    recess_depth_m : float
        Depth of the valve-plate recess outside the seat land [m].
    plenum_radius_m, plenum_height_m : float
        Outer radius and top height (above the plate face) of the outlet plenum [m].
    p1_pa : float
        Downstream (ambient) pressure [Pa].
    T0_K : float
        Upstream total temperature and ambient temperature [K].
    resolution : float
        Mesh resolution factor in [0.25, 8], 1 = the batches' mesh (about 2k cells
        unrefined); cell counts scale linearly in each direction (rounded at a fractional
        factor, :func:`rom.cfd.axisymmetric_mesh.scaled_count`), so cell size goes as
        ``1 / resolution``.  Below 1: the coarser meshes of a mesh study.
    gap_cells : int
        Cells across the seat-disk gap at resolution 1 (``n_gap = gap_cells * resolution``),
        >= 4, the same at every lift.
    wedge_deg : float
        Wedge angle [deg], 0 < wedge_deg <= 5.
    max_iter, max_co, transonic, n_correctors, rdt_smoothing, n_outer_correctors,
    turbulence, wall_function
        Solver settings (:class:`rom.cfd.settings.SolverSettings`).
    scheme : Scheme
        Convection scheme of U and h; default :data:`rom.cfd.settings.SECOND_ORDER_SCHEME`
        (inherited from :class:`rom.cfd.settings.SolverSettings`; a batch passes
        :data:`rom.cfd.settings.DEFAULT_SCHEME` unless told otherwise).
    land_cells : int
        Radial cells over the seat land at resolution 1 (``land_cells * resolution``); the
        near-gap cell size ``(r_s - r_b) / (land_cells * resolution)`` also sets the
        grading of the bore and plenum columns.  Default 10.
    corner_cell_ratio : float or None
        Lift-scaled corner refinement: the cells at the bore edge (gap entry) and the seat
        edge (gap exit) are ``corner_cell_ratio * lift_m / resolution`` in size, in both
        directions, growing geometrically (at most
        :data:`rom.cfd.axisymmetric_mesh.CORNER_GROWTH` per cell at resolution 1) to the
        uniform land size; cell counts follow from that.  None
        (default) = no refinement, the land is uniform at every lift.  Capped at the land
        cell size, so a large lift gives the unrefined mesh.  In (0.05, 4].  At 0.038 mm
        the uniform land (10 cells over 1 mm, 2.6 lifts long) under-resolves the entry
        and exit corners: alpha rose 15.6 % and 8.3 % more on two land halvings.
    corner_cell_m : float or None
        Fixed-size corner refinement [m]: the same corner cells as ``corner_cell_ratio``
        gives, but ``corner_cell_m`` in size at every lift (at this case's resolution), as
        the FSI case's mesh keeps its initial lift's corner cells while the disk moves
        (:mod:`rom.cfd.fsi.levels`); so a table's steady cases can be meshed as an FSI
        level.  Exclusive with ``corner_cell_ratio``; in [1e-6 m, the uniform land cell
        ``(r_s - r_b) / (land_cells * resolution)``].  None (default) = not used.
    fluid : str
        CoolProp name of the gas, one of :data:`rom.cfd.gas.PERFECT_GASES`
        (``scene.gas.fluid``); default ``"Nitrogen"``.
    """

    lift_m: float
    dp_pa: float
    bore_diameter_m: float = 6.0e-3
    seat_outer_diameter_m: float = 8.0e-3
    head_diameter_m: float = 9.0e-3
    reed_thickness_m: float = 0.25e-3
    bore_length_m: float = 6.0e-3
    recess_depth_m: float = 1.0e-3
    plenum_radius_m: float = 15.0e-3
    plenum_height_m: float = 8.0e-3
    p1_pa: float = 101325.0
    T0_K: float = 293.15
    fluid: str = "Nitrogen"
    resolution: float = 1
    gap_cells: int = 8
    wedge_deg: float = 5.0
    land_cells: int = 10
    corner_cell_ratio: float | None = None
    corner_cell_m: float | None = None

    kind: ClassVar[CaseKind] = "axisymmetric"
    force_component: ClassVar[int] = 1  # the valve axis is y on the wedge

    def __post_init__(self) -> None:
        for name in _REAL_FIELDS:
            check_finite(name, getattr(self, name))
        check_finite("resolution", self.resolution, positive=False)
        for name in ("gap_cells", "land_cells"):
            check_int(name, getattr(self, name))
        super().__post_init__()
        check_fluid(self.fluid)
        if self.corner_cell_ratio is not None:
            check_finite("corner_cell_ratio", self.corner_cell_ratio)
            if not 0.05 <= self.corner_cell_ratio <= 4.0:
                raise ValueError(
                    f"corner_cell_ratio must be None or in [0.05, 4], got "
                    f"{self.corner_cell_ratio!r}"
                )
        if self.corner_cell_m is not None:
            self._check_corner_cell_m(self.corner_cell_m)
        if not 1.0e-6 <= self.lift_m <= 2.0e-3:
            raise ValueError(f"lift_m must be in [1e-6, 2e-3] m, got {self.lift_m!r}")
        if not MIN_RESOLUTION <= self.resolution <= 8:
            raise ValueError(f"resolution must be in [{MIN_RESOLUTION:g}, 8], got "
                             f"{self.resolution!r}")
        if not 4 <= self.gap_cells <= 100:
            raise ValueError(f"gap_cells must be in 4..100, got {self.gap_cells!r}")
        if not 0.0 < self.wedge_deg <= 5.0:
            raise ValueError(f"wedge_deg must be in (0, 5] deg, got {self.wedge_deg!r}")
        if not 4 <= self.land_cells <= 200:
            raise ValueError(f"land_cells must be in 4..200, got {self.land_cells!r}")
        if not self.bore_diameter_m < self.seat_outer_diameter_m < self.head_diameter_m:
            raise ValueError(
                "need bore_diameter_m < seat_outer_diameter_m < head_diameter_m, got "
                f"{self.bore_diameter_m!r}, {self.seat_outer_diameter_m!r}, "
                f"{self.head_diameter_m!r}"
            )
        if self.plenum_radius_m <= 1.2 * self.head_diameter_m / 2.0:
            raise ValueError(
                f"plenum_radius_m must exceed 1.2 * head radius "
                f"({0.6 * self.head_diameter_m!r} m), got {self.plenum_radius_m!r}"
            )
        top = self.lift_m + self.reed_thickness_m
        if self.plenum_height_m <= top + 1.0e-3:
            raise ValueError(
                f"plenum_height_m must exceed lift + thickness + 1 mm ({top + 1e-3!r} m), "
                f"got {self.plenum_height_m!r}"
            )

    def _check_corner_cell_m(self, size: float) -> None:
        """ValueError naming ``corner_cell_m`` if it is not a usable fixed corner size."""
        check_finite("corner_cell_m", size)
        if self.corner_cell_ratio is not None:
            raise ValueError(f"corner_cell_m = {size!r} and corner_cell_ratio = "
                             f"{self.corner_cell_ratio!r}: give one corner refinement, not both")
        land_m = ((self.seat_outer_diameter_m - self.bore_diameter_m) / 2.0
                  / (self.land_cells * self.resolution))
        if not 1.0e-6 <= size <= land_m:
            raise ValueError(f"corner_cell_m must be None or in [1e-6, {land_m:.6g}] m (the "
                             f"uniform land cell at resolution {self.resolution:g}), got "
                             f"{size!r}")

    @property
    def p0_pa(self) -> float:
        """Upstream total pressure p1 + dp [Pa]."""
        return self.p1_pa + self.dp_pa

    @property
    def second_order(self) -> bool:
        """Whether U and h use a second-order convection scheme."""
        return self.scheme != "upwind"

    def provenance(self) -> str:
        """One-line record of the numerical settings (for a table's ``provenance``)."""
        return (
            self.solver_provenance(self.is_transonic)
            + f" resolution={resolution_text(self.resolution)} "
            f"gap_cells={self.gap_cells} land_cells={self.land_cells} "
            f"max_iter={self.max_iter}"
            # only when set, so that provenance of unrefined cases (resume checks) stays
            + ("" if self.corner_cell_ratio is None
               else f" corner_cell_ratio={self.corner_cell_ratio:g}")
            + ("" if self.corner_cell_m is None
               else f" corner_cell_m={self.corner_cell_m:.6g}")
            + wall_function_note(self.wall_function) + fluid_note(self.fluid)
        )

    @property
    def n_pressure_samples(self) -> int:
        """Length of the flattened ``pressure_star`` of one case (radial stations)."""
        return RADIAL_S_M.size

    def pressure_grid(self) -> tuple[np.ndarray, None]:
        """The table's radial p* stations :data:`rom.tables.schema.RADIAL_S_M` [m] (no y axis)."""
        return RADIAL_S_M, None

    @property
    def force_scale(self) -> float:
        """Factor from the wedge's sector to the full valve (360 / wedge_deg)."""
        return 360.0 / self.wedge_deg

    def render(self, dest: Path) -> Path:
        """Write this case into ``dest`` (see :func:`render_case`)."""
        return render_case(self, dest)

    @property
    def is_transonic(self) -> bool:
        """Whether the PIMPLE transonic formulation is used."""
        return self.uses_transonic(self.p0_pa, self.p1_pa)

    def geometry(self) -> dict[str, float | str]:
        """Geometry dictionary in the lookup-table convention (``geometry`` attribute)."""
        return {
            "name": "reference_discharge",
            "bore_diameter_m": self.bore_diameter_m,
            "seat_outer_diameter_m": self.seat_outer_diameter_m,
            "reed_head_diameter_m": self.head_diameter_m,
            "reed_thickness_m": self.reed_thickness_m,
        }


def template_values(case: AxisymmetricCase) -> dict[str, str]:
    """Values of every ``$name`` placeholder in the template (pure function).

    Parameters
    ----------
    case : AxisymmetricCase
        The case.

    Returns
    -------
    dict of str to str
        Placeholder name -> text.
    """
    layout = mesh_layout(case)
    values = solver_values(case)
    values.update({
        "lift_m": format_float(case.lift_m),
        "n_gap": str(layout.n_gap),
        "wedge_deg": format_float(case.wedge_deg),
    })
    values.update(block_mesh_text(layout))
    return values


def render_case(case: AxisymmetricCase, dest: Path) -> Path:
    """Write the OpenFOAM case for ``case`` into ``dest``, atomically.

    The case is rendered into a temporary sibling folder and renamed to ``dest``
    (:func:`rom.cfd.template.rendered_case_dir`): ``dest`` is complete or absent.

    Parameters
    ----------
    case : AxisymmetricCase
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
    KeyError
        If a template placeholder has no value (template and code out of step).
    ValueError
        If the case's fluid cannot be modelled as a perfect gas at its state
        (:func:`rom.cfd.gas.perfect_gas`).
    """
    dest = Path(dest)
    values = template_values(case)
    with rendered_case_dir(dest) as tmp:
        write_template(_TEMPLATE_FILES, values, tmp)
        with atomic_path(tmp / "case.json") as f:
            f.write_text(_case_json(case))
    return dest


def _case_json(case: AxisymmetricCase) -> str:
    """JSON record of the case parameters and mesh layout."""
    layout = mesh_layout(case)
    record = {f.name: getattr(case, f.name) for f in fields(case)}
    record["n_cells"] = layout.n_cells
    record["n_gap"] = layout.n_gap
    record["transonic_used"] = case.is_transonic
    record["provenance"] = case.provenance()
    record["kind"] = "axisymmetric"
    record["mesh_commands"] = [["blockMesh"], ["extrudeMesh"]]
    return json.dumps(record, indent=2) + "\n"
