"""Structural model of reed and retainer: finite elements, modes, contact points.

The reed is a clamped beam with its real planform, its clamp either rigid or a
rotational spring ``k_theta = E I / l_c`` at the clamp edge (``reed.clamp_effective_length_m``);
the retainer a second beam
with its own modes, clamped at the end of its land, whose thickness is
calibrated so that its static stiffness at the bore axis equals the scene's
``retainer.stiffness_n_m``. The model keeps the full finite-element matrices
next to the modal basis so that it can run unreduced (all modes) as well as
reduced; torsion would enter as a further DOF per node and is not modelled yet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rom.scene import Scene
from rom.structure.beam import BeamMesh, Modes, clamped_dofs, clamped_system, solve_modes
from rom.structure.geometry import (
    ReedPlanform,
    RetainerProfile,
    SeatGeometry,
    land_squeeze_area_factor_m2,
)
from rom.structure.strips import strip_means


def _mesh_nodes(start: float, end: float, n_el: int, keep: list[float]) -> np.ndarray:
    """Uniform nodes with the given stations inserted (merged if too close)."""
    nodes = np.linspace(start, end, n_el + 1)
    h = (end - start) / n_el
    for k in keep:
        if start < k < end:
            i = int(np.argmin(np.abs(nodes - k)))
            if abs(nodes[i] - k) < 0.35 * h and 0 < i < len(nodes) - 1:
                nodes[i] = k
            else:
                nodes = np.sort(np.append(nodes, k))
    return nodes


@dataclass(frozen=True)
class BeamBody:
    """One beam body with its mesh, matrices, constraints and modes.

    ``clamp_end_s_m``: the body is held (zero deflection) over ``s < clamp_end_s_m``.
    """

    mesh: BeamMesh
    k: np.ndarray
    m: np.ndarray
    fixed: np.ndarray
    modes: Modes
    clamp_end_s_m: float = -math.inf

    def rows(self, s_m: np.ndarray) -> np.ndarray:
        """Deflection rows on all DOFs at stations ``s_m`` (zero inside the clamp).

        Inside the clamp the body is held, but the Hermite interpolation of the element
        ending at a compliant clamp's edge would carry the edge slope into it.
        """
        s = np.atleast_1d(np.asarray(s_m, dtype=float))
        rows = self.mesh.shape_rows(s)
        rows[s < self.clamp_end_s_m - 1e-12] = 0.0
        return rows


@dataclass(frozen=True)
class Structure:
    """Reed, optional retainer, and the contact points that connect them.

    Attributes
    ----------
    seat, planform : geometry of the valve
    reed : BeamBody (modes of the reed as mounted)
    retainer : BeamBody or None (None: no retainer, or rigid retainer has no modes)
    retainer_rigid : bool
    retainer_profile : RetainerProfile or None
    contact_s_m : (nc,) contact stations along the reed
    contact_ds_m : (nc,) reed length represented by each contact point
    contact_width_m : (nc,) reed width, the mean over each point's strip
    plate_fraction : (nc,) share of that width resting on the seat land (the rest is
        over the bore or the plate's recess), the strip's mean
        (:mod:`rom.structure.strips`)
    seat_film_width_m : (nc,) strip means of the seat film's width ``p w`` (its
        Reynolds coefficient over ``mu`` per length, ``K p w``, is the property
        ``seat_film_width3_m3``)
    retainer_film_width_m, retainer_film_width3_m3 : (nc,) strip means of the overlap of
        reed and retainer widths and of its cube
    retainer_gap_m : (nc,) retainer gap at rest (inf where there is no retainer)
    phi_contact, phi_bore, phi_tip : reed modal rows
    psi_contact, psi_bore : retainer modal rows (zero columns when rigid)
    retainer_thickness_m : calibrated retainer thickness (nan without retainer)
    """

    seat: SeatGeometry
    planform: ReedPlanform
    reed: BeamBody
    retainer: BeamBody | None
    retainer_rigid: bool
    retainer_profile: RetainerProfile | None
    clamp_end_s_m: float
    contact_s_m: np.ndarray
    contact_ds_m: np.ndarray
    contact_width_m: np.ndarray
    plate_fraction: np.ndarray
    seat_film_width_m: np.ndarray
    retainer_film_width_m: np.ndarray
    retainer_film_width3_m3: np.ndarray
    retainer_gap_m: np.ndarray
    retainer_width_m: float
    phi_contact: np.ndarray
    phi_bore: np.ndarray
    phi_tip: np.ndarray
    psi_contact: np.ndarray
    psi_bore: np.ndarray
    retainer_thickness_m: float

    @property
    def seat_film_width3_m3(self) -> np.ndarray:
        """The seat film's Reynolds coefficient over ``mu`` per length [m^3]: the land's
        annular factor K times each strip's land width (:class:`StripMeans`)."""
        return land_squeeze_area_factor_m2(self.seat.bore_diameter_m,
                                           self.seat.seat_outer_diameter_m) \
            * self.seat_film_width_m

    @property
    def n_reed_modes(self) -> int:
        return self.phi_contact.shape[1]

    @property
    def n_retainer_modes(self) -> int:
        return self.psi_contact.shape[1]


