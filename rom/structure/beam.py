"""Euler-Bernoulli beam finite elements with a varying cross-section.

One small idea: cubic Hermite elements (deflection ``w`` and slope ``theta`` per
node) whose bending stiffness ``EI(s)`` and mass per length ``mu(s)`` may vary
along the element; both are integrated with Gauss-Legendre quadrature so a real
reed planform (neck widening into a head) is represented without stepping.

Global DOF order is ``[w_0, theta_0, w_1, theta_1, ...]``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg

ArrayFn = Callable[[np.ndarray], np.ndarray]

# Four Gauss points integrate the cubic-Hermite mass matrix exactly for linear
# mu(s) and stay accurate for the smooth head chord; frequencies converge h^4.
N_GAUSS = 4


def hermite(xi: np.ndarray, le: float) -> tuple[np.ndarray, np.ndarray]:
    """Hermite shape functions and their second derivatives on one element.

    Parameters
    ----------
    xi : ndarray
        Local coordinate in [0, 1].
    le : float
        Element length in m.

    Returns
    -------
    N, B : ndarray, shape (len(xi), 4)
        ``w = N @ u_e`` and curvature ``w'' = B @ u_e``.
    """
    xi = np.asarray(xi, dtype=float)
    n = np.stack(
        [
            1 - 3 * xi**2 + 2 * xi**3,
            le * (xi - 2 * xi**2 + xi**3),
            3 * xi**2 - 2 * xi**3,
            le * (-(xi**2) + xi**3),
        ],
        axis=-1,
    )
    b = np.stack(
        [
            (-6 + 12 * xi) / le**2,
            (-4 + 6 * xi) / le,
            (6 - 12 * xi) / le**2,
            (-2 + 6 * xi) / le,
        ],
        axis=-1,
    )
    return n, b


@dataclass(frozen=True)
class BeamMesh:
    """Nodes of a straight beam and its section properties.

    Attributes
    ----------
    nodes_s_m : ndarray
        Node positions along the beam axis, strictly increasing, in m.
    ei_fn, mu_fn : callable
        Bending stiffness EI(s) in N m^2 and mass per length mu(s) in kg/m.
    """

    nodes_s_m: np.ndarray
    ei_fn: ArrayFn
    mu_fn: ArrayFn

    @property
    def n_dof(self) -> int:
        return 2 * len(self.nodes_s_m)

    def gauss_points(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Element index, position s and weight*length of every Gauss point."""
        xg, wg = np.polynomial.legendre.leggauss(N_GAUSS)
        xg = 0.5 * (xg + 1.0)
        wg = 0.5 * wg
        s = self.nodes_s_m
        le = np.diff(s)
        elem = np.repeat(np.arange(len(le)), N_GAUSS)
        sg = (s[:-1, None] + le[:, None] * xg[None, :]).ravel()
        wj = (le[:, None] * wg[None, :]).ravel()
        return elem, sg, wj

    def matrices(self, from_s_m: float = -math.inf) -> tuple[np.ndarray, np.ndarray]:
        """Assemble global stiffness K and consistent mass M (unconstrained).

        Elements ending at or before ``from_s_m`` (inside a clamp) are left out.
        """
        s = self.nodes_s_m
        xg, wg = np.polynomial.legendre.leggauss(N_GAUSS)
        xg = 0.5 * (xg + 1.0)
        wg = 0.5 * wg
        k = np.zeros((self.n_dof, self.n_dof))
        m = np.zeros_like(k)
        first = 0
        if math.isfinite(from_s_m):
            first = max(int(np.searchsorted(s, from_s_m + 1e-12, side="right")) - 1, 0)
        for e in range(first, len(s) - 1):
            le = s[e + 1] - s[e]
            n, b = hermite(xg, le)
            sg = s[e] + le * xg
            ei = self.ei_fn(sg) * wg * le
            mu = self.mu_fn(sg) * wg * le
            idx = slice(2 * e, 2 * e + 4)
            k[idx, idx] += b.T @ (ei[:, None] * b)
            m[idx, idx] += n.T @ (mu[:, None] * n)
        return k, m

    def shape_rows(self, s_points: np.ndarray) -> np.ndarray:
        """Rows ``R`` with ``w(s_points) = R @ u`` (deflection interpolation)."""
        s = self.nodes_s_m
        s_points = np.atleast_1d(np.asarray(s_points, dtype=float))
        if np.any(s_points < s[0] - 1e-12) or np.any(s_points > s[-1] + 1e-12):
            raise ValueError(
                f"points {s_points} lie outside the beam [{s[0]:.6g}, {s[-1]:.6g}] m"
            )
        e = np.clip(np.searchsorted(s, s_points, side="right") - 1, 0, len(s) - 2)
        le = s[e + 1] - s[e]
        xi = (s_points - s[e]) / le
        rows = np.zeros((len(s_points), self.n_dof))
        for i in range(len(s_points)):
            n, _ = hermite(np.array([xi[i]]), le[i])
            rows[i, 2 * e[i] : 2 * e[i] + 4] = n[0]
        return rows

    def load_vector(self, q_at_gauss: np.ndarray) -> np.ndarray:
        """Consistent nodal load for a distributed load given at the Gauss points.

        Parameters
        ----------
        q_at_gauss : ndarray, shape (n_gauss_total,) or (n_gauss_total, n_cases)
            Load per length in N/m at the points returned by :meth:`gauss_points`.
        """
        s = self.nodes_s_m
        xg, _ = np.polynomial.legendre.leggauss(N_GAUSS)
        xg = 0.5 * (xg + 1.0)
        _, _, wj = self.gauss_points()
        q = np.asarray(q_at_gauss, dtype=float)
        q2 = q.reshape(q.shape[0], -1) * wj[:, None]
        f = np.zeros((self.n_dof, q2.shape[1]))
        for e in range(len(s) - 1):
            n, _ = hermite(xg, s[e + 1] - s[e])
            f[2 * e : 2 * e + 4] += n.T @ q2[e * N_GAUSS : (e + 1) * N_GAUSS]
        return f.reshape((self.n_dof,) + q.shape[1:])


