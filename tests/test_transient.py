"""Physics tests of the transient ROM: energy, integrator order, forcing, mass flow.

The modal coordinates are mass-normalised (``phi^T M phi = I``), so the
mechanical energy of the reed and retainer is ``sum(qdot^2 + omega^2 q^2) / 2``
(``Result.modal_*`` and ``Result.*_omega_rad_s``). The Hertz contact law with
restitution 1 is the gradient of ``2/5 k delta^2.5``: with zero structural
damping and no squeeze film the model is conservative, and between contacts
(contact forces zero) the modal energy alone must stay constant.
"""

from __future__ import annotations

import dataclasses
import json
import math

import CoolProp
import numpy as np
import pytest
import scipy.integrate
from scipy.interpolate import RegularGridInterpolator

from rom.api import simulate
from rom.flow.forcing import build_fluid_grids, closed_valve_pressure
from rom.flow.ideal_gas import isentropic_ideal_gas_flux
from rom.results.result import Result
from rom.results.result_file import SERIES, read_result, write_result
from rom.results.summary import summary
from rom.scene import SCENES_DIR, load_scene
from rom.sources.codes import SourceCode
from rom.structure.beam import static_solve
from rom.structure.bodies import build_structure
from rom.transient import expint as kn_int
from rom.transient import kernel as kn
from rom.transient import layout as ly
from rom.transient.assembly import assemble, initial_modal_state
from rom.transient.inputs import load_scene_table, scene_gas_tables
from rom.transient.simulate import run_assembled

# Undamped, conservative contact (see module docstring); 0.2 mm initial bore lift
# in the static bore-load shape, released at rest: the reed swings onto the seat
# at ~1 m/s and chatters, and near the land edge also touches the retainer. Rigid
# clamp: with the scene's compliant one the released shape already presses on the
# retainer next to the land edge (it touches from 0.07 mm bore lift on), so the start
# would not be contact-free; the clamp spring is part of K and of the modal energy
# either way.
CONSERVATIVE = {
    "source.kind": "free", "initial.bore_lift_m": 0.2e-3, "reed.damping_ratio": 0.0,
    "reed.clamp_effective_length_m": 0.0,
    "retainer.damping_ratio": 0.0, "contact.squeeze_film": False, "contact.restitution": 1.0,
    "run.duration_s": 0.02,
}
# Tolerances under which the energy is resolved (see test_energy_conserved...).
TIGHT = {"run.rtol": 1e-10, "run.atol_lift_m": 1e-15}


def modal_energy(res: Result) -> np.ndarray:
    e = 0.5 * np.sum(res.modal_reed_velocity**2 + (res.reed_omega_rad_s * res.modal_reed) ** 2,
                     axis=1)
    e += 0.5 * np.sum(res.modal_retainer_velocity**2
                      + (res.retainer_omega_rad_s * res.modal_retainer) ** 2, axis=1)
    return e


def contact_free(res: Result) -> np.ndarray:
    return (res.seat_force_n == 0.0) & (res.retainer_force_n == 0.0)


def coherent_energy_bound(res: Result, rtol: float, atol_m: float, amplitude_m: float) -> float:
    """Worst-case relative energy error of an error-controlled run.

    Each accepted step keeps the weighted RMS local error below 1, i.e. a local
    error of ~rtol |y| + atol per component, a relative state error of
    rtol + atol/amplitude, and (E quadratic in the state) twice that in energy.
    Adding all n_steps coherently (no cancellation) gives the bound.
    """
    return 2.0 * (rtol + atol_m / amplitude_m) * res.stats["n_steps"]


@pytest.fixture(scope="module")
def scene():
    return load_scene()


# ---------------------------------------------------------------------------
# energy
# ---------------------------------------------------------------------------


def test_energy_conserved_elastic_contact() -> None:
    res = simulate(load_scene(None, {**CONSERVATIVE, **TIGHT}))
    assert not res.stats["failed"]
    assert res.stats["impacts_seat"] > 50  # the test is about contact, so make sure
    e = modal_energy(res)
    free = contact_free(res)
    assert free[0] and free.sum() > 0.5 * free.size
    drift = (e[free].max() - e[free].min()) / e[0]
    # Error budget (coherent_energy_bound): rtol = 1e-10, atol 1e-15 m on a 0.2 mm
    # lift, 4.6e5 steps: 2 (1e-10 + 5e-12) 4.6e5 = 9.6e-5, also the stated 1e-4
    # requirement. The samples are cubic-Hermite dense output; at these steps
    # (omega_max h = 0.04 for the mean step) its (omega h)^4/384 error is < 1e-8.
    # Measured 6.8e-6 after 1294 seat impacts (the local errors partly cancel).
    bound = coherent_energy_bound(res, TIGHT["run.rtol"], TIGHT["run.atol_lift_m"],
                                  res.lift_m[0])
    assert drift < min(bound, 1e-4), (drift, bound)
    # Energy bound: the static bore-load shape is the least-strain-energy shape
    # with a given bore lift (lift^2 <= lift0^2 U / U0), and U <= E <= E0 (1 + bound),
    # so the bore lift can never exceed lift0 sqrt(1 + bound). Measured: the maximum
    # is the initial sample itself.
    assert res.lift_m.max() <= res.lift_m[0] * math.sqrt(1 + bound)


