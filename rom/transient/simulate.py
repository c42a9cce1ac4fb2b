"""The multi-mode transient ROM: assemble the kernel inputs from a scene and run.

Every model level (this modal ROM, the published 1D model in
:mod:`rom.baseline.model1d`) takes a :class:`~rom.scene.Scene` and returns a
:class:`~rom.results.result_file.Result`; :func:`simulate` dispatches on
``fidelity.model``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from rom.flow.forcing import FluidGrids, build_fluid_grids
from rom.flow.gas import GasTables, build_gas_tables
from rom.results.result_file import Result
from rom.scene import Scene, SceneError
from rom.sources.pressure import max_source_pressure_pa, source_arrays, test_pressure_abs_pa
from rom.structure.beam import static_solve
from rom.structure.bodies import Structure, build_structure
from rom.tables.lookup import LookupTable, read_table
from rom.transient import kernel as kn


@dataclass(frozen=True)
class Assembled:
    """Everything a transient run needs, built once per scene."""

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


def load_scene_table(scene: Scene) -> LookupTable:
    """Read the scene's table and check it belongs to the scene's valve."""
    table = read_table(scene.tables_path())
    for key, val in (("bore_diameter_m", scene.valve.bore_diameter_m),
                     ("seat_outer_diameter_m", scene.valve.seat_outer_diameter_m)):
        tv = table.geometry.get(key)
        if tv is not None and abs(float(tv) - val) > 1e-3 * val:
            raise SceneError(
                f"tables.file = '{scene.tables.file}' was made for {key} = {tv}, but the "
                f"scene has valve.{key} = {val}: use a table of this valve"
            )
    return table


def scene_gas_tables(scene: Scene, table: LookupTable | None = None) -> GasTables:
    p1 = scene.gas.ambient_pressure_pa
    p_hi = max(max_source_pressure_pa(scene), 2.0 * p1)
    if table is not None:
        p_hi = max(p_hi, table.p1_pa + float(table.dp_pa[-1]))
    return build_gas_tables(scene.gas.fluid, scene.gas.temperature_k, 0.5 * p1, 1.2 * p_hi)


def initial_modal_state(structure: Structure, lift_m: float, velocity_m_s: float
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Modal coordinates of the static bore-point-load shape with the given bore lift."""
    body = structure.reed
    sb = structure.planform.bore_axis_s_m
    row = body.rows(np.array([sb]))[0]
    u = static_solve(body.k, row.copy(), body.fixed)
    u /= row @ u
    proj = body.modes.phi.T @ (body.m @ u)  # mass-normalised modes
    return lift_m * proj, velocity_m_s * proj


def assemble(scene: Scene) -> Assembled:
    """Build structure, tables, gas properties and the kernel's arrays."""
    st_ = build_structure(scene)
    table = load_scene_table(scene)
    gas = scene_gas_tables(scene, table)
    fluid = build_fluid_grids(st_, table, gas)
    c = scene.contact
    nr, nt, nc = st_.n_reed_modes, st_.n_retainer_modes, len(st_.contact_s_m)
    ds = st_.contact_ds_m
    plate = st_.plate_fraction if c.seat else np.zeros_like(st_.plate_fraction)
    k_seat = c.stiffness_n_m25 * ds * plate
    has_ret = np.isfinite(st_.retainer_gap_m)
    k_ret = np.where(has_ret, c.stiffness_n_m25 * ds, 0.0)
    gap = np.where(has_ret, st_.retainer_gap_m, 1.0)
    mu = gas.mu_pa_s if c.squeeze_film else 0.0
    # Squeeze film of a long strip of width b: force/length = mu b^3 v / h^3.
    c_seat = mu * (plate * st_.contact_width_m) ** 3 * ds
    c_ret = np.where(has_ret,
                     mu * np.minimum(st_.contact_width_m, st_.retainer_width_m) ** 3 * ds, 0.0)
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
    par = np.zeros(kn.P_NPAR)
    par[kn.P_NR], par[kn.P_NT], par[kn.P_NC] = nr, nt, nc
    par[kn.P_SRC] = src_arr.kind_code
    par[kn.P_P1] = p1
    par[kn.P_PTEST] = test_pressure_abs_pa(scene)
    par[kn.P_VLINE], par[kn.P_VCH] = s.line_volume_m3, s.chamber_volume_m3
    par[kn.P_ADEC] = s.decompression_area_m2
    par[kn.P_ASOL] = s.solenoid_area_m2 * (s.test_pressure_bar / 60.0) ** s.throttle_exponent
    par[kn.P_TOPEN], par[kn.P_TDUR], par[kn.P_TRAMP] = (
        s.solenoid_open_s, s.solenoid_duration_s, s.solenoid_ramp_s)
    # Hunt-Crossley: restitution e at impact speed v_ref <=> lambda = 3 (1 - e) / (2 v_ref).
    par[kn.P_HCLAM] = 1.5 * (1.0 - c.restitution) / c.reference_velocity_m_s
    par[kn.P_HSQ] = c.squeeze_min_gap_m
    par[kn.P_MFORM] = 0.0 if scene.fidelity.mass_flow == "nozzle" else 1.0
    par[kn.P_ABORE] = st_.seat.bore_area_m2
    par[kn.P_DBORE] = st_.seat.bore_diameter_m
    c64 = np.ascontiguousarray
    st = (c64(omega_r), zeta_r, c64(omega_t), zeta_t, c64(st_.phi_contact), c64(st_.phi_bore),
          c64(st_.phi_tip), c64(st_.psi_contact), c64(st_.psi_bore), k_seat, k_ret, gap,
          c_seat, c_ret)
    fl = (fluid.lift_grid_m, fluid.dp_grid_pa, c64(fluid.modal_load), c64(fluid.cd_nozzle),
          c64(fluid.alpha), c64(fluid.force_per_pa))
    gs = (np.array(gas.log_p_grid), np.array(gas.pr_grid), np.array(gas.G_nozzle),
          np.array(gas.G_published), np.array(gas.rho_grid), np.array(gas.p_of_rho))
    src = (src_arr.t_s, src_arr.p0_pa)
    q0, qd0 = initial_modal_state(st_, scene.initial.bore_lift_m, scene.initial.bore_velocity_m_s)
    m_line0 = float(gas.density(par[kn.P_PTEST])) * s.line_volume_m3
    m_ch0 = float(gas.density(p1)) * s.chamber_volume_m3
    y0 = np.concatenate([q0, qd0, np.zeros(2 * nt), [m_line0, m_ch0, 0.0]])
    # Absolute tolerances in an energy norm: the deflection tolerance is mapped through
    # each mode's largest amplitude and scaled by omega_1/omega_j, velocities by omega_1.
    # Equal tolerances on all modes let a near-zero high mode sit where DP5's stability
    # function exceeds 1 on the imaginary axis (omega h > ~1) and grow unnoticed in an
    # undamped run; weighting by the modal energy closes that hole.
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
    m_scale = 1e-6 * max(m_line0 + m_ch0, 1e-12)
    atol = np.concatenate([atol_q, atol_qd, atol_r, atol_rd, [m_scale, m_scale, m_scale]])
    return Assembled(scene, st_, table, gas, fluid, par, st, fl, gs, src, y0, atol)


