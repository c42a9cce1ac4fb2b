"""Physics tests for rom.structure.bodies and rom.structure.statics on the shipped reference valve.

Calibration targets are the published figures (free reed 400 Hz FEA with a rigid
clamp, 366 Hz measured with the compliant clamp, mounted reed 829 Hz FEA with a rigid
clamp, retainer 3.2e5 N/m at the bore axis); the
static tests compare the real planform against independent integration and the
rigid-retainer contact against beam theory.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate

from rom.scene import load_scene
from rom.structure.beam import static_solve
from rom.structure.bodies import (
    build_structure,
    clamp_stiffness_n_m_rad,
    modes_summary,
    reed_body,
    retainer_body,
)
from rom.structure.geometry import ReedPlanform
from rom.structure.statics import solve_static, tangent_modes


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture(scope="module")
def rigid(scene):
    """Default valve with a rigid retainer (the statics of the published 1D model)."""
    sc = scene.with_changes({"fidelity.retainer": "rigid"})
    return sc, build_structure(sc)


@pytest.fixture(scope="module")
def rigid_clamp(scene):
    """Rigid retainer, rigid clamp and a constant-curvature retainer (profile exponent 2):
    the beam theory of the 2/3 first contact."""
    sc = scene.with_changes({"fidelity.retainer": "rigid", "reed.clamp_effective_length_m": 0.0,
                             "retainer.profile_exponent": 2.0})
    return sc, build_structure(sc)


@pytest.mark.calibration
def test_modes_summary_matches_published_calibration(scene) -> None:
    """Calibration check: the scene was calibrated to these (with a rigid clamp, reed free
    first mode 400 Hz FEA, mounted 829 Hz FEA; with the compliant clamp the free first mode
    366 Hz measured; retainer 3.2e5 N/m at the bore axis); not evidence of accuracy."""
    ms = modes_summary(scene)
    rigid = modes_summary(scene.with_changes({"reed.clamp_effective_length_m": 0.0}))
    # 0.5 % is the calibration accuracy the issue asks for; the scene's rounded values
    # give 366.00, 400.00 and 828.97 Hz (tools/calibrate_mount.py).
    assert ms.reed_free_hz[0] == pytest.approx(366.0, rel=5e-3)
    assert rigid.reed_free_hz[0] == pytest.approx(400.0, rel=5e-3)
    assert rigid.reed_mounted_hz[0] == pytest.approx(829.0, rel=5e-3)
    # The mounted mode with the compliant clamp is a prediction, not a target: it can
    # only lie below the rigid clamp's (a softer constraint lowers every Rayleigh
    # quotient's minimum).
    assert ms.reed_mounted_hz[0] < rigid.reed_mounted_hz[0]
    assert rigid.clamp_free_n_m_rad is None and ms.clamp_free_n_m_rad is not None
    # Retainer thickness is calibrated by the closed form P a^3/(3EI), which
    # Hermite elements reproduce exactly (the cubic is in the element space), so
    # only the linear solve's round-off separates them: a backward-stable solve
    # errs by at most eps * cond(K_free) in relative terms (cond ~5.8e10 for the
    # 24-element retainer -> 1.3e-5; measured 6.7e-12).
    body = retainer_body(scene, 1)
    free = np.setdiff1d(np.arange(body.k.shape[0]), body.fixed)
    cond = np.linalg.cond(body.k[np.ix_(free, free)])
    assert ms.retainer_stiffness_n_m == pytest.approx(3.2e5, rel=np.finfo(float).eps * cond)


def test_modes_summary_ordering_and_mass(scene) -> None:
    ms = modes_summary(scene)
    # Mounting shortens the free length: every mounted mode is stiffer.
    assert np.all(np.array(ms.reed_mounted_hz) > np.array(ms.reed_free_hz))
    assert np.all(np.diff(ms.reed_free_hz) > 0) and np.all(np.diff(ms.retainer_hz) > 0)
    # Mass: rho t (1 + coating) * planform area, the area by independent quadrature.
    r = scene.reed
    pf = ReedPlanform(r.free_length_m, r.neck_width_m, r.head_diameter_m)
    area = _quad_planform(lambda s: pf.width_m(s), pf, 0.0)
    # The FE mass integrates the width with 4-point Gauss per element: exact on the
    # neck (constant), accurate on the smooth disk, but not on the two elements with
    # a non-smooth width. At the tip w ~ 2 sqrt(2 r u) (u = L - s): the rule errs by
    # c_tip * 2 sqrt(2 r) h^1.5 with c_tip = |2/3 - sum_i w_i sqrt(xi_i)| = 1.16e-3.
    # At the neck/head kink the slope jumps by dw' = 2 d / (b/2) (d: kink to bore
    # axis, b: neck width): the rule errs on a ramp (s - s_k)_+ by at most
    # c_kink dw' h^2, c_kink = max_a |sum_i w_i (xi_i - a)_+ - (1 - a)^2 / 2| =
    # 9.13e-3 (at a = 0.33). Both constants are properties of the Gauss rule, h the
    # longest element. Their sum relative to the area: 1.4e-4 (measured 4.8e-5).
    h = float(np.diff(reed_body(scene, 1).mesh.nodes_s_m).max())
    rad = 0.5 * r.head_diameter_m
    xg, wg = np.polynomial.legendre.leggauss(4)
    xg, wg = 0.5 * (xg + 1.0), 0.5 * wg
    c_tip = abs(2.0 / 3.0 - np.sum(wg * np.sqrt(xg)))
    a = np.linspace(0.0, 1.0, 20001)
    c_kink = np.abs((wg * np.maximum(xg - a[:, None], 0.0)).sum(axis=1) - (1 - a) ** 2 / 2).max()
    d_kink = np.sqrt(rad**2 - (0.5 * r.neck_width_m) ** 2)
    dw_kink = 2.0 * d_kink / (0.5 * r.neck_width_m)
    bound = (c_tip * 2.0 * np.sqrt(2.0 * rad) * h**1.5 + c_kink * dw_kink * h**2) / area
    assert ms.reed_mass_kg == pytest.approx(r.density_kg_m3 * r.thickness_m * area, rel=bound)


def _quad_planform(fn, pf: ReedPlanform, start: float) -> float:
    """Integral of fn(s) over [start, L] split at the planform's kinks."""
    r = 0.5 * pf.head_diameter_m
    kink = pf.bore_axis_s_m - np.sqrt(r * r - (0.5 * pf.neck_width_m) ** 2)
    pts = sorted(p for p in (kink, pf.bore_axis_s_m) if start < p < pf.free_length_m)
    edges = [start, *pts, pf.free_length_m]
    return sum(scipy.integrate.quad(lambda s: float(fn(s)), a, b, limit=200, epsabs=0)[0]
               for a, b in zip(edges[:-1], edges[1:], strict=True))


