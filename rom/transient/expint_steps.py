"""The weights, stages and dense output of the exponential integrator (:mod:`rom.transient.expint`).

Split from the step loop so that each file holds one idea; the method and its
sources are described there. Per mode, ``X = h lambda``; components without an
oscillator use the same formulas at ``lambda = 0`` (the ``R_*`` constants).
"""

from __future__ import annotations

import math

import numpy as np

from rom.jit import kernel_njit

# 1/k! for the Taylor series of phi_3 (k = 3 ... 20): at |x| < 1 the truncation
# error is below 1/21! ~ 2e-20 relative to phi_3 >= 1/6 e^-1.
INV_FACT = np.array([1.0 / math.factorial(k) for k in range(3, 21)])


@kernel_njit
def phi_functions(x):
    """``exp(x), phi_1(x), phi_2(x), phi_3(x)`` of a complex or a real x (numba compiles
    one version per type: the modes' complex lambdas, the film forces' real ones).

    ``phi_k(x) = sum_n x^n / (n + k)!``: below ``|x| = 1`` from the series of phi_3
    and the exact recurrence ``phi_{k-1} = 1/(k-1)! + x phi_k`` (no cancellation);
    above it from ``phi_{k+1} = (phi_k - 1/k!) / x``, which loses at most a factor
    ``1 / |x|^3 <= 1`` of relative accuracy.
    """
    a = abs(x)
    if a < 1.0:
        # terms of the series kept: |x|^N / (N + 3)! < 2e-17 (1e-16 of phi_3 >= 1/6 e^-1)
        n_terms = 7 if a < 1.0 / 64.0 else (10 if a < 0.125 else (14 if a < 0.5 else 18))
        p3 = x * 0.0  # a zero of x's type
        for k in range(n_terms - 1, -1, -1):
            p3 = p3 * x + INV_FACT[k]
        p2 = 0.5 + x * p3
        p1 = 1.0 + x * p2
        e = 1.0 + x * p1
        return e, p1, p2, p3
    e = np.exp(x)
    p1 = (e - 1.0) / x
    p2 = (p1 - 1.0) / x
    p3 = (p2 - 0.5) / x
    return e, p1, p2, p3


@kernel_njit(inline="always")
def _weights(cf, m, eh, p1h, p2h, p3h, e1, p1, p2, p3):
    """Row m of the weights from the phi functions at h lambda / 2 and h lambda."""
    a52 = 0.5 * p2h - p3 + 0.25 * p2 - 0.5 * p3h
    a54 = 0.25 * p2h - a52
    cf[m, 0] = eh
    cf[m, 1] = e1
    cf[m, 2] = 0.5 * p1h
    cf[m, 3] = 0.5 * p1h - p2h
    cf[m, 4] = p2h
    cf[m, 5] = p1 - 2.0 * p2
    cf[m, 6] = p2
    cf[m, 7] = 0.5 * p1h - 2.0 * a52 - a54
    cf[m, 8] = a52
    cf[m, 9] = a54
    cf[m, 10] = p1 - 3.0 * p2 + 4.0 * p3
    cf[m, 11] = -p2 + 4.0 * p3
    cf[m, 12] = 4.0 * p2 - 8.0 * p3
    cf[m, 13] = 2.0 * p2 - 4.0 * p3


@kernel_njit
def coefficients(h, lam, osc, cf):
    """The method's weights at step h: ``cf[m] = (e^{X/2}, e^X, a21, a31, a32, a41, a42,
    a51, a52, a54, b1, b4, b5, d)`` with ``X = h lambda_m`` (the a's and b's without
    their factor h; ``a43 = a42``, ``a53 = a52``; d: the error estimate's weight)."""
    for m in range(lam.shape[0]):
        if osc[m]:
            eh, p1h, p2h, p3h = phi_functions(0.5 * h * lam[m])
            e1, p1, p2, p3 = phi_functions(h * lam[m])
        else:
            eh, p1h, p2h, p3h = 1.0 + 0.0j, 1.0 + 0.0j, 0.5 + 0.0j, 1.0 / 6.0 + 0.0j
            e1, p1, p2, p3 = eh, p1h, p2h, p3h
        _weights(cf, m, eh, p1h, p2h, p3h, e1, p1, p2, p3)


@kernel_njit
def coefficients_real(h, lam_f, cff):
    """:func:`coefficients` of the film forces, whose lambdas are real (``cff`` real).

    Most strips relax at the same rate (``-1 / tau_min`` wherever the gap is wide): a
    row equal to the last one computed is copied (the same floats; the phi functions
    of every strip at every step were a fifth of a step's cost)."""
    k_last = -1
    for k in range(lam_f.shape[0]):
        if k_last >= 0 and lam_f[k] == lam_f[k_last]:
            for c in range(14):
                cff[k, c] = cff[k_last, c]
            continue
        eh, p1h, p2h, p3h = phi_functions(0.5 * h * lam_f[k])
        e1, p1, p2, p3 = phi_functions(h * lam_f[k])
        _weights(cff, k, eh, p1h, p2h, p3h, e1, p1, p2, p3)
        k_last = k


