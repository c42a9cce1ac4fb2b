"""The linearised contact in the integrator's linear part (rom.transient.contact_basis).

The tangent is the contact law's derivative; the basis diagonalises the linear part it
claims to; on a resting contact at steps far beyond the explicit stability limit the
method keeps its order 4; and the default scene's resting phase no longer takes the steps
of the contact's stability limit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from kernel_harness import one_dof, state, tolerances
from scipy.integrate import solve_ivp

from rom import load_scene
from rom.sources.codes import SourceCode
from rom.transient import expint
from rom.transient import layout as ly
from rom.transient.assembly import assemble
from rom.transient.contact import (
    approach_speed_floor_coefficient,
    contact_force,
    contact_force_tangent,
    restitution_chi,
)
from rom.transient.contact_basis import basis_arrays, build_basis


@pytest.fixture(scope="module")
def free_asm():
    """Assembled free-oscillation scene: its gas and table arrays feed the 1-DOF kernel."""
    return assemble(load_scene("free-oscillation"))


def test_tangent_is_the_laws_derivative() -> None:
    """dF/dd' exactly (the law is linear in d'), dF/dd at d' = 0 (a resting contact) by
    central differences: their error is O(delta^2) F''' ~ 1e-8 relative at delta = 1e-4 d;
    1e-6 allows round-off (1e-16 F / 1e-4 d = 1e-12 of the derivative) by far."""
    chi = restitution_chi(0.7)
    k = 7.4e8
    a = float(approach_speed_floor_coefficient(chi, k, 3e-9))
    for d, v_in in ((1e-7, 0.0), (1e-6, 0.05), (2e-6, 0.0)):
        stiff, damp = contact_force_tangent(k, d, 0.0, chi, v_in, a)
        e = 1e-4 * d
        fd = (contact_force(k, d + e, 0.0, chi, v_in, a)
              - contact_force(k, d - e, 0.0, chi, v_in, a)) / (2 * e)
        assert stiff == pytest.approx(fd, rel=1e-6)
        dr = (contact_force(k, d, 1e-3, chi, v_in, a)
              - contact_force(k, d, -1e-3, chi, v_in, a)) / 2e-3
        assert damp == pytest.approx(dr, rel=1e-9)
    assert contact_force_tangent(k, 1e-6, -1e3, chi, 0.0, a) == (0.0, 0.0)  # clipped: no force


def test_basis_diagonalises_the_linear_part() -> None:
    """On the default structure with every retainer point touching: ``W A = Lambda W``
    and ``Re(V W y) = y`` to round-off times the eigenvectors' condition (checked by
    the build against 1e8; 1e-9 here allows cond up to ~5e6 at eps = 2.2e-16)."""
    asm = assemble(load_scene("discharge-60bar"))
    par, st = asm.par, asm.st
    nr, nt, nc = (int(par[i]) for i in (ly.P_NR, ly.P_NT, ly.P_NC))
    n = nr + nt
    kt = np.zeros((2, nc))
    ct = np.zeros((2, nc))
    kt[1, 10:30] = 1.5 * st[10][10:30] * math.sqrt(1e-6)   # 1 um deep, as resting
    ct[1, 10:30] = 1e-3
    kt[0, :4] = 1.5 * st[9][:4] * math.sqrt(2e-7)
    lamz, wq, wv, vq, vv, cmap, kc, cc, *_ = basis_arrays(n, nc)
    nz = build_basis(par, st, kt, ct, lamz, wq, wv, vq, vv, cmap, kc, cc)
    assert nz == n  # all underdamped here: one coordinate per conjugate pair
    om2 = np.diag(np.r_[st[0], st[2]] ** 2)
    damp = np.diag(np.r_[2 * st[1] * st[0], 2 * st[3] * st[2]])
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-(om2 + kc), -(damp + cc)]])
    w = np.hstack([wq[:nz], wv[:nz]])
    v = np.vstack([vq[:, :nz], vv[:, :nz]])
    assert np.abs(w @ a - lamz[:nz, None] * w).max() <= 1e-9 * np.abs(w @ a).max()
    rng = np.random.default_rng(1)
    y = rng.normal(size=2 * n)
    assert np.abs((v @ (w @ y)).real - y).max() <= 1e-9 * np.abs(y).max()
    assert np.all(lamz[:nz].real < 0.0)  # K_c, C_c >= 0: a stable linear part


# A unit mass resting on the seat (k = 1e14 N/m^1.5) under a load 10 N (1 + sin(2 pi f t)
# / 2): static penetration 2.2 nm, contact frequency w_c = 8.3e4 rad/s, damped at
# zeta_max = 0.64 of critical by the floor on v_in. An explicit method's step would be
# below 2.8 / w_c = 34 us; the steps here are 500 ... 125 us (w_c h = 41 ... 10).
_K = 1e14
_F0 = 10.0
_FREQ = 200.0
_T = 5e-3


def _resting(free_asm):
    chi = restitution_chi(0.7)
    par, st, fl = one_dof(free_asm, k_seat=_K, chi=chi)
    par = par.copy()
    par[ly.P_SRC] = SourceCode.TABLE
    p1 = par[ly.P_P1]
    fl = list(fl)
    fl[2] = np.full_like(fl[2], -_F0 / 1e5)  # the modal load per 1e5 Pa of dp
    # p0(t) sampled every 50 ns and interpolated linearly: its error, (dt w_f)^2 / 16 =
    # 2.5e-10 of the load (2e-19 m of penetration), is below every error compared here
    t_src = np.linspace(0.0, _T, 100_001)
    src = (t_src, p1 + 1e5 * (1.0 + 0.5 * np.sin(2 * np.pi * _FREQ * t_src)))
    return par, st, tuple(fl), src, chi, float(st[14][0])


def test_resting_contact_converges_at_order_four(free_asm) -> None:
    """Fixed steps 10/20/40 (w_c h = 41, 21, 10: four to twelve times the explicit limit)
    on the resting contact above against DOP853 at rtol 1e-12 (the same law and load):
    observed orders within 4 +- 0.6. At these steps the tangent changes by more than
    RELIN / h^2 within a step, so the linear part is rebuilt at every step (A = J(y_n)):
    the method's stiff order 4 for a linear part that is the Jacobian. The next error
    term is O(h / T_f) = 2 pi / 10 ... 2 pi / 40 relative to the leading one, shifting
    the order by up to log2(1.6 / 1.3) = 0.3; the band excludes 3 (the embedded
    solution) and 2 (an order-reduced stiff treatment).

    Not asserted, measured: at w_c h <= 5 (80 steps and more) the linear part is
    rebuilt rarely (every 2nd to 160th step) and the tangent's drift it leaves in the
    loads (up to ``h sqrt(dK) = RELIN``) sets the error, 1.4e-6 ... 3e-7 of the
    penetration at 80 ... 320 steps (orders 3.1, 1.3, 1.9); rebuilding whenever the
    tangent drifts by 1 % restores orders 3.6, 4.9, 4.8 there. Adaptive runs see that
    error in their estimate (it is in the loads)."""
    par, st, fl, src, chi, a = _resting(free_asm)
    d_s = (_F0 / _K) ** (2 / 3)

    def f(t, u):
        load = -_F0 * (1.0 + 0.5 * np.sin(2 * np.pi * _FREQ * t))
        fc = contact_force(_K, -u[0], -u[1], chi, 0.0, a) if u[0] < 0.0 else 0.0
        return [u[1], load + fc]

    t_eval = np.linspace(0.0, _T, 11)
    ref = solve_ivp(f, (0.0, _T), [-d_s, 0.0], method="DOP853", rtol=1e-12, atol=1e-22,
                    t_eval=t_eval)
    assert ref.success
    errs = []
    for n_steps in (10, 20, 40):
        _, y, _, stats = expint.integrate(state(-d_s, 0.0), 0.0, _T, _T / 10, 1e-6,
                                          tolerances(1e-12, 1e-9), 1.0, _T / n_steps, par,
                                          st, fl, free_asm.gs, src)
        assert stats[ly.S_NACC] == n_steps and stats[ly.S_NBASIS] == n_steps
        errs.append(np.abs(y[:, 0] - ref.y[0]).max())
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert all(3.4 < o < 4.6 for o in orders), (errs, orders)
    assert errs[-1] < 1e-4 * d_s  # and small: 1.2e-5 of the penetration measured


@pytest.mark.slow
def test_resting_phase_is_not_at_the_contact_stability_limit() -> None:
    """discharge-60bar, 40-100 ms: the reed lies on the retainer (phase iv). The loads
    there follow the chamber pressure, whose time scale tau_f = |dp| / |d dp/dt| (from the
    run's own samples) is tens of ms; the O(h^3) error estimate asks for steps of about
    ``tau_f rtol^(1/3)`` for it, so the steps are those of ``run.max_step_s`` where that is
    smaller: the bound is twice ``max(1 / max_step_s, 1 / (tau_f rtol^(1/3)))`` per
    second. The contact's explicit stability limit, ``|lambda| h <= 2.8`` with ``|lambda|
    = 9.5e5 1/s`` of the contact-constrained system, would take 3.4e5 steps per second."""
    sc = load_scene("discharge-60bar")
    counts = []
    for t_end in (0.040, 0.100):
        res = _resting_run(sc.with_changes({"run.duration_s": t_end}))
        counts.append(res)
    n_window = counts[1][0] - counts[0][0]
    t, dp, nret = counts[1][1], counts[1][2], counts[1][3]
    win = t >= 0.040
    assert np.all(nret[win] > 0)  # resting throughout
    rate = np.gradient(dp, t)[win]
    tau_f = float(np.min(np.abs(dp[win]) / np.maximum(np.abs(rate), 1e-300)))
    per_s = max(1.0 / sc.run.max_step_s, 1.0 / (tau_f * sc.run.rtol ** (1.0 / 3.0)))
    assert n_window <= 2.0 * per_s * 0.060, (n_window, tau_f)
    # the bound discriminates: the stability limit's steps are beyond it (main before the
    # contact basis: 22472 steps in 31-107 ms, 1.8e4 in this window)
    assert 2.0 * per_s < 9.5e5 / 2.8


def _resting_run(sc):
    """Steps, times, dp and retainer contact points of a run of the scene."""
    from rom.transient.simulate import run_assembled

    res = run_assembled(assemble(sc))
    return (res.stats["n_steps"], res.t_s, res.dp_pa, res.retainer_contact_points)