@pytest.mark.parametrize("mounted", [False, True], ids=["free", "mounted"])
def test_tip_compliance_matches_unit_load_integral(scene, mounted: bool) -> None:
    r = scene.reed
    pf = ReedPlanform(r.free_length_m, r.neck_width_m, r.head_diameter_m)
    body = reed_body(scene, 3, mounted=mounted)
    clamp = scene.retainer.land_length_m if mounted else 0.0
    tip = body.rows(np.array([r.free_length_m]))[0]
    u = static_solve(body.k, tip.copy(), body.fixed)
    w_fe = float(tip @ u)
    # Unit-load theorem: tip deflection under a unit tip load is the integral of
    # m(s)^2 / EI(s) with m = (L - s), EI = E t^3/12 * width(s).
    ei0 = r.youngs_modulus_pa * r.thickness_m**3 / 12.0
    length = r.free_length_m
    w_ref = _quad_planform(lambda s: (length - s) ** 2 / (ei0 * pf.width_m(s)), pf, clamp)
    # The clamp's rotational spring carries the moment (L - s_c) at the clamp edge:
    # (L - s_c)^2 / k_theta more (nothing for a rigid clamp).
    w_ref += (length - clamp) ** 2 / clamp_stiffness_n_m_rad(scene, mounted=mounted)
    # The FE model integrates EI(s) with 4 Gauss points per element across the
    # neck/head kink and the sqrt-shaped tip. With an exactly integrated EI a
    # displacement FE model is stiffer than the continuum (w_fe < w_ref), but the
    # Gauss rule is not exact on the sqrt-shaped tip, so the sign is not guaranteed:
    # on the 3.8 mm bore's mesh stations w_fe exceeds w_ref by 8e-6 (free), on the
    # 6 mm bore's it was 1.7e-5 below. Size: a regression bound, not derived: it
    # guards the planform quadrature of EI(s) and the mesh stations.
    assert w_fe == pytest.approx(w_ref, rel=1e-4)


