"""How stiff is what the integrator leaves explicit? The remainder's spectral radius (issue 15).

    PYTHONPATH=$PWD python tools/film_coupling_stiffness.py [T_S]     (default 0.06)

Integrates the default scene to T_S, takes the full state there (modes, rig, film
forces), and forms the Jacobian of the full right-hand side by central differences
(the kernel's own :func:`rom.transient.kernel.rhs` plus the modes' linear part; the
contact memory from :func:`rom.transient.kernel_contact.init_contact_memory`). Then the
spectral radius of J - L, the part an explicit stage sees, for three linear parts L:
the contact basis's (the mechanical block with the touching points' tangents) with the
films' diagonal relaxation rates (what :mod:`rom.transient.expint` integrates exactly
today); that plus the films' coupling to the modes; and J itself. ``2.8 / rho`` is the
step the explicit stages' stability allows. Also with only the k strongest films'
coupling in L. A diagnostic (docs/performance.md, session 14), not a test.
"""
import sys

import numpy as np

from rom.scene.files import load_scene
from rom.transient import expint as kn
from rom.transient import layout as ly
from rom.transient.assembly import assemble
from rom.transient.contact_basis import contact_tangents
from rom.transient.kernel import rhs
from rom.transient.kernel_contact import film_relaxation_rates, init_contact_memory


def radius(m: np.ndarray) -> float:
    return float(np.abs(np.linalg.eigvals(m)).max())


def show(label: str, rho: float) -> None:
    h = 2.8 / rho * 1e6 if rho > 0 else np.inf
    print(f"  explicit remainder, {label:48s}: rho {rho:9.3g} 1/s, 2.8 / rho = {h:9.3g} us")


def main() -> None:
    t_at = float(sys.argv[1]) if len(sys.argv) > 1 else 0.06
    sc = load_scene("discharge-60bar")
    asm = assemble(sc)
    run = sc.run
    _, states, aux, _ = kn.integrate(asm.y0, 0.0, t_at, run.output_interval_s, run.rtol,
                                     asm.atol, run.max_step_s, 0.0, asm.par, asm.st, asm.fl,
                                     asm.gs, asm.src)
    y = states[-1].copy()
    par, st = asm.par, asm.st
    nr, nt, nc = (int(par[k]) for k in (ly.P_NR, ly.P_NT, ly.P_NC))
    nm = nr + nt
    vin, kin = np.zeros((2, nc)), np.zeros((4, nc))
    init_contact_memory(y, par, st, vin, kin)
    f0 = ly.film_start(nr, nt)
    ne = f0 + 2 * nc  # everything but the energy quadratures
    om, ze = np.r_[st[0], st[2]], np.r_[st[1], st[3]]
    iq = np.r_[np.arange(nr), 2 * nr + np.arange(nt)]
    iv = np.r_[nr + np.arange(nr), 2 * nr + nt + np.arange(nt)]

    def rate(yy: np.ndarray) -> np.ndarray:
        dy, a = np.zeros_like(yy), np.zeros(ly.N_AUX)
        rhs(t_at, yy, par, st, asm.fl, asm.gs, asm.src, vin, dy, a)
        for m in range(nm):
            dy[iq[m]] = yy[iv[m]]
            dy[iv[m]] += -2 * ze[m] * om[m] * yy[iv[m]] - om[m] ** 2 * yy[iq[m]]
        return dy[:ne]

    jac = np.zeros((ne, ne))
    for k in range(ne):
        e = max(abs(y[k]) * 1e-6, asm.atol[k] * 1e-3)
        yp, ym = y.copy(), y.copy()
        yp[k] += e
        ym[k] -= e
        jac[:, k] = (rate(yp) - rate(ym)) / (2 * e)
    mech, films = np.r_[iq, iv], np.arange(f0, ne)
    lam_f = np.zeros(2 * nc)
    film_relaxation_rates(y, par, st, lam_f)
    basis = np.zeros_like(jac)  # the contact basis's linear part and the films' diagonal
    basis[np.ix_(mech, mech)] = jac[np.ix_(mech, mech)]
    basis[films, films] = lam_f

    def with_films(sel: np.ndarray) -> np.ndarray:
        lin = basis.copy()
        lin[np.ix_(sel, mech)] = jac[np.ix_(sel, mech)]
        lin[np.ix_(mech, sel)] = jac[np.ix_(mech, sel)]
        return lin

    kt, ct = np.zeros((2, nc)), np.zeros((2, nc))
    contact_tangents(y, par, st, vin, kt, ct)
    tau = -1.0 / lam_f[lam_f < 0]
    print(f"t = {t_at * 1e3:.1f} ms: lift {aux[-1, ly.A_LIFT] * 1e3:.4f} mm, retainer points "
          f"touching {int((kt[1] > 0).sum())}, films with tau > 10 us: "
          f"{int((tau > 1e-5).sum())} of {tau.size}")
    show("basis + the films' diagonal (today)", radius(jac - basis))
    show("that + every film's coupling to the modes", radius(jac - with_films(films)))
    strength = (np.abs(jac[np.ix_(mech, films)]).max(axis=0)
                * np.abs(jac[np.ix_(films, mech)]).max(axis=1))
    order = np.argsort(-strength)
    for k in (4, 16, 32):
        show(f"that with only the {k} strongest films' coupling",
             radius(jac - with_films(films[order[:k]])))


if __name__ == "__main__":
    main()
