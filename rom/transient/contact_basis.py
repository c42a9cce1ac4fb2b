"""The linearised contact in the exponential integrator's linear part: the contact basis.

Why: with the modes alone as the linear part (:mod:`rom.transient.expint`) a reed resting
on its retainer has the contact's stiffness and damping in the explicitly treated loads;
the contact-constrained reed/retainer system has ``|lambda| ~ 9.5e5 1/s`` there (default
scene at 60 ms), so the step sat at the explicit stability limit (``h |lambda| ~ 3``):
59 % of the default run's steps were spent resting. Measured at that state (Jacobian by
central differences): the spectral radius of what the loads keep is 6.7e5 1/s with the
modes as the linear part, still 6.7e5 with the contact's tangent stiffness added but its
damping left in the loads (the floor on the approach speed makes a resting contact
0.5-0.64 times critically damped, :mod:`rom.transient.contact`: its damping is as stiff
as its spring), and 9.1e4 (the films' coupling) with the whole mechanical block, tangent
stiffness and damping, in the linear part. So the linear part here is that block::

    A = [[0, I], [-(Omega^2 + K_c), -(D + C_c)]],   K_c = sum_i k_i g_i g_i^T,
                                                    C_c = sum_i c_i g_i g_i^T,

in the modal coordinates x = (q, r), with ``g_i`` the gradient of point i's penetration
(seat: ``-Phi_i``; retainer: ``(Phi_i, -Psi_i)``) and ``k_i, c_i`` the tangent of the
contact law (:func:`rom.transient.contact.contact_force_tangent`) of every touching point.
Damping is not proportional, so A is diagonalised as it is (complex, 2n x 2n; n = reed +
retainer modes): ``z = W x_full`` has ``z' = Lambda z + W N`` with ``N = f(y) - A y`` the
loads, and every component is integrated by the same exponential Runge-Kutta formulas as
a mode is. The method is consistent for any fixed linear part (what A leaves out is in N)
and keeps its stiff order where N is not stiff, so A needs to follow the contact only
loosely: it is rebuilt (:func:`needs_rebuild`) when the stiffness or damping that the
loads hold against it (the tangents' change since the build, or a new contact, bounded
by ``sum_i |dk_i| |g_i|^2`` and ``sum_i |dc_i| |g_i|^2``, upper bounds of the spectral
radii of the rank-one sums) would put the next step beyond ``h sqrt(dK) <= RELIN`` or
``h dC <= RELIN``: within a third of the explicit stability interval of the stages
(2.8 on both axes for the classical fourth-order method the loads see). A resting contact
changes its tangent slowly: it is rebuilt rarely; an impact's steps are short anyway
(their accuracy sets them), so its changing tangent mostly stays in the loads.

Only one of each complex-conjugate pair of eigenvalues is integrated (the state is real:
``y = y0 + Re(V dz)``, the pair's column counted twice); the columns are computed with the
positions scaled by ``sqrt(diag(Omega^2 + K_c))`` so that the eigenvectors' condition
number says how much rounding the basis adds. Above :data:`COND_MAX`, or where the
eigenvalues do not pair, the build fails and the run goes on with the modes alone.
"""

from __future__ import annotations

import math

import numpy as np

from rom.jit import kernel_njit, njit
from rom.transient import layout as ly
from rom.transient.contact import contact_force_tangent
from rom.transient.kernel_contact import point_kinematics

contact_force_tangent_jit = kernel_njit(inline="always")(contact_force_tangent)

RELIN = 1.0
"""Largest ``h sqrt(dK)`` and ``h dC`` of the contact left in the loads (module docstring)."""

MODES_MAX = 16
"""Most modes (reed + retainer) the basis is built for: a build costs ``O((2n)^3)``, 0.28
ms at the default's 11 modes; at 19 (16 reed modes) its ~230 builds cost more than the
steps they save (bench: 0.81 s CPU against 0.74 s with the modes alone), at the full-order
reference's 107 a build takes ~0.2 s. Such a run keeps the modes alone
(:func:`rom.transient.expint.integrate` builds none)."""

COND_MAX = 1e8
"""Largest condition number of the scaled eigenvectors (rounding: ``COND_MAX`` eps ~ 2e-8
of a state's scale per step at most)."""