def _unit_bore_response(structure):
    body = structure.reed
    rows = body.rows(structure.contact_s_m)
    eb = body.rows(np.array([structure.planform.bore_axis_s_m]))[0]
    u = static_solve(body.k, eb.copy(), body.fixed)
    return rows @ u, float(eb @ u)


def test_first_retainer_contact_at_land_edge(rigid_clamp) -> None:
    sc, st = rigid_clamp
    x_max = sc.retainer.lift_at_bore_m
    w_c, w_b = _unit_bore_response(st)
    # Linear until the first contact: the load at which point i touches is gap/w.
    p_touch = st.retainer_gap_m / w_c
    i_first = int(np.argmin(p_touch))
    p_c = float(p_touch[i_first])
    assert i_first == 0  # the point next to the land edge touches first
    ratio = p_c * w_b / x_max
    # Constant-curvature retainer theory: 2/3 for a tip-loaded uniform beam; the
    # published 1D model switches at ~0.68 (the scene's profile_exponent was chosen
    # for that). The planform (head wider than neck) shifts it a little (measured
    # 0.665 at 24 contact points). 0.60..0.72 is a regression band around the
    # theory, not derived: it guards the retainer profile and the contact stations.
    assert 0.60 < ratio < 0.72, ratio
    below = solve_static(st, 0.999 * p_c)
    assert not below.active.any()
    assert below.lift_m == pytest.approx(0.999 * p_c * w_b, rel=1e-9)  # linear regime
    above = solve_static(st, 1.01 * p_c)
    assert above.active.any() and np.flatnonzero(above.active).min() == 0


def test_compliant_clamp_touches_the_retainer_next_to_the_land_edge(rigid) -> None:
    """The clamp spring turns the reed at the land edge, where the retainer leaves the land
    tangentially (gap ~ (s - land)^2): the reed touches it first at the station next to
    the land edge, long before the rigid clamp's 2/3 x_max (a continuum would touch at
    once; the stations see the gap at ds / 2).

    Closed form (Euler-Bernoulli): under a bore load P at arm a from the land edge the
    reed at x < a deflects theta_0 x + P x^2 (3a - x) / (6 EI_neck), theta_0 = P a / k_theta:
    only the neck (uniform) lies between land and station, so this is exact, and the
    Hermite elements reproduce it (cubic between nodes), up to round-off.
    """
    sc, st = rigid
    w_c, w_b = _unit_bore_response(st)
    p_touch = st.retainer_gap_m / w_c
    assert int(np.argmin(p_touch)) == 0
    r = sc.reed
    x1 = float(st.contact_s_m[0] - st.clamp_end_s_m)
    arm = st.planform.bore_axis_s_m - st.clamp_end_s_m
    ei = r.youngs_modulus_pa * r.neck_width_m * r.thickness_m**3 / 12.0
    w1 = arm * x1 / clamp_stiffness_n_m_rad(sc) + x1**2 * (3 * arm - x1) / (6 * ei)
    # round-off: the bore solve errs by ~eps cond(K) ~ 1e-16 * 1e9
    assert p_touch[0] == pytest.approx(float(st.retainer_gap_m[0]) / w1, rel=1e-6)
    ratio = float(p_touch[0]) * w_b / sc.retainer.lift_at_bore_m
    # before the rigid clamp's 2/3 of constant-curvature theory (measured 0.49 on the
    # scene's exponent-1.5 profile, 0.11 on a constant-curvature one)
    assert ratio < 2.0 / 3.0, ratio
    assert solve_static(st, 1.01 * float(p_touch[0])).active[0]


