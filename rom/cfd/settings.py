"""Solver settings shared by both CFD case kinds, and the choices they may take.

One frozen dataclass, :class:`SolverSettings`, holds the rhoPimpleFoam (LTS) settings;
:class:`rom.cfd.axisymmetric.AxisymmetricCase` and
:class:`rom.cfd.flapper3d.case.Flapper3DCase` derive from it, so both validate and
record them the same way.  The choices (convection scheme, turbulence model, wall
function, case kind) are ``Literal`` types; the tuples and dicts below list the allowed
values for error messages and the CLI's ``choices``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

__all__ = [
    "CASE_KINDS",
    "COLD_START_ITERATIONS",
    "DEFAULT_SCHEME",
    "DEFAULT_TURBULENCE",
    "DEFAULT_WALL_FUNCTION",
    "FORMAL_ORDER",
    "MIN_RESOLUTION",
    "SCHEMES",
    "SECOND_ORDER_SCHEME",
    "TRANSONIC_RATIO",
    "TURBULENCE_MODELS",
    "WALL_FUNCTIONS",
    "CaseKind",
    "Scheme",
    "SolverSettings",
    "Turbulence",
    "WallFunction",
    "check_finite",
    "check_int",
    "check_wall_function",
    "resolution_text",
    "scaled_count",
    "wall_function_note",
]

CaseKind = Literal["axisymmetric", "flapper3d"]
"""Case kinds of ``flapper tables build --case``."""

CASE_KINDS: tuple[CaseKind, ...] = get_args(CaseKind)
"""Allowed case kinds, in the order of :data:`CaseKind`."""

Scheme = Literal["linearUpwind", "upwind"]
"""Convection scheme of U and h."""

SCHEMES: dict[Scheme, str] = {
    "linearUpwind": "Gauss linearUpwind grad({f})",
    "upwind": "Gauss upwind",
}
"""Allowed ``scheme`` values -> divSchemes entry of U and h."""

DEFAULT_SCHEME: Scheme = "upwind"
"""``scheme`` of a batch unless set (``flapper tables build --scheme``,
:func:`rom.cfd.batch.build.build_table`, :func:`rom.cfd.batch.factory.case_factory`) for
both case kinds, and the class default of :class:`rom.cfd.flapper3d.case.Flapper3DCase`:
first order, the scheme that converges in the choked range; every shipped table's."""

FORMAL_ORDER: dict[Scheme, int] = {"linearUpwind": 2, "upwind": 1}
"""Formal order of accuracy of each convection scheme (of the mesh uncertainty's two-mesh
estimate and the cap of its observed order, :mod:`rom.tables.uncertainty`)."""

SECOND_ORDER_SCHEME: Scheme = "linearUpwind"
"""Class default ``scheme`` of :class:`SolverSettings`, and so of
:class:`rom.cfd.axisymmetric.AxisymmetricCase` built directly (not through a batch)."""

Turbulence = Literal["kOmegaSST", "laminar"]
"""Turbulence treatment."""

TURBULENCE_MODELS: tuple[Turbulence, ...] = get_args(Turbulence)
"""Allowed ``turbulence`` values."""

DEFAULT_TURBULENCE: Turbulence = "kOmegaSST"
"""``turbulence`` of both case kinds and of a batch unless set."""

WallFunction = Literal["nutk", "spalding"]
"""Wall treatment of nut."""

DEFAULT_WALL_FUNCTION: WallFunction = "nutk"
"""``wall_function`` of both case kinds unless set (the shipped tables')."""

WALL_FUNCTIONS: dict[WallFunction, str] = {
    "nutk": "nutkWallFunction",
    "spalding": "nutUSpaldingWallFunction",
}
"""Wall treatment of nut (``wall_function``) -> OpenFOAM boundary condition.

``nutk`` switches at y+ = 11 from no wall viscosity to the log law; ``spalding`` follows
Spalding's single law through the viscous sublayer, the buffer layer and the log region,
so it does not change character when refinement moves the first cell across y+ = 11
(the gap's walls sit at y+ 2-10 on the corner-refined mesh at 0.19 mm, 0.3 bar)."""

