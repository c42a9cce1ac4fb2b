"""Grid convergence of a scalar from three meshes: observed order, extrapolation, GCI.

Pure arithmetic, shared by the mesh-study tool (``tools/mesh_independence.py``) and the
tables' per-point uncertainty (:mod:`rom.tables.uncertainty`), so it imports nothing of
the pipeline.

The procedure of Celik et al. (2008), "Procedure for estimation and reporting of
uncertainty due to discretization in CFD applications", J. Fluids Eng. 130, 078001,
which builds on Roache's grid convergence index: from the values f1 (fine), f2, f3
(coarse) on meshes of representative cell size h1 < h2 < h3,

* the observed order p solves ``p = |ln|e32 / e21| + q(p)| / ln r21`` with
  ``q(p) = ln((r21**p - s) / (r32**p - s))``, ``s = sign(e32 / e21)``,
  ``e21 = f2 - f1``, ``e32 = f3 - f2``, ``r21 = h2 / h1``, ``r32 = h3 / h2``
  (q = 0 for a constant refinement ratio). It is solved here as the root of
  ``e32 / e21 = r21**p (r32**p - 1) / (r21**p - 1)`` (the same equation) with Brent's
  method for every ratio: Celik's fixed-point iteration does not converge when r21 < r32;
* the extrapolated value ``f_ext = (r21**p f1 - f2) / (r21**p - 1)``;
* the fine-grid convergence index ``GCI = 1.25 |e21 / f1| / (r21**p - 1)``.

``e32 / e21 > 0`` is monotone convergence if ``e32 / e21 > ln r32 / ln r21`` (the limit of
the right-hand side as p -> 0; 1 for a constant ratio), and otherwise divergence: the
steps do not shrink as any positive order needs. A negative ratio is oscillatory. In
either case p, f_ext and the GCI are not meaningful. The result says
which case it is rather than returning numbers that look like an estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

__all__ = ["GridConvergence", "grid_convergence"]


@dataclass(frozen=True)
class GridConvergence:
    """Three-mesh convergence estimate of one quantity.

    Attributes
    ----------
    kind : str
        ``"monotone"`` (same sign, an order in (0, 20]: an estimate is given),
        ``"diverging"`` (same sign, but the steps do not shrink as any positive order
        needs), ``"out_of_range"`` (they shrink faster than order 20: the coarse mesh
        is not in the asymptotic range), ``"oscillatory"`` (sign change) or ``"exact"``
        (the two finest agree to round-off).
    order : float
        Observed order p (NaN unless ``kind == "monotone"``).
    extrapolated : float
        Richardson-extrapolated value (NaN unless monotone; f1 if exact).
    gci_fine : float
        Fine-grid convergence index, a relative uncertainty band of f1 (NaN unless
        monotone; 0 if exact).
    rel_change_fine : float
        |f1 - f2| / |f1|, the change between the two finest meshes.
    """

    kind: str
    order: float
    extrapolated: float
    gci_fine: float
    rel_change_fine: float


_SAFETY = 1.25  # Roache's factor of safety for three-mesh studies
_MAX_ORDER = 20.0  # orders above this are not a discretisation error


def grid_convergence(values: tuple[float, float, float], cell_sizes: tuple[float, float, float],
                     *, max_iter: int = 200, tol: float = 1e-12) -> GridConvergence:
    """Observed order, extrapolated value and GCI of ``values`` on three meshes.

    Parameters
    ----------
    values : (f1, f2, f3)
        The quantity on the fine, medium and coarse mesh.
    cell_sizes : (h1, h2, h3)
        Representative cell sizes, increasing (any consistent unit; only ratios matter).
    max_iter, tol
        Root search for p (Brent).

    Returns
    -------
    GridConvergence

    Raises
    ------
    ValueError
        If a value is not finite, the cell sizes are not positive and increasing, or
        f1 is zero (the relative measures are undefined).
    """
    f1, f2, f3 = (float(v) for v in values)
    h1, h2, h3 = (float(h) for h in cell_sizes)
    for name, v in (("f1", f1), ("f2", f2), ("f3", f3)):
        if not math.isfinite(v):
            raise ValueError(f"grid_convergence: {name} = {v!r}, allowed a finite number")
    if not (0.0 < h1 < h2 < h3 and math.isfinite(h3)):
        raise ValueError(f"grid_convergence: cell_sizes {cell_sizes!r}, allowed "
                         "0 < h1 < h2 < h3 (fine to coarse)")
    if f1 == 0.0:
        raise ValueError("grid_convergence: f1 = 0, allowed a non-zero fine-mesh value")
    e21, e32 = f2 - f1, f3 - f2
    rel = abs(e21 / f1)
    scale = max(abs(f1), abs(f2), abs(f3))
    nan = math.nan
    if abs(e21) <= 1e-14 * scale:
        return GridConvergence("exact", nan, f1, 0.0, rel)
    if abs(e32) <= 1e-14 * scale:  # a step from nothing: no positive order fits
        return GridConvergence("diverging", nan, nan, nan, rel)
    if e32 / e21 < 0.0:
        return GridConvergence("oscillatory", nan, nan, nan, rel)
    r21, r32 = h2 / h1, h3 / h2
    ratio = abs(e32 / e21)

    def mismatch(p: float) -> float:
        # e32 / e21 of f0 + C h**p, the form Celik's q(p) rearranges
        return (p * math.log(r21) + math.log(math.expm1(p * math.log(r32)))
                - math.log(math.expm1(p * math.log(r21))) - math.log(ratio))

    # the ratio falls to ln r32 / ln r21 as p -> 0 and grows without bound with p, so a
    # positive order exists only above that limit
    p_lo, p_hi = 1e-6, _MAX_ORDER
    if mismatch(p_lo) >= 0.0:
        return GridConvergence("diverging", nan, nan, nan, rel)
    if mismatch(p_hi) <= 0.0:
        return GridConvergence("out_of_range", nan, nan, nan, rel)
    p = brentq(mismatch, p_lo, p_hi, xtol=tol, rtol=4 * np.finfo(float).eps,
               maxiter=max_iter)
    rp = r21**p
    return GridConvergence("monotone", p, (rp * f1 - f2) / (rp - 1.0),
                           _SAFETY * rel / (rp - 1.0), rel)
