"""What sets the transient core's steps, phase by phase (issue 15 item 1): a step trace.

    python tools/step_trace.py [SCENE] [--set KEY=VALUE ...] [--loosen GROUP[,GROUP]]
                               [--factor F] [--windows T0,T1,...]

Runs a copy of :func:`rom.transient.expint.integrate` that records, for every accepted
step, its time, size, the size the controller proposed, the size the contact step limit
left (:mod:`rom.transient.contact_step`), whether the contact basis was in use, the basis
builds so far, the error estimate, and the share of each state group in the estimate's
``y_{n+1} - Y_4`` part (:mod:`rom.transient.expint_global`). Then prints per time window:
steps, mean step, the share at ``run.max_step_s``, contact-limited steps, basis steps and
builds, the median error and the groups' shares. ``--loosen`` multiplies the absolute
tolerance of the named groups (``q qd r rd rig fseat fret``: reed modes and rates,
retainer modes and rates, rig, seat and retainer films) by ``--factor`` (default 100), to
see whether the error estimate or something else sets the step.

Why a copy: the kernel keeps no per-step record (it would cost every run). The copy is
made from the installed source by text substitution at fixed anchors and compiled afresh
without numba's cache (a minute); an anchor that is gone stops the tool with a message
(the kernel changed: update the anchors). A diagnostic, not a test: it asserts nothing
about the physics and changes nothing in the package.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import tempfile
from pathlib import Path

import numpy as np

GROUPS = ("q", "qd", "r", "rd", "rig", "fseat", "fret")
N_COL = 7 + len(GROUPS)

_SUBST = (
    ("par, st, fl, gs, src, max_steps=0, lift_bound_m=math.inf):",
     "par, st, fl, gs, src, trace, max_steps=0, lift_bound_m=math.inf):"),
    ("@njit(cache=True, nogil=True)", "@njit(cache=False, nogil=True)"),
    ("            if t + h_step > t1:\n                h_step = t1 - t",
     "            h_lim_c = h_step\n            if t + h_step > t1:\n"
     "                h_step = t1 - t"),
    ("        t += h_step\n        stats[ly.S_NACC] += 1",
     "        k_tr = int(stats[ly.S_NACC])\n"
     "        if k_tr < trace.shape[0]:\n"
     "            trace[k_tr, 0] = t\n"
     "            trace[k_tr, 1] = h_step\n"
     "            trace[k_tr, 2] = h\n"
     "            trace[k_tr, 3] = h_lim_c\n"
     "            trace[k_tr, 4] = nz\n"
     "            trace[k_tr, 5] = stats[ly.S_NRELIN]\n"
     "            trace[k_tr, 6] = err\n"
     "            bnd = (0, nr, 2 * nr, 2 * nr + nt, 2 * nr + 2 * nt, n_core, n_core + nc,\n"
     "                   n_core + 2 * nc)\n"
     "            for g in range(7):\n"
     "                acc = 0.0\n"
     "                for i in range(bnd[g], bnd[g + 1]):\n"
     "                    sc = atol[i] + rtol * max(abs(y[i]), abs(ynew[i]))\n"
     "                    acc += ((ynew[i] - y4[i]) / sc) ** 2\n"
     "                trace[k_tr, 7 + g] = acc / n_core\n"
     "        t += h_step\n        stats[ly.S_NACC] += 1"),
)


def traced_kernel(tmp: Path):  # noqa: ANN201 (a module made at run time)
    """The instrumented copy of the integrator as a module."""
    import rom.transient.expint as kn

    src = Path(kn.__file__).read_text()
    for old, new in _SUBST:
        if src.count(old) != 1:
            raise SystemExit(f"step_trace: anchor not found once in {kn.__file__}:\n{old}\n"
                             "(the kernel changed: update tools/step_trace.py)")
        src = src.replace(old, new)
    path = tmp / "expint_traced.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("expint_traced", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", nargs="?", default="discharge-60bar")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--loosen", default="", help="groups: " + " ".join(GROUPS))
    ap.add_argument("--factor", type=float, default=100.0)
    ap.add_argument("--windows", default="0,0.006,0.010,0.030,0.110,0.150,0.180",
                    help="window edges in s")
    a = ap.parse_args()
    from rom.scene.files import load_scene, parse_override
    from rom.transient import layout as ly
    from rom.transient.assembly import assemble

    scene = load_scene(a.scene)
    if a.set:
        scene = scene.with_changes(dict(parse_override(s) for s in a.set))
    asm = assemble(scene)
    run = scene.run
    nr, nt, nc = (int(asm.par[k]) for k in (ly.P_NR, ly.P_NT, ly.P_NC))
    f0, r0 = ly.film_start(nr, nt), ly.rig_start(nr, nt)
    bounds = (0, nr, 2 * nr, 2 * nr + nt, 2 * nr + 2 * nt, r0, f0, f0 + nc, f0 + 2 * nc)
    spans = {"q": (0, 1), "qd": (1, 2), "r": (2, 3), "rd": (3, 4), "rig": (5, 6),
             "fseat": (6, 7), "fret": (7, 8)}
    atol = asm.atol.copy()
    for g in filter(None, a.loosen.split(",")):
        if g not in spans:
            ap.error(f"--loosen {g!r}: allowed {', '.join(GROUPS)}")
        i, j = spans[g]
        atol[bounds[i]:bounds[j]] *= a.factor
    edges = [float(x) for x in a.windows.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        print("compiling the traced kernel (no cache) ...", file=sys.stderr, flush=True)
        kn = traced_kernel(Path(tmp))
        tr = np.zeros((int(5 * run.duration_s / 1e-6) + 10, N_COL))
        kn.integrate(asm.y0, 0.0, run.duration_s, run.output_interval_s, run.rtol, atol,
                     run.max_step_s, 0.0, asm.par, asm.st, asm.fl, asm.gs, asm.src, tr)
    n = int(np.count_nonzero(tr[:, 1] > 0))
    tr = tr[:n]
    proposed = np.r_[np.nan, tr[:-1, 2]]
    limited = tr[:, 3] < 0.999 * proposed
    print(f"{scene.name}{' ' + ' '.join(a.set) if a.set else ''}"
          f"{' loosened ' + a.loosen + f' x{a.factor:g}' if a.loosen else ''}: {n} steps")
    print("  window/ms    steps  mean h/us  at max  contact-lim  basis  builds  med err  "
          "shares of |y - Y4|^2: " + " ".join(GROUPS))
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        m = (tr[:, 0] >= lo) & (tr[:, 0] < hi)
        if not m.any():
            continue
        sh = tr[m, 7:].sum(axis=0)
        sh = sh / max(sh.sum(), 1e-300)
        builds = tr[m, 5].max() - tr[m, 5].min()
        print(f"  {lo * 1e3:5.0f}-{hi * 1e3:<5.0f} {m.sum():7d} {tr[m, 1].mean() * 1e6:9.2f} "
              f"{(tr[m, 1] >= 0.999 * run.max_step_s).mean() * 100:6.1f}% "
              f"{limited[m].mean() * 100:10.1f}% {(tr[m, 4] > 0).mean() * 100:5.1f}% "
              f"{builds:7.0f} {np.median(tr[m, 6]):8.3f}  "
              + " ".join(f"{s * 100:3.0f}%" for s in sh))


if __name__ == "__main__":
    main()