def test_energy_bounded_with_shipped_tolerances() -> None:
    """Same undamped run, shipped atol_lift_m = 1e-9 m (rtol 1e-8, tighter than shipped 1e-5).

    Regression bound, not an accuracy derivation: the coherent worst case
    (coherent_energy_bound: 2 (1e-8 + 5e-6) x 3.7e4 steps = 0.37) is looser than
    the asserts, so 10 % in energy and sqrt(1.1) = 1.049 -> 5 % in lift guard
    against the integrator or the contact law creating energy at production
    atol (measured: E_max / E_0 - 1 = 6e-8, lift never above its initial value;
    with the shipped rtol 1e-5 too: 6.2e-5).
    """
    res = simulate(load_scene(None, {**CONSERVATIVE, "run.rtol": 1e-8}))
    e = modal_energy(res)
    free = contact_free(res)
    gain = e[free].max() / e[0]
    assert gain < 1.1, f"undamped elastic run gains energy: E_max / E_0 = {gain:.3f}"
    assert res.lift_m.max() < 1.05 * res.lift_m[0], res.lift_m.max() / res.lift_m[0]


def test_energy_conserved_at_the_shipped_tolerances() -> None:
    """Same undamped elastic run at the shipped rtol 1e-5 and atol_lift_m 1e-9.

    Requirement, not a measured value: issue 15 asks the energy balance to close to
    1e-3 of the peak energy at the default tolerance; here, with no source of energy
    or dissipation, that is the drift of the modal energy between contact-free samples
    (the contact's strain energy is zero there). Measured 4.2e-4 after ~1100 impacts
    in 5.0e4 steps (DP5 before: diverged to 3.8e12 m at rtol 1e-3, issue 15). The lift
    bound is the energy bound of test_energy_conserved_elastic_contact with that drift.
    """
    res = simulate(load_scene(None, CONSERVATIVE))
    assert res.stats["impacts_seat"] > 50
    e = modal_energy(res)
    free = contact_free(res)
    assert free.sum() > 0.5 * free.size
    drift = (e[free].max() - e[free].min()) / e[0]
    assert drift < 1e-3, drift
    assert res.lift_m.max() <= res.lift_m[0] * math.sqrt(1 + 1e-3)


def test_restitution_dissipates_only_at_impacts(scene) -> None:
    sc = load_scene(None, {**CONSERVATIVE, **TIGHT, "contact.restitution": 0.7})
    res = simulate(sc)
    e = modal_energy(res)
    idx = np.flatnonzero(contact_free(res))
    ef = e[idx]
    # Between two contact-free samples only contacts act (no damping), and the
    # contact law with e < 1 only removes energy (its damping force opposes the
    # penetration rate). Allowed gain: the integration error, at most
    # coherent_energy_bound relative to the current energy, whose
    # amplitude is at least lift0 sqrt(min E / E0) (5 % of lift0 at the end):
    # 1.4e-4 for 3.5e5 steps. Measured largest gain 8.9e-9.
    gains = np.diff(ef) / ef[:-1]
    amp_min = res.lift_m[0] * math.sqrt(ef.min() / e[0])
    bound = coherent_energy_bound(res, TIGHT["run.rtol"], TIGHT["run.atol_lift_m"], amp_min)
    assert gains.max() < bound, (gains.max(), bound)
    # ... and it does remove it (a qualitative check, not a tolerance): one impact at
    # e = 0.7 keeps e^2 = 0.49 of the impact-normal kinetic energy, and there are
    # > 50 of them; measured 0.26 % remains after 20 ms.
    assert ef[-1] < 0.5 * e[0]
    # Contact stiffness is sized so that penetrations stay below the scene's
    # accepted tolerance (a scene requirement, 10 um; measured 3.7 um on the seat).
    tol = sc.contact.penetration_tolerance_m
    assert res.stats["max_seat_penetration_m"] < tol
    assert res.stats["max_retainer_penetration_m"] < tol
    assert res.stats["max_seat_penetration_m"] > 0.0  # the reed did hit the seat


# ---------------------------------------------------------------------------
# integrator order
# ---------------------------------------------------------------------------


def test_free_modes_are_exact_at_any_step() -> None:
    """The integrator solves the linear modal oscillators exactly (rom.transient.expint):
    with no load at all (no retainer, dp = 0, released in the air) a fixed step of
    omega_2 h = 37 (DP5's stability limit is 3.3) reproduces the closed-form damped
    oscillation to round-off. Round-off: each step multiplies z by exp(h lambda) (a
    relative error of a few ulp) and converts between z and (q, qdot) (cond ~ 2): after
    20 steps <= ~100 ulp of the 50 um lift, i.e. 2.2e-14 relative; 1e-12 allows it 45x."""
    T = 4e-4
    sc = load_scene(None, {"source.kind": "free", "initial.bore_lift_m": 0.05e-3,
                           "retainer.present": False, "contact.squeeze_film": False,
                           "fidelity.reed_modes": 2, "run.duration_s": T,
                           "run.output_interval_s": 4e-5})
    asm = assemble(sc)
    st = asm.structure
    w = st.reed.modes.omega_rad_s
    z = sc.reed.damping_ratio
    q0, qd0 = initial_modal_state(st, sc.initial.bore_lift_m, 0.0)
    wd = w * math.sqrt(1 - z * z)
    for h in (2e-5, 2e-4):
        res = run_assembled(asm, fixed_step_s=h)
        assert res.stats["impacts_seat"] == 0 and np.all(res.seat_force_n == 0.0)
        tt = res.t_s[:, None]
        q = np.exp(-z * w * tt) * (q0 * np.cos(wd * tt) + (qd0 + z * w * q0) / wd
                                   * np.sin(wd * tt))
        err = np.abs(res.lift_m - q @ st.phi_bore).max()
        assert err < 1e-12 * sc.initial.bore_lift_m, (h, w[-1] * h, err)


