"""Physics tests of the compliant clamp (rom.structure.beam.clamped_system) against closed forms.

A uniform cantilever ``0 <= x <= L`` whose root slope is held by a rotational spring
``k_theta``. With ``w = A cos bx/L + B sin bx/L + C cosh bx/L + D sinh bx/L`` and
``b = beta L``:

* root: ``w(0) = 0`` gives ``C = -A``; the spring carries the root moment,
  ``EI w''(0) = k_theta w'(0)`` (a tip load bends the beam upwards, ``w'' > 0``, and
  turns the root the same way, ``w' > 0``), so ``-2 A beta^2 EI = k_theta beta (B + D)``,
  i.e. ``B + D = -2 A b / K`` with ``K = k_theta L / EI``;
* free tip: ``w''(L) = w'''(L) = 0``.

Eliminating ``D`` leaves a 2x2 system in ``A, B`` whose determinant, using
``cos^2 + sin^2 = cosh^2 - sinh^2 = 1``, is

    (1 + cos b cosh b) + (b / K) (cos b sinh b - sin b cosh b) = 0.

(The sign of the second term matters: with it a softer clamp lowers every root, as it
must; the opposite sign would raise them.) Limits: ``K -> inf`` gives the clamped-free
``1 + cos b cosh b = 0``; ``K -> 0`` the pinned-free ``tan b = tanh b`` (roots 0, the
rigid rotation, and 3.9266). Below it is solved as ``K (1 + c ch) + b (c sh - s ch) = 0``
divided by ``cosh b``, which holds for ``K = 0`` too and keeps the terms O(1).

The static tip deflection under a tip load ``P`` adds the rigid rotation of the root,
``theta_0 = P L / k_theta``: ``P L^3 / (3 EI) + P L^2 / k_theta``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize

from rom.structure.beam import BeamMesh, clamped_dofs, clamped_system, solve_modes, static_solve

# Uniform steel strip, roughly the reed: 20 mm x 5 mm x 0.25 mm.
L = 20e-3
E = 206e9
B = 5e-3
T = 0.25e-3
EI = E * B * T**3 / 12.0
MU = 7800.0 * B * T

CLAMPED_B = (1.8751040687119611, 4.6940911329741745)  # 1 + cos b cosh b = 0
PINNED_B2 = 3.9266023120479245                        # tan b = tanh b, first non-zero root


def characteristic(b: float, big_k: float) -> float:
    """``[K (1 + cos b cosh b) + b (cos b sinh b - sin b cosh b)] / cosh b``."""
    return (big_k * (1.0 / math.cosh(b) + math.cos(b))
            + b * (math.cos(b) * math.tanh(b) - math.sin(b)))


def spring_roots(big_k: float) -> tuple[float, float]:
    """First two roots ``b`` for ``K = k_theta L / EI`` in ``(0, inf)``.

    They lie between the pinned and the clamped roots (the frequencies rise
    monotonically with the clamp's stiffness): ``(0, 1.8751)`` and
    ``(3.9266, 4.6941)``; the function changes sign across each bracket.
    """
    b1 = scipy.optimize.brentq(characteristic, 1e-9, CLAMPED_B[0], args=(big_k,), xtol=1e-15)
    b2 = scipy.optimize.brentq(characteristic, PINNED_B2, CLAMPED_B[1], args=(big_k,),
                               xtol=1e-15)
    return b1, b2


def omega(b: float | np.ndarray) -> np.ndarray:
    return np.asarray(b) ** 2 * np.sqrt(EI / (MU * L**4))


def uniform_mesh(n_el: int, start: float = 0.0) -> BeamMesh:
    return BeamMesh(np.linspace(start, start + L, n_el + 1), lambda s: EI + 0.0 * s,
                    lambda s: MU + 0.0 * s)


def spring_modes(n_el: int, big_k: float, n_modes: int | None = 2):
    mesh = uniform_mesh(n_el)
    k, m, fixed = clamped_system(mesh, 0.0, big_k * EI / L)
    return solve_modes(k, m, fixed, n_modes)


def test_characteristic_equation_limits() -> None:
    # K -> inf: the second term is O(b / K) against the first's slope O(1) at the clamped
    # roots (|d/db (1/ch + c)| = 0.95 and 1.0), so the roots move by about 5 / K.
    b1, b2 = spring_roots(1e8)
    assert abs(b1 - CLAMPED_B[0]) < 10 / 1e8 and abs(b2 - CLAMPED_B[1]) < 10 / 1e8
    # K = 0: only the pinned term is left; its non-zero root is the pinned-free one.
    # (round-off: terms of O(4) evaluated to ~eps each, so ~1e-15 x a few x 4)
    assert characteristic(PINNED_B2, 0.0) == pytest.approx(0.0, abs=1e-13)
    # A softer clamp lowers both roots (the sign derived in the module docstring).
    roots = np.array([spring_roots(k) for k in (0.5, 2.0, 10.0, 100.0)])
    assert np.all(np.diff(roots, axis=0) > 0)


@pytest.mark.parametrize("big_k", [0.5, 2.0, 10.0, 100.0, 1e3])
def test_spring_clamp_frequencies_match_characteristic_roots(big_k: float) -> None:
    """First two FE frequencies against the roots, at 40 elements.

    Bound (derived): for Hermite cubics the Ritz projection of a uniform beam's
    eigenfunction is its nodal interpolant (the static Green's function is cubic), whose
    curvature error on an element is ``w'''' h^2 / 2 (xi^2 - xi + 1/6)``, so the energy of
    the error is ``h^4 / 720 * integral(EI w''''^2)``; with ``w'''' = beta^4 w`` that is
    ``(beta h)^4 / 720`` of the eigenvalue, whatever the boundary conditions (the spring
    acts on a nodal slope, which the interpolant gets exactly). omega errs by half that;
    the bound allows the whole ``(beta h)^4 / 720`` for the higher-order terms, plus the
    eigensolver's round-off, ``eps * omega_max^2 / omega_n^2``. The order itself is
    checked in :func:`test_spring_clamp_frequency_convergence_order`.
    """
    n_el = 40
    b = np.array(spring_roots(big_k))
    modes = spring_modes(n_el, big_k)
    w2_max = spring_modes(n_el, big_k, None).omega_rad_s[-1] ** 2
    err = np.abs(modes.omega_rad_s / omega(b) - 1.0)
    round_off = np.finfo(float).eps * w2_max / omega(b) ** 2
    bound = (b / n_el) ** 4 / 720 + round_off
    assert np.all(err <= bound), (big_k, err, bound)
    # Rayleigh-Ritz: consistent-mass FE frequencies bound the exact ones from above, up
    # to the eigensolver's round-off (which dominates mode 1: measured -1.5e-8 at K = 10
    # against a round-off bound of 1.2e-7 and a discretisation error of +2.4e-9).
    assert np.all(modes.omega_rad_s >= omega(b) * (1.0 - round_off))


def test_spring_clamp_frequency_convergence_order() -> None:
    # Mode 2 at K = 2 with 8 and 16 elements: errors ~6e-5 and ~4e-6 (far above the
    # eigensolver's ~1e-12 round-off there), so the observed order is clean. The
    # band 3.5..4.5 around the derived 4 allows pre-asymptotic terms at 8 elements.
    w_exact = omega(spring_roots(2.0)[1])
    e8 = abs(spring_modes(8, 2.0).omega_rad_s[1] / w_exact - 1.0)
    e16 = abs(spring_modes(16, 2.0).omega_rad_s[1] / w_exact - 1.0)
    order = math.log2(e8 / e16)
    assert 3.5 < order < 4.5, (e8, e16, order)


def test_rigid_and_very_stiff_spring_give_the_clamped_beam() -> None:
    mesh = uniform_mesh(20)
    k, m = mesh.matrices()
    rigid = solve_modes(k, m, clamped_dofs(mesh, 0.0), 2).omega_rad_s
    k_inf, m_inf, fixed = clamped_system(mesh, 0.0, math.inf)
    np.testing.assert_array_equal(fixed, clamped_dofs(mesh, 0.0))
    np.testing.assert_allclose(solve_modes(k_inf, m_inf, fixed, 2).omega_rad_s, rigid,
                               rtol=1e-12)
    # K -> inf: the FE frequencies approach the rigid clamp's as 1 / K, with the
    # analytic coefficient: omega = omega_clamped (1 - c / K), c = K (1 - (b(K)/b_inf)^2).
    # (Far beyond K ~ 1e4 the spring's own eigenvalue, k_theta over the slope's mass
    # ~ mu h^3 / 105, makes the eigensolver's round-off eps * omega_max^2 swamp the
    # 1 / K shift: at K = 1e9 it is 5e-4.)
    for big_k in (1e2, 1e3, 1e4):
        b = np.array(spring_roots(big_k))
        shift = 1.0 - (b / np.array(CLAMPED_B)) ** 2
        w = spring_modes(20, big_k).omega_rad_s
        w2_max = spring_modes(20, big_k, None).omega_rad_s[-1] ** 2
        # Both FE runs carry the discretisation error e = (b h / L)^4 / 1440 of their own
        # b; as b^4 = b_inf^4 (1 - shift)^2 the difference is e_inf 2 shift (measured
        # 7.65e-8 on mode 2 at K = 100, that estimate 7.9e-8): allowed twice that for
        # higher-order terms, plus the round-off of the two solves.
        tol = (2 * np.finfo(float).eps * w2_max / w**2
               + 2 * shift * (np.array(CLAMPED_B) / 20) ** 4 / 720)
        assert np.all(np.abs(1.0 - w / rigid - shift) <= tol), (big_k, 1.0 - w / rigid, shift)
        assert np.all(shift * big_k < 5.0)  # the analytic shift is O(1 / K)


def test_pinned_clamp_has_a_rigid_rotation_and_the_pinned_mode() -> None:
    modes = spring_modes(40, 0.0)
    w2 = omega(PINNED_B2)
    # The rigid rotation is a zero eigenvalue: round-off ~eps * omega_max^2 in omega^2.
    w_max = spring_modes(40, 0.0, None).omega_rad_s[-1]
    assert modes.omega_rad_s[0] ** 2 <= 1e-12 * w_max**2
    # Second mode: the bound of the spring test.
    assert modes.omega_rad_s[1] / w2 - 1.0 == pytest.approx(
        0.0, abs=(PINNED_B2 / 40) ** 4 / 720 + np.finfo(float).eps * w_max**2 / w2**2)


@pytest.mark.parametrize("n_el", [1, 3, 10])
@pytest.mark.parametrize("big_k", [0.3, 5.0])
def test_spring_clamp_tip_load_deflection_exact(n_el: int, big_k: float) -> None:
    mesh = uniform_mesh(n_el)
    k_theta = big_k * EI / L
    k, _, fixed = clamped_system(mesh, 0.0, k_theta)
    p = 2.5  # N
    f = np.zeros(mesh.n_dof)
    f[-2] = p
    u = static_solve(k, f, fixed)
    # The exact solution is a cubic plus the root's rigid rotation theta_0 = P L / k_theta,
    # both in the Hermite space: exact up to round-off (cond(K) ~1e8 at 10 elements).
    assert u[1] == pytest.approx(p * L / k_theta, rel=1e-9)
    assert u[-2] == pytest.approx(p * L**3 / (3 * EI) + p * L**2 / k_theta, rel=1e-9)
    assert u[-1] == pytest.approx(p * L**2 / (2 * EI) + p * L / k_theta, rel=1e-9)


def test_clamp_inside_the_beam_equals_the_shorter_beam() -> None:
    # A beam held over [0, a] with the spring at a is the beam of length L on the spring
    # at its root: the elements inside the clamp must not add their own stiffness to the
    # edge slope (they would add ~4 EI / h, far stiffer than the spring). Same elements
    # on the free part, so the two eigenproblems are identical up to round-off.
    a = 5e-3
    h = L / 20
    nodes = np.concatenate([np.linspace(0.0, a, 6)[:-1], np.linspace(a, a + L, 21)])
    long = BeamMesh(nodes, lambda s: EI + 0.0 * s, lambda s: MU + 0.0 * s)
    k, m, fixed = clamped_system(long, a, 2.0 * EI / L)
    w_long = solve_modes(k, m, fixed, 3).omega_rad_s
    w_short = spring_modes(20, 2.0, 3).omega_rad_s
    # Round-off of the eigensolver, eps * omega_max^2 / omega_n^2 (measured 7.7e-9 on
    # mode 1, the node positions differing in their last bits).
    w2_max = spring_modes(20, 2.0, None).omega_rad_s[-1] ** 2
    assert np.all(np.abs(w_long / w_short - 1.0) <= np.finfo(float).eps * w2_max / w_short**2)
    assert h == pytest.approx(np.diff(nodes)[-1])


def test_clamped_system_refuses_bad_input() -> None:
    mesh = uniform_mesh(4)
    with pytest.raises(ValueError, match="allowed >= 0"):
        clamped_system(mesh, 0.0, -1.0)
    with pytest.raises(ValueError, match="needs a node at its edge"):
        clamped_system(mesh, 0.3 * L / 4, 1.0)
