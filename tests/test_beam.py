"""Physics tests for rom.structure.beam: Hermite Euler-Bernoulli elements against closed forms.

A uniform clamped-free cantilever has textbook answers for its natural
frequencies (``omega_n = (beta_n L)^2 sqrt(EI / (mu L^4))``) and its static
deflections (``P L^3 / 3EI`` under a tip load, ``q L^4 / 8EI`` under a uniform
load); every tolerance below says why it is what it is.
"""

from __future__ import annotations

import numpy as np
import pytest

from rom.structure.beam import BeamMesh, clamped_dofs, hermite, solve_modes, static_solve

# Uniform steel strip, roughly the reed: 20 mm x 5 mm x 0.25 mm.
L = 20e-3
E = 206e9
B = 5e-3
T = 0.25e-3
EI = E * B * T**3 / 12.0
MU = 7800.0 * B * T

# Roots of 1 + cos(bL) cosh(bL) = 0 (clamped-free), to 10 digits.
BETA_L = np.array([1.8751040687, 4.6940911330, 7.8547574382])


def uniform_mesh(n_el: int) -> BeamMesh:
    return BeamMesh(np.linspace(0.0, L, n_el + 1), lambda s: EI + 0.0 * s, lambda s: MU + 0.0 * s)


def cantilever_modes(n_el: int, n_modes: int | None = 3):
    mesh = uniform_mesh(n_el)
    k, m = mesh.matrices()
    fixed = clamped_dofs(mesh, 0.0)
    return mesh, k, m, fixed, solve_modes(k, m, fixed, n_modes)


def analytic_omega() -> np.ndarray:
    return BETA_L**2 * np.sqrt(EI / (MU * L**4))


def test_cantilever_frequencies_match_analytic() -> None:
    *_, modes = cantilever_modes(40)
    err = np.abs(modes.omega_rad_s / analytic_omega() - 1.0)
    # 0.5 % is the engineering requirement; cubic Hermite elements converge as h^4,
    # at 40 elements the error is ~1e-8..1e-6, so this is far from marginal.
    assert np.all(err < 5e-3), err
    # Derived bound: for cubic Hermite elements with consistent mass the eigenvalue
    # error is lambda_h / lambda - 1 = (beta h)^4 / 720 + O(h^6) (so omega errs by
    # half that); the bound allows the full (beta h)^4 / 720 for the higher-order
    # terms, plus the eigensolver's round-off, eps * lambda_max / lambda_n in omega^2.
    # Measured 1.2e-8, 1.3e-7, 1.0e-6 against bounds 1.7e-7 (round-off dominated),
    # 2.7e-7, 2.1e-6.
    h = L / 40
    all_modes = cantilever_modes(40, None)[-1]
    w2_max = all_modes.omega_rad_s[-1] ** 2
    bound = (BETA_L / L * h) ** 4 / 720 + np.finfo(float).eps * w2_max / analytic_omega() ** 2
    assert np.all(err <= bound), (err, bound)


def test_cantilever_frequency_convergence_order() -> None:
    # Mode 3 at 8 and 16 elements: errors ~6e-4 and ~4e-5 (observed order 3.94),
    # far above the ~1e-13 round-off of the eigensolver, so the order is clean.
    w_exact = analytic_omega()[2]
    e8 = abs(cantilever_modes(8)[-1].omega_rad_s[2] / w_exact - 1.0)
    e16 = abs(cantilever_modes(16)[-1].omega_rad_s[2] / w_exact - 1.0)
    order = np.log2(e8 / e16)
    # Rayleigh-Ritz with cubic Hermite: eigenvalue error O(h^{2(p-1)}) = O(h^4).
    # The band 3.5..4.5 allows for pre-asymptotic terms at 8 elements.
    assert 3.5 < order < 4.5, (e8, e16, order)


def test_cantilever_frequencies_converge_from_above() -> None:
    # Consistent-mass Rayleigh-Ritz is an upper bound on every eigenvalue.
    w = analytic_omega()
    for n_el in (4, 8, 16):
        modes = cantilever_modes(n_el)[-1]
        assert np.all(modes.omega_rad_s >= w * (1.0 - 1e-12)), n_el