@kernel_njit
def coefficients_basis(h, lamz, nz, cfb):
    """:func:`coefficients` of the contact basis's first ``nz`` eigenvalues
    (:mod:`rom.transient.contact_basis`), every one integrated (a zero eigenvalue by the
    series), with ``e^{X/2} - 1`` and ``e^X - 1`` in columns 14 and 15: the basis
    integrates increments, ``y = y0 + Re(V dz)``, so that a state at rest stays there
    to the last bit whatever the eigenvectors' condition number."""
    for k in range(nz):
        x = h * lamz[k]
        eh, p1h, p2h, p3h = phi_functions(0.5 * x)
        e1, p1, p2, p3 = phi_functions(x)
        _weights(cfb, k, eh, p1h, p2h, p3h, e1, p1, p2, p3)
        cfb[k, 14] = 0.5 * x * p1h
        cfb[k, 15] = x * p1


# The same weights at lambda = 0 (the components without an oscillator).
R_A21, R_A31, R_A32, R_A41, R_A42 = 0.5, 0.0, 0.5, 0.0, 0.5
R_A51, R_A52, R_A54 = 0.25, 0.125, 0.0
R_B1, R_B4, R_B5, R_D = 1.0 / 6.0, 1.0 / 6.0, 2.0 / 3.0, 1.0 / 3.0


@kernel_njit
def to_state(z, m, lam, iq, iv, y):
    """Write q and qdot of mode m from its complex coordinate z."""
    q = z.imag / lam[m].imag
    y[iq[m]] = q
    y[iv[m]] = z.real + lam[m].real * q


@kernel_njit
def stage(s, h, y, z0, nst, cf, lam, iq, iv, osc, rest, ytmp):
    """State of stage s (2 ... 5) from the step's start and the loads of the earlier stages."""
    for m in range(lam.shape[0]):
        if not osc[m]:
            continue
        f1, f2, f3, f4 = nst[0, iv[m]], nst[1, iv[m]], nst[2, iv[m]], nst[3, iv[m]]
        if s == 2:
            z = cf[m, 0] * z0[m] + h * cf[m, 2] * f1
        elif s == 3:
            z = cf[m, 0] * z0[m] + h * (cf[m, 3] * f1 + cf[m, 4] * f2)
        elif s == 4:
            z = cf[m, 1] * z0[m] + h * (cf[m, 5] * f1 + cf[m, 6] * (f2 + f3))
        else:
            z = cf[m, 0] * z0[m] + h * (cf[m, 7] * f1 + cf[m, 8] * (f2 + f3) + cf[m, 9] * f4)
        to_state(z, m, lam, iq, iv, ytmp)
    for k in range(rest.shape[0]):
        i = rest[k]
        if s == 2:
            ytmp[i] = y[i] + h * R_A21 * nst[0, i]
        elif s == 3:
            ytmp[i] = y[i] + h * (R_A31 * nst[0, i] + R_A32 * nst[1, i])
        elif s == 4:
            ytmp[i] = y[i] + h * (R_A41 * nst[0, i] + R_A42 * (nst[1, i] + nst[2, i]))
        else:
            ytmp[i] = y[i] + h * (R_A51 * nst[0, i] + R_A52 * (nst[1, i] + nst[2, i])
                                  + R_A54 * nst[3, i])


@kernel_njit
def dense(theta, h, y, z0, nst, lam, iq, iv, osc, rest, out):
    """The dense output at ``t + theta h`` (module docstring), into ``out``."""
    for m in range(lam.shape[0]):
        if not osc[m]:
            continue
        v = iv[m]
        f1, f4, f5 = nst[0, v], nst[3, v], nst[4, v]
        a = 4.0 * f5 - 3.0 * f1 - f4
        b = 2.0 * f1 - 4.0 * f5 + 2.0 * f4
        e, p1, p2, p3 = phi_functions(theta * h * lam[m])
        z = e * z0[m] + theta * h * (p1 * f1 + theta * p2 * a + 2.0 * theta * theta * p3 * b)
        to_state(z, m, lam, iq, iv, out)
    for k in range(rest.shape[0]):
        i = rest[k]
        f1, f4, f5 = nst[0, i], nst[3, i], nst[4, i]
        a = 4.0 * f5 - 3.0 * f1 - f4
        b = 2.0 * f1 - 4.0 * f5 + 2.0 * f4
        out[i] = y[i] + theta * h * (f1 + theta * (0.5 * a + theta * b / 3.0))


