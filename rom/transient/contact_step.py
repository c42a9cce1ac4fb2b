"""A step may not jump over a contact: the step limit of the exponential integrator.

The integrator (:mod:`rom.transient.expint`) solves the modes exactly, so in flight its
step may span many periods of the high modes; it sees the loads at its stages only
(``c = 0, 1/2, 1``). A contact point whose gap a fast mode closes and opens again
between two stages would be passed through without a force (found by the undamped
elastic-contact test: a near-clamp seat point touched for 2 us inside a 20 us step,
and a later deep "missed" penetration released energy). So before every step each
free contact point's gap is compared with a bound on how far the modes can move it
within the step; where the bound reaches the gap by more than the deflection
tolerance (``run.atol_lift_m``: a contact that shallow is below the run's
resolution), the step is cut so that every mode that moves that point appreciably
is resolved (``omega h <= 1``), as an explicit method would resolve it everywhere.
Far from contact nothing changes.

Bound of mode j's excursion in a step h under its present load f held constant: with
``z = q' - conj(lambda) q`` the exact change is ``(e^{h lambda} - 1) (z + f / lambda)``
(``h phi_1(h lambda) = (e^{h lambda} - 1) / lambda``), so q moves at most
``|z + f / lambda| min(2, |lambda| h) / Im(lambda)``: the amplitude of the oscillation
about the loaded equilibrium (a mode held still by its load moves little). A mode
without an oscillator moves at most ``|q'| h + |f| h^2 / 2``. The loads change within
the step; where that matters the stages see it (error control).
"""

from __future__ import annotations

import math

from rom.jit import kernel_njit
from rom.transient import layout as ly

OMEGA_H = 1.0
"""A mode that may close a gap is resolved with ``omega h <= OMEGA_H`` (a sixth of a
period between the stages at c = 0, 1/2, 1)."""

SIGNIFICANT = 0.05
"""A mode moves a point appreciably when its excursion bound there exceeds this
fraction of the point's gap."""


@kernel_njit
def _excursion(m, h, y, n, lam, iq, iv, osc):
    q = y[iq[m]]
    v = y[iv[m]]
    if not osc[m]:
        return abs(v) * h + 0.5 * abs(n[iv[m]]) * h * h
    z = complex(v - lam[m].real * q, lam[m].imag * q) + n[iv[m]] / lam[m]
    return abs(z) / lam[m].imag * min(2.0, abs(lam[m]) * h)


@kernel_njit
def _gaps(i, y, nr, nt, st):
    """Gaps of contact point ``i`` to the seat and to the retainer [m] at state ``y``; inf
    on a side without a contact spring there (nothing to touch)."""
    phi_c, psi_c, k_seat, k_ret, gap0 = st[4], st[7], st[9], st[10], st[11]
    w = 0.0
    for j in range(nr):
        w += phi_c[i, j] * y[j]
    v = 0.0
    for j in range(nt):
        v += psi_c[i, j] * y[2 * nr + j]
    g_seat = w if k_seat[i] > 0.0 else math.inf
    g_ret = gap0[i] + v - w if k_ret[i] > 0.0 else math.inf
    return g_seat, g_ret


@kernel_njit
def contact_step_limit(h, y, n, par, st, lam, iq, iv, osc, exc, pen_tol):
    """The largest step <= h that cannot jump over a contact deeper than ``pen_tol``.

    ``n``: the loads at y (:func:`rom.transient.kernel.rhs`); ``exc``: work array of
    one entry per mode; ``pen_tol``: the deflection tolerance (a contact that could
    only be missed by penetrating less than this is below the run's resolution).
    """
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    phi_c, psi_c = st[4], st[7]
    for m in range(nr + nt):
        exc[m] = _excursion(m, h, y, n, lam, iq, iv, osc)
    h_lim = h
    for i in range(int(par[ly.P_NC])):
        g_seat, g_ret = _gaps(i, y, nr, nt, st)
        for side in range(2):
            g = g_seat if side == 0 else g_ret
            if g <= 0.0 or g == math.inf:
                continue  # in contact (the stages see its force), or no spring there
            reach = 0.0
            for j in range(nr):
                reach += abs(phi_c[i, j]) * exc[j]
            if side == 1:
                for j in range(nt):
                    reach += abs(psi_c[i, j]) * exc[nr + j]
            if reach < g + pen_tol:
                continue
            # this point may touch within h: resolve every mode that moves it appreciably
            for j in range(nr + nt):
                a = abs(phi_c[i, j]) if j < nr else (abs(psi_c[i, j - nr]) if side == 1
                                                     else 0.0)
                if a * exc[j] > SIGNIFICANT * g and osc[j]:
                    lm = abs(lam[j])
                    if lm * h_lim > OMEGA_H:
                        h_lim = OMEGA_H / lm
    return h_lim


@kernel_njit
def contact_step_limit_basis(h, y, z0, fz0, lamz, nz, cmap, par, st, exc, pen_tol):
    """:func:`contact_step_limit` in the contact basis (:mod:`rom.transient.contact_basis`).

    The same bound per coordinate k, ``|z_k + f_k / lambda_k| min(2, |lambda_k| h)`` (the
    linear part is stable: tangent stiffness and damping are >= 0), moving point i's gap
    by ``cmap[side, i, k]`` per unit (last column: the row's largest, which bounds the
    reach of a point quickly); ``fz0``: the coordinate loads at the step's start.
    """
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    exc_sum = 0.0
    for k in range(nz):
        lm = abs(lamz[k])
        if lm > 0.0:
            exc[k] = abs(z0[k] + fz0[k] / lamz[k]) * min(2.0, lm * h)
        else:
            exc[k] = abs(fz0[k]) * h
        exc_sum += exc[k]
    last = cmap.shape[2] - 1
    h_lim = h
    for i in range(int(par[ly.P_NC])):
        g_seat, g_ret = _gaps(i, y, nr, nt, st)
        for side in range(2):
            g = g_seat if side == 0 else g_ret
            if g <= 0.0 or g == math.inf or cmap[side, i, last] * exc_sum < g + pen_tol:
                continue  # in contact, no spring there, or out of reach whatever the share
            reach = 0.0
            for k in range(nz):
                reach += cmap[side, i, k] * exc[k]
            if reach < g + pen_tol:
                continue
            for k in range(nz):
                if cmap[side, i, k] * exc[k] > SIGNIFICANT * g:
                    lm = abs(lamz[k])
                    if lm * h_lim > OMEGA_H:
                        h_lim = OMEGA_H / lm
    return h_lim
