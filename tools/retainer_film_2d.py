"""The retainer's squeeze film: the model's long-strip law against a 2D Reynolds solution.

An experiment, not a model (session 13, docs/surge_phases.md):

    PYTHONPATH=$PWD python tools/retainer_film_2d.py [NS NY]

At states of the 30 bar run's opening, the gap between reed and retainer h(s) (uniform
across the width: a beam), floored at contact.penetration_tolerance_m as in the model,
and the first reed mode's shape phi(s) (unit maximum) as the squeeze velocity. Long
strip (the model's law, venting across the reed only): C_ls = sum mu b^3 phi^2 / h^3 ds,
b the overlap of reed and retainer widths. 2D: div(h^3 grad p) = 12 mu phi on that
overlap (|y| < b(s) / 2), p = 0 on its sides and at the tip, no flux at the retainer
land's edge; C_2d = int p phi dA (second-order finite volumes, NS x NY cells; on a
uniform strip with closed ends the same scheme gives the long strip to 3e-4 at 81
cells across). Prints both modal damping coefficients and their ratio.

Session 14 adds the along-reed venting as it could enter the model, on the same states:

- **1D Galerkin film** (:func:`galerkin_film`): the 2D Reynolds equation with the pressure
  taken as ``P(s) (1 - 4 y^2 / b^2)`` across the overlap, weighted by the same profile,
  gives one equation along the reed, ``(8/15) d/ds(b h^3 dP/ds) - 16 h^3 P / (3 b) = 8 mu b
  v``: the long strip where ``dP/ds = 0`` (exactly ``mu b^3 v / h^3`` per length), coupled
  to its neighbours through the along-reed conduction. Closed at the clamp, ``P = 0``
  beyond the tip. Checked here against the exact series of a uniform rectangle (Timoshenko's
  plate series: 0.4217 of the long strip for a square; the one-term profile gives 0.4187).
- **Diagonal factor** (:func:`venting_factor`): each strip's own ratio of that solution to
  its long strip under a uniform closing speed, a per-strip multiplier that would keep the
  model's one-strip-at-a-time film law.
"""
import sys

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from rom import load_scene, simulate
from rom.structure.bodies import build_structure
from rom.transient.assembly import assemble

sc = load_scene("discharge-30bar")
st = build_structure(sc)
asm = assemble(sc)
mu = asm.gas.mu_pa_s
h_f = sc.contact.penetration_tolerance_m
res = simulate(sc.with_changes({"run.duration_s": 0.04}))
s0, s1 = st.clamp_end_s_m, sc.reed.free_length_m
ns, ny = (int(sys.argv[1]), int(sys.argv[2])) if len(sys.argv) > 2 else (400, 81)
s = np.linspace(s0, s1, ns + 1)
sc_ = 0.5 * (s[1:] + s[:-1])
ds = s[1] - s[0]
rows = st.reed.rows(sc_) @ st.reed.modes.phi           # (ns, nr)
phi1 = rows[:, 0] / np.abs(rows[:, 0]).max()
width = np.minimum(st.planform.width_m(sc_), sc.retainer.width_m)
gap0 = st.retainer_profile.gap_m(sc_)
ymax = 0.5 * width.max()
y = np.linspace(-ymax, ymax, ny + 1)
yc = 0.5 * (y[1:] + y[:-1])
dy = y[1] - y[0]

def galerkin_film(b, h, ds_m, v, mu_pa_s):
    """Film forces per cell of the 1D Galerkin film (module docstring): b, h, ds_m, v per
    cell along the reed from the clamp (closed) to the tip (P = 0 beyond it)."""
    a = 8.0 / 15.0
    k = 16.0 * h**3 * ds_m / (3.0 * b)
    cond = b * h**3
    face = 1.0 / (0.5 * ds_m[:-1] / cond[:-1] + 0.5 * ds_m[1:] / cond[1:])
    main = k.copy()
    main[:-1] += a * face
    main[1:] += a * face
    main[-1] += a * cond[-1] / (0.5 * ds_m[-1])
    m = sp.diags([main, -a * face, -a * face], [0, 1, -1], format="csc")
    p = spl.spsolve(m, 8.0 * mu_pa_s * b * ds_m * v)
    return 2.0 / 3.0 * b * p * ds_m


