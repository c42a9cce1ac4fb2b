"""Which film stops the 30 bar (and 10 bar) opening oscillation: the seat land's or the
retainer's. An experiment, not a model: the assembled kernel inputs' film coefficients
(``asm.st[12]`` seat, ``asm.st[13]`` retainer) are zeroed per surface, which no scene key
can do (``contact.squeeze_film`` switches both).

    PYTHONPATH=$PWD python tools/film_split_experiment.py

Session 13 figures: docs/surge_phases.md, "Session 13".
"""
import dataclasses
import sys

import numpy as np

sys.path.insert(0, "tools")
from surge_phase_study import sustained_oscillation  # noqa: E402

from rom import load_scene, summary  # noqa: E402
from rom.transient.assembly import assemble  # noqa: E402
from rom.transient.simulate import run_assembled  # noqa: E402

for p in (30, 10):
    asm = assemble(load_scene(f"discharge-{p}bar"))
    for label, idx in (("both films", ()), ("no seat film", (12,)), ("no retainer film", (13,)),
                       ("neither", (12, 13))):
        st = list(asm.st)
        for k in idx:
            st[k] = np.zeros_like(st[k])
        res = run_assembled(dataclasses.replace(asm, st=tuple(st)))
        s = summary(res)
        share, late = sustained_oscillation(res)
        f = s["opening_interval_frequencies_hz"]
        print(f"{p} bar {label:17s} max lift {s['max_lift_m']*1e3:.4f} mm, opening intervals "
              f"{len(f)}, oscillating share {share:.2f}, late amplitude {late*1e6:.1f} um, "
              f"impacts {s['seat_impacts']}/{s['retainer_impacts']}", flush=True)
