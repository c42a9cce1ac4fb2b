"""The published 1D model and the modal ROM agree where one mode suffices.

Both are built from the same reed finite-element model (stiffness K, mass M,
bore-axis row e_b). With the complete mass-normalised modal basis,
K^-1 = sum_j phi_j phi_j^T / omega_j^2, which gives closed forms for what each
model's approximation costs, independently of either model's own code path
(the 1D model's static contact solves, the kernel's modal integration):

* Frequency. The 1D model's mass m is the Rayleigh mass of the static bore-load
  shape u_s = K^-1 e_b / (e_b^T K^-1 e_b), its spring k_b = 1 / (e_b^T K^-1 e_b),
  so omega_1D^2 = k_b / m is the Rayleigh quotient of u_s. In modal coordinates
  u_s has components a_j = phi_b,j / omega_j^2 (up to a factor), hence
  omega_1D^2 = sum a_j^2 omega_j^2 / sum a_j^2 >= omega_1^2 (Rayleigh bound).
* Static lift under a distributed pressure load dp q(s). The 1D model applies the
  resultant F = dp int q at the bore axis: x_1D = F / k_b. The one-mode modal
  model: x_m1 = phi_b,1 g_1 / omega_1^2 with g_1 = dp int q phi_1 (the kernel's
  modal load). Their ratio R = phi_b,1 g_1 k_b / (omega_1^2 F) is the combined
  cost of one-mode truncation and of the point-load assumption.
"""

from __future__ import annotations

import numpy as np
import pytest

from rom import load_scene, simulate
from rom.baseline.model1d import one_dof_parameters
from rom.structure.bodies import build_structure, reed_body
from rom.transient.assembly import assemble

P1 = 101325.0
DP = 5000.0       # Pa: lift ~42 um, far below first retainer contact (2/3 of 0.642 mm)
T_RAMP = 0.02     # s: 17 periods of the 829 Hz mounted reed: quasi-static
T_END = 0.04


def _bore_stiffness(prm) -> float:
    """k_b of the 1D spring: its slope in the linear range (before retainer contact)."""
    k = np.diff(prm.spring_force_n[:6]) / np.diff(prm.lift_m[:6])
    # Linear below contact: the slopes agree to round-off (measured 1e-15).
    np.testing.assert_allclose(k, k[0], rtol=1e-9)
    return float(k[0])


def _complete_basis(scene, mounted: bool):
    body = reed_body(scene, None, mounted=mounted)
    st = build_structure(scene)
    eb = body.rows(np.array([st.planform.bore_axis_s_m]))[0]
    return eb @ body.modes.phi, body.modes.omega_rad_s


@pytest.mark.slow
@pytest.mark.parametrize("name", ["discharge-60bar", "free-oscillation"],
                         ids=["mounted", "free"])
def test_1d_frequency_is_rayleigh_quotient_of_modal_basis(name: str) -> None:
    sc = load_scene(name)
    prm = one_dof_parameters(sc)
    k_b = _bore_stiffness(prm)
    omega_1d = np.sqrt(k_b / prm.mass_kg[0])
    pb, w = _complete_basis(sc, mounted=sc.retainer.present)
    # k_b is the inverse of the bore compliance sum phi_b^2 / omega^2 (measured to
    # 8e-9: the statics solve and the 70-mode eigensolve each err by ~eps cond(K)).
    assert k_b * np.sum(pb**2 / w**2) == pytest.approx(1.0, rel=1e-7)
    a = pb / w**2
    omega_rayleigh = np.sqrt(np.sum(a**2 * w**2) / np.sum(a**2))
    assert omega_1d == pytest.approx(omega_rayleigh, rel=1e-7)
    # Rayleigh bound, and how close the 1D model's frequency is to the modal
    # first mode: measured +0.24 % mounted, +0.048 % free.
    one = build_structure(sc.with_changes({"fidelity.reed_modes": 1}))
    omega_m1 = one.reed.modes.omega_rad_s[0]
    # Same eigenproblem, reduced and complete solve: each errs by ~eps ||K|| in
    # omega^2, i.e. relative to the largest eigenvalue (measured 6e-9 on omega_1).
    assert abs(omega_m1**2 - w[0] ** 2) <= 1e-12 * w[-1] ** 2
    assert omega_1d >= omega_m1
    assert omega_1d / omega_m1 - 1.0 < 5e-3


