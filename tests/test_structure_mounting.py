"""The reed's mounting: calibration of free length, land length and clamp compliance.

The calibration checks (marked ``calibration``) hold values the scene was fitted to
(published: free first mode measured 366 Hz, FEA 400 Hz with a rigid clamp; mounted
FEA 829 Hz with a rigid clamp): not evidence of accuracy. What the clamp model
predicts (other thicknesses, the coated reed) is tested for the scaling its
parametrisation implies, ``k_theta = E I / l_c``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rom.scene import SceneError, load_scene
from rom.structure.bodies import clamp_stiffness_n_m_rad, reed_body
from rom.structure.mounting import (
    calibrate_clamp_length,
    calibrate_free_length,
    calibrate_land_length,
    first_mode_hz,
)


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.mark.calibration
def test_calibration_functions_reproduce_the_scene_values(scene) -> None:
    """Calibration check: tools/calibrate_mount.py's values, rounded as in the scene.

    The scene stores the free length and the land length to 1 um and l_c to 1 um
    (4 digits); each calibrated value must round to the scene's (half a unit: 0.5 um).
    """
    assert calibrate_free_length(scene) == pytest.approx(scene.reed.free_length_m, abs=0.5e-6)
    assert calibrate_land_length(scene) == pytest.approx(scene.retainer.land_length_m,
                                                         abs=0.5e-6)
    assert calibrate_clamp_length(scene) == pytest.approx(
        scene.reed.clamp_effective_length_m, abs=0.5e-6)


@pytest.mark.calibration
def test_scene_free_first_mode_is_the_measured_366_hz(scene) -> None:
    """Calibration check: the compliant clamp gives the measured 366 Hz, the rigid one the
    FEA's 400 Hz; 0.5 % is the calibration accuracy the issue asks for (computed 366.00
    and 400.00 Hz)."""
    assert first_mode_hz(scene, mounted=False) == pytest.approx(366.0, rel=5e-3)
    rigid = scene.with_changes({"reed.clamp_effective_length_m": 0.0})
    assert first_mode_hz(rigid, mounted=False) == pytest.approx(400.0, rel=5e-3)
    assert first_mode_hz(rigid, mounted=True) == pytest.approx(829.0, rel=5e-3)


@pytest.mark.calibration
@pytest.mark.slow
def test_free_oscillation_scene_rings_at_the_measured_366_hz() -> None:
    """Calibration check: the manual-excitation scene, run, rings at the measured 366 Hz.

    The lift-maxima intervals give the damped frequency f sqrt(1 - zeta^2) (0.02 % below
    f at zeta = 2 %); an interval is off by at most one output interval dt, f dt = 3.7e-3
    relative. The 0.5 % of the calibration plus that. Measured 365.93 Hz.
    """
    from rom import simulate, summary

    sc = load_scene("free-oscillation", {"run.duration_s": 0.02})
    f = summary(simulate(sc))["interval_frequencies_hz"]
    assert len(f) >= 5
    f_damped = 366.0 * math.sqrt(1 - sc.reed.damping_ratio**2)
    assert np.median(f) == pytest.approx(f_damped, rel=5e-3 + 366.0 * sc.run.output_interval_s)


def _round_off(sc, mounted: bool, w: np.ndarray) -> np.ndarray:
    """Relative round-off of omega from a symmetric eigensolve: eps * omega_max^2 / omega^2
    for each of the two solves compared."""
    w_max = reed_body(sc, None, mounted=mounted).modes.omega_rad_s[-1]
    return 2 * np.finfo(float).eps * w_max**2 / w**2


def test_clamp_stiffness_is_ei_over_clamp_length(scene) -> None:
    r = scene.reed
    ei_neck = r.youngs_modulus_pa * r.neck_width_m * r.thickness_m**3 / 12.0
    # Both clamp edges (s = 0 and the land's end) lie on the neck.
    for mounted in (False, True):
        assert clamp_stiffness_n_m_rad(scene, mounted=mounted) == pytest.approx(
            ei_neck / r.clamp_effective_length_m, rel=1e-12)
    assert math.isinf(clamp_stiffness_n_m_rad(
        scene.with_changes({"reed.clamp_effective_length_m": 0.0})))


def test_clamp_compliance_adds_one_free_dof_and_lowers_every_mode(scene) -> None:
    rigid = scene.with_changes({"reed.clamp_effective_length_m": 0.0})
    for mounted in (False, True):
        soft = reed_body(scene, 5, mounted=mounted)
        hard = reed_body(rigid, 5, mounted=mounted)
        assert len(hard.fixed) - len(soft.fixed) == 1  # the edge slope is free
        # A softer constraint (a spring instead of a held DOF) lowers every eigenvalue
        # (Courant-Fischer), by more than round-off.
        assert np.all(soft.modes.omega_rad_s < hard.modes.omega_rad_s * (1 - 1e-6))


@pytest.mark.parametrize("thickness_m", [0.20e-3, 0.30e-3])
def test_thickness_scales_every_frequency_linearly(scene, thickness_m: float) -> None:
    """With k_theta = E I / l_c the clamp scales with the reed's E I, so K = k_theta L / E I
    does not depend on thickness: every frequency scales as sqrt(EI / mu) ~ t, exactly
    (free length, planform and l_c unchanged). A constant k_theta would not."""
    ratio = thickness_m / scene.reed.thickness_m
    other = scene.with_changes({"reed.thickness_m": thickness_m})
    for mounted in (False, True):
        w0 = reed_body(scene, 3, mounted=mounted).modes.omega_rad_s
        w1 = reed_body(other, 3, mounted=mounted).modes.omega_rad_s
        # Same eigenproblem scaled: only the round-off of the two eigensolves differs
        # (measured up to 1.7e-7 on mode 1, against 6.4e-7 mounted, 2.5e-6 free).
        assert np.all(np.abs(w1 / (w0 * ratio) - 1.0) <= _round_off(scene, mounted, w0))


def test_coating_adds_mass_only(scene) -> None:
    # 10 % more mass per length everywhere, same stiffness: omega^2 / 1.1 exactly.
    coated = scene.with_changes({"reed.coating_mass_ratio": 0.1})
    for mounted in (False, True):
        w0 = reed_body(scene, 3, mounted=mounted).modes.omega_rad_s
        w1 = reed_body(coated, 3, mounted=mounted).modes.omega_rad_s
        assert np.all(np.abs(w1 * math.sqrt(1.1) / w0 - 1.0) <= _round_off(scene, mounted, w0))


def test_clamp_length_range_is_checked(scene) -> None:
    with pytest.raises(SceneError, match="reed.clamp_effective_length_m"):
        scene.with_changes({"reed.clamp_effective_length_m": -1e-3})
    with pytest.raises(SceneError, match="reed.clamp_effective_length_m.*hinge"):
        scene.with_changes({"reed.clamp_effective_length_m": 2 * scene.reed.free_length_m})
    # the rigid clamp and the largest allowed compliance are expressible
    scene.with_changes({"reed.clamp_effective_length_m": 0.0})
    scene.with_changes({"reed.clamp_effective_length_m": scene.reed.free_length_m})


def test_reed_is_held_inside_the_clamp_but_turns_at_its_edge(scene) -> None:
    # The Hermite element ending at the compliant clamp's edge would carry the edge
    # slope into the clamp (a dip below the valve plate); inside the clamp the reed is
    # held, so its deflection rows are zero there, and the edge slope is not.
    body = reed_body(scene, 1, mounted=True)
    land = scene.retainer.land_length_m
    inside = np.linspace(0.0, land, 50)[:-1]
    assert np.all(body.rows(inside) == 0.0)
    edge = int(np.flatnonzero(np.isclose(body.mesh.nodes_s_m, land, rtol=0, atol=1e-12))[0])
    slope = body.modes.phi[2 * edge + 1, 0]
    assert abs(slope) > 0.0 and body.modes.phi[2 * edge, 0] == 0.0