# One mode (2 kHz, zeta 1 %) under the nonlinear squeeze film of a retainer strip (its
# force F relaxes to c qdot / (G - q)^3 with tau = (c / h^3) h / (p_a A), gap 0.5 ...
# 1.5 mm, film damping ratio 0.05 ... 0.4, tau ~ 1e-4 s against a 5e-4 s period):
# smooth, with no closed form, so the reference is an independent integrator.
_W = 2 * math.pi * 2000.0
_G = 1e-3
_C = 0.1 * _W * _G**3
_T = 1e-3
_AREA = 0.1  # m^2: a nominal film area that sets tau ~ 1e-4 s (h / tau <= 0.25)


def _film_oscillator(omegas: list[float], phis: list[float]):
    """Kernel inputs of unit-mass modes sharing one retainer-film point (no contact: the
    gap never closes), driven by nothing but the film; the free-oscillation scene's gas
    and table arrays (dp = 0, no flow)."""
    asm = assemble(load_scene("free-oscillation"))
    n = len(omegas)
    st = (np.array(omegas), np.full(n, 0.01), np.zeros(0), np.zeros(0), np.array([phis]),
          np.array(phis), np.array(phis), np.zeros((1, 0)), np.zeros(0), np.zeros(1),
          np.ones(1), np.array([_G]), np.zeros(1), np.array([_C]), np.zeros(1), np.zeros(1),
          np.ones(1), np.array([_AREA]))
    fl = list(asm.fl)
    fl[2] = np.ascontiguousarray(np.repeat(fl[2][:, :, :1], n, axis=2))  # times dp = 0
    par = asm.par.copy()
    par[ly.P_NR], par[ly.P_NT], par[ly.P_NC] = n, 0, 1
    par[ly.P_HSQ] = 1e-6  # below every gap of the run: the film law is smooth
    par[ly.P_TAUMIN] = 1e-9  # below every tau of the run
    assert int(par[ly.P_SRC]) == SourceCode.FREE
    return asm, par, st, tuple(fl)


def _film_errors(omegas: list[float], phis: list[float], steps: tuple[int, ...]) -> np.ndarray:
    asm, par, st, fl = _film_oscillator(omegas, phis)
    n = len(omegas)
    om, ph = np.array(omegas), np.array(phis)
    q0 = np.zeros(n)
    q0[0] = 0.5e-3

    p_a = par[ly.P_P1]

    def f(_t, u):
        q, v, film = u[:n], u[n:2 * n], u[2 * n]
        gap = _G - ph @ q
        damping = _C / gap**3
        tau = max(damping * gap / (p_a * _AREA), 1e-9)
        return np.concatenate([v, -ph * film - 2 * 0.01 * om * v - om**2 * q,
                               [(damping * (ph @ v) - film) / tau]])

    t_eval = np.linspace(0.0, _T, 11)
    ref = scipy.integrate.solve_ivp(f, (0.0, _T), np.concatenate([q0, np.zeros(n + 1)]),
                                    method="DOP853", rtol=1e-13, atol=1e-20, t_eval=t_eval)
    lift_ref = ph @ ref.y[:n]
    y0 = np.zeros(ly.state_size(n, 0, 1))
    y0[:n] = q0
    errs = []
    for n_steps in steps:
        # samples every T/10 coincide with step ends: step values, not dense output
        _, _, aux, stats = kn_int.integrate(y0, 0.0, _T, _T / 10, 1e-5, np.ones(y0.size), 1.0,
                                            _T / n_steps, par, st, fl, asm.gs, asm.src)
        assert stats[ly.S_NACC] == n_steps
        errs.append(np.abs(aux[:, ly.A_LIFT] - lift_ref).max())
    return np.array(errs)


def test_fixed_step_convergence_order() -> None:
    """The integrator's observed order is its theoretical 4 (Hochbruck & Ostermann 2005),
    and stays 4 with a stiff mode at omega h >> 1 (stiff order 4).

    Measured (steps 40/80): errors 8.0e-10 / 4.7e-11 m on a 0.5 mm swing (order 4.09;
    DOP853's reference at rtol 1e-13 is ~1e-16 m, far below), and with the second mode at
    100 omega (omega_2 h = 31 / 16) the same to 3 digits (4.09). The film force is a state
    (rom.transient.contact.film_force_rate) with h / tau <= 0.25; its relaxation -1/tau,
    frozen at each step's start, is its exact linear part (a real lambda), the rest of its
    rate (and tau's variation within the step) is in its loads: the method's stiff order 4
    holds for it as for the modes."""
    steps = (40, 80)
    errs = _film_errors([_W], [1.0], steps)
    order = math.log2(errs[0] / errs[1])
    # omega h = 0.31 / 0.16 (h / tau <= 0.25): the next term of the error is O(omega h)
    # relative to the leading one, shifting the observed order by
    # ~log2((1 + 0.31) / (1 + 0.16)) = 0.18.
    # The band 4 +- 0.5 allows that and excludes 3 (e.g. the embedded third-order
    # solution propagated) and 5.
    assert 3.5 < order < 4.5, (errs, order)
    stiff = _film_errors([_W, 100 * _W], [1.0, 0.1], steps)
    order_stiff = math.log2(stiff[0] / stiff[1])
    assert 3.5 < order_stiff < 4.5, (stiff, order_stiff)
    # Discriminating bound, not an accuracy derivation: the stiff mode (omega_2 h = 31,
    # ten times beyond any explicit Runge-Kutta method's stability limit) must not spoil
    # the error (stiff order: the error constant does not grow with omega_2 h); 2x the
    # error without it allows for the film coupling, an unstable or order-reduced
    # treatment of the mode would be orders of magnitude off.
    assert stiff[1] < 2 * errs[1], (stiff, errs)


