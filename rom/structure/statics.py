"""Static deflection of the reed against a rigid retainer (unilateral contact).

Used to derive the published 1D model's lift-dependent spring F_s(x), mass m(x)
and damping b(x) from the same reed and retainer as the modal ROM, and to test
wrapping: with a bore-axis load the reed first touches the constant-curvature
retainer at the land edge when x = 2/3 x_max and then wraps outwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from rom.errors import SolveFailed
from rom.structure.bodies import Structure


@dataclass(frozen=True)
class StaticState:
    """Equilibrium under a bore-axis load ``load_n`` with the contacts that close."""

    load_n: float
    u: np.ndarray           # all reed DOFs
    lift_m: float           # at the bore axis
    active: np.ndarray      # (nc,) bool: contact point lies on the retainer
    reaction_n: np.ndarray  # (nc,) contact reactions on the reed (>= 0, downwards)


def solve_static(structure: Structure, load_n: float, max_iter: int = 200) -> StaticState:
    """Active-set solution of ``K u = P e_b - R^T lam``, ``R u <= gap``, ``lam >= 0``.

    Exact for rigid contact (no penalty): each iteration solves the KKT system
    with the active points held on the retainer, then adds the most violated
    point or drops a point whose reaction would pull.
    """
    body = structure.reed
    free = np.setdiff1d(np.arange(body.k.shape[0]), body.fixed)
    k = body.k[np.ix_(free, free)]
    rows = body.rows(structure.contact_s_m)[:, free]
    gap = structure.retainer_gap_m
    eb = body.rows(np.array([structure.planform.bore_axis_s_m]))[0, free]
    f = load_n * eb
    nc = len(gap)
    has = np.isfinite(gap)
    active = np.zeros(nc, bool)
    kf = scipy.linalg.cho_factor(k)
    u = scipy.linalg.cho_solve(kf, f)
    lam = np.zeros(nc)
    for _ in range(max_iter):
        idx = np.flatnonzero(active)
        if idx.size:
            r = rows[idx]
            kinv_rt = scipy.linalg.cho_solve(kf, r.T)
            s = r @ kinv_rt
            lam_a = np.linalg.solve(s, r @ u - gap[idx])
            u_c = u - kinv_rt @ lam_a
        else:
            lam_a = np.zeros(0)
            u_c = u
        viol = np.where(has, rows @ u_c - gap, -np.inf)
        viol[active] = -np.inf
        if idx.size and lam_a.min() < -1e-12 * max(1.0, abs(load_n)):
            active[idx[np.argmin(lam_a)]] = False
            continue
        if viol.max() > 1e-12:
            active[int(np.argmax(viol))] = True
            continue
        lam = np.zeros(nc)
        lam[idx] = lam_a
        u_full = np.zeros(body.k.shape[0])
        u_full[free] = u_c
        return StaticState(load_n, u_full, float(eb @ u_c), active, lam)
    # found by the stress suite (4 reed and 4 retainer elements, a 1e9 Pa retainer, the 1D
    # model's load sweep): a failed solve is an error naming what to change, not a crash
    raise SolveFailed(
        f"static contact of the reed on the retainer did not converge for a bore load of "
        f"{load_n:.6g} N (the 1D model's and fidelity.auto's load sweeps): the active set "
        f"of contact points cycles; refine reed.elements or retainer.elements, or check "
        f"retainer.youngs_modulus_pa and retainer.lift_at_bore_m")


def _held_system(structure: Structure, state: StaticState
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stiffness, mass and bore row of the reed held where it lies on the retainer."""
    body = structure.reed
    free = np.setdiff1d(np.arange(body.k.shape[0]), body.fixed)
    k = body.k[np.ix_(free, free)]
    m = body.m[np.ix_(free, free)]
    # The reed counts as lying on the retainer from the land up to the outermost
    # contact (wrapped). Holding only the active stations would alternate between a
    # pin (one station) and a near-clamp (two neighbours) as the contact front moves
    # between stations, making the tangent frequency jump down with rising load.
    held = np.zeros_like(state.active)
    if state.active.any():
        held[: int(np.flatnonzero(state.active).max()) + 1] = True
        held &= np.isfinite(structure.retainer_gap_m)
    r = body.rows(structure.contact_s_m)[:, free][held]
    eb = body.rows(np.array([structure.planform.bore_axis_s_m]))[0, free]
    if r.shape[0]:
        # Held points: project onto the null space of the constraint rows.
        ns = scipy.linalg.null_space(r)
        k, m, eb = ns.T @ k @ ns, ns.T @ m @ ns, ns.T @ eb
    return k, m, eb