def reed_mesh(scene: Scene) -> BeamMesh:
    r, v = scene.reed, scene.valve
    pf = ReedPlanform(r.free_length_m, r.neck_width_m, r.head_diameter_m)
    keep = [pf.bore_axis_s_m, pf.bore_axis_s_m - 0.5 * v.seat_outer_diameter_m]
    if scene.retainer.present and scene.retainer.land_length_m > 0:
        keep.append(scene.retainer.land_length_m)
    nodes = _mesh_nodes(0.0, r.free_length_m, r.elements, keep)
    inertia = 1.0 / 12.0 * r.thickness_m**3
    mass_area = r.density_kg_m3 * r.thickness_m * (1.0 + r.coating_mass_ratio)
    return BeamMesh(
        nodes,
        lambda s: r.youngs_modulus_pa * inertia * pf.width_m(s),
        lambda s: mass_area * pf.width_m(s),
    )


def retainer_thickness(scene: Scene) -> float:
    """Thickness giving the scene's stiffness at the bore axis.

    A cantilever of length ``a`` loaded at ``a`` deflects ``P a^3 / (3 E I)``
    whatever overhangs beyond, and Hermite elements reproduce that exactly, so
    the closed form is the calibration.
    """
    ret, r = scene.retainer, scene.reed
    a = (r.free_length_m - 0.5 * r.head_diameter_m) - ret.land_length_m
    inertia = ret.stiffness_n_m * a**3 / (3.0 * ret.youngs_modulus_pa)
    return float((12.0 * inertia / ret.width_m) ** (1.0 / 3.0))


def retainer_mesh(scene: Scene) -> tuple[BeamMesh, np.ndarray]:
    """The retainer's beam mesh and its clamped DOFs."""
    ret, r = scene.retainer, scene.reed
    t = retainer_thickness(scene)
    s_b = r.free_length_m - 0.5 * r.head_diameter_m
    nodes = _mesh_nodes(ret.land_length_m, r.free_length_m, ret.elements, [s_b])
    ei = ret.youngs_modulus_pa * ret.width_m * t**3 / 12.0
    mu = ret.density_kg_m3 * ret.width_m * t
    mesh = BeamMesh(nodes, lambda s: ei + 0.0 * s, lambda s: mu + 0.0 * s)
    return mesh, clamped_dofs(mesh, ret.land_length_m)


def retainer_body(scene: Scene, n_modes: int | None) -> BeamBody:
    mesh, fixed = retainer_mesh(scene)
    k, m = mesh.matrices()
    return BeamBody(mesh, k, m, fixed, solve_modes(k, m, fixed, n_modes))


def reed_clamp_end_s_m(scene: Scene, *, mounted: bool = True) -> float:
    """Where the reed leaves its clamp: the land's end when mounted, else the valve-plate clamp."""
    return scene.retainer.land_length_m if (mounted and scene.retainer.present) else 0.0


