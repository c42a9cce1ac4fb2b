"""Node distributions along the edges of the flapper3d mesh, pure numpy.

:func:`graded` is the one-sided geometric grading every block uses; :func:`ring_grid`,
with :func:`tent_sizes` and :func:`tent_count`, grades the plan rings of the corner
refinement (:mod:`rom.cfd.flapper3d.corner`), where each radial line has its own first
cell at either end; :func:`hermite_nodes` places graded nodes on a curved block edge.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["RECESS_TOP_CELL_M", "graded", "graded_rows", "hermite_nodes", "ring_grid", "tent_count",
           "tent_sizes"]

RECESS_TOP_CELL_M: float = 0.06e-3
"""Top cell of the recess layers (at z0, the plate face over the bore) at resolution 1
without corner refinement, about half the uniform 0.125 mm land cell (the axisymmetric
mesh's recess rows start at half its land cell too)."""


def graded(n: int, first: float) -> np.ndarray:
    """Node fractions 0..1 of ``n`` geometric cells whose first cell is ``first`` (fraction)."""
    if n * first >= 1.0 or n == 1:
        return np.linspace(0.0, 1.0, n + 1)
    lo, hi = 1.0, 2.0
    while first * (hi**n - 1.0) / (hi - 1.0) < 1.0:
        hi *= 2.0
    for _ in range(200):
        q = 0.5 * (lo + hi)
        if first * (q**n - 1.0) / (q - 1.0) < 1.0:
            lo = q
        else:
            hi = q
    q = 0.5 * (lo + hi)
    sizes = first * q ** np.arange(n)
    f = np.concatenate(([0.0], np.cumsum(sizes)))
    f /= f[-1]
    f[-1] = 1.0
    return f


def graded_rows(n: int, first: np.ndarray) -> np.ndarray:
    """:func:`graded` for many first cells at once: (m, n + 1) node fractions.

    Parameters
    ----------
    n : int
        Cells per row.
    first : np.ndarray
        (m,) first cells as fractions of each row's length.
    """
    first = np.asarray(first, dtype=float).ravel()
    out = np.tile(np.linspace(0.0, 1.0, n + 1), (first.size, 1))
    todo = (n * first < 1.0) & (n > 1)
    if not np.any(todo):
        return out
    a = first[todo]

    def span(q: np.ndarray) -> np.ndarray:
        return a * (q**n - 1.0) / (q - 1.0)

    lo, hi = np.ones_like(a), np.full_like(a, 2.0)
    while np.any(span(hi) < 1.0):
        hi = np.where(span(hi) < 1.0, 2.0 * hi, hi)
    for _ in range(100):
        q = 0.5 * (lo + hi)
        short = span(q) < 1.0
        lo, hi = np.where(short, q, lo), np.where(short, hi, q)
    q = 0.5 * (lo + hi)
    f = np.concatenate([np.zeros((a.size, 1)),
                        np.cumsum(a[:, None] * q[:, None] ** np.arange(n), axis=1)], axis=1)
    f /= f[:, -1:]
    f[:, -1] = 1.0
    out[todo] = f
    return out


def _tent(n: int, a: float, b: float, q: float) -> np.ndarray:
    """Cell sizes ``min(a q^i, b q^(n-1-i))``, i = 0..n-1 (b = inf: one-sided)."""
    i = np.arange(n, dtype=float)
    return np.minimum(a * q**i, b * q ** (n - 1.0 - i))


def tent_sizes(n: int, first_a: float, first_b: float, length: float) -> np.ndarray:
    """``n`` cell sizes spanning ``length`` that grow geometrically from both ends.

    Cell i is ``min(a q^i, b q^(n-1-i))`` with the one growth ratio q >= 1 that makes
    them span ``length``: the first cell is ``first_a``, the last ``first_b`` (``inf``:
    graded from the first end only), and no two neighbours differ by more than q.
    When ``n`` cells of the smaller end size already span ``length`` or more, the cells
    are uniform (and so no larger than asked).

    Parameters
    ----------
    n : int
        Cells, >= 1.
    first_a, first_b : float
        Wanted end cell sizes [m] (``first_b`` may be ``inf``).
    length : float
        Edge length [m], > 0.

    Returns
    -------
    np.ndarray
        (n,) cell sizes summing to ``length``.
    """
    lo_end = min(first_a, first_b)
    if n == 1 or n * lo_end >= length:
        return np.full(n, length / n)
    lo, hi = 1.0, 2.0
    while _tent(n, first_a, first_b, hi).sum() < length:
        hi *= 2.0
    for _ in range(200):
        q = 0.5 * (lo + hi)
        lo, hi = (q, hi) if _tent(n, first_a, first_b, q).sum() < length else (lo, q)
    sizes = _tent(n, first_a, first_b, 0.5 * (lo + hi))
    return sizes * (length / sizes.sum())


def tent_count(first_a: float, first_b: float, length: float, growth: float) -> int:
    """Fewest cells of :func:`tent_sizes` whose growth ratio stays <= ``growth``.

    Parameters
    ----------
    first_a, first_b : float
        End cell sizes [m] (either may be ``inf``, not both).
    length : float
        Edge length [m].
    growth : float
        Largest neighbour-to-neighbour size ratio, > 1.

    Returns
    -------
    int
        The count (1 when one cell of the smaller end size spans ``length``).
    """
    small = min(first_a, first_b)
    if small >= length:
        return 1
    # bound: two one-sided halves from the smaller end size, each spanning half
    n_max = 2 * math.ceil(math.log1p(0.5 * length * (growth - 1.0) / small)
                          / math.log(growth)) + 1
    for n in range(1, n_max + 1):
        if _tent(n, first_a, first_b, growth).sum() >= length:
            return n
    return n_max


def ring_grid(inner: np.ndarray, outer: np.ndarray, first_in_m: np.ndarray | None,
              first_out_m: np.ndarray | None, n: int) -> np.ndarray:
    """Nodes of a ring block between two node rows, graded along each line on its own.

    Line j runs straight from ``inner[j]`` to ``outer[j]`` with ``n`` cells whose end
    cells are ``first_in_m[j]`` and ``first_out_m[j]`` (None: that end is free) as in
    :func:`tent_sizes`; the end rows are ``inner`` and ``outer`` exactly.

    Parameters
    ----------
    inner, outer : np.ndarray
        (m, 2) end nodes of the lines [m].
    first_in_m, first_out_m : np.ndarray or None
        (m,) wanted end cells [m]; at least one is given.
    n : int
        Cells along every line.

    Returns
    -------
    np.ndarray
        (m, n + 1, 2) nodes.
    """
    length = np.linalg.norm(outer - inner, axis=1)
    m = inner.shape[0]
    a = np.full(m, np.inf) if first_in_m is None else np.asarray(first_in_m, float)
    b = np.full(m, np.inf) if first_out_m is None else np.asarray(first_out_m, float)
    f = np.empty((m, n + 1))
    for j in range(m):
        if np.isinf(a[j]):  # grade from the outer end: mirror
            sizes = tent_sizes(n, b[j], a[j], length[j])[::-1]
        else:
            sizes = tent_sizes(n, a[j], b[j], length[j])
        f[j] = np.concatenate(([0.0], np.cumsum(sizes))) / length[j]
    f[:, -1] = 1.0
    grid = inner[:, None, :] + f[:, :, None] * (outer - inner)[:, None, :]
    grid[:, 0], grid[:, -1] = inner, outer
    return grid


def hermite_nodes(a: np.ndarray, b: np.ndarray, ta: float, tb: float, n: int,
                  first: float) -> np.ndarray:
    """``n`` geometric cells (first cell ``first`` [m] at a) along a cubic Hermite curve.

    The curve leaves ``a`` at angle ``ta`` and arrives at ``b`` at angle ``tb`` [rad]."""
    chord = float(np.linalg.norm(b - a))
    da = chord * np.array([math.cos(ta), math.sin(ta)])
    db = chord * np.array([math.cos(tb), math.sin(tb)])
    t = np.linspace(0.0, 1.0, 2001)[:, None]
    curve = (
        (2 * t**3 - 3 * t**2 + 1) * a + (t**3 - 2 * t**2 + t) * da
        + (-2 * t**3 + 3 * t**2) * b + (t**3 - t**2) * db
    )
    arc = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(curve, axis=0), axis=1))))
    target = graded(n, first / arc[-1]) * arc[-1]
    out = np.stack([np.interp(target, arc, curve[:, 0]), np.interp(target, arc, curve[:, 1])], 1)
    out[0], out[-1] = a, b
    return out
