"""The CFD cases' gas: a calorically perfect gas with constant transport, from the scene's.

Both case templates model the gas as ``hePsiThermo`` / ``perfectGas`` / ``hConst`` /
``const`` transport: one molar mass, one cp, one viscosity and one Prandtl number.  They
are taken from CoolProp (HEOS) at the scene's gas temperature and ambient pressure
(``scene.gas.temperature_k``, ``scene.gas.ambient_pressure_pa``), so an argon scene gets
an argon solution; a fluid that is not a near-ideal gas there is refused, not modelled
with wrong physics.

Nitrogen at 293.15 K keeps the constants every shipped table was computed with
(:data:`NITROGEN_293K`), not today's CoolProp values: they differ from CoolProp 6.6 by
3e-6 in molar mass (28.0134 against 28.01348) and 0.4 % in viscosity (1.76e-5 against
1.753e-5 Pa s), and re-rendering a finished case of a table with other constants would
make its resume checks and its comparison with the shipped tables meaningless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "NITROGEN_293K",
    "PERFECT_GASES",
    "R_UNIVERSAL",
    "PerfectGas",
    "check_fluid",
    "fluid_note",
    "perfect_gas",
]

R_UNIVERSAL: float = 8314.462618
"""Universal gas constant [J/(kmol K)], the value OpenFOAM uses (RR)."""

PERFECT_GASES: tuple[str, ...] = ("Air", "Argon", "Helium", "Nitrogen", "Oxygen")
"""CoolProp fluids the cases model as a perfect gas (compressibility within 0.1 % of 1 at
293 K, 1 atm; no condensation in the valve's pressure range)."""

MAX_COMPRESSIBILITY_DEVIATION: float = 0.02
"""Largest |Z - 1| at the scene's state for which the perfect gas is accepted."""


@dataclass(frozen=True)
class PerfectGas:
    """Constants of a calorically perfect gas with constant transport (SI).

    Attributes
    ----------
    fluid : str
        CoolProp fluid name.
    mol_weight_kg_kmol : float
        Molar mass [kg/kmol] (OpenFOAM ``molWeight``).
    cp_j_kg_k : float
        Specific heat at constant pressure [J/(kg K)].
    mu_pa_s : float
        Dynamic viscosity [Pa s].
    pr : float
        Prandtl number [-].
    """

    fluid: str
    mol_weight_kg_kmol: float
    cp_j_kg_k: float
    mu_pa_s: float
    pr: float

    @property
    def r_j_kg_k(self) -> float:
        """Specific gas constant R / M [J/(kg K)]."""
        return R_UNIVERSAL / self.mol_weight_kg_kmol

    @property
    def gamma(self) -> float:
        """Ratio of specific heats cp / (cp - R/M)."""
        return self.cp_j_kg_k / (self.cp_j_kg_k - self.r_j_kg_k)


NITROGEN_293K: PerfectGas = PerfectGas(
    fluid="Nitrogen", mol_weight_kg_kmol=28.0134, cp_j_kg_k=1041.0, mu_pa_s=1.76e-5, pr=0.72)
"""Nitrogen of every shipped table (CoolProp HEOS at 293.15 K, 1-8.7 bar: cp 1041-1054
J/(kg K), mu 1.757e-5-1.768e-5 Pa s, Pr 0.718-0.724, as an earlier CoolProp gave them);
used for Nitrogen at 293.15 K, see the module docstring."""

_NITROGEN_293K_T_K: float = 293.15


def check_fluid(fluid: object) -> None:
    """Refuse a scene gas the cases cannot model as a perfect gas.

    Raises
    ------
    ValueError
        Naming ``gas.fluid``, the value and :data:`PERFECT_GASES`.
    """
    if not isinstance(fluid, str) or fluid not in PERFECT_GASES:
        raise ValueError(f"gas.fluid {fluid!r}: the CFD cases model a calorically perfect "
                         f"gas; allowed {', '.join(PERFECT_GASES)}")


def fluid_note(fluid: str) -> str:
    """Provenance suffix of a case's gas; empty for nitrogen, so that the records of
    earlier batches (all nitrogen) still match."""
    return "" if fluid == "Nitrogen" else f" fluid={fluid}"


def perfect_gas(fluid: str, temperature_k: float, pressure_pa: float) -> PerfectGas:
    """Perfect-gas constants of ``fluid`` at (``temperature_k``, ``pressure_pa``).

    Parameters
    ----------
    fluid : str
        CoolProp fluid name, one of :data:`PERFECT_GASES` (``scene.gas.fluid``).
    temperature_k : float
        Gas temperature [K] (``scene.gas.temperature_k``).
    pressure_pa : float
        Pressure the properties are taken at [Pa] (the ambient pressure p1).

    Returns
    -------
    PerfectGas
        :data:`NITROGEN_293K` for Nitrogen at 293.15 K, else CoolProp's molar mass, cp,
        viscosity and Prandtl number at that state (:func:`rom.flow.fluid.state_at`).

    Raises
    ------
    ValueError
        If ``fluid`` is not one of :data:`PERFECT_GASES`, or its compressibility factor
        at that state is further than :data:`MAX_COMPRESSIBILITY_DEVIATION` from 1.
    """
    check_fluid(fluid)
    if fluid == "Nitrogen" and math.isclose(temperature_k, _NITROGEN_293K_T_K, abs_tol=1e-9):
        return NITROGEN_293K
    from rom.flow.fluid import state_at

    state = state_at(fluid, temperature_k, pressure_pa)
    z = state.compressibility_factor()
    if not abs(z - 1.0) <= MAX_COMPRESSIBILITY_DEVIATION:
        raise ValueError(
            f"gas.fluid {fluid!r} at {temperature_k:g} K, {pressure_pa:g} Pa: compressibility "
            f"factor {z:.4f}, allowed within {MAX_COMPRESSIBILITY_DEVIATION:g} of 1 "
            "(the CFD cases model a perfect gas)")
    cp = state.cpmass()
    mu = state.viscosity()
    k = state.conductivity()
    return PerfectGas(fluid=fluid, mol_weight_kg_kmol=1e3 * state.molar_mass(),
                      cp_j_kg_k=cp, mu_pa_s=mu, pr=cp * mu / k)
