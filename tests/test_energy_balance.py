"""Physics tests of the energy balance (rom.results.energy, the kernel's E_* quadratures).

The balance ``W_gas + W_film_stiffness = dE_stored + D_damping + D_film + D_contact`` is
not closed by construction: the works and dissipations are integrated by the kernel
from their powers, the stored energies come from the state. So a residual that falls
at the method's order, and dissipations equal to closed-form values, test the
integrator and the energy partition of each force law. The one-mode systems are those
of ``kernel_harness`` (a unit modal mass whose coordinate is the point's deflection).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from kernel_harness import one_dof, pressed, state, tolerances

from rom import load_scene, simulate, summary
from rom.results.energy import ENERGY_TOLERANCE_REL, EnergyBalance, energy_note
from rom.results.result_file import read_result, write_result
from rom.scene import SCENES_DIR
from rom.transient import expint
from rom.transient import layout as ly
from rom.transient.assembly import assemble
from rom.transient.contact import film_force_rate, film_rate_energy, restitution_chi
from rom.transient.simulate import kernel_energy


@pytest.fixture(scope="module")
def free_asm():
    """Assembled free-oscillation scene: its gas and table arrays feed the 1-DOF kernel."""
    return assemble(load_scene("free-oscillation"))


def _run(asm, par, st, fl, y0, t_end, n_out, *, rtol=1e-6, fixed=0.0, h_max=1.0,
         atol=None, src=None):
    atol = tolerances(1e-12, 1e-9, 1e-6, 1e-6) if atol is None else atol
    t, y, aux, stats = expint.integrate(y0, 0.0, t_end, t_end / n_out, rtol, atol, h_max,
                                        fixed, par, st, fl, asm.gs,
                                        asm.src if src is None else src)
    assert not stats[ly.S_FAIL]
    return t, kernel_energy(y, aux, 1, 0, 1), y, stats


# ---------------------------------------------------------------------------
# an undamped oscillation against a compressible squeeze film: the rate
# ---------------------------------------------------------------------------

OMEGA = 2 * math.pi * 500.0     # rad/s, unit modal mass
GAP0 = 100e-6                   # the rigid retainer's gap: the film gap is GAP0 - q
AMP = 50e-6                     # released from this deflection: the gap stays >= 50 um
# Film: dashpot b = c / h^3 = 2 * 0.05 * OMEGA at the rest gap (a 5 % damping ratio) and
# tau omega ~ 1 there (area A = b h / (p_a tau)), so it damps and springs alike; tau_min
# so small that the gas law holds everywhere (no branch switch: the system is smooth).
C_FILM = 2 * 0.05 * OMEGA * GAP0**3


def film_system(asm):
    p_a = asm.par[ly.P_P1]
    area = 2 * 0.05 * OMEGA * GAP0 / (p_a / OMEGA)  # tau = b h / (p_a A) = 1 / OMEGA
    return one_dof(asm, c_ret=C_FILM, area_ret=area, gap0=GAP0, h_floor=1e-6,
                   tau_min=1e-12, omega=OMEGA)


def film_residual(asm, *, fixed=0.0, rtol=1e-6) -> tuple[float, EnergyBalance, int]:
    par, st, fl = film_system(asm)
    t_end = 4 * 2 * math.pi / OMEGA
    _, eb, _, stats = _run(asm, par, st, fl, state(AMP, 0.0), t_end, 40, rtol=rtol,
                           fixed=fixed, atol=tolerances(1e-15, 1e-12, 1e-12, 1e-12))
    return eb.residual_rel(), eb, int(stats[ly.S_NACC])


def test_film_oscillation_partition_is_physical(free_asm) -> None:
    """The film dissipates (it damps 5 %: after 4 periods a substantial part of the
    energy is gone) and its gap-dependent spring exchanges work; nothing else acts."""
    rel, eb, _ = film_residual(free_asm, fixed=2 * math.pi / OMEGA / 400)
    e0 = eb.stored_j[0]
    assert e0 == pytest.approx(0.5 * (OMEGA * AMP) ** 2, rel=1e-12)
    assert eb.dissipated_film_j[-1] > 0.1 * e0
    assert np.all(np.diff(eb.dissipated_film_j) >= 0.0)
    assert abs(eb.work_film_stiffness_j).max() > 1e-3 * e0  # the term is not negligible here
    assert not eb.work_gas_j.any() and not eb.dissipated_damping_j.any()
    assert not eb.dissipated_contact_j.any() and not eb.stored_contact_j.any()
    assert rel < 1e-8


def test_residual_falls_at_the_methods_order_with_the_step(free_asm) -> None:
    """Fixed steps (error control off): the method is of order 4 (rom.transient.expint),
    and so is its quadrature of the powers (the same stages and weights), so halving h
    divides the residual by 2^4 = 16. Asserted: an observed order between 3.5 and 5
    on both halvings (order 3.5 leaves room for the finite-h terms of h^5; above 5 the
    residual would not be the method's error)."""
    period = 2 * math.pi / OMEGA
    res = [film_residual(free_asm, fixed=period / n)[0] for n in (25, 50, 100)]
    orders = [math.log2(res[i] / res[i + 1]) for i in range(2)]
    assert all(3.5 < p < 5.0 for p in orders), (res, orders)


def test_residual_falls_as_the_tolerance_tightens(free_asm) -> None:
    """Error control: the step follows rtol^(1/3) (the third-order error estimate,
    exponent 1/3) and the residual h^4, so a decade of rtol divides it by 10^(4/3) =
    21.5. Asserted: more than 10 per decade (an order in rtol above 1: a residual
    that did not converge, or converged at first order, fails)."""
    res = [film_residual(free_asm, rtol=r)[0] for r in (1e-5, 1e-6, 1e-7)]
    assert res[0] / res[1] > 10.0 and res[1] / res[2] > 10.0, res
    assert res[1] < 1e-6


# ---------------------------------------------------------------------------
# modal damping: the analytic dissipation of a single mode
# ---------------------------------------------------------------------------


def test_damped_mode_dissipates_the_integral_of_c_v2(free_asm) -> None:
    """One mode, zeta = 0.05, released from AMP: the dissipated energy is int c v^2 dt
    (c = 2 zeta omega per unit mass), which for the closed-form free decay is E0 - E(t).
    Error bound of the kernel's three-node (Simpson) quadrature of c v^2 at a fixed
    step h: T h^4 max|P''''| / 2880 with P'''' <= (2 omega)^4 P_max, P_max = 2 zeta
    omega v_max^2 <= 4 zeta omega E0."""
    zeta = 0.05
    par, st, fl = one_dof(free_asm, omega=OMEGA)
    st = (st[0], np.array([zeta]), *st[2:])
    t_end = 10 * 2 * math.pi / OMEGA
    h = 0.1 / OMEGA
    t, eb, _, _ = _run(free_asm, par, st, fl, state(AMP, 0.0), t_end, 200, fixed=h)
    wd = OMEGA * math.sqrt(1 - zeta**2)
    a = zeta * OMEGA
    q = AMP * np.exp(-a * t) * (np.cos(wd * t) + a / wd * np.sin(wd * t))
    v = -AMP * np.exp(-a * t) * (OMEGA**2 / wd) * np.sin(wd * t)
    e = 0.5 * (v**2 + (OMEGA * q) ** 2)
    e0 = e[0]
    bound = t_end * h**4 * (2 * OMEGA) ** 4 * 4 * zeta * OMEGA * e0 / 2880 + 1e-12 * e0
    assert np.abs(eb.dissipated_damping_j - (e0 - e)).max() < bound
    assert eb.dissipated_damping_j[-1] > 0.9 * e0  # ten periods at 5 %: most is gone
    assert eb.residual_rel() < bound / e0


@pytest.mark.parametrize("omega_h", [0.9, 11.0])
def test_damped_mode_rung_over_long_steps_dissipates_exactly(free_asm, omega_h: float) -> None:
    """One mode, zeta = 0.2, free decay on fixed steps of omega h = 0.9 and 11 (the
    integrator solves the mode exactly there; the three-node rule erred by (omega h)^4 /
    180 of the power and more: residual 3.8e-3 and 0.27 before). The dissipation is then
    the closed-form E0 - E(t) to round-off (rom.transient.damping_energy: the step's
    own solution, no quadrature): bound 100 eps E0 per step, and so is the residual."""
    zeta = 0.2
    par, st, fl = one_dof(free_asm, omega=OMEGA)
    st = (st[0], np.array([zeta]), *st[2:])
    t_end = 10 * 2 * math.pi / OMEGA
    t, eb, _, stats = _run(free_asm, par, st, fl, state(AMP, 0.0), t_end, 200,
                           fixed=omega_h / OMEGA)
    wd = OMEGA * math.sqrt(1 - zeta**2)
    a = zeta * OMEGA
    q = AMP * np.exp(-a * t) * (np.cos(wd * t) + a / wd * np.sin(wd * t))
    v = -AMP * np.exp(-a * t) * (OMEGA**2 / wd) * np.sin(wd * t)
    e = 0.5 * (v**2 + (OMEGA * q) ** 2)
    bound = 100 * np.finfo(float).eps * e[0] * int(stats[ly.S_NACC])
    assert np.abs(eb.dissipated_damping_j - (e[0] - e)).max() < bound
    assert eb.dissipated_damping_j[-1] > 0.99 * e[0]  # 10 periods at 20 %: all but 1e-5
    assert abs(eb.residual_j).max() < bound


def test_damped_mode_under_a_gas_force_dissipates_the_integral_of_c_v2(free_asm) -> None:
    """One mode, zeta = 0.2, pushed from rest by a constant gas force F on steps of omega h
    = 5: the dissipation int c v^2 dt against an independent quadrature of the closed-form
    solution (q = F / omega^2 (1 - e^(-a t) (cos wd t + a / wd sin wd t))), composite
    Simpson on 2e5 panels (its error (omega dt)^4 / 180 < 1e-17 of the power). The
    work term W = [F q] of the identity is exact for a constant load, so the bound is
    round-off: 100 eps per step of the largest energy, F times 2 F / omega^2."""
    zeta, force = 0.2, 2.0
    par, st, fl = one_dof(free_asm, omega=OMEGA)
    st = (st[0], np.array([zeta]), *st[2:])
    par, fl, src = pressed(free_asm, par, fl, force)
    t_end = 5 * 2 * math.pi / OMEGA
    t, eb, _, stats = _run(free_asm, par, st, fl, state(0.0, 0.0), t_end, 50,
                           fixed=5.0 / OMEGA, src=src)
    wd = OMEGA * math.sqrt(1 - zeta**2)
    a = zeta * OMEGA
    tt = np.linspace(0.0, t_end, 400_001)
    v = force / OMEGA**2 * np.exp(-a * tt) * (OMEGA**2 / wd) * np.sin(wd * tt)
    p = 2 * zeta * OMEGA * v**2
    dt = tt[1] - tt[0]
    d_ref = np.concatenate(([0.0], np.cumsum(dt / 3 * (p[:-2:2] + 4 * p[1:-1:2] + p[2::2]))))
    d_ref = d_ref[:: (len(d_ref) - 1) // 50]
    scale = force * 2 * force / OMEGA**2
    bound = 100 * np.finfo(float).eps * scale * int(stats[ly.S_NACC])
    assert np.abs(eb.dissipated_damping_j - d_ref).max() < bound
    assert eb.dissipated_damping_j[-1] > 0.1 * scale
    assert eb.residual_rel() < 1e-12


# ---------------------------------------------------------------------------
# contact: one impact dissipates (1 - e^2) of the kinetic energy
# ---------------------------------------------------------------------------

K_HC = 1e6   # N/m^1.5 on the 1 kg modal mass (e does not depend on k or m)
RTOL_IMPACT = 1e-11


@pytest.mark.parametrize("v_in", [0.1, 1.0])
def test_single_impact_dissipates_the_restitutions_share(free_asm, v_in: float) -> None:
    """A free unit mass hits the seat at v_in with the scene's restitution e (0.7): the
    contact dissipates 1/2 m v_in^2 (1 - e^2). Tolerance: the kernel's restitution is
    e to within 100 n RTOL (test_physics_contact: the local errors of n steps, with the
    onset of contact's order drop), so 1 - e^2 to within 2 e of that."""
    e = load_scene().contact.restitution
    par, st, fl = one_dof(free_asm, k_seat=K_HC, chi=restitution_chi(e))
    t_c = 3.3 * (1.0 / (K_HC**2 * v_in)) ** 0.2  # the Hertz contact time, and some
    _, eb, y, stats = _run(free_asm, par, st, fl, state(0.0, -v_in), 3 * t_c, 100,
                           rtol=RTOL_IMPACT, h_max=t_c / 50,
                           atol=tolerances(1e-13, 1e-12))
    assert y[-1, 0] > 0.0 and y[-1, 1] > 0.0  # it left the seat
    assert eb.stored_contact_j[-1] == 0.0 and eb.stored_contact_j.max() > 0.0
    ke0 = 0.5 * v_in**2
    tol = ke0 * 2 * e * 100 * int(stats[ly.S_NACC]) * RTOL_IMPACT
    assert eb.dissipated_contact_j[-1] == pytest.approx(ke0 * (1 - e**2), abs=tol)
    assert abs(eb.residual_j).max() < tol


# ---------------------------------------------------------------------------
# the gas's work
# ---------------------------------------------------------------------------


def test_constant_gas_force_does_work_f_times_q(free_asm) -> None:
    """An undamped mode under a constant gas force F from rest at q = 0: the gas does
    W = F q(t) (exact: the force does not change), which the kernel's work by parts
    (rom.transient.energy_kernel) gives to round-off, at steps of omega h = 5 too."""
    force = 2.0
    par, st, fl = one_dof(free_asm, omega=OMEGA)
    par, fl, src = pressed(free_asm, par, fl, force)
    t_end = 5 * 2 * math.pi / OMEGA
    _, eb, y, _ = _run(free_asm, par, st, fl, state(0.0, 0.0), t_end, 50, fixed=5.0 / OMEGA,
                       src=src)
    scale = force * 2 * force / OMEGA**2  # F times the largest deflection 2 F / omega^2
    assert np.abs(eb.work_gas_j - force * y[:, 0]).max() < 1e-12 * scale
    assert eb.residual_rel() < 1e-12


# ---------------------------------------------------------------------------
# shipped scenes, summary, warning, result file
# ---------------------------------------------------------------------------

SCENES = sorted(p.stem for p in SCENES_DIR.glob("*.toml"))
FAST = ("free-oscillation",)


@pytest.mark.parametrize("name", [pytest.param(n, marks=() if n in FAST else pytest.mark.slow)
                                  for n in SCENES])
def test_shipped_scene_balance_closes_at_the_default_tolerance(name: str) -> None:
    """Issue 15's requirement (not a measured value): every shipped scene's residual
    below ENERGY_TOLERANCE_REL (1e-3; rom.results.energy says why) at its own
    tolerances, and no energy warning."""
    res = simulate(load_scene(name))
    s = summary(res)
    assert s["energy_residual_rel"] < ENERGY_TOLERANCE_REL, s["energy_residual_rel"]
    assert not s.get("energy_notes")


def test_summary_keys_and_result_file_round_trip(tmp_path) -> None:
    res = simulate(load_scene("free-oscillation", {"run.duration_s": 0.005}))
    s = summary(res)
    for key in ("energy_residual_rel", "energy_work_gas_j", "energy_dissipated_damping_j",
                "energy_dissipated_film_j", "energy_dissipated_contact_j",
                "energy_work_film_stiffness_j", "energy_stored_max_j"):
        assert key in s
    # free oscillation, damping only: what is dissipated is what the modes lost
    assert s["energy_dissipated_damping_j"] > 0.0
    assert s["energy_dissipated_damping_j"] == pytest.approx(-s["energy_stored_change_j"],
                                                             rel=1e-3)
    back = read_result(write_result(tmp_path / "r.h5", res, s))
    assert back.energy is not None and res.energy is not None
    for name, data in res.energy.series().items():
        np.testing.assert_array_equal(getattr(back.energy, name), data)


def _balance(residual_rel: float) -> EnergyBalance:
    n = 5
    stored = np.ones(n)
    work = np.linspace(0.0, residual_rel, n)  # nothing stored changes: all of it residual
    z = np.zeros(n)
    return EnergyBalance(work, z, stored, z, z, z, z, z)


def test_warning_only_above_the_tolerance() -> None:
    assert energy_note(_balance(0.5 * ENERGY_TOLERANCE_REL), "x") == []
    (note,) = energy_note(_balance(3 * ENERGY_TOLERANCE_REL), "x")
    assert "0.003" in note and "run.rtol" in note


def test_film_rate_energy_is_the_film_law() -> None:
    """The kernel's one-pass film (rate and energy) computes the law's rate with the
    same operations: the same float as film_force_rate, at every branch (no film,
    below the floor, tau held at tau_min, the gas spring)."""
    rng = np.random.default_rng(7)
    for _ in range(2000):
        c = float(rng.choice([0.0, 10 ** rng.uniform(-14, -8)]))
        args = (c, float(10 ** rng.uniform(-6, -4)), 1e5, float(rng.uniform(-2e-5, 2e-4)),
                1e-5, float(10 ** rng.uniform(-9, -5)), float(rng.normal()),
                float(rng.normal()))
        rate, stored, diss, _ = film_rate_energy(*args)
        assert rate == film_force_rate(*args)
        assert stored >= 0.0 and diss >= 0.0


@pytest.mark.parametrize("model", ["modal", "1d"])
def test_samples_sparser_than_the_motion_keep_the_largest_stored_energy(model: str,
                                                                        tmp_path) -> None:
    """A 0.2 ms surge sampled once at the end of a 20 ms run (reed damping 0.2: the ringing
    is gone after a few ms): the samples store nothing of
    the motion, but the residual is relative to the largest stored energy the model's
    steps saw (EnergyBalance.stored_peak_j; the stress suite's SPARSE_SAMPLES_1D: 7e18
    before). That peak is bounded by the densely sampled run's: not above it by more than
    the run's tolerance (the 1D model's is a lower bound, without its films; the modal
    kernel's is at its steps, which the 10 us samples interleave), and the residual is
    within ENERGY_TOLERANCE_REL; it survives the result file."""
    base = {"fidelity.model": model, "retainer.present": False, "contact.seat": False,
            "source.surge_dp_max_pa": 5e3, "source.surge_start_s": 0.0,
            "source.surge_rise_s": 1e-4, "source.surge_hold_s": 0.0,
            "source.surge_fall_s": 1e-4, "run.duration_s": 2e-2, "reed.damping_ratio": 0.2,
            "outputs.plots": False}
    dense = simulate(load_scene("discharge-surge", {**base, "run.output_interval_s": 2e-6}))
    sparse = simulate(load_scene("discharge-surge", {**base, "run.output_interval_s": 2e-2}))
    peak_dense = float(dense.energy.stored_j.max())
    assert sparse.t_s.size == 2
    assert float(sparse.energy.stored_j.max()) < 0.1 * peak_dense  # the samples miss it
    assert 0.5 * peak_dense < sparse.energy.stored_peak_j <= peak_dense * (1 + 1e-3)
    assert sparse.energy.residual_rel() < ENERGY_TOLERANCE_REL
    back = read_result(write_result(tmp_path / "r.h5", sparse))
    assert back.energy is not None
    assert back.energy.stored_peak_j == sparse.energy.stored_peak_j
