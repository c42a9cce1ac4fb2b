"""The loads of the exponential integrator (:mod:`rom.transient.expint`): the right-hand
side without the linear part the integrator takes exactly, per mode or in the contact basis.

Per mode the linear part is each oscillator's (and the film forces' frozen relaxation);
in the contact basis (:mod:`rom.transient.contact_basis`) it is the whole mechanical block
with the linearised contact, and the loads get back ``K_c x + C_c x'``.
"""

from __future__ import annotations

import math

import numpy as np

from rom.jit import kernel_njit, njit
from rom.transient import layout as ly
from rom.transient.contact_basis import contact_linear_loads
from rom.transient.kernel import rhs


@njit(cache=True)
def mode_tables(par, st):
    """Per mode (reed then retainer): lambda, the slots of q and qdot, omega, zeta, and
    whether it is integrated as an oscillator (``Im lambda > 0``)."""
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    nm = nr + nt
    lam = np.zeros(nm, dtype=np.complex128)
    iq = np.zeros(nm, dtype=np.int64)
    iv = np.zeros(nm, dtype=np.int64)
    om = np.zeros(nm)
    ze = np.zeros(nm)
    osc = np.zeros(nm, dtype=np.bool_)
    for m in range(nm):
        if m < nr:
            om[m], ze[m], iq[m], iv[m] = st[0][m], st[1][m], m, nr + m
        else:
            j = m - nr
            om[m], ze[m], iq[m], iv[m] = st[2][j], st[3][j], 2 * nr + j, 2 * nr + nt + j
        wd = om[m] * math.sqrt(max(1.0 - ze[m] * ze[m], 0.0))
        lam[m] = complex(-ze[m] * om[m], wd)
        osc[m] = wd > 0.0
    return lam, iq, iv, om, ze, osc


@kernel_njit
def full_rate(y, n, nm, iq, iv, om, ze, osc, f0, lam_f, out):
    """The full time derivative from the loads ``n`` (:func:`_loads`)."""
    for i in range(y.shape[0]):
        out[i] = n[i]
    for k in range(lam_f.shape[0]):
        out[f0 + k] += lam_f[k] * y[f0 + k]
    for m in range(nm):
        if osc[m]:
            out[iq[m]] = y[iv[m]]
            out[iv[m]] = n[iv[m]] - 2.0 * ze[m] * om[m] * y[iv[m]] - om[m] ** 2 * y[iq[m]]


@kernel_njit
def loads(t, y, par, st, fl, gs, src, vin, n, aux, nm, iq, iv, om, ze, osc, f0, lam_f):
    """:func:`rom.transient.kernel.rhs`, with the linear part of the non-oscillator modes
    moved into their loads (they are integrated at lambda = 0) and the film forces'
    frozen linear part ``lam_f F`` taken out of theirs."""
    rhs(t, y, par, st, fl, gs, src, vin, n, aux)
    for k in range(lam_f.shape[0]):
        n[f0 + k] -= lam_f[k] * y[f0 + k]
    for m in range(nm):
        if not osc[m]:
            n[iq[m]] = y[iv[m]]
            n[iv[m]] += -2.0 * ze[m] * om[m] * y[iv[m]] - om[m] ** 2 * y[iq[m]]


@kernel_njit
def loads_basis(t, y, par, st, fl, gs, src, vin, n, aux, iq, iv, f0, lam_f, kc, cc):
    """:func:`loads` with the contact basis's linear part: the film forces' ``lam_f F`` out,
    ``K_c x + C_c x'`` (``kc, cc``: :func:`rom.transient.contact_basis.build_basis`) back
    into the modal loads."""
    rhs(t, y, par, st, fl, gs, src, vin, n, aux)
    for k in range(lam_f.shape[0]):
        n[f0 + k] -= lam_f[k] * y[f0 + k]
    contact_linear_loads(y, n, iq, iv, kc, cc, 1.0)


@kernel_njit
def full_rate_basis(y, n, iq, iv, om, ze, f0, lam_f, kc, cc, out):
    """The full time derivative from the loads ``n`` of :func:`loads_basis`."""
    for i in range(y.shape[0]):
        out[i] = n[i]
    for k in range(lam_f.shape[0]):
        out[f0 + k] += lam_f[k] * y[f0 + k]
    for m in range(iq.shape[0]):
        out[iq[m]] = y[iv[m]]
        out[iv[m]] = n[iv[m]] - 2.0 * ze[m] * om[m] * y[iv[m]] - om[m] ** 2 * y[iq[m]]
    contact_linear_loads(y, out, iq, iv, kc, cc, -1.0)