def test_small_load_is_linear_without_contact(rigid) -> None:
    _, st = rigid
    _, w_b = _unit_bore_response(st)
    s = solve_static(st, 0.05)
    assert not s.active.any()
    assert np.all(s.reaction_n == 0.0)
    assert s.lift_m == pytest.approx(0.05 * w_b, rel=1e-12)


def test_wrapping_moves_outward_and_respects_retainer(rigid) -> None:
    sc, st = rigid
    x_max = sc.retainer.lift_at_bore_m
    rows = st.reed.rows(st.contact_s_m)
    eb = st.reed.rows(np.array([st.planform.bore_axis_s_m]))[0]
    free = np.setdiff1d(np.arange(st.reed.mesh.n_dof), st.reed.fixed)
    # 0.05 N (no contact: the first station next to the land edge touches at 0.2 N)
    # .. 100 N (~5x the peak fluid force, c_pv A_bore 7.6 bar).
    loads = np.geomspace(0.05, 100.0, 50)
    outer, lifts = [], []
    for p in loads:
        s = solve_static(st, float(p))
        # Unilateral rigid contact: reactions push only (the solver accepts
        # -1e-12 * load as zero), the reed never passes the retainer at any contact
        # point (the solver's violation threshold is 1e-12 m).
        assert np.all(s.reaction_n >= -1e-12 * p)
        assert np.all(rows @ s.u - st.retainer_gap_m <= 1e-12)
        # Equilibrium on the free DOFs: K u = P e_b - R^T lambda (the clamp carries
        # the rest). Residual relative to the load vector, round-off of a solve
        # with cond(K) ~1e9: 1e-6 is loose.
        res = (st.reed.k @ s.u - p * eb + rows.T @ s.reaction_n)[free]
        assert np.abs(res).max() <= 1e-6 * p * np.abs(eb).max()
        outer.append(np.flatnonzero(s.active).max() if s.active.any() else -1)
        lifts.append(s.lift_m)
    lifts = np.array(lifts)
    # Bore lift never exceeds the retainer's lift at the bore axis by more than the
    # contact discretisation allows: contact is enforced at the contact points only, and
    # the bore axis lies between two of them, where the reed (a beam, bending less than a
    # chord) rises above the retainer's profile by at most the sagitta of the profile's
    # chord over one spacing, kappa ds^2 / 8 (kappa the profile's largest curvature, its
    # second difference over the points; 0.14 um at 48 points). 1e-9 m: round-off slack.
    ds = st.contact_ds_m
    assert np.ptp(ds) <= 1e-12 * ds[0]  # the points are evenly spaced
    kappa = np.abs(np.diff(st.retainer_gap_m, 2)).max() / ds[0] ** 2
    sagitta = kappa * ds[0] ** 2 / 8
    assert np.all(lifts <= x_max + sagitta + 1e-9), (lifts.max() - x_max, sagitta)
    assert np.all(np.diff(lifts) > 0)  # stiffening, but the reed still rises
    outer = np.array(outer)
    assert outer[0] == -1 and outer[-1] > 10
    assert np.all(np.diff(outer) >= 0)  # the contact front only moves outward
    # Stiffening: the secant stiffness P / x rises once in contact.
    k_sec = loads / lifts
    in_c = outer >= 0
    assert np.all(np.diff(k_sec[in_c]) > 0)


def test_tangent_frequency_rises_with_load_once_in_contact(rigid) -> None:
    sc, st = rigid
    f_mounted = modes_summary(sc, 1).reed_mounted_hz[0]
    loads = np.geomspace(0.05, 30.0, 50)
    f1, kt = [], []
    for p in loads:
        s = solve_static(st, float(p))
        w, k = tangent_modes(st, s)
        if not s.active.any():
            # No contact: the tangent problem is the mounted reed itself.
            assert w[0] / (2 * np.pi) == pytest.approx(f_mounted, rel=1e-9)
            continue
        f1.append(w[0] / (2 * np.pi))
        kt.append(k)
    f1 = np.array(f1)
    assert len(f1) > 20 and f1[0] > f_mounted
    # As the contact front moves outward the free bending length beyond it only
    # shrinks, so the first frequency must not fall. Identical active sets give
    # identical tangent problems, so only round-off (1e-9 relative) is allowed.
    drops = f1[1:] < f1[:-1] * (1 - 1e-9)
    assert not drops.any(), (
        f"tangent first frequency falls with load at {np.flatnonzero(drops).size} of "
        f"{len(f1) - 1} load steps, e.g. {f1[:-1][drops][:3]} Hz -> {f1[1:][drops][:3]} Hz"
    )


