"""The coefficients of a table against its raw values (part of the table validation).

A table stores both: alpha and c_pv (the definitions of :data:`rom.tables.schema.DEFINITIONS`)
and the raw mass flow and force they were made from. The models read the raw mass flow
(the flow coefficients are rebuilt from it, :mod:`rom.flow.forcing`) and c_pv, so a table
whose raw values disagree with its coefficients (a mass flow in g/s, a force of another
bore) ran without a word: the bounds on alpha alone do not see it. Checked at the
converged points:

* ``c_pv = force_n / (A_bore dp)`` to :data:`IDENTITY_RTOL`;
* the upstream density the alpha definition implies, ``rho0 = (mdot / (alpha A_flow))^2 /
  (2 dp)``, the same at every lift of a dp level (one upstream state) to
  :data:`IDENTITY_RTOL`, and within a factor :data:`RHO_IDEAL_FACTOR` of the ideal gas's
  ``(p1 + dp) / (R T0)`` for the gases the CFD cases use (:data:`MOLAR_MASS_KG_MOL`).

Why these tolerances: every shipped and test table meets both identities to 1e-15 (each
coefficient is a few floating-point operations on its raw values); 1e-9 leaves room for
any rounding and catches any unit or area error (factors of 1e-6 and more apart). The
ideal gas differs from these gases' real densities by under 1 % at the tables' 0.3-9 bar
and room temperature; a factor 2 is far outside that and far inside a unit error.
"""

from __future__ import annotations

import math

import numpy as np

from rom.tables.schema import LookupTable, TableError

__all__ = ["IDENTITY_RTOL", "MOLAR_MASS_KG_MOL", "RHO_IDEAL_FACTOR", "check_consistency"]

IDENTITY_RTOL = 1e-9
"""Relative tolerance of the coefficient identities (module docstring)."""

RHO_IDEAL_FACTOR = 2.0
"""The implied upstream density may differ from the ideal gas's by at most this factor."""

MOLAR_MASS_KG_MOL = {"Air": 28.9647e-3, "Argon": 39.948e-3, "Helium": 4.002602e-3,
                     "Nitrogen": 28.0134e-3, "Oxygen": 31.9988e-3}
"""Molar masses of :data:`rom.cfd.gas.PERFECT_GASES` (NIST Chemistry WebBook)."""

_R_UNIVERSAL = 8.314462618  # J / (mol K), CODATA 2018


def _first(table: LookupTable, bad: np.ndarray, what: str) -> TableError:
    i, j = (int(k) for k in np.argwhere(bad)[0])
    return TableError(f"{table.where}: {what} at {int(bad.sum())} converged point(s); first "
                      f"at lift={table.lift_m[i]:.6g} m, dp={table.dp_pa[j]:.6g} Pa")


def check_consistency(table: LookupTable) -> None:
    """Raise TableError where the coefficients disagree with the raw values (module
    docstring), naming the first point and what was expected."""
    d_bore = float(table.geometry["bore_diameter_m"])
    a_bore = 0.25 * math.pi * d_bore**2
    ok = np.asarray(table.converged, bool)
    dp = np.asarray(table.dp_pa, float)[np.newaxis, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        c_pv = np.asarray(table.force_n, float) / (a_bore * dp)
        off = ok & ~(np.abs(c_pv / np.asarray(table.c_pv, float) - 1.0) <= IDENTITY_RTOL)
        if off.any():
            i, j = (int(k) for k in np.argwhere(off)[0])
            raise _first(table, off, f"c_pv is not force_n / (A_bore dp) (A_bore of the "
                                     f"geometry's bore {d_bore:.6g} m): c_pv "
                                     f"{float(table.c_pv[i, j]):.6g} where the force gives "
                                     f"{float(c_pv[i, j]):.6g}")
        lift = np.asarray(table.lift_m, float)[:, np.newaxis]
        a_flow = np.minimum(math.pi * d_bore * lift, a_bore)
        rho0 = (np.asarray(table.mdot_kg_s, float) / (np.asarray(table.alpha, float)
                                                       * a_flow)) ** 2 / (2.0 * dp)
    use = ok & (lift > 0)
    for j in range(dp.shape[1]):
        col = rho0[use[:, j], j]
        if col.size > 1 and not (col.max() - col.min() <= IDENTITY_RTOL * col.mean()):
            mid = float(np.median(col))
            n_off = int(np.sum(use[:, j] & ~(np.abs(rho0[:, j] / mid - 1.0) <= IDENTITY_RTOL)))
            i = int(np.argmax(np.where(use[:, j], np.abs(rho0[:, j] - mid), -1.0)))
            raise TableError(
                f"{table.where}: alpha and mdot_kg_s imply an upstream density of "
                f"{float(rho0[i, j]):.6g} kg/m^3 at lift={table.lift_m[i]:.6g} m, "
                f"dp={table.dp_pa[j]:.6g} Pa, against its dp level's median {mid:.6g} (one "
                f"upstream state: allowed equal to {IDENTITY_RTOL:g}; {n_off} point(s) of "
                "the level off it)")
    molar = MOLAR_MASS_KG_MOL.get(str(table.gas))
    if molar is None or not use.any():
        return
    rho_ideal = (float(table.p1_pa) + dp) * molar / (_R_UNIVERSAL * float(table.T0_K))
    ratio = rho0 / rho_ideal
    far = use & ~((ratio >= 1.0 / RHO_IDEAL_FACTOR) & (ratio <= RHO_IDEAL_FACTOR))
    if far.any():
        i, j = (int(k) for k in np.argwhere(far)[0])
        raise _first(table, far, f"alpha and mdot_kg_s imply an upstream density of "
                                 f"{float(rho0[i, j]):.6g} kg/m^3 against the ideal "
                                 f"{table.gas}'s {float(rho_ideal[0, j]):.6g} at (p1 + dp, "
                                 f"T0): allowed within a factor {RHO_IDEAL_FACTOR:g} (a mass "
                                 "flow in other units?)")