def tangent_modes(structure: Structure, state: StaticState, n: int = 1
                  ) -> tuple[np.ndarray, float]:
    """First angular frequencies and bore stiffness, reed held where it lies on the retainer."""
    k, m, eb = _held_system(structure, state)
    lam = scipy.linalg.eigh(k, m, eigvals_only=True, subset_by_index=[0, n - 1])
    compliance = float(eb @ np.linalg.solve(k, eb))
    # held at the bore itself (a coarse reed lying on the retainer up to and over the
    # bore station): the bore row is in the constraints, the bore does not move, its
    # stiffness is unbounded (the stress suite found the ZeroDivisionError: 4 reed
    # elements on a 50 um retainer, the 1D model's load sweep up to 1e3 N)
    return np.sqrt(lam), (1.0 / compliance if compliance > 0.0 else math.inf)


def rayleigh_mass(structure: Structure, state: StaticState) -> float:
    """Mass at the bore axis of the tangent static shape (Rayleigh-Ritz, one DOF).

    The shape is the held reed's deflection under a bore load, scaled to unit bore
    lift, so ``psi^T M psi`` is the mass that moves with the bore lift. It stays
    finite as the reed wraps (the shape localises near the bore), unlike
    ``k_t / omega_1^2``, whose stiffness grows without bound there.
    """
    k, m, eb = _held_system(structure, state)
    psi = np.linalg.solve(k, eb)
    lift_per_load = float(eb @ psi)
    if not lift_per_load > 0.0:
        raise ValueError("rayleigh_mass: the bore station is held (the reed lies on the "
                         "retainer over the bore), so no shape has a unit bore lift")
    return float(psi @ m @ psi) / lift_per_load**2


def shape_at_lift(structure: Structure, lift_m: float, s_m: np.ndarray) -> np.ndarray:
    """Reed deflection w(s) [m] of the static equilibrium whose bore-axis lift is ``lift_m``.

    The bending shape the steady CFD cases (``cfd_cases/flapper3d``) give the reed at
    one lift: the mounted reed under a bore-axis point load (the resultant of the gas
    pressure, which is concentrated on the head) with rigid retainer contact, so above
    first contact (x/x_max = 2/3) the reed wraps the retainer.  The load is found by
    bisection; below first contact the shape is the point-loaded cantilever's.  At or
    above the retainer's lift at the bore (the retainer itself deflects, as at 120 bar)
    the shape is that of 0.999 x_max scaled to ``lift_m``: the retainer is a cantilever
    from the same land, so its deflection keeps the wrapped shape to first order.

    Parameters
    ----------
    structure : Structure
        Reed and retainer (:func:`rom.structure.bodies.build_structure`).
    lift_m : float
        Bore-axis lift [m], in (0, 1.5 x_max].
    s_m : np.ndarray
        Stations along the reed from the clamp [m].

    Returns
    -------
    np.ndarray
        Deflection at ``s_m`` [m] (0 over the clamped land).

    Raises
    ------
    ValueError
        If ``lift_m`` is not in (0, 1.5 x_max].
    """
    x_max = np.inf
    if structure.retainer_profile is not None:
        x_max = structure.retainer_profile.lift_at_bore_m
    if not 0.0 < lift_m <= 1.5 * x_max:
        raise ValueError(f"lift_m must be in (0, {1.5 * x_max!r}] m, got {lift_m!r}")
    target = min(lift_m, 0.999 * x_max)
    rows = structure.reed.rows(np.asarray(s_m, dtype=float))
    lo, hi = 0.0, 1.0
    while solve_static(structure, hi).lift_m < target:
        hi *= 2.0
        if hi > 1e6:
            raise ValueError(f"lift {target!r} m is not reached by any load below 1e6 N")
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if solve_static(structure, mid).lift_m < target:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12 * hi:
            break
    state = solve_static(structure, 0.5 * (lo + hi))
    return rows @ state.u * (lift_m / state.lift_m)