@njit(cache=True)
def basis_arrays(nm, nc):
    """Work arrays of the basis for nm modes and nc points: ``lamz, wq, wv, vq, vv, cmap,
    kc, cc`` (:func:`build_basis`), the weights ``cfb`` (16 columns,
    :func:`rom.transient.expint_steps.coefficients_basis`), the coordinate loads of the
    five stages ``fz``, two coordinate vectors and the step limit's excursions."""
    c = np.complex128
    return (np.zeros(2 * nm, dtype=c), np.zeros((2 * nm, nm), dtype=c),
            np.zeros((2 * nm, nm), dtype=c), np.zeros((nm, 2 * nm), dtype=c),
            np.zeros((nm, 2 * nm), dtype=c), np.zeros((2, nc, 2 * nm + 1)),
            np.zeros((nm, nm)), np.zeros((nm, nm)), np.zeros((2 * nm, 16), dtype=c),
            np.zeros((5, 2 * nm), dtype=c), np.zeros(2 * nm, dtype=c),
            np.zeros(2 * nm, dtype=c), np.zeros(2 * nm))


@njit(cache=True)
def gradient_norms(par, st):
    """``|g_i|^2`` of every point's seat (row 0) and retainer (row 1) penetration."""
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    nc = int(par[ly.P_NC])
    phi_c, psi_c = st[4], st[7]
    gsq = np.zeros((2, nc))
    for i in range(nc):
        a = 0.0
        for j in range(nr):
            a += phi_c[i, j] ** 2
        b = 0.0
        for j in range(nt):
            b += psi_c[i, j] ** 2
        gsq[0, i] = a
        gsq[1, i] = a + b
    return gsq


@kernel_njit
def contact_tangents(y, par, st, vin, kt, ct):
    """Tangent stiffness ``kt`` and damping ``ct`` (rows: seat, retainer) of every contact
    point at the state y, with the contact memory ``vin``; 0 where a point is free.

    Returns
    -------
    bool
        Whether any point has a tangent (touches with a force that does not vanish).
    """
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    phi_c, psi_c, k_seat, k_ret, gap0 = st[4], st[7], st[9], st[10], st[11]
    a_seat, a_ret = st[14], st[15]
    chi = par[ly.P_CHI]
    touching = False
    for i in range(int(par[ly.P_NC])):
        w, wd, v, vd = point_kinematics(i, y, nr, nt, phi_c, psi_c)
        kt[0, i], ct[0, i], kt[1, i], ct[1, i] = 0.0, 0.0, 0.0, 0.0
        if w < 0.0 and k_seat[i] > 0.0:
            kt[0, i], ct[0, i] = contact_force_tangent_jit(k_seat[i], -w, -wd, chi, vin[0, i],
                                                           a_seat[i])
        g = gap0[i] + v - w
        if g < 0.0 and k_ret[i] > 0.0:
            kt[1, i], ct[1, i] = contact_force_tangent_jit(k_ret[i], -g, wd - vd, chi,
                                                           vin[1, i], a_ret[i])
        if kt[0, i] > 0.0 or ct[0, i] > 0.0 or kt[1, i] > 0.0 or ct[1, i] > 0.0:
            touching = True
    return touching


@kernel_njit
def needs_rebuild(h, kt, ct, kt0, ct0, gsq):
    """Whether the contact stiffness or damping that the loads hold against the linear
    part built from ``kt0, ct0`` (zeros: the modes alone) exceeds :data:`RELIN` at step h."""
    dk = 0.0
    dc = 0.0
    for s in range(2):
        for i in range(kt.shape[1]):
            dk += abs(kt[s, i] - kt0[s, i]) * gsq[s, i]
            dc += abs(ct[s, i] - ct0[s, i]) * gsq[s, i]
    return h * math.sqrt(dk) > RELIN or h * dc > RELIN


