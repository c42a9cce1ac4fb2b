"""Reference formula: the textbook isentropic ideal-gas nozzle flux with choking.

Not used by the models (they interpolate real-gas tables, :mod:`rom.flow.gas_tables`);
it is the independent check the tests compare those tables and the kernel with.
"""

from __future__ import annotations

import math


def isentropic_ideal_gas_flux(p0: float, p1: float, T0: float, R_specific: float,
                              kappa: float) -> float:
    """Textbook isentropic ideal-gas nozzle mass flux with choking [kg/(m^2 s)].

    ``G = p0 / sqrt(R T0) * sqrt(2 k/(k-1) * (r^(2/k) - r^((k+1)/k)))`` with
    ``r = max(p1/p0, (2/(k+1))^(k/(k-1)))``.

    Parameters
    ----------
    p0 : float
        Upstream stagnation pressure [Pa], > 0.
    p1 : float
        Downstream (back) pressure [Pa], 0 <= p1 <= p0.
    T0 : float
        Stagnation temperature [K], > 0.
    R_specific : float
        Specific gas constant [J/(kg K)], > 0.
    kappa : float
        Ratio of specific heats, > 1.

    Returns
    -------
    float
        Mass flux through the throat; 0.0 for ``p1 == p0``.

    Raises
    ------
    ValueError
        For non-physical inputs, including ``p1 > p0`` (this reference formula is
        one-directional; use :func:`rom.flow.flux.flux_signed` for reverse flow).
    """
    for name, val in (("p0", p0), ("T0", T0), ("R_specific", R_specific)):
        if not (math.isfinite(val) and val > 0.0):
            raise ValueError(f"{name} must be a finite positive number, got {val!r}")
    if not (math.isfinite(kappa) and kappa > 1.0):
        raise ValueError(f"kappa must be a finite number > 1, got {kappa!r}")
    if not (math.isfinite(p1) and 0.0 <= p1 <= p0):
        raise ValueError(f"p1 must satisfy 0 <= p1 <= p0 = {p0!r}, got {p1!r}")
    r_crit = (2.0 / (kappa + 1.0)) ** (kappa / (kappa - 1.0))
    r = max(p1 / p0, r_crit)
    psi = 2.0 * kappa / (kappa - 1.0) * (r ** (2.0 / kappa) - r ** ((kappa + 1.0) / kappa))
    return p0 / math.sqrt(R_specific * T0) * math.sqrt(max(psi, 0.0))
