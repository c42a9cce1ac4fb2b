"""Parametric axisymmetric radial-diffuser CFD case of the reference discharge valve.

First step of the CFD-to-table pipeline: one steady compressible nitrogen case at one
valve lift and one pressure difference, rendered from the OpenFOAM v1912 template in
``cfd_cases/axisymmetric/template`` and run with ``rhoPimpleFoam`` in local-time-stepping
(LTS, ``ddtSchemes default localEuler``) pseudo-steady mode.

Geometry (SI; x = radius r, y = axial coordinate z, valve-plate face at z = 0)::

      z
      ^            outlet (ambient total pressure p1, T0)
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

In the plenum column (R_h .. plenum radius) the rows at the rim (recess, gap, disk
thickness) fan out linearly to coarse rows at the outlet radius (``MeshLayout.z_out_m``):
the gap row is lift/n_gap tall at the rim and about 70 um at the outlet.  With the gap row
running flat through the plenum (2.5 um x 1 mm cells at small lift) lifts <= 0.14 mm never
converged; with the fan 0.028-0.7 mm converge at 0.3 bar (``scheme="upwind"``, 0.053 mm
along the whole dp chain 0.3 -> 7.6 bar) and alpha/c_pv at lift >= 0.265 mm changed by
< 0.4 %.

The mesh is a blockMesh 2D slab extruded by ``extrudeMesh`` (``extrudeModel wedge``) into
a wedge of ``wedge_deg`` about the y axis.  The gap rows have a fixed number of cells
``n_gap = gap_cells * resolution`` at every lift; other counts scale with ``resolution``.

Gas: nitrogen as a calorically perfect gas (hePsiThermo, const transport) with constants
matching CoolProp at 293.15 K.  Turbulence: kOmegaSST with wall functions.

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

import math
import string
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import ClassVar

from rom.resources import case_template_dir

__all__ = [
    "TEMPLATE_DIR",
    "AxisymmetricCase",
    "MeshLayout",
    "SAMPLE_S_M",
    "mesh_layout",
    "render_case",
    "template_values",
]

TEMPLATE_DIR: Path = case_template_dir("axisymmetric")
"""Template case (string.Template ``$name`` placeholders) rendered by :func:`render_case`."""


def read_template(directory: Path) -> tuple[tuple[Path, string.Template], ...]:
    """Every file of a template case as (path relative to ``directory``, template).

    The case modules read their templates once, at import, so that a running batch keeps
    rendering the templates that match the code it loaded, even when the working tree
    changes under it (an edited template with a new placeholder made every later case of
    a running batch fail with a KeyError)."""
    return tuple((src.relative_to(directory), string.Template(src.read_text()))
                 for src in sorted(Path(directory).rglob("*")) if src.is_file())


def write_template(files: tuple[tuple[Path, string.Template], ...], values: dict[str, str],
                   dest: Path) -> None:
    """Substitute ``values`` into every template file and write it under ``dest``."""
    for rel, template in files:
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(template.substitute(values))


_TEMPLATE_FILES = read_template(TEMPLATE_DIR)

SAMPLE_S_M: tuple[float, ...] = tuple(i * 1.0e-4 for i in range(51))
"""Radial pressure stations [m] of the lookup table (0..5 mm, 51 points)."""

# Nitrogen, CoolProp HEOS at 293.15 K: Cp 1041.3 (1 atm) - 1054 (8.6 bar) J/(kg K),
# mu 1.757e-5 - 1.768e-5 Pa s, Pr 0.718 - 0.724.
N2_MOL_WEIGHT: float = 28.0134
N2_CP: float = 1041.0
N2_MU: float = 1.76e-5
N2_PR: float = 0.72
R_UNIVERSAL: float = 8314.462618  # J/(kmol K), the value OpenFOAM uses (RR)

_SLAB_DEPTH_M: float = 1.0e-3

TRANSONIC_RATIO: float = 1.5
"""p0/p1 above which ``transonic`` is chosen automatically.