@njit(cache=True)
def build_basis(par, st, kt, ct, lamz, wq, wv, vq, vv, cmap, kc, cc):
    """Diagonalise the linear part with the contact tangents ``kt, ct`` (module docstring).

    Writes the integrated eigenvalues ``lamz``, the rows ``wq, wv`` (positions and rates
    to coordinates; the loads act on the rates only), the columns ``vq, vv``
    (coordinates to positions and rates, a conjugate pair's column doubled), and
    ``cmap[side, i, k]``, how much coordinate k moves point i's seat (side 0) and
    retainer (side 1) gap per unit (its last column: the row's largest entry); ``kc,
    cc``: ``K_c`` and ``C_c`` (n x n, for :func:`contact_linear_loads`).

    Returns
    -------
    int
        The number of coordinates (<= 2n), or 0 when the basis is unusable (eigenvalues
        that do not pair, or condition number above :data:`COND_MAX`).
    """
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    nc = int(par[ly.P_NC])
    n = nr + nt
    phi_c, psi_c = st[4], st[7]
    kc[:, :] = 0.0
    cc[:, :] = 0.0
    grad = np.zeros(n)
    for s in range(2):
        for i in range(nc):
            if kt[s, i] == 0.0 and ct[s, i] == 0.0:
                continue
            for j in range(nr):
                grad[j] = -phi_c[i, j] if s == 0 else phi_c[i, j]
            for j in range(nt):
                grad[nr + j] = 0.0 if s == 0 else -psi_c[i, j]
            for a in range(n):
                for b in range(n):
                    gg = grad[a] * grad[b]
                    kc[a, b] += kt[s, i] * gg
                    cc[a, b] += ct[s, i] * gg
    stiff = kc.copy()
    damp = cc.copy()
    for a in range(n):
        om = st[0][a] if a < nr else st[2][a - nr]
        ze = st[1][a] if a < nr else st[3][a - nr]
        stiff[a, a] += om * om
        damp[a, a] += 2.0 * ze * om
    scale = np.ones(n)
    for a in range(n):
        if stiff[a, a] > 0.0:
            scale[a] = math.sqrt(stiff[a, a])
    # scaled: u = (scale x, x'), A_s = T A T^-1
    amat = np.zeros((2 * n, 2 * n), dtype=np.complex128)
    for a in range(n):
        amat[a, n + a] = scale[a]
        for b in range(n):
            amat[n + a, b] = -stiff[a, b] / scale[b]
            amat[n + a, n + b] = -damp[a, b]
    if not np.all(np.isfinite(amat)):  # a diverged state: the run's own checks stop it
        return 0
    lam, vec = np.linalg.eig(amat)
    if not np.all(np.isfinite(lam)):
        return 0
    inv = np.linalg.inv(vec)
    cond = np.abs(vec).sum(axis=0).max() * np.abs(inv).sum(axis=0).max()
    if not cond <= COND_MAX:
        return 0
    tol = 1e-8 * np.abs(lam).max()
    nz = 0
    n_pos = 0
    n_neg = 0
    for k in range(2 * n):
        im = lam[k].imag
        if im < -tol:
            n_neg += 1
            continue
        wgt = 1.0
        if im > tol:
            n_pos += 1
            wgt = 2.0
        lamz[nz] = lam[k]
        for a in range(n):
            wq[nz, a] = inv[k, a] * scale[a]
            wv[nz, a] = inv[k, n + a]
            vq[a, nz] = wgt * vec[a, k] / scale[a]
            vv[a, nz] = wgt * vec[n + a, k]
        nz += 1
    if n_pos != n_neg:  # a real matrix's complex eigenvalues come in conjugate pairs
        return 0
    last = cmap.shape[2] - 1  # the largest entry of each row, for a quick bound
    for i in range(nc):
        cmap[0, i, last] = 0.0
        cmap[1, i, last] = 0.0
        for k in range(nz):
            w = 0.0j
            for j in range(nr):
                w += phi_c[i, j] * vq[j, k]
            v = 0.0j
            for j in range(nt):
                v += psi_c[i, j] * vq[nr + j, k]
            cmap[0, i, k] = abs(w)
            cmap[1, i, k] = abs(v - w)
            cmap[0, i, last] = max(cmap[0, i, last], cmap[0, i, k])
            cmap[1, i, last] = max(cmap[1, i, last], cmap[1, i, k])
    return nz


@kernel_njit
def contact_linear_loads(y, n, iq, iv, kc, cc, sign):
    """Add back to the modal loads ``n`` what the contact basis's linear part takes out:
    ``K_c x + C_c x'`` times ``sign`` (the loads are ``f(y) - A y``; -1 turns loads back
    into the full rate); ``kc, cc`` from :func:`build_basis`."""
    m = iq.shape[0]
    for a in range(m):
        f = 0.0
        for b in range(m):
            f += kc[a, b] * y[iq[b]] + cc[a, b] * y[iv[b]]
        n[iv[a]] += sign * f
