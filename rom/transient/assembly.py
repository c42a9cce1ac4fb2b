"""Assembly of the modal ROM: a scene turned into the transient kernel's arrays.

Everything the kernel (:mod:`rom.transient.kernel`) needs is built here, once per
scene, as plain arrays and tuples of arrays in the slots of
:mod:`rom.transient.layout`; numba is not imported until the run.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rom.flow.bore_inertia import inertia_length_per_area_1_m
from rom.flow.forcing import FluidGrids
from rom.scene import Scene
from rom.sources.arrays import source_arrays
from rom.sources.codes import SourceCode
from rom.sources.rig import test_pressure_abs_pa
from rom.structure.beam import static_solve
from rom.structure.bodies import Structure, build_structure
from rom.tables.schema import LookupTable
from rom.transient import layout as ly
from rom.transient.contact import (
    approach_speed_floor_coefficient,
    squeeze_film_areas,
    squeeze_film_coefficients,
)
from rom.transient.initial_contact import check_initial_contact
from rom.transient.inputs import (
    SceneResources,
    check_scene_resources,
    initial_rig_state,
    scene_gas_tables,
    scene_volume_gas,
)
from rom.transient.setup_cache import cached_chi, cached_fluid_grids

if TYPE_CHECKING:  # CoolProp and numba come with it: imported only when tables are built
    from rom.flow.gas_tables import GasTables


@dataclass(frozen=True)
class Assembled:
    """Everything a transient run needs, built once per scene.

    ``par``, ``st``, ``fl``, ``gs`` and ``src`` are the kernel's inputs (slots in
    :mod:`rom.transient.layout`, tuple orders in :func:`assemble`);
    ``table_mismatches`` are the table/scene differences the scene accepted.
    """

    scene: Scene
    structure: Structure
    table: LookupTable
    gas: GasTables
    fluid: FluidGrids
    par: np.ndarray
    st: tuple
    fl: tuple
    gs: tuple
    src: tuple
    y0: np.ndarray
    atol: np.ndarray
    table_mismatches: tuple[str, ...]


def initial_modal_state(structure: Structure, lift_m: float, velocity_m_s: float
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Modal coordinates of the static bore-point-load shape with the given bore lift.

    Parameters
    ----------
    structure : Structure
        The assembled structure (mass-normalised reed modes).
    lift_m, velocity_m_s : float
        Bore-axis lift [m] and velocity [m/s] of the shape.

    Returns
    -------
    q, qdot : numpy.ndarray
        Reed modal coordinates and velocities.
    """
    body = structure.reed
    sb = structure.planform.bore_axis_s_m
    row = body.rows(np.array([sb]))[0]
    u = static_solve(body.k, row.copy(), body.fixed)
    u /= row @ u
    proj = body.modes.phi.T @ (body.m @ u)  # mass-normalised modes
    return lift_m * proj, velocity_m_s * proj


def check_initial_state(scene: Scene, structure: Structure) -> None:
    """Refuse an initial state inside a contact (:mod:`rom.transient.initial_contact`):
    the static shape of :func:`initial_modal_state` in the kept modes, at the contact
    points that have a seat (``contact.seat``, on the seat land) or a retainer."""
    shape = structure.phi_contact @ initial_modal_state(structure, 1.0, 0.0)[0]
    seat = structure.plate_fraction * (1.0 if scene.contact.seat else 0.0)
    has_ret = np.isfinite(structure.retainer_gap_m)
    check_initial_contact(scene, shape, structure.contact_s_m, seat,
                          has_ret.astype(float), np.where(has_ret, structure.retainer_gap_m, 1.0))


def assemble(scene: Scene) -> Assembled:
    """Build structure, tables, gas properties and the kernel's arrays.

    Raises
    ------
    SceneError
        From :func:`rom.transient.inputs.check_scene_resources`, before anything
        expensive is built.
    """
    resources = check_scene_resources(scene)
    st_ = build_structure(scene)
    gas = scene_gas_tables(scene, resources.table)
    return assemble_from(scene, resources, st_, gas,
                         cached_fluid_grids(scene, st_, resources.table, gas))