# ---------------------------------------------------------------------------
# fluid forcing
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def unreduced(scene):
    """All reed modes (complete basis) with the default table and gas."""
    sc = scene.with_changes({"fidelity.reed_modes": 0})
    st = build_structure(sc)
    table = load_scene_table(sc)
    gas = scene_gas_tables(sc, table)
    return sc, st, table, gas, build_fluid_grids(st, table, gas)


def _planform_line_load(st, p_star, s: np.ndarray) -> np.ndarray:
    """Independent width integral of p*(r) at stations s (200-point Gauss)."""
    pf = st.planform
    yg, wg = np.polynomial.legendre.leggauss(200)
    half = 0.5 * pf.width_m(s)
    y = half[:, None] * yg[None, :]
    r = np.hypot(s[:, None] - pf.bore_axis_s_m, y)
    return (p_star(r) * wg).sum(axis=1) * half


def _gauss_kink_constant(n: int, power: float) -> float:
    """max over x0 of |n-point Gauss - exact| for (x - x0)_+^power on [0, 1]."""
    xg, wg = np.polynomial.legendre.leggauss(n)
    xg, wg = 0.5 * (xg + 1.0), 0.5 * wg
    x0 = np.linspace(0.0, 1.0, 4001)
    exact = (1.0 - x0) ** (power + 1.0) / (power + 1.0)
    gauss = (np.clip(xg[None, :] - x0[:, None], 0.0, None) ** power * wg).sum(axis=1)
    return float(np.abs(gauss - exact).max())


def _kink_quadrature_bound(st, r_nodes: np.ndarray, p_nodes: np.ndarray,
                           weight=None) -> float:
    """A-priori bound on the quadrature error of integral p*(r) weight(s) dA.

    p*(r) is piecewise linear in r (nodes r_k, held beyond the last), so it has
    kinks with slope jumps J_k on the circles r = r_k. Across the width (Gauss,
    N_WIDTH points on the whole chord L(s)) each crossing costs at most
    c_n J L^2 (c_n = _gauss_kink_constant(n, 1), the rule being exact for lines),
    two crossings per station: 2 c_n J_k int L^2 |w| ds over |s - s_b| < r_k.
    Along s the width integral has (r_k - |s - s_b|)^(3/2) tangency terms with
    coefficient (4/3) J_k sqrt(2 r_k); on the element of length h holding one, the
    beam's 4-point rule errs by at most d_4 coefficient h^(5/2). The 200-point
    reference adds its own width term (c_200); its 20001-point trapezoid in s is
    ~1e5 x finer and negligible. All terms add in absolute value (no cancellation
    assumed), so the bound is a worst case: the Gauss error averaged over the kink
    position is exactly zero (the rule integrates x^2/2 exactly), and the
    measured errors are 20-200x smaller.
    """
    from rom.flow.forcing import N_WIDTH
    from rom.structure.beam import N_GAUSS

    pf = st.planform
    sb = pf.bore_axis_s_m
    nodes = st.reed.mesh.nodes_s_m
    c_rom, c_ref = _gauss_kink_constant(N_WIDTH, 1.0), _gauss_kink_constant(200, 1.0)
    d_s = _gauss_kink_constant(N_GAUSS, 1.5)
    slopes = np.diff(p_nodes) / np.diff(r_nodes)
    jumps = np.abs(np.diff(np.concatenate([[0.0], slopes, [0.0]])))
    s = np.linspace(max(sb - r_nodes[-1], nodes[0]), min(sb + r_nodes[-1], nodes[-1]), 20001)
    ds = s[1] - s[0]
    w = np.ones_like(s) if weight is None else np.abs(weight(s))
    length = pf.width_m(s)
    err = 0.0
    for rk, jk in zip(r_nodes, jumps, strict=True):
        if jk == 0.0 or rk == 0.0:
            continue
        m = np.abs(s - sb) < rk
        err += 2 * (c_rom + c_ref) * jk * float((length[m] ** 2 * w[m]).sum() * ds)
        for x in (sb - rk, sb + rk):
            if not nodes[0] < x < nodes[-1]:
                continue  # tangency beyond the reed tip: no such term
            i = int(np.clip(np.searchsorted(nodes, x), 1, nodes.size - 1))
            wx = 1.0 if weight is None else float(np.abs(weight(np.array([x])))[0])
            err += d_s * 4 / 3 * jk * math.sqrt(2 * rk) * (nodes[i] - nodes[i - 1]) ** 2.5 * wx
    return err


def test_force_table_and_projection_scale(unreduced) -> None:
    sc, st, table, _, fl = unreduced
    # (The table rows' resultant is c_pv * A_bore by construction, force_per_pa[1:] is
    # assigned that product: asserting it would compare a value with itself. The
    # rescaling is checked against an independent integral in
    # test_modal_load_does_the_work_of_the_pressure.)
    # Regression bound on the shipped CFD table, not an accuracy derivation: the
    # table's force and its own pressure distribution integrated over the reed
    # planform are two CFD outputs of the same flow; the distribution leaves out the
    # rim and upper faces, whose share is not known a priori. 2 % guards against an
    # inconsistent table (measured 0.9993..1.0042).
    assert 0.98 < fl.projection_scale.min() and fl.projection_scale.max() < 1.02
    # Closed row (lift 0): p* = 1 on the bore, linear to 0 across the land; the
    # seat disk lies entirely under the head, so the force per Pa is the ring
    # integral pi rb^2 + 2 pi/(rs - rb) int_rb^rs (rs - r) r dr.
    rb, rs = 0.5 * sc.valve.bore_diameter_m, 0.5 * sc.valve.seat_outer_diameter_m
    f_closed = math.pi * rb**2 + 2 * math.pi / (rs - rb) * (
        rs * (rs**2 - rb**2) / 2 - (rs**3 - rb**3) / 3)
    # The ROM integrates with 4 Gauss points per element x N_WIDTH = 64 across the
    # width, across the kinks of p* at rb and rs: worst-case bound
    # (_kink_quadrature_bound) 2.6e-3; measured -1.1e-4.
    bound = _kink_quadrature_bound(st, np.array([0.0, rb, rs]), np.array([1.0, 1.0, 0.0]))
    np.testing.assert_allclose(fl.force_per_pa[0], f_closed, rtol=bound / f_closed)