def test_unreduced_model_keeps_every_free_dof(scene) -> None:
    sc = scene.with_changes({"fidelity.reed_modes": 0, "fidelity.retainer_modes": 0})
    st = build_structure(sc)
    n_free = st.reed.mesh.n_dof - len(st.reed.fixed)
    assert st.n_reed_modes == n_free
    assert st.n_retainer_modes == st.retainer.mesh.n_dof - len(st.retainer.fixed)
    # Complete basis: the modal transform is invertible on the free DOFs, so the
    # bore-point static shape is reproduced exactly by its modal projection.
    body = st.reed
    eb = body.rows(np.array([st.planform.bore_axis_s_m]))[0]
    u = static_solve(body.k, eb.copy(), body.fixed)
    a = body.modes.phi.T @ (body.m @ u)
    # Round-off of a 70-mode mass-orthonormal basis: ~1e-12 relative.
    np.testing.assert_allclose(body.modes.phi @ a, u, rtol=0, atol=1e-9 * np.abs(u).max())
    # Reduced default basis (8 modes) is a subset of it: same lowest frequencies.
    # Both eigensolves err by ~eps * ||K|| in omega^2, i.e. relative to the largest
    # eigenvalue of the full set (measured 7.6e-9 relative on omega_1).
    red = build_structure(scene)
    w2_full = body.modes.omega_rad_s**2
    np.testing.assert_allclose(red.reed.modes.omega_rad_s**2, w2_full[: red.n_reed_modes],
                               rtol=0, atol=1e-12 * w2_full[-1])


def test_contact_geometry_consistent(scene) -> None:
    st = build_structure(scene)
    # Contact points tile the moving reed: from the land edge to the tip.
    assert st.contact_s_m[0] - 0.5 * st.contact_ds_m[0] == pytest.approx(st.clamp_end_s_m)
    assert st.contact_s_m[-1] + 0.5 * st.contact_ds_m[-1] == pytest.approx(
        scene.reed.free_length_m)
    # Over the bore axis the strip's plate fraction is the strip's mean of the seat
    # land's part of the reed's width, (seat chord - bore chord) / width (the head is
    # wider than the seat there). The land's part (cs - cb)(d) grows with the distance d
    # from the axis while |d| < r_b, and the width shrinks, so the mean lies between the
    # values at the axis and at the strip's far edge (the point lies within ds/2 of the
    # axis). On the neck, outside the seat's circle, the plate is recessed: fraction 0.
    axis = np.argmin(np.abs(st.contact_s_m - st.planform.bore_axis_s_m))
    r_b, r_s = 0.5 * scene.valve.bore_diameter_m, 0.5 * scene.valve.seat_outer_diameter_m
    off = abs(st.contact_s_m[axis] - st.planform.bore_axis_s_m)
    far = off + 0.5 * st.contact_ds_m[axis]
    assert far < r_b

    def land_share(d: float) -> float:
        width = st.planform.width_m(np.array([st.planform.bore_axis_s_m + d]))[0]
        return 2.0 * (np.sqrt(r_s**2 - d**2) - np.sqrt(r_b**2 - d**2)) / width

    assert land_share(0.0) - 1e-12 <= st.plate_fraction[axis] <= land_share(far) + 1e-12
    assert st.plate_fraction[0] == 0.0
    # The retainer gap at the point nearest the bore axis is close to lift_at_bore
    # (quadratic profile, point offset by < ds/2 from the axis).
    ds = st.contact_ds_m[0]
    a = st.planform.bore_axis_s_m - st.clamp_end_s_m
    assert st.retainer_gap_m[axis] == pytest.approx(
        scene.retainer.lift_at_bore_m, rel=2 * (0.5 * ds) / a + 1e-12)