TRANSONIC_RATIO: float = 1.5
"""p0/p1 above which ``transonic`` is chosen automatically.

The gap vena contracta is near-sonic already at p0/p1 = 1.6 (critical ratio 1.89): at
0.2 mm, 0.6 bar the non-transonic run oscillated by 1-2 % in the gap, transonic converged."""

COLD_START_ITERATIONS: int = 200
"""LTS iterations a start from rest runs at ``cold_start_max_co`` before the case's
``max_co`` (:func:`rom.cfd.run.run_case_async`).  The crash it avoids came in iteration 9
(0.02 mm 3D case); 200 is also the fewest iterations before an early stop."""


def check_finite(name: str, value: object, *, positive: bool = True) -> None:
    """Raise ValueError unless ``value`` is a finite real (and > 0 when ``positive``).

    Parameters
    ----------
    name : str
        Field name, for the message.
    value : object
        Value to check.
    positive : bool
        Also require ``value > 0``.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if positive and value <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")


def check_int(name: str, value: object) -> None:
    """Raise ValueError unless ``value`` is an int (a bool is not)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{name} must be an int, got {value!r}")


def check_wall_function(value: object) -> None:
    """Refuse a ``wall_function`` that is not a key of :data:`WALL_FUNCTIONS`."""
    if not isinstance(value, str) or value not in WALL_FUNCTIONS:
        raise ValueError(f"wall_function must be one of {sorted(WALL_FUNCTIONS)}, "
                         f"got {value!r}")


MIN_RESOLUTION: float = 0.25
"""Smallest mesh resolution factor of either case kind: the coarse end of a mesh study
(2 cells across the gap of the axisymmetric case's 8)."""


def resolution_text(resolution: float) -> str:
    """A resolution factor as the provenance writes it: ``1``, ``2`` for integers (the
    text of every earlier batch, so their cases resume), the float's repr otherwise
    (``0.707``): two different meshes never share a text."""
    value = float(resolution)
    return str(int(value)) if value.is_integer() else repr(value)


def scaled_count(n1: int, resolution: float) -> int:
    """``n1`` cells of a mesh block at resolution 1, at ``resolution``: ``n1 * resolution``
    rounded half up, at least 1.  Exactly ``n1 * resolution`` at an integer factor, so
    integer-resolution meshes are those of earlier batches, cell for cell; at a
    fractional one (a mesh study's coarser meshes) the rounding makes the refinement
    ratio of a block differ from the factor by up to half a cell."""
    return max(1, math.floor(n1 * resolution + 0.5))


def wall_function_note(value: str) -> str:
    """Provenance suffix; empty for the default, so earlier batches' records still match."""
    return "" if value == DEFAULT_WALL_FUNCTION else f" wall_function={value}"


