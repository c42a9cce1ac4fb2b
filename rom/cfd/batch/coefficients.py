"""Flow coefficients of the lookup table from raw mass flow and reed force.

``alpha`` (flow coefficient) and ``c_pv`` (pressure force coefficient) as defined in
``rom.tables.schema.DEFINITIONS``; the upstream density comes from CoolProp
(:func:`rom.flow.fluid.state_at`).
"""

from __future__ import annotations

import numpy as np

from rom.structure.area import bore_area_m2, flow_area_m2

__all__ = ["flow_coefficients"]


def flow_coefficients(mdot_kg_s: np.ndarray | float, force_n: np.ndarray | float,
                      lift_m: np.ndarray | float, dp_pa: np.ndarray | float, *,
                      bore_diameter_m: float, p1_pa: float, T0_K: float, gas: str
                      ) -> tuple[np.ndarray, np.ndarray]:
    """alpha and c_pv from raw mass flow and reed force (``rom.tables.schema.DEFINITIONS``).

    ``alpha = mdot / (A_flow sqrt(2 dp rho0))`` with ``A_flow = min(pi d x, pi d^2/4)`` and
    rho0 the upstream density at (p1 + dp, T0) from CoolProp; ``c_pv = F / (A_bore dp)``.
    For tables, ``mdot_kg_s`` and ``force_n`` are (n, m) over ``lift_m`` (n,) x
    ``dp_pa`` (m,); scalars give one point.

    Parameters
    ----------
    mdot_kg_s, force_n : array_like
        Full-valve mass flow [kg/s] and reed force [N].
    lift_m, dp_pa : array_like
        Lifts [m] and pressure differences [Pa].
    bore_diameter_m : float
        Bore diameter [m].
    p1_pa, T0_K : float
        Ambient pressure [Pa] and upstream temperature [K].
    gas : str
        CoolProp fluid name.

    Returns
    -------
    (alpha, c_pv) : tuple of np.ndarray
    """
    from rom.flow.fluid import state_at

    lifts = np.asarray(lift_m, dtype=float)
    dps = np.asarray(dp_pa, dtype=float)
    a_b = bore_area_m2(bore_diameter_m)
    a_flow = np.asarray(flow_area_m2(lifts, bore_diameter_m, a_b))
    rho0 = np.array([state_at(gas, T0_K, p1_pa + dp).rhomass() for dp in dps.ravel()])
    rho0 = rho0.reshape(dps.shape)
    if lifts.ndim == 1 and dps.ndim == 1:  # table: lifts down, dp across
        a_flow, dps, rho0 = a_flow[:, None], dps[None, :], rho0[None, :]
    alpha = np.asarray(mdot_kg_s) / (a_flow * np.sqrt(2 * dps * rho0))
    c_pv = np.asarray(force_n) / (a_b * dps)
    return alpha, c_pv