@kernel_njit
def stage_film(s, h, y, f0, nst, cff, ytmp):
    """:func:`stage` of the film forces ``y[f0 + k]`` (real lambdas, weights ``cff``)."""
    for k in range(cff.shape[0]):
        i = f0 + k
        f1, f2, f3, f4 = nst[0, i], nst[1, i], nst[2, i], nst[3, i]
        if s == 2:
            ytmp[i] = cff[k, 0] * y[i] + h * cff[k, 2] * f1
        elif s == 3:
            ytmp[i] = cff[k, 0] * y[i] + h * (cff[k, 3] * f1 + cff[k, 4] * f2)
        elif s == 4:
            ytmp[i] = cff[k, 1] * y[i] + h * (cff[k, 5] * f1 + cff[k, 6] * (f2 + f3))
        else:
            ytmp[i] = cff[k, 0] * y[i] + h * (cff[k, 7] * f1 + cff[k, 8] * (f2 + f3)
                                             + cff[k, 9] * f4)


@kernel_njit
def dense_film(theta, h, y, f0, nst, lam_f, out):
    """:func:`dense` of the film forces ``y[f0 + k]`` (real lambdas ``lam_f``; equal
    lambdas share their phi functions, :func:`coefficients_real`)."""
    lam_last = 1.0  # no film relaxes at a positive rate
    e, p1, p2, p3 = 1.0, 1.0, 0.5, 1.0 / 6.0
    for k in range(lam_f.shape[0]):
        i = f0 + k
        f1, f4, f5 = nst[0, i], nst[3, i], nst[4, i]
        a = 4.0 * f5 - 3.0 * f1 - f4
        b = 2.0 * f1 - 4.0 * f5 + 2.0 * f4
        if lam_f[k] != lam_last:
            e, p1, p2, p3 = phi_functions(theta * h * lam_f[k])
            lam_last = lam_f[k]
        out[i] = e * y[i] + theta * h * (p1 * f1 + theta * p2 * a + 2.0 * theta * theta * p3 * b)


@kernel_njit
def solution_modes(h, y, z0, nst, cf, lam, iq, iv, osc, nr, phi_b, atol, rtol, ynew):
    """The fourth-order solution of every oscillator mode into ``ynew``; returns the sum
    of their squared weighted error estimates and the bore lift's error estimate."""
    err = 0.0
    errlift = 0.0
    for m in range(lam.shape[0]):
        if not osc[m]:
            continue
        v = iv[m]
        f1, f4, f5 = nst[0, v], nst[3, v], nst[4, v]
        z = cf[m, 1] * z0[m] + h * (cf[m, 10] * f1 + cf[m, 11] * f4 + cf[m, 12] * f5)
        to_state(z, m, lam, iq, iv, ynew)
        ez = h * cf[m, 13] * (2.0 * f5 - f1 - f4)
        eq = ez.imag / lam[m].imag
        ev = ez.real + lam[m].real * eq
        sq = atol[iq[m]] + rtol * max(abs(y[iq[m]]), abs(ynew[iq[m]]))
        sv = atol[v] + rtol * max(abs(y[v]), abs(ynew[v]))
        err += (eq / sq) ** 2 + (ev / sv) ** 2
        if m < nr:
            errlift += phi_b[m] * eq
    return err, errlift


@kernel_njit
def solution_rest(h, y, nst, rest, n_e0, nr, phi_b, atol, rtol, ynew):
    """:func:`solution_modes` of the components without an oscillator (lambda = 0); the
    energy quadratures (from ``n_e0`` on) are not error-controlled."""
    err = 0.0
    errlift = 0.0
    for k in range(rest.shape[0]):
        i = rest[k]
        ynew[i] = y[i] + h * (R_B1 * nst[0, i] + R_B4 * nst[3, i] + R_B5 * nst[4, i])
        if i >= n_e0:
            continue
        e = h * R_D * (2.0 * nst[4, i] - nst[0, i] - nst[3, i])
        sc = atol[i] + rtol * max(abs(y[i]), abs(ynew[i]))
        err += (e / sc) ** 2
        if i < nr:
            errlift += phi_b[i] * e
    return err, errlift


@kernel_njit
def solution_film(h, y, f0, nst, cff, atol, rtol, ynew):
    """:func:`solution_modes` of the film forces ``y[f0 + k]`` (real lambdas, weights ``cff``)."""
    err = 0.0
    for k in range(cff.shape[0]):
        i = f0 + k
        ynew[i] = cff[k, 1] * y[i] + h * (cff[k, 10] * nst[0, i] + cff[k, 11] * nst[3, i]
                                          + cff[k, 12] * nst[4, i])
        e = h * cff[k, 13] * (2.0 * nst[4, i] - nst[0, i] - nst[3, i])
        sc = atol[i] + rtol * max(abs(y[i]), abs(ynew[i]))
        err += (e / sc) ** 2
    return err