def clamp_stiffness_n_m_rad(scene: Scene, *, mounted: bool = True) -> float:
    """Rotational stiffness ``k_theta = E I(s_c) / l_c`` of the reed's clamp (inf: rigid).

    ``l_c`` (``reed.clamp_effective_length_m``) is a property of the clamp, the reed's
    ``E I`` at the clamp edge ``s_c`` one of the reed, so a thinner reed gets a softer
    clamp: its own bending inside the clamp is what the spring stands for. The same
    ``l_c`` holds at the end of the retainer land when mounted, where the reed leaves
    the faces that hold it (land and valve plate) just as it leaves the valve-plate
    clamp without a retainer; the valve-plate clamp then lies inside the held land and
    its compliance no longer acts.
    """
    r = scene.reed
    if r.clamp_effective_length_m == 0.0:
        return math.inf
    s_c = reed_clamp_end_s_m(scene, mounted=mounted)
    pf = ReedPlanform(r.free_length_m, r.neck_width_m, r.head_diameter_m)
    ei = r.youngs_modulus_pa * r.thickness_m**3 / 12.0 * float(pf.width_m(np.array(s_c)))
    return ei / r.clamp_effective_length_m


def reed_system(scene: Scene, *, mounted: bool = True
                ) -> tuple[BeamMesh, np.ndarray, np.ndarray, np.ndarray]:
    """Mesh, stiffness, mass and held DOFs of the reed on its clamp (see :func:`reed_body`)."""
    mesh = reed_mesh(scene)
    k, m, fixed = clamped_system(mesh, reed_clamp_end_s_m(scene, mounted=mounted),
                                 clamp_stiffness_n_m_rad(scene, mounted=mounted))
    return mesh, k, m, fixed


def reed_body(scene: Scene, n_modes: int | None, *, mounted: bool = True) -> BeamBody:
    """The reed as mounted (held by the retainer land) or free (valve-plate clamp only)."""
    mesh, k, m, fixed = reed_system(scene, mounted=mounted)
    return BeamBody(mesh, k, m, fixed, solve_modes(k, m, fixed, n_modes),
                    reed_clamp_end_s_m(scene, mounted=mounted))


def build_structure(scene: Scene) -> Structure:
    """Assemble the structural model the scene asks for."""
    fid, ret, r, v = scene.fidelity, scene.retainer, scene.reed, scene.valve
    pf = ReedPlanform(r.free_length_m, r.neck_width_m, r.head_diameter_m)
    seat = SeatGeometry(v.bore_diameter_m, v.seat_outer_diameter_m)
    reed = reed_body(scene, fid.reed_modes or None)
    clamp = ret.land_length_m if ret.present else 0.0
    nc = fid.contact_points
    ds = (r.free_length_m - clamp) / nc
    sc = clamp + (np.arange(nc) + 0.5) * ds
    strips = strip_means(sc, np.full(nc, ds), pf, v.bore_diameter_m,
                         v.seat_outer_diameter_m, ret.width_m)
    phi_c = reed.rows(sc) @ reed.modes.phi
    phi_b = (reed.rows(np.array([pf.bore_axis_s_m])) @ reed.modes.phi)[0]
    phi_t = (reed.rows(np.array([r.free_length_m])) @ reed.modes.phi)[0]
    if ret.present:
        profile = RetainerProfile(ret.land_length_m, ret.lift_at_bore_m, pf.bore_axis_s_m,
                                  ret.profile_exponent)
        gap = profile.gap_m(sc)
        rigid = fid.retainer == "rigid"
        body = None if rigid else retainer_body(scene, fid.retainer_modes or None)
        t_ret = retainer_thickness(scene)
    else:
        profile, body, rigid, t_ret = None, None, True, float("nan")
        gap = np.full(nc, np.inf)
    if body is not None:
        psi_c = body.rows(sc) @ body.modes.phi
        psi_b = (body.rows(np.array([pf.bore_axis_s_m])) @ body.modes.phi)[0]
    else:
        psi_c = np.zeros((nc, 0))
        psi_b = np.zeros(0)
    return Structure(
        seat=seat, planform=pf, reed=reed, retainer=body, retainer_rigid=rigid,
        retainer_profile=profile, clamp_end_s_m=clamp, contact_s_m=sc,
        contact_ds_m=np.full(nc, ds), contact_width_m=strips.width_m,
        plate_fraction=strips.plate_fraction, seat_film_width_m=strips.seat_film_width_m,
        retainer_film_width_m=strips.retainer_film_width_m,
        retainer_film_width3_m3=strips.retainer_film_width3_m3,
        retainer_gap_m=gap, retainer_width_m=ret.width_m, phi_contact=phi_c,
        phi_bore=phi_b, phi_tip=phi_t, psi_contact=psi_c, psi_bore=psi_b,
        retainer_thickness_m=t_ret,
    )


