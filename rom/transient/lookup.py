"""The (lift, |dp|) table lookup both model levels use: one definition each.

Plain functions of scalars and arrays: the 1D model calls them as they are,
the numba kernel (:mod:`rom.transient.kernel`) compiles them with ``njit``, so
both interpolate, clamp and count extrapolation the same way.
"""

from __future__ import annotations

import numpy as np


def grid_cell(x: float, grid: np.ndarray) -> tuple[int, float]:
    """Index and weight for linear interpolation in ``grid``, clamped at the ends.

    Parameters
    ----------
    x : float
    grid : numpy.ndarray
        Increasing, at least two points.

    Returns
    -------
    i, w : int, float
        ``x`` lies at ``grid[i] + w (grid[i+1] - grid[i])`` (w = 0 below, 1 above the grid).
    """
    n = grid.shape[0]
    if x <= grid[0]:
        return 0, 0.0
    if x >= grid[n - 1]:
        return n - 2, 1.0
    i = int(np.searchsorted(grid, x)) - 1
    return i, (x - grid[i]) / (grid[i + 1] - grid[i])


def bilinear_weights(wx: float, wy: float) -> tuple[float, float, float, float]:
    """Weights of the corners (i, j), (i+1, j), (i, j+1), (i+1, j+1) of a cell."""
    return (1 - wx) * (1 - wy), wx * (1 - wy), (1 - wx) * wy, wx * wy


def blend(v: np.ndarray, i: int, j: int, w00: float, w10: float, w01: float, w11: float
          ) -> float:
    """Bilinear value of the 2D table ``v`` in cell (i, j) with the corner weights."""
    return (w00 * v[i, j] + w10 * v[i + 1, j]
            + w01 * v[i, j + 1] + w11 * v[i + 1, j + 1])


def table_excess(lift: float, adp: float, lift_grid: np.ndarray, dp_grid: np.ndarray
                 ) -> tuple[float, float, float]:
    """How far (lift, |dp|) lies outside the table: below the lowest lift, above the
    highest lift, above the highest dp level (0 inside).

    Below the lowest dp level is not counted here (the coefficients are held at that
    level; :func:`rom.transient.extrapolation.low_dp_note` reports it apart, since they
    are not dp-independent there), and neither is a lift below a lowest row at lift 0:
    that row is the closed valve, which a seat penetration (lift < 0) still is,
    with zero flow area; only a lowest row above 0 makes a lower lift an
    extrapolation.
    """
    low = lift_grid[0]
    lift_below = low - lift if (lift < low and low > 0.0) else 0.0
    lift_above = lift - lift_grid[-1] if lift > lift_grid[-1] else 0.0
    dp_above = adp - dp_grid[-1] if adp > dp_grid[-1] else 0.0
    return lift_below, lift_above, dp_above


def bilinear_lookup(x: float, y: float, gx: np.ndarray, gy: np.ndarray, v: np.ndarray
                    ) -> float:
    """Bilinear value of ``v`` on the grid (gx, gy) at (x, y), clamped at the edges.

    :func:`grid_cell`, :func:`bilinear_weights` and :func:`blend` in one call (the
    kernel calls them apart, to share one cell among several tables).
    """
    i, wx = grid_cell(x, gx)
    j, wy = grid_cell(y, gy)
    w00, w10, w01, w11 = bilinear_weights(wx, wy)
    return float(blend(v, i, j, w00, w10, w01, w11))