def run_assembled(asm: Assembled, *, fixed_step_s: float = 0.0) -> Result:
    """Integrate an assembled scene; ``fixed_step_s > 0`` switches error control off."""
    sc = asm.scene
    t0 = time.perf_counter()
    t, y, aux, stats = kn.integrate(
        asm.y0, 0.0, sc.run.duration_s, sc.run.output_interval_s, sc.run.rtol, asm.atol,
        sc.run.max_step_s, fixed_step_s, asm.par, asm.st, asm.fl, asm.gs, asm.src)
    wall = time.perf_counter() - t0
    nr, nt = asm.structure.n_reed_modes, asm.structure.n_retainer_modes
    ib = 2 * nr + 2 * nt
    return Result(
        scene=sc, model="modal", t_s=t, lift_m=aux[:, kn.A_LIFT], tip_lift_m=aux[:, kn.A_TIP],
        retainer_deflection_m=aux[:, kn.A_RETB], p0_pa=aux[:, kn.A_P0], dp_pa=aux[:, kn.A_DP],
        mdot_kg_s=aux[:, kn.A_MDOT], mass_kg=y[:, ib + 2], seat_force_n=aux[:, kn.A_FSEAT],
        retainer_force_n=aux[:, kn.A_FRET], fluid_force_n=aux[:, kn.A_FFLUID],
        line_pressure_pa=aux[:, kn.A_PLINE],
        modal_reed=y[:, :nr], modal_reed_velocity=y[:, nr:2 * nr],
        modal_retainer=y[:, 2 * nr:2 * nr + nt],
        modal_retainer_velocity=y[:, 2 * nr + nt:ib],
        reed_omega_rad_s=asm.structure.reed.modes.omega_rad_s,
        retainer_omega_rad_s=(asm.structure.retainer.modes.omega_rad_s
                              if asm.structure.retainer is not None else np.zeros(0)),
        stats={
            "n_steps": int(stats[kn.S_NACC]), "n_rejected": int(stats[kn.S_NREJ]),
            "n_rhs": int(stats[kn.S_NRHS]),
            "integrator_error_estimate_m": float(stats[kn.S_ERRLIFT]),
            "max_seat_penetration_m": float(stats[kn.S_MAXPEN_SEAT]),
            "max_retainer_penetration_m": float(stats[kn.S_MAXPEN_RET]),
            "impacts_seat": int(stats[kn.S_IMP_SEAT]),
            "impacts_retainer": int(stats[kn.S_IMP_RET]),
            "table_out_of_range_steps": int(stats[kn.S_OOR]),
            "min_step_s": float(stats[kn.S_HMIN]), "failed": bool(stats[kn.S_FAIL]),
            "projection_scale_min": float(asm.fluid.projection_scale.min()),
            "projection_scale_max": float(asm.fluid.projection_scale.max()),
        },
        table_sha256=asm.table.file_sha256 or "",
        wall_time_s=wall,
    )


def simulate(scene: Scene) -> Result:
    """Run the scene with the model level it asks for (``fidelity.model``)."""
    if scene.fidelity.model == "1d":
        from rom.baseline.model1d import simulate_1d

        return simulate_1d(scene)
    return run_assembled(assemble(scene))