@dataclass(frozen=True)
class ModesSummary:
    """Natural frequencies a valve engineer checks first (Hz).

    reed_free_hz : reed clamped at the valve plate only, not held by the retainer
        (the manual-excitation test; for the reference measured 366 Hz, FEA with a
        rigid clamp 400 Hz).
    reed_mounted_hz : reed as mounted: the retainer land lies on it, its closed
        contact linearised as a clamp that shortens the free length (FEA with a rigid
        clamp 829 Hz).
    retainer_hz : the retainer alone, clamped at its land (empty without a retainer).
    retainer_stiffness_n_m : static stiffness of the retainer model at the bore axis;
        None when the scene has no retainer (``retainer.present = false``).
    retainer_thickness_m : calibrated retainer thickness; None without a retainer.
    reed_mass_kg : mass of the whole reed (free length).
    clamp_free_n_m_rad, clamp_mounted_n_m_rad : rotational stiffness of the reed's
        clamp at the valve-plate clamp and at the end of the retainer land; None for a
        rigid clamp (``reed.clamp_effective_length_m = 0``), mounted also None without
        a retainer.
    """

    reed_free_hz: list[float]
    reed_mounted_hz: list[float]
    retainer_hz: list[float]
    retainer_stiffness_n_m: float | None
    retainer_thickness_m: float | None
    reed_mass_kg: float
    clamp_free_n_m_rad: float | None = None
    clamp_mounted_n_m_rad: float | None = None


def modes_summary(scene: Scene, n: int = 5) -> ModesSummary:
    """The first ``n`` natural frequencies of the reed (free and mounted) and retainer.

    Parameters
    ----------
    scene : Scene
    n : int
        Modes per body.

    Returns
    -------
    ModesSummary
    """
    free = reed_body(scene, n, mounted=False)
    mounted = reed_body(scene, n, mounted=True) if scene.retainer.present else free
    ones = np.zeros(free.mesh.n_dof)
    ones[0::2] = 1.0
    reed_mass = float(ones @ free.m @ ones)
    if scene.retainer.present:
        body = retainer_body(scene, n)
        sb = scene.reed.free_length_m - 0.5 * scene.reed.head_diameter_m
        row = body.rows(np.array([sb]))[0]
        from rom.structure.beam import static_solve

        u = static_solve(body.k, row.copy(), body.fixed)
        k_ret = 1.0 / float(row @ u)
        ret_hz = body.modes.freq_hz.tolist()
        t_ret = retainer_thickness(scene)
    else:
        # No retainer: no stiffness or thickness to report (None, not nan, so
        # printers can say so and JSON stays valid).
        k_ret, ret_hz, t_ret = None, [], None
    def finite(k: float) -> float | None:
        return None if math.isinf(k) else k

    k_free = finite(clamp_stiffness_n_m_rad(scene, mounted=False))
    k_mounted = (finite(clamp_stiffness_n_m_rad(scene, mounted=True))
                 if scene.retainer.present else None)
    return ModesSummary(free.modes.freq_hz.tolist(), mounted.modes.freq_hz.tolist(), ret_hz,
                        k_ret, t_ret, reed_mass, k_free, k_mounted)