def clamped_dofs(mesh: BeamMesh, clamp_end_s_m: float) -> np.ndarray:
    """Indices of the DOFs held by a clamp covering ``s <= clamp_end_s_m``."""
    nodes = np.flatnonzero(mesh.nodes_s_m <= clamp_end_s_m + 1e-12)
    if len(nodes) == 0:
        raise ValueError(f"clamp end {clamp_end_s_m} m lies before the first node")
    return np.sort(np.concatenate([2 * nodes, 2 * nodes + 1]))


def clamped_system(
    mesh: BeamMesh, clamp_end_s_m: float, rotational_stiffness_n_m_rad: float = math.inf
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stiffness, mass and held DOFs of the beam clamped over ``s <= clamp_end_s_m``.

    A rigid clamp (``rotational_stiffness_n_m_rad = inf``) holds every DOF of the
    nodes in it (:func:`clamped_dofs`). A compliant clamp holds the deflection at its
    edge and resists the edge slope ``theta`` with a rotational spring, moment
    ``k_theta * theta``: the clamp's own compliance (the reed bending and bearing
    inside a clamp that does not hold it perfectly at its edge). The beam inside
    the clamp is held; its elements are left out of both matrices, since otherwise
    the last one would tie the edge slope to the held nodes with its own stiffness,
    about 4 EI / h, a second and much stiffer spring in parallel. Leaving them out
    does not change the rigid case (all their DOFs are held).

    Parameters
    ----------
    mesh : BeamMesh
    clamp_end_s_m : float
        Clamp edge in m; a compliant clamp needs a node there.
    rotational_stiffness_n_m_rad : float
        ``k_theta`` in N m/rad, ``>= 0``; ``inf`` is a rigid clamp, 0 a pin.

    Returns
    -------
    k, m : ndarray
        Global stiffness (with the clamp spring) and consistent mass.
    fixed : ndarray
        Indices of the held DOFs.
    """
    k_theta = float(rotational_stiffness_n_m_rad)
    if not k_theta >= 0.0:
        raise ValueError(f"rotational stiffness {k_theta!r} N m/rad: allowed >= 0 (inf: rigid)")
    k, m = mesh.matrices(from_s_m=clamp_end_s_m)
    fixed = clamped_dofs(mesh, clamp_end_s_m)
    if math.isinf(k_theta):
        return k, m, fixed
    edge = int(fixed[-1]) // 2
    if abs(mesh.nodes_s_m[edge] - clamp_end_s_m) > 1e-12:
        raise ValueError(f"a compliant clamp needs a node at its edge {clamp_end_s_m!r} m; "
                         f"the nearest node inside it is at {mesh.nodes_s_m[edge]!r} m")
    k[2 * edge + 1, 2 * edge + 1] += k_theta
    return k, m, fixed[fixed != 2 * edge + 1]


@dataclass(frozen=True)
class Modes:
    """Mass-normalised modes of a constrained beam.

    Attributes
    ----------
    omega_rad_s : ndarray, shape (n,)
        Angular natural frequencies, ascending.
    phi : ndarray, shape (n_dof_total, n)
        Mode shapes on all DOFs (zeros on clamped ones), ``phi.T M phi = I``.
    """

    omega_rad_s: np.ndarray
    phi: np.ndarray

    @property
    def freq_hz(self) -> np.ndarray:
        return self.omega_rad_s / (2 * np.pi)


def solve_modes(
    k: np.ndarray, m: np.ndarray, fixed: np.ndarray, n_modes: int | None = None
) -> Modes:
    """Generalised eigenproblem ``K phi = omega^2 M phi`` on the free DOFs.

    ``n_modes=None`` keeps all modes: the modal basis is then complete and the
    modal model is the unreduced finite-element model in other coordinates.
    """
    free = np.setdiff1d(np.arange(k.shape[0]), fixed)
    kf = k[np.ix_(free, free)]
    mf = m[np.ix_(free, free)]
    n_all = len(free)
    n = n_all if n_modes is None else int(n_modes)
    if not 1 <= n <= n_all:
        raise ValueError(f"n_modes={n_modes}: allowed 1..{n_all} (the free DOFs of the mesh)")
    lam, vec = scipy.linalg.eigh(kf, mf, subset_by_index=[0, n - 1])
    phi = np.zeros((k.shape[0], n))
    phi[free] = vec
    return Modes(np.sqrt(np.maximum(lam, 0.0)), phi)


def static_solve(k: np.ndarray, f: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """Linear static deflection with the given DOFs held at zero."""
    free = np.setdiff1d(np.arange(k.shape[0]), fixed)
    u = np.zeros(k.shape[0])
    u[free] = np.linalg.solve(k[np.ix_(free, free)], f[free])
    return u