def assemble_from(scene: Scene, resources: SceneResources, st_: Structure, gas: GasTables,
                  fluid: FluidGrids) -> Assembled:
    """The kernel's arrays from parts built beforehand (:func:`assemble` builds them).

    A sweep (:mod:`rom.sweeps.setup_cache`) builds the parts once for every scene that
    shares their inputs and passes them here; they must be what :func:`assemble` would
    build for ``scene``.

    Parameters
    ----------
    scene : Scene
    resources : SceneResources
        :func:`rom.transient.inputs.check_scene_resources` of ``scene``.
    st_ : Structure
        :func:`rom.structure.bodies.build_structure` of ``scene``.
    gas : GasTables
        :func:`rom.transient.inputs.scene_gas_tables` of ``scene`` and its table.
    fluid : FluidGrids
        :func:`rom.flow.forcing.build_fluid_grids` of the three above.

    Returns
    -------
    Assembled
    """
    table = resources.table
    c = scene.contact
    nr, nt, nc = st_.n_reed_modes, st_.n_retainer_modes, len(st_.contact_s_m)
    ds = st_.contact_ds_m
    plate = st_.plate_fraction if c.seat else np.zeros_like(st_.plate_fraction)
    k_seat = c.stiffness_n_m25 * ds * plate
    has_ret = np.isfinite(st_.retainer_gap_m)
    k_ret = np.where(has_ret, c.stiffness_n_m25 * ds, 0.0)
    gap = np.where(has_ret, st_.retainer_gap_m, 1.0)
    chi = cached_chi(scene)
    # The floor on the approach speed takes each point's strip mass (its length ds of
    # reed, in series with that of the retainer for the retainer contact): k / m per
    # length, so a resting contact's damping per length does not change with the
    # number of contact points (rom.transient.contact).
    m_reed = (scene.reed.density_kg_m3 * scene.reed.thickness_m
              * (1.0 + scene.reed.coating_mass_ratio) * st_.contact_width_m * ds)
    inv_m_ret = 1.0 / m_reed
    if st_.retainer is not None:
        inv_m_ret = inv_m_ret + 1.0 / (scene.retainer.density_kg_m3 * scene.retainer.width_m
                                       * st_.retainer_thickness_m * ds)
    a_seat = approach_speed_floor_coefficient(chi, k_seat, m_reed)
    a_ret = approach_speed_floor_coefficient(chi, k_ret, 1.0 / inv_m_ret)
    c_seat, c_ret = squeeze_film_coefficients(st_, gas.mu_pa_s if c.squeeze_film else 0.0,
                                              c.seat)
    area_seat, area_ret = squeeze_film_areas(st_, c.seat)
    reed_modes = st_.reed.modes
    omega_r = reed_modes.omega_rad_s
    zeta_r = np.full(nr, scene.reed.damping_ratio)
    if st_.retainer is not None:
        omega_t = st_.retainer.modes.omega_rad_s
    else:
        omega_t = np.zeros(0)
    zeta_t = np.full(nt, scene.retainer.damping_ratio)
    src_arr = source_arrays(scene)
    s = scene.source
    p1 = scene.gas.ambient_pressure_pa
    par = np.zeros(ly.P_NPAR)
    par[ly.P_NR], par[ly.P_NT], par[ly.P_NC] = nr, nt, nc
    par[ly.P_SRC] = int(src_arr.code)
    par[ly.P_P1] = p1
    par[ly.P_PTEST] = test_pressure_abs_pa(scene)
    par[ly.P_VLINE], par[ly.P_VCH] = s.line_volume_m3, s.chamber_volume_m3
    par[ly.P_ADEC] = s.decompression_area_m2
    par[ly.P_ASOL] = s.solenoid_area_m2
    par[ly.P_TOPEN], par[ly.P_TDUR], par[ly.P_TRAMP] = (
        s.solenoid_open_s, s.solenoid_duration_s, s.solenoid_ramp_s)
    par[ly.P_CHI] = chi
    # The film grows down to the contact tolerance; its relaxation time is held at
    # least 1 / (highest kept modal frequency) (rom.transient.contact).
    par[ly.P_HSQ] = c.penetration_tolerance_m
    par[ly.P_TAUMIN] = 1.0 / max(float(omega_r.max()), float(omega_t.max()) if nt else 0.0)
    par[ly.P_MFORM] = 0.0 if scene.fidelity.mass_flow == "nozzle" else 1.0
    par[ly.P_ABORE] = st_.seat.bore_area_m2
    par[ly.P_DBORE] = st_.seat.bore_diameter_m
    par[ly.P_TREF] = scene.gas.temperature_k
    par[ly.P_UALINE] = s.line_heat_transfer_w_k
    par[ly.P_UACH] = s.chamber_heat_transfer_w_k
    if scene.fidelity.bore_gas_inertia:
        par[ly.P_LINERT] = inertia_length_per_area_1_m(scene.valve.bore_length_m,
                                                       st_.seat.bore_diameter_m)
    rig = src_arr.code == SourceCode.RIG
    rig0 = np.zeros(ly.N_RIG)  # m_out starts at 0; all zero without a rig
    if rig:
        vg = scene_volume_gas(scene).arrays()
        r0 = initial_rig_state(scene)
        par[ly.P_HSUP], par[ly.P_HAMB] = r0.h_supply_j_kg, r0.h_ambient_j_kg
        rig0[[ly.Y_MLINE, ly.Y_MCH, ly.Y_ULINE, ly.Y_UCH]] = (
            r0.m_line_kg, r0.m_chamber_kg, r0.u_line_j, r0.u_chamber_j)
    else:  # unused by the kernel without a rig; numba still needs arrays of the right rank
        vg = (np.zeros(2), np.zeros(2), np.zeros((2, 2)), np.zeros((2, 2)))
    # kernel_arrays (below) makes each C-contiguous and writable
    st = (omega_r, zeta_r, omega_t, zeta_t, st_.phi_contact, st_.phi_bore, st_.phi_tip,
          st_.psi_contact, st_.psi_bore, k_seat, k_ret, gap, c_seat, c_ret, a_seat, a_ret,
          area_seat, area_ret)
    fl = (fluid.lift_grid_m, fluid.dp_grid_pa, fluid.modal_load, fluid.cd_nozzle, fluid.alpha,
          fluid.force_per_pa)
    gs = (np.array(gas.log_p_grid), np.array(gas.pr_grid), np.array(gas.G_nozzle),
          np.array(gas.G_published), np.array(gas.rho_grid), np.array(gas.p_of_rho),
          *(np.array(a) for a in vg))
    src = (src_arr.t_s, src_arr.p0_pa)
    q0, qd0 = initial_modal_state(st_, scene.initial.bore_lift_m, scene.initial.bore_velocity_m_s)
    check_initial_state(scene, st_)
    y0 = np.concatenate([q0, qd0, np.zeros(2 * nt), rig0, np.zeros(2 * nc), np.zeros(ly.N_ENERGY)])
    # Absolute tolerances in an energy norm: the deflection tolerance is mapped through
    # each mode's largest amplitude and scaled by omega_1/omega_j, velocities by omega_1.
    # Equal tolerances on all modes let a near-zero high mode sit where an explicit
    # method's stability function exceeds 1 on the imaginary axis and grow unnoticed in
    # an undamped run (DP5, used before rom.transient.expint); weighting by the modal
    # energy closes that hole, and it is the natural norm of the modes' energy.
    # rom.transient.expint reads atol_q[0] * amp_r[0] back as atol_lift_m.
    a_lift = scene.run.atol_lift_m
    amp_r = np.maximum(np.abs(st_.phi_contact).max(axis=0), np.abs(st_.phi_bore))
    w1 = omega_r[0]
    atol_q = a_lift / amp_r * (w1 / omega_r)
    atol_qd = a_lift / amp_r * w1
    if nt:
        amp_t = np.abs(st_.psi_contact).max(axis=0)
        atol_r = a_lift / amp_t * (w1 / omega_t)
        atol_rd = a_lift / amp_t * w1
    else:
        atol_r = atol_rd = np.zeros(0)
    m_line0, m_ch0 = rig0[ly.Y_MLINE], rig0[ly.Y_MCH]
    m_scale = 1e-6 * max(m_line0 + m_ch0, 1e-12)
    # internal energy to the same relative accuracy: the mass scale times u of the gas
    u_scale = m_scale * max(abs(rig0[ly.Y_ULINE]) / max(m_line0, 1e-30), 1e3) if rig \
        else m_scale
    atol_rig = np.full(ly.N_RIG, m_scale)
    atol_rig[[ly.Y_ULINE, ly.Y_UCH]] = u_scale
    # A film force's tolerance is the force that deflects its point statically by the
    # lift tolerance (the point's compliance in the kept modes, reed and retainer in
    # series for the retainer film).
    comp_seat = np.sum(st_.phi_contact ** 2 / omega_r ** 2, axis=1)
    comp_ret = comp_seat + (np.sum(st_.psi_contact ** 2 / omega_t ** 2, axis=1) if nt else 0.0)
    # The energy quadratures are not error-controlled (rom.transient.expint); their atol
    # only sets where a value counts as subnormal (expint.FLUSH_REL times it).
    atol = np.concatenate([atol_q, atol_qd, atol_r, atol_rd, atol_rig,
                           a_lift / comp_seat, a_lift / comp_ret, np.ones(ly.N_ENERGY)])
    return Assembled(scene, st_, table, gas, fluid, par, kernel_arrays(st), kernel_arrays(fl),
                     kernel_arrays(gs), kernel_arrays(src), y0, atol,
                     resources.table_mismatches)


def kernel_arrays(arrays: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
    """The kernel's input arrays, each C-contiguous and writable (copied where not).

    numba types an array by its layout and whether it is read-only, and compiles (and
    caches) one specialisation per type: an array read-only on a setup-cache miss (a
    table's grid) and writable on a hit made the second run of a fresh install compile
    the kernel again (34 s after the first run's 80 s).
    """
    return tuple(np.require(a, requirements=("C", "W")) for a in arrays)