The gap vena contracta is near-sonic already at p0/p1 = 1.6 (critical ratio 1.89): at
0.2 mm, 0.6 bar the non-transonic run oscillated by 1-2 % in the gap, transonic converged."""

_P_SOLVER_SYM = "        solver          GAMG;\n        smoother        GaussSeidel;"
# the transonic p equation has a convection term (div(phid,p)): asymmetric matrix
_P_SOLVER_ASYM = "        solver          PBiCGStab;\n        preconditioner  DILU;"


SCHEMES: dict[str, str] = {
    "linearUpwind": "Gauss linearUpwind grad({f})",
    "upwind": "Gauss upwind",
}
"""Allowed ``AxisymmetricCase.scheme`` values -> divSchemes entry of U and h."""

TURBULENCE_MODELS: tuple[str, ...] = ("kOmegaSST", "laminar")
"""Allowed ``AxisymmetricCase.turbulence`` values."""

DEFAULT_WALL_FUNCTION: str = "nutk"
"""``wall_function`` of both case kinds unless set (the shipped tables')."""

WALL_FUNCTIONS: dict[str, str] = {
    "nutk": "nutkWallFunction",
    "spalding": "nutUSpaldingWallFunction",
}
"""Wall treatment of nut (``wall_function``) -> OpenFOAM boundary condition.

``nutk`` switches at y+ = 11 from no wall viscosity to the log law; ``spalding`` follows
Spalding's single law through the viscous sublayer, the buffer layer and the log region,
so it does not change character when refinement moves the first cell across y+ = 11
(the gap's walls sit at y+ 2-10 on the corner-refined mesh at 0.19 mm, 0.3 bar)."""

_INT_FIELDS = (
    "resolution", "gap_cells", "max_iter", "n_correctors", "n_outer_correctors", "land_cells",
)


def _check_finite(name: str, value: float, *, positive: bool = True) -> None:
    """Raise ValueError unless ``value`` is a finite real (and > 0 when ``positive``)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if positive and value <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")


@dataclass(frozen=True, kw_only=True)
class AxisymmetricCase:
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
    resolution : int
        Mesh resolution factor, 1 = coarse (about 2k cells); cell counts scale linearly
        in each direction.
    gap_cells : int
        Cells across the seat-disk gap at resolution 1 (``n_gap = gap_cells * resolution``),
        >= 4, the same at every lift.
    wedge_deg : float
        Wedge angle [deg], 0 < wedge_deg <= 5.
    max_iter : int
        Maximum number of LTS pseudo-time iterations.
    max_co : float
        Maximum local Courant number of the LTS time step.
    transonic : bool or None
        ``PIMPLE transonic``; None chooses it from the pressure ratio
        (p0/p1 > :data:`TRANSONIC_RATIO`).
    n_correctors : int
        PIMPLE pressure correctors per iteration.
    rdt_smoothing : float
        ``rDeltaTSmoothingCoeff`` of the LTS time step, in (0, 1].  0.3 converged at
        0.3 bar; 0.05 left a slowly decaying bulk pressure oscillation of the bore
        (upstream cells then step 40x slower than their flow time scale), 1.0 oscillated.
    scheme : str
        Convection scheme of U and h: ``"linearUpwind"`` (second order, default) or
        ``"upwind"`` (first order).  An explicit, recorded case setting (``case.json``,
        :meth:`AxisymmetricCase.provenance`): where only first order converges, the case
        says so instead of the runner switching silently.
    n_outer_correctors : int
        PIMPLE outer correctors per LTS iteration (1 = PISO-like).
    land_cells : int
        Radial cells over the seat land at resolution 1 (``land_cells * resolution``); the
        near-gap cell size ``(r_s - r_b) / (land_cells * resolution)`` also sets the
        grading of the bore and plenum columns.  Default 10.
    turbulence : str
        ``"kOmegaSST"`` (default) or ``"laminar"``.
    wall_function : str
        Wall treatment of the turbulent viscosity, a key of :data:`WALL_FUNCTIONS`:
        ``"nutk"`` (default, the shipped tables) or ``"spalding"``.
    corner_cell_ratio : float or None
        Lift-scaled corner refinement: the cells at the bore edge (gap entry) and the seat
        edge (gap exit) are ``corner_cell_ratio * lift_m / resolution`` in size, in both
        directions, growing geometrically (at most :data:`CORNER_GROWTH` per cell at
        resolution 1) to the uniform land size; cell counts follow from that.  None
        (default) = no refinement, the land is uniform at every lift.  Capped at the land
        cell size, so a large lift gives the unrefined mesh.  In (0.05, 4].  At 0.038 mm
        the uniform land (10 cells over 1 mm, 2.6 lifts long) under-resolves the entry
        and exit corners: alpha rose 15.6 % and 8.3 % more on two land halvings.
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
    resolution: int = 1
    gap_cells: int = 8
    wedge_deg: float = 5.0
    max_iter: int = 3000
    max_co: float = 0.5
    transonic: bool | None = None
    n_correctors: int = 2
    rdt_smoothing: float = 0.3
    scheme: str = "linearUpwind"
    n_outer_correctors: int = 1
    land_cells: int = 10
    turbulence: str = "kOmegaSST"
    corner_cell_ratio: float | None = None
    wall_function: str = DEFAULT_WALL_FUNCTION

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in _INT_FIELDS:
                if isinstance(value, bool) or not isinstance(value, int):
                    raise ValueError(f"{f.name} must be an int, got {value!r}")
            elif f.name == "scheme":
                if value not in SCHEMES:
                    raise ValueError(f"scheme must be one of {sorted(SCHEMES)}, got {value!r}")
            elif f.name == "turbulence":
                if value not in TURBULENCE_MODELS:
                    raise ValueError(
                        f"turbulence must be one of {sorted(TURBULENCE_MODELS)}, got {value!r}"
                    )
            elif f.name == "wall_function":
                check_wall_function(value)
            elif f.name == "corner_cell_ratio":
                if value is not None:
                    _check_finite(f.name, value)
                    if not 0.05 <= value <= 4.0:
                        raise ValueError(
                            f"corner_cell_ratio must be None or in [0.05, 4], got {value!r}"
                        )
            elif f.name == "transonic":
                if value is not None and not isinstance(value, bool):
                    raise ValueError(f"transonic must be True, False or None, got {value!r}")
            else:
                _check_finite(f.name, value)
        if not 1.0e-6 <= self.lift_m <= 2.0e-3:
            raise ValueError(f"lift_m must be in [1e-6, 2e-3] m, got {self.lift_m!r}")
        if not 1 <= self.resolution <= 8:
            raise ValueError(f"resolution must be in 1..8, got {self.resolution!r}")
        if not 4 <= self.gap_cells <= 100:
            raise ValueError(f"gap_cells must be in 4..100, got {self.gap_cells!r}")
        if not 0.0 < self.wedge_deg <= 5.0:
            raise ValueError(f"wedge_deg must be in (0, 5] deg, got {self.wedge_deg!r}")
        if not 0.0 < self.rdt_smoothing <= 1.0:
            raise ValueError(f"rdt_smoothing must be in (0, 1], got {self.rdt_smoothing!r}")
        if self.max_iter < 10:
            raise ValueError(f"max_iter must be >= 10, got {self.max_iter!r}")
        if not 1 <= self.n_correctors <= 10:
            raise ValueError(f"n_correctors must be in 1..10, got {self.n_correctors!r}")
        if not 1 <= self.n_outer_correctors <= 20:
            raise ValueError(
                f"n_outer_correctors must be in 1..20, got {self.n_outer_correctors!r}"
            )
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
            f"rhoPimpleFoam LTS {self.turbulence} scheme={self.scheme} "
            f"transonic={'yes' if self.is_transonic else 'no'} maxCo={self.max_co:g} "
            f"nOuter={self.n_outer_correctors} nCorr={self.n_correctors} "
            f"rDeltaTSmoothing={self.rdt_smoothing:g} resolution={self.resolution} "
            f"gap_cells={self.gap_cells} land_cells={self.land_cells} "
            f"max_iter={self.max_iter}"
            # only when set, so that provenance of unrefined cases (resume checks) stays
            + ("" if self.corner_cell_ratio is None
               else f" corner_cell_ratio={self.corner_cell_ratio:g}")
            + wall_function_note(self.wall_function)
        )

    kind: ClassVar[str] = "axisymmetric"
    force_component: ClassVar[int] = 1  # the valve axis is y on the wedge

    @property
    def n_pressure_samples(self) -> int:
        """Length of the flattened ``pressure_star`` of one case (radial stations)."""
        return len(SAMPLE_S_M)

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
        if self.transonic is not None:
            return self.transonic
        return self.p0_pa / self.p1_pa > TRANSONIC_RATIO

    def geometry(self) -> dict[str, float | str]:
        """Geometry dictionary in the lookup-table convention (``geometry`` attribute)."""
        return {
            "name": "reference_discharge",
            "bore_diameter_m": self.bore_diameter_m,
            "seat_outer_diameter_m": self.seat_outer_diameter_m,
            "reed_head_diameter_m": self.head_diameter_m,
            "reed_thickness_m": self.reed_thickness_m,
        }


@dataclass(frozen=True)
class MeshLayout:
    """Block structure of the 2D slab (see :func:`mesh_layout`).

    Attributes
    ----------
    r_m : tuple of float
        Radial breakpoints (0, r_b, r_s, R_h, plenum radius) [m].
    z_m : tuple of float
        Axial breakpoints (-bore length, -recess, 0, lift, lift + thickness, top) [m].
    n_r : tuple of int
        Cells in the four radial columns.
    n_z : dict
        Cells in the rows ``bore``, ``recess``, ``gap``, ``thick``, ``top``.
    grading_r : tuple
        blockMesh expansion ratios (last/first cell) of the radial columns; an entry may be
        multi-grading sections ``((length fraction, cell fraction, ratio), ...)``.
    grading_z : dict
        blockMesh expansion ratios of the rows.
    n_cells : int
        Cells of the slab (= cells of the wedge).
    corner_cell_m : float
        Size of the cells at the bore and seat edges [m] (the uniform land cell unless
        ``corner_cell_ratio`` refines them).
    z_out_m : tuple of float
        Axial breakpoints at the plenum radius (outlet); empty = ``z_m``.  The rows of the
        plenum column fan out from ``z_m`` at the reed rim to ``z_out_m`` at the outlet, so
        the thin gap row does not run through the plenum at small lift.
    """

    r_m: tuple[float, ...]
    z_m: tuple[float, ...]
    n_r: tuple[int, ...]
    n_z: dict[str, int]
    grading_r: tuple[float | tuple[tuple[float, float, float], ...], ...]
    grading_z: dict[str, float]
    n_cells: int = field(default=0)
    z_out_m: tuple[float, ...] = field(default=())
    corner_cell_m: float = field(default=0.0)

    @property
    def n_gap(self) -> int:
        """Cells across the seat-disk gap."""
        return self.n_z["gap"]


def _expansion(first: float, length: float, n: int) -> float:
    """blockMesh expansion ratio (last/first) for ``n`` geometric cells of size ``first``.

    Parameters
    ----------
    first : float
        Wanted size of the first cell [m].
    length : float
        Edge length [m].
    n : int
        Number of cells.

    Returns
    -------
    float
        Ratio of last to first cell size; 1 if ``first * n >= length``.
    """
    if n <= 1 or first * n >= length:
        return 1.0
    lo, hi = 1.0, 10.0
    while first * (hi**n - 1.0) / (hi - 1.0) < length:
        hi *= 2.0
    for _ in range(200):
        q = 0.5 * (lo + hi)
        total = first * (q**n - 1.0) / (q - 1.0) if q > 1.0 else first * n
        lo, hi = (q, hi) if total < length else (lo, q)
    q = 0.5 * (lo + hi)
    return q ** (n - 1)


CORNER_GROWTH: float = 1.15
"""Largest cell-to-cell growth of the corner refinement at resolution 1 (``1.15**(1/res)``
at resolution ``res``, so that refining halves every cell)."""


def _graded_count(first: float, length: float, growth: float) -> int:
    """Fewest cells of geometric growth <= ``growth`` from ``first`` that span ``length``."""
    if first >= length:
        return 1
    return math.ceil(math.log1p(length * (growth - 1.0) / first) / math.log(growth))


def _mesh_graded(first1: float, length: float, base: int, res: int) -> tuple[int, float]:
    """(cells, expansion ratio) of an edge with first cell ``first1 / res``.

    The count is found at resolution 1 (at least ``base``, growth <= CORNER_GROWTH) and
    multiplied by ``res``, so a resolution series refines the same distribution."""
    n = max(base, _graded_count(first1, length, CORNER_GROWTH)) * res
    return n, _expansion(first1 / res, length, n)


def mesh_layout(case: AxisymmetricCase) -> MeshLayout:
    """Breakpoints, cell counts and gradings of the slab mesh (pure function).

    Parameters
    ----------
    case : AxisymmetricCase
        The case.

    Returns
    -------
    MeshLayout
        Block layout; the near-gap cell size is
        ``(r_s - r_b) / (land_cells * resolution)``, or with ``corner_cell_ratio`` set,
        ``corner_cell_ratio * lift / resolution`` at the bore and seat edges.
    """
    res = case.resolution
    r_b = case.bore_diameter_m / 2.0
    r_s = case.seat_outer_diameter_m / 2.0
    r_h = case.head_diameter_m / 2.0
    top = case.lift_m + case.reed_thickness_m
    r_m = (0.0, r_b, r_s, r_h, case.plenum_radius_m)
    z_m = (-case.bore_length_m, -case.recess_depth_m, 0.0, case.lift_m, top, case.plenum_height_m)
    n_land = case.land_cells * res
    dx = (r_s - r_b) / n_land
    n_out = 20 * res
    dx1 = (r_s - r_b) / case.land_cells  # uniform land cell at resolution 1
    corner1 = dx1 if case.corner_cell_ratio is None else min(
        dx1, case.corner_cell_ratio * case.lift_m)
    grading_land: float | tuple[tuple[float, float, float], ...] = 1.0
    if corner1 < dx1:
        # entry and exit corners at corner size, both ends of the land graded towards them
        # (blockMesh multi-grading: two halves of equal length and cell count)
        half, q_half = _mesh_graded(corner1, 0.5 * (r_s - r_b), case.land_cells // 2, res)
        n_land = 2 * half
        grading_land = ((0.5, 0.5, q_half), (0.5, 0.5, 1.0 / q_half))
        n_bore_r, q_bore_r = _mesh_graded(corner1, r_b, 12, res)
        n_over, q_over = _mesh_graded(corner1, r_h - r_s, max(2, round((r_h - r_s) / dx1)),
                                      res)
        n_bore_z, q_bore_z = _mesh_graded(corner1, case.bore_length_m, 15, res)
        n_recess, q_recess = _mesh_graded(0.5 * corner1, case.recess_depth_m, 8, res)
    else:
        n_bore_r, q_bore_r = 12 * res, _expansion(dx, r_b, 12 * res)
        n_over, q_over = max(2, round((r_h - r_s) / dx)), 1.0
        n_bore_z, q_bore_z = 15 * res, _expansion(dx, case.bore_length_m, 15 * res)
        n_recess = 8 * res
        q_recess = _expansion(0.5 * dx, case.recess_depth_m, n_recess)
    n_r = (n_bore_r, n_land, n_over, n_out)
    n_z = {
        "bore": n_bore_z,
        "recess": n_recess,
        "gap": case.gap_cells * res,
        "thick": 4 * res,
        "top": 20 * res,
    }
    # fine cells (about dx) next to the gap entry/exit, coarse far away
    grading_r = (
        1.0 / q_bore_r,
        grading_land,
        q_over,
        _expansion(dx, case.plenum_radius_m - r_h, n_out),
    )
    grading_z = {
        "bore": 1.0 / q_bore_z,
        "recess": 1.0 / q_recess,
        "gap": 1.0,
        "thick": 1.0,
        "top": _expansion(dx, case.plenum_height_m - top, n_z["top"]),
    }
    n_cells = (
        n_bore_r * n_z["bore"]
        + (n_over + n_out) * n_z["recess"]
        + sum(n_r) * n_z["gap"]
        + n_out * n_z["thick"]
        + sum(n_r) * n_z["top"]
    )
    # plenum column: the gap and disk-thickness rows fan out from the rim (z_m) to
    # coarse rows at the outlet radius, so the jet's thin gap row spreads with it instead
    # of running 2.5 um tall through the whole plenum (unsteady at lift <= 0.14 mm)
    t = case.reed_thickness_m
    z_out = (
        z_m[0], z_m[1], -0.4 * case.recess_depth_m, case.lift_m + 0.5 * t,
        top + min(t, 0.25 * (case.plenum_height_m - top)), z_m[5],
    )
    return MeshLayout(r_m, z_m, n_r, n_z, grading_r, grading_z, n_cells, z_out,
                      corner1 / res)


def _grading_text(g: float | tuple[tuple[float, float, float], ...]) -> str:
    """blockMesh grading of one direction: a ratio, or multi-grading sections
    ``((length fraction, cell fraction, ratio) ...)``."""
    if isinstance(g, tuple):
        return "(" + " ".join(f"({a:.6g} {b:.6g} {q:.6g})" for a, b, q in g) + ")"
    return f"{g:.6g}"


def _vid(i: int, j: int, front: int) -> int:
    """Vertex index of lattice point (radial i, axial j) on the back (0) or front (1) plane."""
    return front * 30 + j * 5 + i


def _block_mesh_text(layout: MeshLayout) -> dict[str, str]:
    """Vertices, blocks and boundary text of the slab blockMeshDict."""
    verts = []
    for front, zc in ((0, -_SLAB_DEPTH_M), (1, 0.0)):
        for j, z in enumerate(layout.z_m):
            for i, x in enumerate(layout.r_m):
                last = i == len(layout.r_m) - 1
                y = layout.z_out_m[j] if last and layout.z_out_m else z
                verts.append(f"    ({x:.9e} {y:.9e} {zc:.3e})  // {_vid(i, j, front)}")
    rows = {"bore": (0, 2), "recess": (1, 2), "gap": (2, 3), "thick": (3, 4), "top": (4, 5)}
    cols_in_row = {
        "bore": (0,),
        "recess": (2, 3),
        "gap": (0, 1, 2, 3),
        "thick": (3,),
        "top": (0, 1, 2, 3),
    }
    blocks = []
    for row, (j0, j1) in rows.items():
        for i in cols_in_row[row]:
            v = [
                _vid(i, j0, 0), _vid(i + 1, j0, 0), _vid(i + 1, j1, 0), _vid(i, j1, 0),
                _vid(i, j0, 1), _vid(i + 1, j0, 1), _vid(i + 1, j1, 1), _vid(i, j1, 1),
            ]
            blocks.append(
                f"    hex ({' '.join(map(str, v))}) ({layout.n_r[i]} {layout.n_z[row]} 1) "
                f"simpleGrading ({_grading_text(layout.grading_r[i])} "
                f"{_grading_text(layout.grading_z[row])} 1)"
                f"  // {row} column {i}"
            )

    def side(edges: list[tuple[tuple[int, int], tuple[int, int]]]) -> str:
        out = []
        for (ia, ja), (ib, jb) in edges:
            out.append(
                f"            ({_vid(ia, ja, 0)} {_vid(ib, jb, 0)} "
                f"{_vid(ib, jb, 1)} {_vid(ia, ja, 1)})"
            )
        return "\n".join(out)

    def planes(front: int) -> str:
        out = []
        for row, (j0, j1) in rows.items():
            for i in cols_in_row[row]:
                out.append(
                    f"            ({_vid(i, j0, front)} {_vid(i + 1, j0, front)} "
                    f"{_vid(i + 1, j1, front)} {_vid(i, j1, front)})"
                )
        return "\n".join(out)

    patches: list[tuple[str, str, str]] = [
        ("inlet", "patch", side([((0, 0), (1, 0))])),
        (
            "outlet",
            "patch",
            side(
                [((4, 1), (4, 2)), ((4, 2), (4, 3)), ((4, 3), (4, 4)), ((4, 4), (4, 5))]
                + [((i, 5), (i + 1, 5)) for i in range(4)]
            ),
        ),
        ("boreWall", "wall", side([((1, 0), (1, 2))])),
        ("seat", "wall", side([((1, 2), (2, 2))])),
        ("plate", "wall", side([((2, 1), (2, 2)), ((2, 1), (3, 1)), ((3, 1), (4, 1))])),
        ("reedLower", "wall", side([((i, 3), (i + 1, 3)) for i in range(3)])),
        ("reedRim", "wall", side([((3, 3), (3, 4))])),
        ("reedUpper", "wall", side([((i, 4), (i + 1, 4)) for i in range(3)])),
        ("axis", "empty", side([((0, 0), (0, 2)), ((0, 2), (0, 3)), ((0, 4), (0, 5))])),
        ("front", "patch", planes(1)),
        ("back", "patch", planes(0)),
    ]
    boundary = "\n".join(
        f"    {name}\n    {{\n        type {kind};\n        faces\n        (\n{faces}\n"
        "        );\n    }"
        for name, kind, faces in patches
    )
    return {"vertices": "\n".join(verts), "blocks": "\n".join(blocks), "boundary": boundary}


def check_wall_function(value: object) -> None:
    """Refuse a ``wall_function`` that is not a key of :data:`WALL_FUNCTIONS`."""
    if not isinstance(value, str) or value not in WALL_FUNCTIONS:
        raise ValueError(f"wall_function must be one of {sorted(WALL_FUNCTIONS)}, "
                         f"got {value!r}")


def wall_function_note(value: str) -> str:
    """Provenance suffix; empty for the default, so earlier batches' records still match."""
    return "" if value == DEFAULT_WALL_FUNCTION else f" wall_function={value}"


def _fmt(x: float) -> str:
    """Float in OpenFOAM-friendly round-trip notation."""
    return repr(float(x))


def solver_values(case: AxisymmetricCase) -> dict[str, str]:
    """Template values shared by every case kind: gas, operating point, solver settings.

    ``case`` needs ``dp_pa``, ``p0_pa``, ``p1_pa``, ``T0_K``, ``bore_diameter_m``,
    ``max_iter``, ``is_transonic``, ``n_correctors``, ``max_co``, ``rdt_smoothing``,
    ``scheme``, ``n_outer_correctors``, ``turbulence``, ``wall_function`` and
    ``provenance()`` (duck-typed, so :class:`rom.cfd.flapper3d.case.Flapper3DCase` uses it too).
    """
    r_gas = R_UNIVERSAL / N2_MOL_WEIGHT
    gamma = N2_CP / (N2_CP - r_gas)
    # inlet turbulence: 5 % intensity, mixing length 10 % of the bore radius
    u_ref = math.sqrt(2.0 * case.dp_pa / (case.p0_pa / (r_gas * case.T0_K)))
    u_ref = min(u_ref, 300.0)
    k_init = max(1.5 * (0.05 * 0.1 * u_ref) ** 2, 1e-4)
    length = 0.1 * case.bore_diameter_m / 2.0
    omega_init = math.sqrt(k_init) / (0.09**0.25 * length)
    k_amb = 1e-4
    omega_amb = math.sqrt(k_amb) / (0.09**0.25 * 1e-3)
    return {
        "mol_weight": _fmt(N2_MOL_WEIGHT),
        "cp": _fmt(N2_CP),
        "mu": _fmt(N2_MU),
        "pr": _fmt(N2_PR),
        "gamma": f"{gamma:.6f}",
        "p0": _fmt(case.p0_pa),
        "p1": _fmt(case.p1_pa),
        "p_init": _fmt(case.p1_pa),
        "T0": _fmt(case.T0_K),
        "k_init": f"{k_init:.6g}",
        "k_amb": f"{k_amb:.6g}",
        "omega_init": f"{omega_init:.6g}",
        "omega_amb": f"{omega_amb:.6g}",
        "turb_intensity": "0.05",
        "mixing_length": _fmt(length),
        "end_time": str(case.max_iter),
        "write_interval": str(case.max_iter),
        "transonic": "yes" if case.is_transonic else "no",
        "n_correctors": str(case.n_correctors),
        "p_min": _fmt(0.05 * case.p1_pa),
        "p_max": _fmt(2.0 * case.p0_pa),
        "p_solver": _P_SOLVER_ASYM if case.is_transonic else _P_SOLVER_SYM,
        "max_co": _fmt(case.max_co),
        "rdt_smoothing": _fmt(case.rdt_smoothing),
        "rdt_damping": "0.5",
        "nut_wall": WALL_FUNCTIONS[case.wall_function],
        "div_u": SCHEMES[case.scheme].format(f="U"),
        "div_h": SCHEMES[case.scheme].format(f="h"),
        "n_outer_correctors": str(case.n_outer_correctors),
        "simulation_type": "laminar" if case.turbulence == "laminar" else "RAS",
        "provenance": case.provenance(),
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
        "lift_m": _fmt(case.lift_m),
        "n_gap": str(layout.n_gap),
        "wedge_deg": _fmt(case.wedge_deg),
    })
    values.update(_block_mesh_text(layout))
    return values