@pytest.mark.parametrize("n_el", [1, 3, 10])
def test_tip_load_deflection_exact(n_el: int) -> None:
    mesh = uniform_mesh(n_el)
    k, _ = mesh.matrices()
    fixed = clamped_dofs(mesh, 0.0)
    p = 2.5  # N
    f = np.zeros(mesh.n_dof)
    f[-2] = p
    u = static_solve(k, f, fixed)
    # Hermite cubics contain the exact (cubic) solution: exact up to round-off
    # (condition number of K ~1e8 for 10 elements -> ~1e-9 relative at worst).
    assert u[-2] == pytest.approx(p * L**3 / (3 * EI), rel=1e-9)
    assert u[-1] == pytest.approx(p * L**2 / (2 * EI), rel=1e-9)  # tip slope


@pytest.mark.parametrize("n_el", [2, 7, 40])
def test_uniform_load_deflection_exact_at_nodes(n_el: int) -> None:
    mesh = uniform_mesh(n_el)
    k, _ = mesh.matrices()
    fixed = clamped_dofs(mesh, 0.0)
    q = 300.0  # N/m
    _, sg, _ = mesh.gauss_points()
    f = mesh.load_vector(np.full(sg.shape, q))
    # Consistent load: the translational components sum to the resultant q L.
    assert f[0::2].sum() == pytest.approx(q * L, rel=1e-12)
    u = static_solve(k, f, fixed)
    # For uniform EI the Green's function is cubic, so Hermite FE nodal values are
    # exact for any load: w(s) = q s^2 (6 L^2 - 4 L s + s^2) / (24 EI).
    s = mesh.nodes_s_m
    w_exact = q * s**2 * (6 * L**2 - 4 * L * s + s**2) / (24 * EI)
    assert u[-2] == pytest.approx(q * L**4 / (8 * EI), rel=1e-9)
    np.testing.assert_allclose(u[0::2], w_exact, rtol=1e-9, atol=1e-9 * u[-2])


def test_modes_mass_normalised_and_clamped() -> None:
    mesh, k, m, fixed, modes = cantilever_modes(40, None)
    phi = modes.phi
    n = phi.shape[1]
    assert n == mesh.n_dof - len(fixed)  # n_modes=None keeps every free DOF
    # Generalised symmetric eigensolver: orthonormality to ~1e-12 (round-off
    # grows with cond(M) of the full 80-DOF basis; 1e-9 leaves margin).
    np.testing.assert_allclose(phi.T @ m @ phi, np.eye(n), atol=1e-9)
    # K-orthogonality with omega^2 on the diagonal. A backward-stable eigensolver
    # errs by ~eps * ||K|| in absolute terms, i.e. relative to the largest
    # eigenvalue (the lowest mode's omega^2 is 1e-8 of it): 1e-12 * omega_max^2.
    kk = phi.T @ k @ phi
    w2 = modes.omega_rad_s**2
    np.testing.assert_allclose(kk, np.diag(w2), rtol=0, atol=1e-12 * w2[-1])
    assert np.all(phi[fixed] == 0.0)
    assert np.all(np.diff(modes.omega_rad_s) > 0)


def test_shape_rows_interpolate_and_refuse_outside() -> None:
    mesh, _, _, _, modes = cantilever_modes(10)
    s = mesh.nodes_s_m
    rows = mesh.shape_rows(s)
    # At the nodes the Hermite interpolation returns the nodal deflection DOF.
    expected = np.zeros((len(s), mesh.n_dof))
    expected[np.arange(len(s)), 2 * np.arange(len(s))] = 1.0
    np.testing.assert_allclose(rows, expected, atol=1e-12)
    # Partition of unity for the deflection shape functions (rigid translation).
    xi = np.linspace(0.0, 1.0, 7)
    n, _ = hermite(xi, 1.3e-3)
    np.testing.assert_allclose(n[:, 0] + n[:, 2], 1.0, atol=1e-14)
    for bad in (-1e-6, L + 1e-6, np.array([0.5 * L, 2 * L])):
        with pytest.raises(ValueError, match="outside the beam"):
            mesh.shape_rows(bad)


def test_constraint_errors() -> None:
    mesh = BeamMesh(np.linspace(1e-3, L, 5), lambda s: EI + 0 * s, lambda s: MU + 0 * s)
    with pytest.raises(ValueError, match="before the first node"):
        clamped_dofs(mesh, 0.0)
    k, m = mesh.matrices()
    fixed = clamped_dofs(mesh, 1e-3)
    with pytest.raises(ValueError, match="n_modes"):
        solve_modes(k, m, fixed, mesh.n_dof)  # more modes than free DOFs
