"""Stages, solution and dense output of the exponential integrator in the contact basis.

The same formulas as per mode (:mod:`rom.transient.expint_steps`; the method in
:mod:`rom.transient.expint`), for the coordinates ``z = W y`` of the linear part with the
linearised contact (:mod:`rom.transient.contact_basis`): the loads enter as ``W N`` (the
rates' rows of W: the positions carry no load there), and every result goes back to the
state as an increment, ``y0 + Re(V dz)``. ``fz[s]``: the projected loads of stage s + 1.
"""

from __future__ import annotations

from rom.jit import kernel_njit
from rom.transient.expint_steps import phi_functions


@kernel_njit
def to_coords(y, iq, iv, wq, wv, nz, z0):
    """The coordinates ``z0 = W y`` of the mechanical states."""
    n = iq.shape[0]
    for k in range(nz):
        z = 0.0j
        for a in range(n):
            z += wq[k, a] * y[iq[a]] + wv[k, a] * y[iv[a]]
        z0[k] = z


@kernel_njit
def project(n_s, iv, wv, nz, fz_s):
    """The loads ``n_s`` (modal forces in the rates' slots) as coordinate loads ``W N``."""
    n = iv.shape[0]
    for k in range(nz):
        f = 0.0j
        for a in range(n):
            f += wv[k, a] * n_s[iv[a]]
        fz_s[k] = f


@kernel_njit
def add_increment(y, dz, iq, iv, vq, vv, nz, out):
    """``out = y + Re(V dz)`` in the mechanical slots."""
    n = iq.shape[0]
    for a in range(n):
        q = 0.0
        v = 0.0
        for k in range(nz):
            d = dz[k]
            q += vq[a, k].real * d.real - vq[a, k].imag * d.imag
            v += vv[a, k].real * d.real - vv[a, k].imag * d.imag
        out[iq[a]] = y[iq[a]] + q
        out[iv[a]] = y[iv[a]] + v


@kernel_njit
def stage_basis(s, h, y, z0, fz, cfb, nz, iq, iv, vq, vv, dz, ytmp):
    """The mechanical states of stage s (2 ... 5), as :func:`rom.transient.expint_steps.stage`."""
    for k in range(nz):
        f1, f2, f3, f4 = fz[0, k], fz[1, k], fz[2, k], fz[3, k]
        if s == 2:
            dz[k] = cfb[k, 14] * z0[k] + h * cfb[k, 2] * f1
        elif s == 3:
            dz[k] = cfb[k, 14] * z0[k] + h * (cfb[k, 3] * f1 + cfb[k, 4] * f2)
        elif s == 4:
            dz[k] = cfb[k, 15] * z0[k] + h * (cfb[k, 5] * f1 + cfb[k, 6] * (f2 + f3))
        else:
            dz[k] = cfb[k, 14] * z0[k] + h * (cfb[k, 7] * f1 + cfb[k, 8] * (f2 + f3)
                                              + cfb[k, 9] * f4)
    add_increment(y, dz, iq, iv, vq, vv, nz, ytmp)


@kernel_njit
def solution_basis(h, y, z0, fz, cfb, nz, iq, iv, vq, vv, dz, ynew, atol, rtol, nr, phi_b):
    """The fourth-order solution's mechanical states into ``ynew``; returns the sum of
    their squared weighted error estimates and the estimate of the bore lift's error."""
    for k in range(nz):
        f1, f4, f5 = fz[0, k], fz[3, k], fz[4, k]
        dz[k] = cfb[k, 15] * z0[k] + h * (cfb[k, 10] * f1 + cfb[k, 11] * f4 + cfb[k, 12] * f5)
    add_increment(y, dz, iq, iv, vq, vv, nz, ynew)
    for k in range(nz):  # dz now holds the coordinates' error estimates
        dz[k] = h * cfb[k, 13] * (2.0 * fz[4, k] - fz[0, k] - fz[3, k])
    err = 0.0
    errlift = 0.0
    for a in range(iq.shape[0]):
        eq = 0.0
        ev = 0.0
        for k in range(nz):
            ez = dz[k]
            eq += vq[a, k].real * ez.real - vq[a, k].imag * ez.imag
            ev += vv[a, k].real * ez.real - vv[a, k].imag * ez.imag
        i, j = iq[a], iv[a]
        sq = atol[i] + rtol * max(abs(y[i]), abs(ynew[i]))
        sv = atol[j] + rtol * max(abs(y[j]), abs(ynew[j]))
        err += (eq / sq) ** 2 + (ev / sv) ** 2
        if a < nr:
            errlift += phi_b[a] * eq
    return err, errlift


@kernel_njit
def dense_basis(theta, h, y, z0, fz, lamz, nz, iq, iv, vq, vv, dz, out):
    """The dense output's mechanical states at ``t + theta h``
    (:func:`rom.transient.expint_steps.dense`), into ``out``."""
    for k in range(nz):
        f1, f4, f5 = fz[0, k], fz[3, k], fz[4, k]
        a = 4.0 * f5 - 3.0 * f1 - f4
        b = 2.0 * f1 - 4.0 * f5 + 2.0 * f4
        x = theta * h * lamz[k]
        e, p1, p2, p3 = phi_functions(x)
        dz[k] = x * p1 * z0[k] + theta * h * (p1 * f1 + theta * p2 * a
                                              + 2.0 * theta * theta * p3 * b)
    add_increment(y, dz, iq, iv, vq, vv, nz, out)
