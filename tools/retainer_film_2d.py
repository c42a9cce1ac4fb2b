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

t = res.t_s
for tk in (0.010, 0.014, 0.018, float(t[np.argmax(res.lift_m)]), 0.030):
    k = int(np.argmin(abs(t - tk)))
    c_ls, c_2d, h = sizes(k)
    print(f"t {t[k]*1e3:6.2f} ms lift {res.lift_m[k]*1e3:.4f} mm min gap {h.min()*1e6:.1f} um: "
          f"long strip {c_ls:.3e}, 2D {c_2d:.3e} N s/m (mode 1, unit maximum), "
          f"ratio 2D / strip {c_2d / c_ls:.3f}",
          flush=True)
