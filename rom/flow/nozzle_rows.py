"""One pressure row of the flux tables: real-gas isentropic nozzle and published form.

Called by :func:`rom.flow.gas_tables.build_gas_tables` once per tabulated upstream
pressure; see there for the model assumptions.
"""

from __future__ import annotations

import math

import CoolProp
import numpy as np
from fluids.flow_meter import nozzle_expansibility
from scipy.optimize import minimize_scalar

# Bracket (as p_throat / p0) searched for the choking pressure. Real gases of
# practical interest have critical ratios of ~0.48-0.60; the bracket is kept wide
# so dense or polyatomic fluids are still handled, and the optimum is checked not
# to sit on a bound.
PR_CRIT_BOUNDS = (0.05, 0.99)
# Brent tolerance on the critical ratio. G is flat at its maximum, so an error
# of 1e-9 in the ratio changes G by O(1e-18) relative; the tolerance only matters
# for reporting the critical ratio itself.
PR_CRIT_XATOL = 1e-9


def nozzle_flux_row(state: CoolProp.AbstractState, p0: float, T0: float,
                    pr_grid: np.ndarray) -> tuple[np.ndarray, float]:
    """Real-gas isentropic nozzle flux over ``pr_grid`` for stagnation ``(p0, T0)``.

    Parameters
    ----------
    state : CoolProp.AbstractState
        State of the fluid (HEOS); updated in place.
    p0 : float
        Stagnation pressure [Pa].
    T0 : float
        Stagnation temperature [K].
    pr_grid : numpy.ndarray
        Back-pressure ratios ``p1/p0`` on [0, 1].

    Returns
    -------
    row : numpy.ndarray
        Mass flux [kg/(m^2 s)] at each ratio, constant (choked) below the critical
        ratio, exactly 0 at ratio 1.
    pr_crit : float
        Critical (choking) pressure ratio [-].
    """
    state.update(CoolProp.PT_INPUTS, p0, T0)
    s0 = state.smass()
    h0 = state.hmass()

    def g_of_pt(pt: float) -> float:
        # PS flash along the stagnation isentrope; PSmass on an AbstractState avoids
        # the PropsSI string parsing, which would dominate the build time.
        state.update(CoolProp.PSmass_INPUTS, pt, s0)
        dh = h0 - state.hmass()
        # dh can be ~-1e-10 h0 close to pr = 1 from flash tolerance; clip so the
        # sqrt stays real (the node at pr = 1 is set to 0 exactly below anyway).
        return state.rhomass() * math.sqrt(2.0 * max(dh, 0.0))

    res = minimize_scalar(lambda r: -g_of_pt(r * p0), bounds=PR_CRIT_BOUNDS,
                          method="bounded", options={"xatol": PR_CRIT_XATOL})
    pr_crit = float(res.x)
    if not (PR_CRIT_BOUNDS[0] + 1e-6 < pr_crit < PR_CRIT_BOUNDS[1] - 1e-6):
        raise RuntimeError(
            f"choking pressure ratio search hit its bound ({pr_crit:.6g}) at p0={p0:.6g} Pa"
        )
    g_crit = g_of_pt(pr_crit * p0)

    row = np.empty(pr_grid.shape[0])
    for j, pr in enumerate(pr_grid):
        if pr <= pr_crit:
            # Choked: the throat stays at p_crit whatever the back pressure, so the
            # flux is constant (identical value, not just close) below pr_crit.
            row[j] = g_crit
        elif pr >= 1.0:
            row[j] = 0.0
        else:
            row[j] = g_of_pt(pr * p0)
    return row, pr_crit


def published_flux_row(p0: float, rho0: float, kappa0: float, pr_crit: float,
                       pr_grid: np.ndarray) -> np.ndarray:
    """``eps * sqrt(2 dp rho0)`` with ISO 5167 nozzle expansibility, beta = 0.

    Parameters
    ----------
    p0, rho0, kappa0 : float
        Upstream pressure [Pa], density [kg/m^3] and isentropic exponent [-].
    pr_crit : float
        Critical pressure ratio; ``eps`` is frozen below it (this form does not
        choke, see :class:`rom.flow.gas_tables.GasTables`).
    pr_grid : numpy.ndarray
        Back-pressure ratios on [0, 1].

    Returns
    -------
    numpy.ndarray
        Mass flux [kg/(m^2 s)] at each ratio.
    """
    row = np.empty(pr_grid.shape[0])
    for j, pr in enumerate(pr_grid):
        # beta = 0: the valve port discharges from a large plenum (no approach
        # velocity). D/Do are then unused by fluids but must be given.
        eps = nozzle_expansibility(D=1.0, Do=0.0, P1=p0, P2=max(pr, pr_crit) * p0,
                                   k=kappa0, beta=0.0)
        row[j] = eps * math.sqrt(2.0 * p0 * (1.0 - pr) * rho0)
    return row