def venting_factor(b, h, ds_m, mu_pa_s):
    """Each cell's Galerkin film force over its long strip's, under a uniform closing speed."""
    f = galerkin_film(b, h, ds_m, np.ones_like(h), mu_pa_s)
    return f / (mu_pa_s * b**3 * ds_m / h**3)


def rectangle_check(n=2000):
    """Uniform square (b x b, vented all round: half of it, closed at the mid-line) by the
    Galerkin film against the exact series; returns (galerkin, exact) / long strip."""
    b, hh = 1e-3, 1e-5
    dsq = np.full(n, 0.5 * b / n)
    f = galerkin_film(np.full(n, b), np.full(n, hh), dsq, np.ones(n), 1.0)
    ls = b**3 * 0.5 * b / hh**3
    odd = np.arange(1, 200, 2)
    exact = 1.0 - 192.0 / np.pi**5 * np.sum(np.tanh(odd * np.pi / 2.0) / odd**5)
    return float(f.sum() / ls), float(exact)


def sizes(k):
    w = rows @ res.modal_reed[k]
    v = float(res.retainer_deflection_m[k])
    h = np.maximum(gap0 + v - w, h_f)
    c_ls = float(np.sum(mu * width**3 * phi1**2 / h**3) * ds)
    inside = np.abs(yc)[None, :] < 0.5 * width[:, None]      # (ns, ny)
    idx = -np.ones(inside.shape, int)
    idx[inside] = np.arange(inside.sum())
    n = int(inside.sum())
    h3 = h**3
    A = sp.lil_matrix((n, n))
    b = np.zeros(n)
    for i in range(ns):
        for j in range(ny):
            if not inside[i, j]:
                continue
            r = idx[i, j]
            diag = 0.0
            # along s: faces at i-1/2 and i+1/2 (harmonic-ish: arithmetic mean of h^3)
            for di in (-1, 1):
                ii = i + di
                if ii < 0:
                    continue  # land edge: no flux
                hf = 0.5 * (h3[i] + h3[ii]) if ii < ns else h3[i]
                cf = hf / ds**2
                if ii < ns and inside[ii, j]:
                    diag += cf
                    A[r, idx[ii, j]] = -cf
                else:  # the tip or the planform's edge: p = 0 on the face (ghost -p)
                    diag += 2.0 * cf
            for dj in (-1, 1):
                jj = j + dj
                cf = h3[i] / dy**2
                if 0 <= jj < ny and inside[i, jj]:
                    diag += cf
                    A[r, idx[i, jj]] = -cf
                else:  # the side edge: p = 0 on the face (ghost -p)
                    diag += 2.0 * cf
            A[r, r] = diag
            b[r] = 12.0 * mu * phi1[i]
    p = spl.spsolve(A.tocsr(), b)
    P = np.zeros(inside.shape)
    P[inside] = p
    c_2d = float(np.sum(P * phi1[:, None]) * ds * dy)
    return c_ls, c_2d, h

g_sq, e_sq = rectangle_check()
print(f"square plate: Galerkin film {g_sq:.4f}, exact series {e_sq:.4f} of the long strip")
t = res.t_s
for tk in (0.010, 0.014, 0.018, float(t[np.argmax(res.lift_m)]), 0.030):
    k = int(np.argmin(abs(t - tk)))
    c_ls, c_2d, h = sizes(k)
    print(f"t {t[k]*1e3:6.2f} ms lift {res.lift_m[k]*1e3:.4f} mm min gap {h.min()*1e6:.1f} um: "
          f"long strip {c_ls:.3e}, 2D {c_2d:.3e} N s/m (mode 1, unit maximum), "
          f"ratio 2D / strip {c_2d / c_ls:.3f}",
          flush=True)
    dsv = np.full(h.size, ds)
    c_g = float(np.sum(galerkin_film(width, h, dsv, phi1, mu) * phi1))
    beta = venting_factor(width, h, dsv, mu)
    c_b = float(np.sum(beta * mu * width**3 * phi1**2 / h**3) * ds)
    print(f"    1D Galerkin film / strip {c_g / c_ls:.3f} (/ 2D {c_g / c_2d:.3f}); diagonal "
          f"factor / strip {c_b / c_ls:.3f} (its per-strip range {beta.min():.2f}-"
          f"{beta.max():.2f})", flush=True)
