"""Work done in a thread while the modal core integrates (rom.transient.simulate's
``alongside``; rom.api.run imports matplotlib that way): the compiled integrator holds no
GIL, the work runs and is joined before the result returns, its errors do not touch the
run, and the run's numbers are those of a run without it. Structural, not timed."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from rom.scene import load_scene
from rom.transient import expint
from rom.transient.assembly import assemble
from rom.transient.simulate import run_assembled


@pytest.fixture(scope="module")
def short_asm():
    # 10 ms: the opening, with contacts and the rig; a few hundred steps
    return assemble(load_scene("discharge-60bar", {"run.duration_s": 10e-3}))


def test_the_integrator_is_compiled_without_the_gil() -> None:
    assert expint.integrate.targetoptions.get("nogil") is True


def test_alongside_runs_in_another_thread_and_is_joined(short_asm) -> None:
    seen: dict[str, object] = {}

    def work() -> None:
        seen["thread"] = threading.current_thread().name
        seen["done"] = True

    res = run_assembled(short_asm, alongside=work)
    assert seen == {"thread": "flapper-alongside-core", "done": True}
    plain = run_assembled(short_asm)
    for name in ("t_s", "lift_m", "dp_pa", "mdot_kg_s", "modal_reed"):
        assert np.array_equal(getattr(res, name), getattr(plain, name)), name
    assert res.stats["n_steps"] == plain.stats["n_steps"]


def test_an_error_alongside_leaves_the_run_alone(short_asm) -> None:
    def work() -> None:
        raise ImportError("no such module (work done ahead)")

    res = run_assembled(short_asm, alongside=work)
    assert np.isfinite(res.lift_m).all() and res.stats["n_steps"] > 0
    assert not [t for t in threading.enumerate() if t.name == "flapper-alongside-core"]