@pytest.fixture(scope="module")
def ramp_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("qs") / "ramp.csv"
    t = np.linspace(0.0, T_RAMP, 201)
    rows = [f"{ti:.17g},{P1 + DP * ti / T_RAMP:.17g}" for ti in t]
    rows.append(f"{T_END + 0.01:.17g},{P1 + DP:.17g}")
    path.write_text("t_s,p0_pa\n" + "\n".join(rows) + "\n")
    return path


def _lift_interp(fluid, table: np.ndarray, lift: float) -> float:
    """The kernel's interpolation at |dp| at or below the lowest dp level (column 0)."""
    assert DP <= fluid.dp_grid_pa[0]
    return float(np.interp(lift, fluid.lift_grid_m, table[:, 0]))


@pytest.mark.slow
def test_quasi_static_lift_agrees_within_the_1d_approximation(ramp_csv) -> None:
    # A rigid clamp: with the compliant one the loaded reed leaves the land edge at a slope
    # and rises into the retainer's tangential gap (~ s^2) just past it at any lift, so a
    # contact point close enough to the land edge touches (48 points: the first, 0.15 mm
    # from it, at 0.14 um gap); with a rigid clamp the first contact is at 2/3 x_max.
    base = {"source.kind": "prescribed", "source.csv": str(ramp_csv), "run.duration_s": T_END,
            "reed.clamp_effective_length_m": 0.0}
    # the reed's linear models are compared: without the published superposition of
    # F_p / k_ret, which the modal model has no counterpart of without contact
    sc_1d = load_scene(None, {**base, "fidelity.model": "1d",
                              "fidelity.retainer_superposition": False})
    sc_m1 = load_scene(None, {**base, "fidelity.reed_modes": 1})
    res_1d, res_m1 = simulate(sc_1d), simulate(sc_m1)
    tail = res_1d.t_s > T_END - 0.01
    x_1d, x_m1 = res_1d.lift_m[tail].mean(), res_m1.lift_m[tail].mean()
    # No contact anywhere: the comparison is of the linear models.
    assert res_m1.stats["impacts_retainer"] == 0 and res_1d.stats["impacts_retainer"] == 0
    assert x_1d < 0.5 * sc_1d.retainer.lift_at_bore_m

    asm = assemble(sc_m1)
    fl, st = asm.fluid, asm.structure
    w1, pb1 = st.reed.modes.omega_rad_s[0], st.phi_bore[0]
    k_b = _bore_stiffness(one_dof_parameters(sc_1d))
    g1 = _lift_interp(fl, fl.modal_load[:, :, 0], x_m1)
    f_res = _lift_interp(fl, fl.force_per_pa, x_1d)
    # Each model's static equilibrium (independent of the other's code):
    assert x_1d == pytest.approx(DP * f_res / k_b, rel=TOL_QS)
    assert x_m1 == pytest.approx(pb1 * DP * g1 / w1**2, rel=TOL_QS)
    ratio = pb1 * g1 * k_b / (w1**2 * f_res)
    assert x_m1 / x_1d == pytest.approx(ratio, rel=2 * TOL_QS)
    # The approximation itself is small: measured R = 0.9981 (x_1D 41.54 um,
    # x_m1 41.46 um; the full 8-mode model gives 41.57 um).
    assert abs(ratio - 1.0) < 5e-3


# Quasi-static residual of the tail mean: the ramp leaves a free oscillation of
# relative amplitude ~ 1 / (omega T_ramp) = 1e-2 decaying with 2 % damping over
# 20 ms (e^-2 = 0.13), plus squeeze-film damping; its mean over the 10 ms tail
# (8 periods) is a fraction ~1 / (2 pi 8) of that amplitude: ~3e-5; the
# integrators' rtol is 1e-5. 2e-4 covers both with margin. Measured (rigid clamp, 48
# contact points): each model's tail mean is its own static equilibrium to 3e-12, and
# x_m1 / x_1D = 0.998083 against the predicted R = 0.998083 (difference 5e-12).
TOL_QS = 2e-4


@pytest.mark.slow
def test_1d_model_rings_in_the_free_oscillation_scene() -> None:
    """Without a seat (free-oscillation) the 1D reed rings through x = 0: its spring is
    linear below the seat plane as above it (it had no restoring force there and
    drifted to -4.15 mm in 20 ms)."""
    sc = load_scene("free-oscillation", {"run.duration_s": 0.02, "fidelity.model": "1d",
                                         "contact.squeeze_film": False})
    res = simulate(sc)
    x0 = sc.initial.bore_lift_m
    # An undamped-ish linear oscillator released at x0 stays within |x| <= x0.
    assert np.abs(res.lift_m).max() <= 1.01 * x0, (res.lift_m.min(), res.lift_m.max())