@dataclass(frozen=True, kw_only=True)
class SolverSettings:
    """rhoPimpleFoam (LTS pseudo-steady) settings of a case, validated on construction.

    Parameters
    ----------
    max_iter : int
        Maximum number of LTS pseudo-time iterations, >= 10.
    max_co : float
        Maximum local Courant number of the LTS time step, > 0.
    transonic : bool or None
        ``PIMPLE transonic``; None chooses it from the pressure ratio
        (p0/p1 > :data:`TRANSONIC_RATIO`, see :meth:`uses_transonic`).
    n_correctors : int
        PIMPLE pressure correctors per iteration, 1..10.
    rdt_smoothing : float
        ``rDeltaTSmoothingCoeff`` of the LTS time step, in (0, 1].  0.3 converged at
        0.3 bar; 0.05 left a slowly decaying bulk pressure oscillation of the bore
        (upstream cells then step 40x slower than their flow time scale), 1.0 oscillated.
    scheme : Scheme
        Convection scheme of U and h: ``"linearUpwind"`` (second order; default,
        :data:`SECOND_ORDER_SCHEME`) or ``"upwind"`` (first order; the batches' default,
        :data:`DEFAULT_SCHEME`).  An explicit, recorded case setting (``case.json``, provenance):
        where only first order converges, the case says so instead of the runner
        switching silently.
    n_outer_correctors : int
        PIMPLE outer correctors per LTS iteration (1 = PISO-like), 1..20.
    turbulence : Turbulence
        ``"kOmegaSST"`` (default, :data:`DEFAULT_TURBULENCE`) or ``"laminar"``.
    wall_function : WallFunction
        Wall treatment of the turbulent viscosity, a key of :data:`WALL_FUNCTIONS`:
        ``"nutk"`` (default, the shipped tables) or ``"spalding"``.
    cold_start_max_co : float or None
        LTS Courant number of the first :data:`COLD_START_ITERATIONS` iterations of a run
        that starts from the template's fields at rest (no ``initial_from``;
        :func:`rom.cfd.run.run_case_async`), ``max_co`` after them; runs continued from
        another case's fields use ``max_co`` throughout.  None (default) = ``max_co`` for
        every run, as every batch before it.  In (0, ``max_co``].  The 3D case at 0.02 mm (corner
        ratio 0.25, 158k cells) diverges from rest at maxCo 0.5 in its 9th iteration (the
        density predictor drains a cell over the bore to rho < 0) and runs at 0.2
        (docs/cfd_tables.md, "flapper3d of the 3.8 mm valve").
    """

    max_iter: int = 3000
    max_co: float = 0.5
    transonic: bool | None = None
    n_correctors: int = 2
    rdt_smoothing: float = 0.3
    scheme: Scheme = SECOND_ORDER_SCHEME
    n_outer_correctors: int = 1
    turbulence: Turbulence = DEFAULT_TURBULENCE
    wall_function: WallFunction = DEFAULT_WALL_FUNCTION
    cold_start_max_co: float | None = None

    def __post_init__(self) -> None:
        for name in ("max_iter", "n_correctors", "n_outer_correctors"):
            check_int(name, getattr(self, name))
        for name in ("max_co", "rdt_smoothing"):
            check_finite(name, getattr(self, name))
        if self.scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {sorted(SCHEMES)}, got {self.scheme!r}")
        if self.turbulence not in TURBULENCE_MODELS:
            raise ValueError(f"turbulence must be one of {sorted(TURBULENCE_MODELS)}, "
                             f"got {self.turbulence!r}")
        check_wall_function(self.wall_function)
        if self.transonic is not None and not isinstance(self.transonic, bool):
            raise ValueError(f"transonic must be True, False or None, got {self.transonic!r}")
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
        if self.cold_start_max_co is not None:
            check_finite("cold_start_max_co", self.cold_start_max_co)
            if not self.cold_start_max_co <= self.max_co:
                raise ValueError(f"cold_start_max_co must be in (0, max_co={self.max_co!r}], "
                                 f"got {self.cold_start_max_co!r}")

    def uses_transonic(self, p0_pa: float, p1_pa: float) -> bool:
        """Whether the PIMPLE transonic formulation is used at total pressure ``p0_pa``
        [Pa] over ambient ``p1_pa`` [Pa]."""
        if self.transonic is not None:
            return self.transonic
        return p0_pa / p1_pa > TRANSONIC_RATIO

    def solver_provenance(self, transonic: bool) -> str:
        """Start of a case's provenance line: the solver and these settings."""
        return (
            f"rhoPimpleFoam LTS {self.turbulence} scheme={self.scheme} "
            f"transonic={'yes' if transonic else 'no'} maxCo={self.max_co:g} "
            f"nOuter={self.n_outer_correctors} nCorr={self.n_correctors} "
            f"rDeltaTSmoothing={self.rdt_smoothing:g}"
            # only when set, so that earlier batches keep their provenance (resume checks)
            + ("" if self.cold_start_max_co is None
               else f" coldStartMaxCo={self.cold_start_max_co:g} for "
                    f"{COLD_START_ITERATIONS} iterations")
        )
