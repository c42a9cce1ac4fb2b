"""Physics tests of the structural bodies against closed-form beam theory.

The retainer as the code models it (rom.structure.bodies.retainer_body) is a
uniform Euler-Bernoulli strip of width ``retainer.width_m`` and the calibrated
thickness ``retainer_thickness(scene)``, clamped at the end of its land
(``s = land_length_m``) and free at the reed tip (``s = reed.free_length_m``):
a uniform cantilever of length L = free_length - land. Its natural frequencies
are omega_n = (beta_n L)^2 / L^2 sqrt(EI / mu) with beta_n L the roots of
1 + cos cosh = 0 (Timoshenko, Vibration Problems in Engineering; Blevins,
Formulas for Natural Frequency and Mode Shape, table 8-1).
"""

from __future__ import annotations

import numpy as np
import pytest

from rom import load_scene
from rom.structure.beam import solve_modes
from rom.structure.bodies import modes_summary, retainer_body, retainer_thickness

BETA_L = np.array([1.8751040687, 4.6940911330, 7.8547574382])


@pytest.mark.parametrize("n_el", [12, 24])
def test_retainer_frequencies_match_uniform_cantilever(n_el: int) -> None:
    sc = load_scene(None, {"retainer.elements": n_el})
    ret = sc.retainer
    body = retainer_body(sc, 3)
    t = retainer_thickness(sc)
    length = sc.reed.free_length_m - ret.land_length_m
    ei = ret.youngs_modulus_pa * ret.width_m * t**3 / 12.0
    mu = ret.density_kg_m3 * ret.width_m * t
    omega = BETA_L**2 / length**2 * np.sqrt(ei / mu)
    err = body.modes.omega_rad_s / omega - 1.0
    # Rayleigh-Ritz with consistent mass bounds every eigenvalue from above.
    assert np.all(err >= -1e-12), err
    # Tolerance from the element's convergence order: cubic Hermite elements err
    # in lambda = omega^2 by (beta h)^4 / 720 + O(h^6) (omega by half of that); the
    # mesh is uniform but for the node moved onto the bore-axis station, so h is the
    # longest element (1.33 L/n). Allowing the whole (beta h)^4 / 720 covers the
    # higher-order terms; the eigensolver's round-off, eps * lambda_max / lambda_n,
    # is added (it dominates mode 1 on fine meshes). Measured at 24 elements:
    # 3.3e-8, 1.0e-6, 9.1e-6 (bounds 1.8e-7, 6.4e-6, 5.0e-5).
    h = float(np.diff(body.mesh.nodes_s_m).max())
    w2_max = solve_modes(body.k, body.m, body.fixed, None).omega_rad_s[-1] ** 2
    bound = (BETA_L / length * h) ** 4 / 720 + np.finfo(float).eps * w2_max / omega**2
    assert np.all(err <= bound), (err, bound)


def test_retainer_frequency_converges_at_fourth_order() -> None:
    # Mode 3 at 6 and 12 elements (errors 1.9e-3 and 1.6e-4, far above round-off;
    # observed order 3.6): an h^4 method gives log2(e6/e12) = 4. The band allows
    # pre-asymptotic terms and the node moved onto the bore-axis station (h_max / h
    # is 1.17 at 6 and 1.34 at 12 elements, which can lower the observed order by
    # up to 4 log2(1.34 / 1.17) = 0.8): 3.0..4.5.
    errs = []
    for n_el in (6, 12):
        sc = load_scene(None, {"retainer.elements": n_el})
        ret = sc.retainer
        t = retainer_thickness(sc)
        length = sc.reed.free_length_m - ret.land_length_m
        ei = ret.youngs_modulus_pa * ret.width_m * t**3 / 12.0
        mu = ret.density_kg_m3 * ret.width_m * t
        omega3 = BETA_L[2] ** 2 / length**2 * np.sqrt(ei / mu)
        errs.append(retainer_body(sc, 3).modes.omega_rad_s[2] / omega3 - 1.0)
    order = np.log2(errs[0] / errs[1])
    assert 3.0 < order < 4.5, (errs, order)


def test_modes_summary_without_retainer_reports_no_stiffness() -> None:
    """free-oscillation has no retainer: no stiffness or thickness (None, not nan)."""
    sc = load_scene("free-oscillation")
    assert not sc.retainer.present
    ms = modes_summary(sc)
    assert ms.retainer_stiffness_n_m is None
    assert ms.retainer_thickness_m is None
    assert ms.retainer_hz == []
    # Without a retainer the "mounted" reed is the free reed.
    assert ms.reed_mounted_hz == ms.reed_free_hz
    with_ret = modes_summary(load_scene())
    assert with_ret.retainer_stiffness_n_m is not None
    assert np.isfinite(with_ret.retainer_stiffness_n_m)
    assert with_ret.retainer_thickness_m > 0
