"""What every CFD case kind provides: the interface batch, run and post-processing use.

:class:`rom.cfd.axisymmetric.AxisymmetricCase` and
:class:`rom.cfd.flapper3d.case.Flapper3DCase` satisfy :class:`CfdCase`; the rest of the
pipeline (:mod:`rom.cfd.batch`, :mod:`rom.cfd.post`, :mod:`rom.cfd.template`) is written
against it, not against either class.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np

from rom.cfd.settings import CaseKind, Scheme, Turbulence, WallFunction

__all__ = ["CfdCase", "CaseFactory"]


class CfdCase(Protocol):
    """One steady case at one (lift, dp): rendered into a directory, run, post-processed."""

    @property
    def kind(self) -> CaseKind:
        """Case kind (``case.json`` ``kind``)."""
        ...

    @property
    def lift_m(self) -> float:
        """Valve lift at the bore axis [m]."""
        ...

    @property
    def dp_pa(self) -> float:
        """Pressure difference p0 - p1 [Pa]."""
        ...

    @property
    def p1_pa(self) -> float:
        """Downstream (ambient) pressure [Pa]."""
        ...

    @property
    def T0_K(self) -> float:  # noqa: N802 - the cases' field name
        """Upstream total temperature [K]."""
        ...

    @property
    def fluid(self) -> str:
        """CoolProp name of the gas (``scene.gas.fluid``)."""
        ...

    @property
    def resolution(self) -> float:
        """Mesh resolution factor (cell size goes as its inverse)."""
        ...

    @property
    def bore_diameter_m(self) -> float:
        """Bore diameter [m]."""
        ...

    @property
    def head_diameter_m(self) -> float:
        """Reed head diameter [m]."""
        ...

    @property
    def max_iter(self) -> int:
        """Maximum LTS iterations (:class:`rom.cfd.settings.SolverSettings`)."""
        ...

    @property
    def max_co(self) -> float:
        """Maximum local Courant number."""
        ...

    @property
    def n_correctors(self) -> int:
        """PIMPLE pressure correctors."""
        ...

    @property
    def rdt_smoothing(self) -> float:
        """``rDeltaTSmoothingCoeff`` of the LTS time step."""
        ...

    @property
    def scheme(self) -> Scheme:
        """Convection scheme of U and h."""
        ...

    @property
    def n_outer_correctors(self) -> int:
        """PIMPLE outer correctors."""
        ...

    @property
    def turbulence(self) -> Turbulence:
        """Turbulence treatment."""
        ...

    @property
    def wall_function(self) -> WallFunction:
        """Wall treatment of nut."""
        ...

    @property
    def p0_pa(self) -> float:
        """Upstream total pressure p1 + dp [Pa]."""
        ...

    @property
    def is_transonic(self) -> bool:
        """Whether the PIMPLE transonic formulation is used."""
        ...

    @property
    def force_component(self) -> int:
        """Index (0, 1, 2) of the valve axis in the case's coordinates."""
        ...

    @property
    def force_scale(self) -> float:
        """Factor from the modelled sector to the full valve."""
        ...

    @property
    def n_pressure_samples(self) -> int:
        """Length of the flattened ``pressure_star`` of one case."""
        ...

    def pressure_grid(self) -> tuple[np.ndarray, np.ndarray | None]:
        """Stations (s_m, y_m) of the table's p* [m]; y_m None for a radial profile."""
        ...

    def provenance(self) -> str:
        """One-line record of the numerical settings (a table's ``provenance``)."""
        ...

    def render(self, dest: Path) -> Path:
        """Write the OpenFOAM case into ``dest``; returns ``dest``."""
        ...


class CaseFactory(Protocol):
    """``(lift_m, dp_pa) -> case``: the cases of one batch."""

    def __call__(self, lift_m: float, dp_pa: float) -> CfdCase: ...