def render_case(case: AxisymmetricCase, dest: Path) -> Path:
    """Write the OpenFOAM case for ``case`` into ``dest`` (created; must not hold a case).

    Parameters
    ----------
    case : AxisymmetricCase
        The case.
    dest : Path
        Case directory to create.

    Returns
    -------
    Path
        ``dest``.

    Raises
    ------
    FileExistsError
        If ``dest`` already contains a ``system`` directory.
    KeyError
        If a template placeholder has no value (template and code out of step).
    """
    dest = Path(dest)
    if (dest / "system").exists():
        raise FileExistsError(f"{dest} already contains an OpenFOAM case")
    write_template(_TEMPLATE_FILES, template_values(case), dest)
    (dest / "case.json").write_text(_case_json(case))
    return dest


def _case_json(case: AxisymmetricCase) -> str:
    """JSON record of the case parameters and mesh layout."""
    import json

    layout = mesh_layout(case)
    record = {f.name: getattr(case, f.name) for f in fields(case)}
    record["n_cells"] = layout.n_cells
    record["n_gap"] = layout.n_gap
    record["transonic_used"] = case.is_transonic
    record["provenance"] = case.provenance()
    record["kind"] = "axisymmetric"
    record["mesh_commands"] = [["blockMesh"], ["extrudeMesh"]]
    return json.dumps(record, indent=2) + "\n"