# rows of the force table: 0 = closed valve, then the default scene's table lifts
@pytest.mark.parametrize(("row", "j"), [("closed", 0), ("mid", 2), ("max", -1)],
                         ids=["closed", "mid", "max-lift-max-dp"])
def test_modal_load_does_the_work_of_the_pressure(unreduced, row: str, j: int) -> None:
    """Virtual work of the modal load on the bore-load shape vs 2-D quadrature.

    With a complete basis, u = phi a with a = phi^T M u, so the modal load g does
    the work g . a = f . u = integral of p*(x, y) w(x) dA (times the force
    rescaling). This checks width integration, consistent loads, the clamp cut
    and the projection together against an independent integral.
    """
    sc, st, table, _, fl = unreduced
    i = {"closed": 0, "mid": table.lift_m.size // 2, "max": table.lift_m.size}[row]
    body = st.reed
    eb = body.rows(np.array([st.planform.bore_axis_s_m]))[0]
    u = static_solve(body.k, eb.copy(), body.fixed)
    a = body.modes.phi.T @ (body.m @ u)
    work_modal = float(fl.modal_load[i, j] @ a)
    if i == 0:
        def p_star(r):
            return closed_valve_pressure(r, sc.valve.bore_diameter_m,
                                         sc.valve.seat_outer_diameter_m)
    else:
        ps = table.pressure_star[i - 1, j]

        def p_star(r):
            return np.interp(r, table.s_m, ps, right=ps[-1])
    s = np.linspace(st.clamp_end_s_m, sc.reed.free_length_m, 20001)
    w = body.rows(s) @ u
    line = _planform_line_load(st, p_star, s)
    work_ref = fl.projection_scale[i, j] * scipy.integrate.trapezoid(line * w, s)
    # Limited by the ROM's Gauss rules across the kinks of p*(r) (bore and seat edges;
    # every node of the piecewise-linear table distribution): worst-case bound
    # (_kink_quadrature_bound, weighted by |w|) 2.7e-3 closed, 1.9e-2 mid, 2.7e-3 max.
    # Measured -1.2e-4, -6.9e-4, +1.1e-5 (the reference is converged: 40001 points in
    # s change it by < 2e-8).
    if i == 0:
        rn = np.array([0.0, 0.5 * sc.valve.bore_diameter_m, 0.5 * sc.valve.seat_outer_diameter_m])
        pn = np.array([1.0, 1.0, 0.0])
    else:
        rn, pn = np.asarray(table.s_m, float), np.asarray(ps, float)

    def w_of_s(x):
        return body.rows(x) @ u

    bound = _kink_quadrature_bound(st, rn, pn, w_of_s) * fl.projection_scale[i, j]
    assert work_modal == pytest.approx(work_ref, abs=bound)
    if i > 0:
        # The rescaling, against the independent integral: projection_scale x the
        # reference integral of the distribution is the table's force c_pv A_bore, to
        # the same quadrature bound (unweighted; 1.9e-2 mid, 2.7e-3 max). Measured
        # +6.5e-4, -1.9e-5.
        force_ref = fl.projection_scale[i, j] * scipy.integrate.trapezoid(line, s)
        f_table = float(table.c_pv[i - 1, j]) * st.seat.bore_area_m2
        bound_f = _kink_quadrature_bound(st, rn, pn) * fl.projection_scale[i, j]
        assert force_ref == pytest.approx(f_table, abs=bound_f)


# ---------------------------------------------------------------------------
# mass flow at a prescribed state, straight through the kernel's rhs
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def asm_unreduced(scene):
    # All modes, so the bore-load shape reproduces the requested lift exactly.
    return assemble(scene.with_changes({"fidelity.reed_modes": 0, "source.kind": "surge"}))


def _rhs_at(asm, lift: float, p0: float) -> np.ndarray:
    st = asm.structure
    q, _ = initial_modal_state(st, lift, 0.0)
    y = asm.y0.copy()
    y[: st.n_reed_modes] = q
    src = (np.array([0.0, 1.0]), np.array([p0, p0]))
    dy = np.zeros_like(y)
    aux = np.zeros(ly.N_AUX)
    vin = np.zeros((2, st.contact_s_m.size))  # contact memory (no point touches)
    kn.rhs(0.5, y, asm.par, asm.st, asm.fl, asm.gs, src, vin, dy, aux)
    assert np.all(np.isfinite(dy))
    return aux


@pytest.mark.parametrize(("i", "j"), [(1, 0), (4, 1), (7, 4), (8, 2)])
def test_mass_flow_reproduces_table_at_nodes(asm_unreduced, i: int, j: int) -> None:
    """Round-trip (consistency) check of the kernel's table lookup, not of accuracy.

    cd is built as mdot / (A G) from the same table, area formula and gas table the
    kernel multiplies back with, and force_per_pa is c_pv A_bore: what is tested is
    that the kernel hits the right cell with weights 0/1 and the same G form.
    """
    table = asm_unreduced.table
    aux = _rhs_at(asm_unreduced, table.lift_m[i], table.p1_pa + table.dp_pa[j])
    # Round-off: the bore lift is a sum over all modes of phi_b q from a static solve;
    # ~100 ulp = 2e-14, 1e-12 leaves 50x. Measured <= 2.4e-15.
    assert aux[ly.A_LIFT] == pytest.approx(table.lift_m[i], rel=1e-12)
    # The lift's round-off moves the interpolation weight by lift/dlift (<= 3 for these
    # cells) times its relative error, the coefficient by that times |dc/c| (< 1), the
    # flow area and G a few ulp more: rel 1e-11. Measured <= 3.6e-15.
    assert aux[ly.A_MDOT] == pytest.approx(table.mdot_kg_s[i, j], rel=1e-11)
    assert aux[ly.A_FFLUID] == pytest.approx(
        table.c_pv[i, j] * asm_unreduced.structure.seat.bore_area_m2 * table.dp_pa[j],
        rel=1e-11)


# pr = p1/p0 = 0.77 (subcritical), 0.27 and 0.13 (both choked).
@pytest.mark.parametrize(("lift", "dp"), [(0.1e-3, 0.3e5), (0.33e-3, 2.7e5), (0.6e-3, 7.0e5)],
                         ids=["subcritical", "choked-3.7bar", "choked-8bar"])
def test_mass_flow_is_isentropic_nozzle(asm_unreduced, lift: float, dp: float) -> None:
    asm = asm_unreduced
    p1 = asm.par[ly.P_P1]
    t0 = asm.scene.gas.temperature_k
    aux = _rhs_at(asm, lift, p1 + dp)
    fl = asm.fluid
    cd = RegularGridInterpolator((fl.lift_grid_m, fl.dp_grid_pa), fl.cd_nozzle)(
        [[lift, dp]])[0]
    a_flow = min(math.pi * asm.scene.valve.bore_diameter_m * lift,
                 math.pi / 4 * asm.scene.valve.bore_diameter_m**2)
    n2 = CoolProp.AbstractState("HEOS", "Nitrogen")
    r_spec = n2.gas_constant() / n2.molar_mass()
    n2.update(CoolProp.PT_INPUTS, p1 + dp, t0)
    z0, kappa0 = n2.compressibility_factor(), n2.cpmass() / n2.cvmass()
    n2.update(CoolProp.PT_INPUTS, p1 + 0.5 * dp, t0)
    kappa = n2.cpmass() / n2.cvmass()
    g_ideal = isentropic_ideal_gas_flux(p1 + dp, p1, t0, r_spec, kappa)
    # cd (the same bilinear interpolation of fl.cd_nozzle as the kernel's) and the
    # flow area (the same formula) are computed alike on both sides: this checks the
    # kernel's flux factor G(p0, p1) against the ideal-gas nozzle. Bound, as in
    # test_gas.test_nozzle_matches_ideal_gas: |Z0 - 1|/2 (rho = p/(Z R T)),
    # |d ln G/d kappa| |kappa0 - kappa_mean| (one constant kappa), and the gas
    # table's linear interpolation, <= h^2/8 |f"/f| per direction: h_x^2/8 in ln p0
    # (G ~ p0) plus, unchoked only, h_pr^2/8 |g"/g| of the ideal-gas shape.
    # Bound 4.9e-4 / 1.2e-3 / 2.6e-3; measured 1.8e-4 / 4.9e-4 / 1.1e-3.
    dk = 1e-4
    g_hi = isentropic_ideal_gas_flux(p1 + dp, p1, t0, r_spec, kappa + dk)
    g_lo = isentropic_ideal_gas_flux(p1 + dp, p1, t0, r_spec, kappa - dk)
    dlng_dk = (math.log(g_hi) - math.log(g_lo)) / (2 * dk)
    lp, pg = asm.gas.log_p_grid, asm.gas.pr_grid
    interp = (lp[1] - lp[0]) ** 2 / 8
    pr = p1 / (p1 + dp)
    if pr > asm.gas.pr_crit.max():
        def g(x: float) -> float:
            return math.sqrt(x ** (2 / kappa0) - x ** ((kappa0 + 1) / kappa0))
        d = 1e-4
        interp += (pg[1] - pg[0]) ** 2 / 8 * abs((g(pr + d) - 2 * g(pr) + g(pr - d)) / d**2
                                                / g(pr))
    bound = 0.5 * abs(z0 - 1) + abs(dlng_dk) * abs(kappa0 - kappa) + interp
    assert aux[ly.A_MDOT] == pytest.approx(cd * a_flow * g_ideal, rel=bound)
    assert 0.3 < cd < 1.0  # a plausible discharge coefficient


def test_closed_valve_has_no_flow(asm_unreduced) -> None:
    aux = _rhs_at(asm_unreduced, 0.0, asm_unreduced.par[ly.P_P1] + 3e5)
    assert aux[ly.A_MDOT] == 0.0
    assert aux[ly.A_FFLUID] > 0.0  # closed-valve pressure still lifts the reed


# ---------------------------------------------------------------------------
# reverse flow and zero dp from a prescribed source
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("p0", [0.7e5, 101325.0], ids=["backflow", "dp0"])
def test_prescribed_source_reverse_and_zero_dp(tmp_path, p0: float) -> None:
    text = (SCENES_DIR / "_reference-discharge.toml").read_text()
    assert text.count('kind = "test_rig"') == 1
    # Relative csv path: resolved against the scene file's folder.
    (tmp_path / "scene.toml").write_text(
        text.replace('kind = "test_rig"', 'kind = "prescribed"\ncsv = "p0.csv"'))
    (tmp_path / "p0.csv").write_text(f"t_s,p0_pa\n0.0,{p0}\n1.0,{p0}\n")
    # released open at 0.03 mm: the scene's static shape touches the retainer next to its
    # land edge from 0.038 mm on, and a start inside a contact is refused
    # (rom.transient.initial_contact)
    sc = load_scene(tmp_path / "scene.toml",
                    {"run.duration_s": 0.005, "initial.bore_lift_m": 0.03e-3})
    res = simulate(sc)
    for name in ("lift_m", "mdot_kg_s", "mass_kg", "fluid_force_n", "seat_force_n"):
        assert np.all(np.isfinite(getattr(res, name))), name
    dp = sc.gas.ambient_pressure_pa - p0
    tol = sc.contact.penetration_tolerance_m
    open_ = res.lift_m > 0
    assert open_[0]
    if p0 < sc.gas.ambient_pressure_pa:
        # Round-off: p0 from interpolating a constant is within 2 ulp of p0, i.e.
        # 2e-16 p0 / dp = 5e-16 relative to dp; 1e-12 is round-off with 2000x room.
        np.testing.assert_allclose(res.dp_pa, -dp, rtol=1e-12)
        # Gas flows back into the chamber while the valve is open...
        assert np.all(res.mdot_kg_s[open_ & (res.t_s > 0)] < 0.0)
        assert res.mass_kg[-1] < 0.0
        # ... and the reverse dp presses the reed onto its seat: at the end it
        # rests there (lift <= 0) with a penetration below the scene tolerance.
        assert np.all(res.lift_m[-100:] <= 0.0)
        assert np.all(res.lift_m >= -tol)
        assert np.all(res.fluid_force_n[-100:] < 0.0)
        assert res.stats["max_seat_penetration_m"] < tol
    else:
        # dp = 0: interpolating a constant p0(t), p0 (1 - w) + p0 w, is within 2 ulp of
        # p0 (measured 1 ulp, 1.5e-11 Pa).
        dp_max = 2 * np.spacing(p0)
        assert np.abs(res.dp_pa).max() <= dp_max
        # No pressure difference, no flow and no load: that dp in the last (linear)
        # pr cell gives G <= (npr - 1) dp_max / p0 G(pr_grid[-2]), times cd_max and
        # the bore area (the largest flow area): 5.2e-17 kg/s (measured 4.0e-18); the
        # load is dp_max times the largest force per Pa, 1.1e-15 N (measured 5.6e-16).
        # (dp_max / p0 = 2.9e-16 also covers the 1-2 ulp of 1 - pr from the division.)
        asm = assemble(sc)
        gas = asm.gas
        g_edge = gas.flux(p0, gas.pr_grid[-2] * p0)
        mdot_max = (float(asm.fluid.cd_nozzle.max()) * asm.structure.seat.bore_area_m2
                    * (gas.pr_grid.size - 1) * dp_max / p0 * g_edge)
        assert np.abs(res.mdot_kg_s).max() <= mdot_max
        assert np.abs(res.fluid_force_n).max() <= dp_max * float(asm.fluid.force_per_pa.max())
        # Damped, unforced, released at rest from the least-energy shape for its lift:
        # the lift cannot grow. Regression bound (guards against spurious forcing at
        # dp = 0): the a-priori integration-error bound with shipped tolerances
        # (coherent_energy_bound, 2 (1e-5 + 3e-6) 2.8e3 steps -> 3.7 % in lift) is
        # looser. Measured: the maximum is the initial sample.
        assert res.lift_m.max() <= res.lift_m[0] * (1 + 1e-6)


# ---------------------------------------------------------------------------
# the shipped scene end to end
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def default_run(scene):
    return simulate(scene.with_changes({"run.duration_s": 0.03}))


def test_default_scene_opens(default_run) -> None:
    res = default_run
    s = summary(res)
    # Published maximum lift at the bore axis is the retainer's 0.642 mm; the reed
    # reaches it and bends the flexible retainer slightly (k_ret 3.2e5 N/m at
    # ~10 N is ~30 um): 0.55..0.8 mm. A plausibility bracket from the geometry (that
    # the valve opens onto the retainer), not an accuracy bound; measured 0.660 mm.
    assert 0.55e-3 < s["max_lift_m"] < 0.8e-3
    assert s["time_of_max_lift_s"] > res.scene.source.solenoid_open_s
    assert s["peak_mdot_kg_s"] > 0.0 and s["mass_kg"] > 0.0
    assert s["open_duration_s"] > 0.0 and s["impacts"] >= 1
    assert not res.stats["failed"]
    tol = res.scene.contact.penetration_tolerance_m
    assert res.stats["max_seat_penetration_m"] < tol
    assert res.stats["max_retainer_penetration_m"] < tol
    # The documented summary keys (others may exist).
    documented = {"max_lift_m", "time_of_max_lift_s", "max_retainer_deflection_m",
                  "open_duration_s", "impacts", "interval_frequencies_hz", "interval_times_s",
                  "peak_mdot_kg_s", "mass_kg", "wall_time_s", "n_steps"}
    assert documented <= set(s)
    json.dumps(s)  # JSON-serialisable as written by --summary-json
    assert len(s["interval_frequencies_hz"]) == len(s["interval_times_s"])
    # Mass conservation of the outflow: mass_kg is the integrated state d m/dt =
    # mdot (a 5th-order quadrature along the trajectory; the same to 1e-10 relative
    # at rtol 1e-7); the trapezoid rule on the 1e-5 s samples is 2nd order, its error
    # on each pair of intervals ~ (T_h - T_2h)/3 there (Richardson). The errors of the
    # oscillating mass flow have both signs, so the signed total can cancel (measured
    # 4.5e-9 relative against an actual difference of 9.1e-9): the bound is the sum of
    # the pairs' |T_h - T_2h| (3x the estimate; 5.3e-6 relative).
    m_int = scipy.integrate.trapezoid(res.mdot_kg_s, res.t_s)
    assert res.t_s.size % 2 == 1  # the pairs end on the last sample
    f, h = res.mdot_kg_s, res.scene.run.output_interval_s
    pairs = 0.5 * h * np.abs(f[:-2:2] - 2 * f[1:-1:2] + f[2::2])
    assert res.mass_kg[-1] == pytest.approx(m_int, abs=float(pairs.sum()))


def test_result_hdf5_round_trip(default_run, tmp_path) -> None:
    path = write_result(tmp_path / "run.h5", default_run)
    back = read_result(path)
    for name in SERIES:
        np.testing.assert_array_equal(getattr(back, name), getattr(default_run, name),
                                      err_msg=name)
    assert {"t_s", "lift_m", "mdot_kg_s", "mass_kg", "retainer_deflection_m"} <= set(SERIES)


def test_rigid_retainer_does_not_deflect(scene) -> None:
    res = simulate(scene.with_changes({"run.duration_s": 0.012, "fidelity.retainer": "rigid"}))
    assert res.modal_retainer.shape[1] == 0
    assert np.all(res.retainer_deflection_m == 0.0)
    assert res.lift_m.max() > 0.5 * scene.retainer.lift_at_bore_m  # it did open


def test_1d_model_returns_same_fields(scene, default_run) -> None:
    res = simulate(scene.with_changes({"run.duration_s": 0.01, "fidelity.model": "1d"}))
    assert isinstance(res, Result) and res.model == "1d"
    n = res.t_s.size
    assert n == int(round(0.01 / scene.run.output_interval_s)) + 1
    # both have an energy balance (rom.results.energy); the 1D model's has one more term,
    # the work of its m'(x) (rom.baseline.energy1d), and its summary the two keys of it
    assert res.energy is not None and default_run.energy is not None
    assert res.energy.work_mass_variation_j is not None
    assert default_run.energy.work_mass_variation_j is None
    for f in dataclasses.fields(Result):
        if f.name == "energy":
            continue
        v = getattr(res, f.name)
        ref = getattr(default_run, f.name)
        assert type(v) is type(ref), f.name
        if isinstance(v, np.ndarray) and v.ndim >= 1 and ref.shape[0] == default_run.t_s.size:
            assert v.shape[0] == n, f.name
    mass_keys = {"energy_work_mass_variation_j", "energy_work_mass_variation_abs_max_j"}
    assert set(summary(res)) == set(summary(default_run)) | mass_keys
    assert np.all(np.isfinite(res.lift_m)) and res.lift_m.max() > 0.0


def test_free_oscillation_scene_rings_at_the_free_reed_frequency():
    """Manual excitation test (valve_facts: measured 366 Hz): reed without retainer or plate.

    The lift-maxima intervals of the released reed give its damped first frequency,
    f sqrt(1 - zeta^2) (0.02 % below f at zeta = 2 %). Tolerance: even with maxima
    taken at the nearest output sample, an interval is off by at most one output
    interval dt, i.e. f dt = 4e-3 relative, and a median of intervals no more.
    Measured: median / (f sqrt(1 - zeta^2)) - 1 = +1e-5 (intervals within 4e-5).
    """
    from rom import load_scene, modes_summary, simulate, summary

    sc = load_scene("free-oscillation", {"run.duration_s": 0.02})
    f = summary(simulate(sc))["interval_frequencies_hz"]
    assert len(f) >= 5
    f_free = modes_summary(sc, 1).reed_free_hz[0]
    f_damped = f_free * math.sqrt(1 - sc.reed.damping_ratio**2)
    assert np.median(f) == pytest.approx(f_damped, rel=f_free * sc.run.output_interval_s)


def test_phi_functions_against_their_integrals() -> None:
    """phi_k(x) = int_0^1 exp((1 - s) x) s^(k-1) / (k-1)! ds (Hochbruck & Ostermann 2010,
    eq. 2.10), by composite Gauss-Legendre (10 panels of 40 points): for |x| <= 60 the
    integrand is entire and varies by at most e^6 per panel, where the degree-79 rule's
    error is below 1e-16 relative (large-n rules carry ~1e-14 errors in their nodes).
    Allowed: 1e-13 relative, the recurrence above |x| = 1 losing at most 1/|x|^3 <= 1
    of a few ulp per operation, the series below it exact to 2e-17 (its truncation)."""
    from rom.transient.expint_steps import phi_functions

    sg, wg = np.polynomial.legendre.leggauss(40)
    edges = np.linspace(0.0, 1.0, 11)
    s = (0.5 * (sg[None, :] + 1.0) * 0.1 + edges[:-1, None]).ravel()
    w = np.tile(0.05 * wg, 10)
    rng = np.random.default_rng(15)
    for mag in (1e-3, 0.01, 0.1, 0.3, 0.9, 1.0, 1.1, 3.0, 20.0, 60.0):
        for _ in range(5):
            x = mag * np.exp(1j * rng.uniform(0.5 * np.pi, 1.5 * np.pi))  # Re x <= 0
            x = complex(-abs(x.real) * 0.1, x.imag) if rng.uniform() < 0.5 else complex(x)
            got = phi_functions(x)
            ref = [np.exp(x)] + [np.sum(w * np.exp((1 - s) * x) * s ** (k - 1))
                                 / math.factorial(k - 1) for k in (1, 2, 3)]
            for k in range(4):
                assert abs(got[k] - ref[k]) <= 1e-13 * abs(ref[k]), (x, k, got[k], ref[k])
