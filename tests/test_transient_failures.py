"""A failed solve is an error, never a result: both model levels raise SolveFailed.

The modal kernel gives up when its step size falls below its floor
(``expint.H_FLOOR_S``); made to fail here by a NaN in its inputs, which makes
every step's error estimate NaN (never accepted). With error control off
(fixed step) the NaN is accepted instead and the outputs are not finite, the
other failure. The 1D model fails when scipy's Radau reports ``success=False``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rom import load_scene, simulate
from rom.errors import SolveFailed
from rom.transient.assembly import assemble
from rom.transient.simulate import run_assembled

KEYS = ("run.rtol", "run.max_step_s", "contact.stiffness_n_m25")


@pytest.fixture(scope="module")
def short_asm():
    """The default scene over 12 ms: lift-off and the first retainer contact (~7 ms)."""
    return assemble(load_scene("discharge-60bar").with_changes({"run.duration_s": 0.012}))


def _with_zeta(asm, value: float):
    st = list(asm.st)
    st[1] = np.full_like(st[1], value)  # reed modal damping ratios
    return dataclasses.replace(asm, st=tuple(st))


def test_a_good_run_is_a_result(short_asm) -> None:
    res = run_assembled(short_asm)
    assert not res.stats["failed"]
    assert np.isfinite(res.lift_m).all()
    assert res.lift_m.max() > 0.3e-3  # the poisoned rows below are reached


def test_kernel_giving_up_at_the_start_raises(short_asm) -> None:
    with pytest.raises(SolveFailed) as exc:
        run_assembled(_with_zeta(short_asm, np.nan))
    msg = str(exc.value)
    assert "reached t = 0 s of run.duration_s = 0.012 s" in msg
    assert "no step accepted" in msg
    for key in KEYS:
        assert key in msg


def test_kernel_giving_up_mid_run_names_the_time_reached(short_asm) -> None:
    # A table poisoned above 0.3 mm lift is harmless until the reed lifts that far.
    fl = list(short_asm.fl)
    load = fl[2].copy()  # modal load
    load[short_asm.fluid.lift_grid_m > 0.3e-3] = np.nan
    fl[2] = load
    with pytest.raises(SolveFailed) as exc:
        run_assembled(dataclasses.replace(short_asm, fl=tuple(fl)))
    msg = str(exc.value)
    t_reached = float(msg.split("reached t = ")[1].split(" s")[0])
    assert 0.0 < t_reached < 0.012
    assert "smallest accepted step" in msg and "gave up" in msg


def test_non_finite_outputs_raise(short_asm) -> None:
    # Error control off: the NaN steps are accepted and the samples are NaN.
    with pytest.raises(SolveFailed, match="not finite"):
        run_assembled(_with_zeta(short_asm, np.nan), fixed_step_s=1e-6)


def _integrate(asm, y0, atol, st):
    from rom.transient import expint as kn

    return kn.integrate(y0, 0.0, 1e-4, 1e-4, 1e-6, atol, 1e-5, 0.0, asm.par, st, asm.fl,
                        asm.gs, asm.src)


def test_kernel_refuses_a_state_of_another_layout(short_asm) -> None:
    """numba does not check bounds: the kernel refuses a state, tolerances or structure
    arrays that do not fit the layout of rom.transient.layout (the rig-only layout of
    before the film states, and states of one contact point more or less)."""
    from rom.transient import layout as ly

    asm = short_asm
    par = asm.par
    nr, nt, nc = int(par[ly.P_NR]), int(par[ly.P_NT]), int(par[ly.P_NC])
    n = ly.state_size(nr, nt, nc)
    assert asm.y0.shape == asm.atol.shape == (n,)
    t, y, _, stats = _integrate(asm, asm.y0, asm.atol, asm.st)  # the assembly's fits
    assert y.shape[1] == n and not stats[ly.S_FAIL]
    layout = "2 nr \\+ 2 nt \\+ 5 \\+ 2 nc"
    for m in (n - 2 * nc, n - 2, n + 2):  # without the films; one point less or more
        y0 = np.zeros(m)
        y0[:min(m, n)] = asm.y0[:min(m, n)]
        with pytest.raises(ValueError, match=layout):
            _integrate(asm, y0, np.ones(m), asm.st)
    with pytest.raises(ValueError, match=layout):
        _integrate(asm, asm.y0, asm.atol[:-1], asm.st)
    for k in (4, 12, 17):  # the contact modes, a film coefficient, the film areas
        st = list(asm.st)
        st[k] = st[k][:-1]
        with pytest.raises(ValueError, match="contact points"):
            _integrate(asm, asm.y0, asm.atol, tuple(st))


@pytest.fixture()
def short_1d_scene():
    return load_scene("discharge-60bar").with_changes(
        {"fidelity.model": "1d", "run.duration_s": 0.002})


def test_1d_failure_raises_with_the_solver_message(short_1d_scene, monkeypatch) -> None:
    import rom.baseline.events as ev
    import rom.baseline.model1d as m1

    real = ev.solve_ivp

    def failing(*args, **kwargs):
        sol = real(*args, **kwargs)
        sol.success = False
        sol.message = "Required step size is less than spacing between numbers."
        return sol

    monkeypatch.setattr(ev, "solve_ivp", failing)
    with pytest.raises(SolveFailed) as exc:
        m1.simulate_1d(short_1d_scene)
    msg = str(exc.value)
    assert "Required step size is less than spacing between numbers." in msg
    assert "reached t = 0.002 s of run.duration_s = 0.002 s" in msg
    assert "run.rtol" in msg and "run.max_step_s" in msg


def test_1d_non_finite_state_raises(short_1d_scene, monkeypatch) -> None:
    import rom.baseline.events as ev
    import rom.baseline.model1d as m1

    real = ev.solve_ivp

    def diverged(*args, **kwargs):
        sol = real(*args, **kwargs)
        sol.y[0, -1] = np.inf
        return sol

    monkeypatch.setattr(ev, "solve_ivp", diverged)
    with pytest.raises(SolveFailed, match="not finite"):
        m1.simulate_1d(short_1d_scene)


def test_1d_reports_accepted_steps(short_1d_scene) -> None:
    from rom.baseline.model1d import simulate_1d

    st = simulate_1d(short_1d_scene).stats
    # Radau takes several RHS evaluations per accepted step (Newton iterations and
    # the finite-difference Jacobian): accepted steps are fewer than evaluations.
    assert 0 < st["n_steps"] < st["n_rhs"]


@pytest.mark.slow
def test_decayed_modes_are_flushed_not_subnormal() -> None:
    """Issue 15: a long free oscillation slowed down threefold once its damped high modes
    fell into subnormal floats (~100x slower arithmetic). The integrator flushes a modal
    coordinate to zero below 1e-150 of its absolute tolerance (rom.transient.expint),
    so after 4 s (mode 2 decays as exp(-zeta omega_2 t) = exp(-1.1e3), far below the
    smallest normal float 2.2e-308) no state is subnormal, and the step count grows
    linearly with the duration (both runs take the largest step in free flight)."""
    counts = []
    for duration in (2.0, 4.0):
        sc = load_scene("free-oscillation", {"run.duration_s": duration,
                                             "run.output_interval_s": 1e-3})
        res = simulate(sc)
        modal = np.concatenate([res.modal_reed, res.modal_reed_velocity], axis=1)
        tiny = (modal != 0.0) & (np.abs(modal) < np.finfo(float).tiny)
        assert not tiny.any(), f"subnormal modal coordinates after {duration} s"
        counts.append(res.stats["n_steps"])
    # free flight at run.max_step_s: n = T / h_max + a few steps at the start
    h_max = load_scene("free-oscillation").run.max_step_s
    for duration, n in zip((2.0, 4.0), counts, strict=True):
        assert duration / h_max <= n <= duration / h_max + 50, (duration, n)
