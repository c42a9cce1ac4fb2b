"""Numba-compiled lookups in the gas tables: mass flux and isothermal p(rho).

Pure interpolation on the raw arrays of a :class:`rom.flow.gas_tables.GasTables`
(passed one by one, since numba cannot take the dataclass). The transient
kernel calls these directly; :class:`~rom.flow.gas_tables.GasTables` calls them
element-wise through the ``fill_*`` loops, so kernel and post-processing agree
bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from rom.jit import njit

__all__ = [
    "density_from_pressure",
    "fill_density",
    "fill_flux",
    "fill_pressure",
    "flux_in_range",
    "flux_signed",
    "pressure_from_density",
]


@njit(cache=True)
def _interp_g(log_p_grid: np.ndarray, pr_grid: np.ndarray, G: np.ndarray,
              p_up: float, pr: float) -> float:
    """Bilinear interpolation of ``G`` in (ln p_up, pr); ``p_up > 0``, pr in [0, 1]."""
    n_p = log_p_grid.shape[0]
    n_pr = pr_grid.shape[0]
    # Uniform grids: the cell index is computed directly instead of searched, which
    # keeps the lookup O(1) in the kernel's inner loop.
    dx = (log_p_grid[n_p - 1] - log_p_grid[0]) / (n_p - 1)
    t = (math.log(p_up) - log_p_grid[0]) / dx
    scale = 1.0
    if t < 0.0:
        # Below the grid: take the edge row and scale it by p_up / p_edge. For an
        # ideal gas at fixed pr and T0, G is exactly proportional to p0, so this
        # is far better than a flat clamp and still never raises in the kernel.
        i = 0
        w = 0.0
        scale = p_up / math.exp(log_p_grid[0])
    elif t >= n_p - 1:
        i = n_p - 2
        w = 1.0
        scale = p_up / math.exp(log_p_grid[n_p - 1])
    else:
        i = int(t)
        w = t - i
    dpr = (pr_grid[n_pr - 1] - pr_grid[0]) / (n_pr - 1)
    u = (pr - pr_grid[0]) / dpr
    if u <= 0.0:
        j = 0
        v = 0.0
    elif u >= n_pr - 1:
        j = n_pr - 2
        v = 1.0
    else:
        j = int(u)
        v = u - j
    g0 = G[i, j] + v * (G[i, j + 1] - G[i, j])
    g1 = G[i + 1, j] + v * (G[i + 1, j + 1] - G[i + 1, j])
    return scale * (g0 + w * (g1 - g0))


@njit(cache=True)
def flux_signed(log_p_grid: np.ndarray, pr_grid: np.ndarray, G: np.ndarray,
                p_a: float, p_b: float) -> float:
    """Signed mass flux from side a to side b [kg/(m^2 s)].

    The upstream side is whichever has the higher pressure, so reverse flow
    (``p_b > p_a``) returns ``-G(p_b, p_a/p_b)``. ``G`` is interpolated bilinearly
    in (ln p_up, pr). Because ``G(pr=1) = 0`` exactly, the result is continuous
    (and zero) as ``p_b`` crosses ``p_a``.

    Parameters
    ----------
    log_p_grid : numpy.ndarray, shape (np_,)
        ``GasTables.log_p_grid`` (uniform).
    pr_grid : numpy.ndarray, shape (npr,)
        ``GasTables.pr_grid`` (uniform on [0, 1]).
    G : numpy.ndarray, shape (np_, npr)
        ``GasTables.G_nozzle`` or ``GasTables.G_published``.
    p_a, p_b : float
        Pressures [Pa].

    Returns
    -------
    float
        Flux, positive if ``p_a > p_b``, 0.0 if equal.

    Notes
    -----
    Out-of-range upstream pressure never raises (the kernel must not throw): the
    edge row of the table is used, scaled by ``p_up / p_edge`` (exact for an ideal
    gas, since G is proportional to p0 at fixed pr and T0). Check
    :func:`flux_in_range` to record such events. A negative downstream pressure
    is treated as pr = 0 (fully choked); a non-positive upstream pressure gives 0.

    The last pr cell (``1 - pr < 1/(npr-1)``) is linear in dp while the exact flux
    goes like sqrt(dp); inside that cell the table underestimates the flux (by up
    to ~30 % at mid-cell, 100 % relative as dp -> 0, but the absolute error is
    bounded by G at ``pr = 1 - 1/(npr-1)``). This acts as a regularisation of the
    infinite slope dG/d(dp) at dp = 0, which an explicit integrator benefits from.
    """
    if p_a == p_b:
        return 0.0
    if p_a > p_b:
        p_up = p_a
        p_dn = p_b
        sign = 1.0
    else:
        p_up = p_b
        p_dn = p_a
        sign = -1.0
    if p_up <= 0.0:
        return 0.0
    pr = p_dn / p_up
    if pr < 0.0:
        pr = 0.0
    return sign * _interp_g(log_p_grid, pr_grid, G, p_up, pr)


@njit(cache=True)
def flux_in_range(log_p_grid: np.ndarray, p_a: float, p_b: float) -> bool:
    """Whether ``max(p_a, p_b)`` lies inside the tabulated upstream-pressure range.

    Parameters
    ----------
    log_p_grid : numpy.ndarray, shape (np_,)
        ``GasTables.log_p_grid``.
    p_a, p_b : float
        Pressures [Pa].

    Returns
    -------
    bool
        True iff ``exp(log_p_grid[0]) <= max(p_a, p_b) <= exp(log_p_grid[-1])``.
        False for a non-positive upstream pressure.
    """
    p_up = max(p_a, p_b)
    if p_up <= 0.0:
        return False
    x = math.log(p_up)
    return log_p_grid[0] <= x <= log_p_grid[log_p_grid.shape[0] - 1]


@njit(cache=True)
def pressure_from_density(rho_grid: np.ndarray, p_of_rho: np.ndarray, rho: float) -> float:
    """Isothermal pressure ``p(rho, T0)`` [Pa] by linear interpolation.

    Parameters
    ----------
    rho_grid : numpy.ndarray, shape (nrho,)
        ``GasTables.rho_grid`` (uniform).
    p_of_rho : numpy.ndarray, shape (nrho,)
        ``GasTables.p_of_rho``.
    rho : float
        Density [kg/m^3].

    Returns
    -------
    float
        Pressure [Pa]. Beyond the grid ends the end segments are extrapolated
        linearly (never raises; the grid spans 0.5 p_min .. 1.2 p_max so this only
        happens for states far outside the design range).
    """
    n = rho_grid.shape[0]
    dr = (rho_grid[n - 1] - rho_grid[0]) / (n - 1)
    t = (rho - rho_grid[0]) / dr
    if t < 0.0:
        i = 0
    elif t >= n - 1:
        i = n - 2
    else:
        i = int(t)
    w = t - i  # outside [0, 1] on the end segments -> linear extrapolation
    return p_of_rho[i] + w * (p_of_rho[i + 1] - p_of_rho[i])


@njit(cache=True)
def density_from_pressure(rho_grid: np.ndarray, p_of_rho: np.ndarray, p: float) -> float:
    """Isothermal density ``rho(p, T0)`` [kg/m^3], inverse of
    :func:`pressure_from_density`.

    Uses the same piecewise-linear segments (found by binary search, since
    ``p_of_rho`` is monotonic but not uniform), so the two functions are exact
    inverses of each other up to rounding. Linear extrapolation beyond the ends.

    Parameters
    ----------
    rho_grid : numpy.ndarray, shape (nrho,)
        ``GasTables.rho_grid``.
    p_of_rho : numpy.ndarray, shape (nrho,)
        ``GasTables.p_of_rho`` (strictly increasing).
    p : float
        Pressure [Pa].

    Returns
    -------
    float
        Density [kg/m^3].
    """
    n = p_of_rho.shape[0]
    i = int(np.searchsorted(p_of_rho, p)) - 1
    if i < 0:
        i = 0
    elif i > n - 2:
        i = n - 2
    w = (p - p_of_rho[i]) / (p_of_rho[i + 1] - p_of_rho[i])
    return rho_grid[i] + w * (rho_grid[i + 1] - rho_grid[i])


@njit(cache=True)
def fill_flux(log_p_grid: np.ndarray, pr_grid: np.ndarray, G: np.ndarray,
              pa: np.ndarray, pb: np.ndarray, out: np.ndarray) -> None:
    """``out[k] = flux_signed(..., pa[k], pb[k])`` for 1-D arrays of equal length."""
    for k in range(out.shape[0]):
        out[k] = flux_signed(log_p_grid, pr_grid, G, pa[k], pb[k])


@njit(cache=True)
def fill_pressure(rho_grid: np.ndarray, p_of_rho: np.ndarray,
                   rho: np.ndarray, out: np.ndarray) -> None:
    """``out[k] = pressure_from_density(..., rho[k])`` for 1-D arrays."""
    for k in range(out.shape[0]):
        out[k] = pressure_from_density(rho_grid, p_of_rho, rho[k])


@njit(cache=True)
def fill_density(rho_grid: np.ndarray, p_of_rho: np.ndarray,
                 p: np.ndarray, out: np.ndarray) -> None:
    """``out[k] = density_from_pressure(..., p[k])`` for 1-D arrays."""
    for k in range(out.shape[0]):
        out[k] = density_from_pressure(rho_grid, p_of_rho, p[k])
