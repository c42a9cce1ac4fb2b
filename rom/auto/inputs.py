"""What the a priori estimates of :mod:`rom.auto.estimates` need, gathered from a scene.

Everything here is built from the scene file, its table and its gas (set-up the run
needs anyway, from the disk cache); nothing integrates the dynamics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rom.auto.estimates import peak_dp_quasi_steady
from rom.scene import Scene
from rom.structure.area import flow_area_m2
from rom.structure.beam import static_solve
from rom.structure.bodies import Structure, build_structure
from rom.tables.schema import LookupTable


@dataclass(frozen=True)
class Forcing:
    """The pressure load's envelope: its largest dp, rise time and how they were found."""

    dp_max_pa: float
    rise_s: float
    how: str


@dataclass(frozen=True)
class EstimateInputs:
    """The numbers the a priori estimates take (SI).

    Attributes
    ----------
    forcing : Forcing
    force_max_n : float
        Largest pressure force on the reed: ``max c_pv * A_bore * dp_max``.
    k_bore_n_m : float
        Static stiffness of the reed at the bore axis (no contact).
    deflection_per_n : (nc,) array
        Static deflection per newton of bore load at the contact points [m/N].
    gap_m : (nc,) array
        The retainer's gap above the contact points (inf without a retainer).
    lift_ref_m : float
        The lift the errors are relative to: the quasi-static lift under the largest
        force, at most the retainer's lift.
    reed_phi_bore, reed_omega_rad_s : (N,) arrays
        All FE modes of the reed: bore values and angular frequencies.
    reed_phi_contact : (nc, N) array
        All FE modes of the reed at the contact points.
    retainer_psi_bore, retainer_omega_rad_s : (M,) arrays
        All FE modes of the retainer (empty without a flexible retainer).
    k_retainer_n_m : float
    contact_s : float
        Duration of a seat impact (inf: no seat).
    """

    forcing: Forcing
    force_max_n: float
    k_bore_n_m: float
    deflection_per_n: np.ndarray
    gap_m: np.ndarray
    lift_ref_m: float
    reed_phi_bore: np.ndarray
    reed_omega_rad_s: np.ndarray
    reed_phi_contact: np.ndarray
    retainer_psi_bore: np.ndarray
    retainer_omega_rad_s: np.ndarray
    k_retainer_n_m: float
    contact_s: float


def _bilinear(x: float, y: float, gx: np.ndarray, gy: np.ndarray, v: np.ndarray) -> float:
    """Bilinear interpolation, held at the grid's edges."""
    x = min(max(x, gx[0]), gx[-1])
    y = min(max(y, gy[0]), gy[-1])
    row = np.array([np.interp(x, gx, v[:, j]) for j in range(gy.size)])
    return float(np.interp(y, gy, row))


def quasi_static_lift_m(table: LookupTable, a_bore_m2: float, k_bore_n_m: float,
                        x_max_m: float, dp_pa: float) -> float:
    """The reed's static lift at the bore under dp: ``k x = c_pv(x, dp) A_bore dp``, at
    most ``x_max_m`` (fixed-point iteration: c_pv varies slowly with the lift)."""
    x = 0.5 * float(table.lift_m[-1])
    for _ in range(20):
        f = _bilinear(x, dp_pa, table.lift_m, table.dp_pa, table.c_pv) * a_bore_m2 * dp_pa
        x = min(f / k_bore_n_m, x_max_m)
    return x


def test_rig_forcing(scene: Scene, st: Structure, k_bore: float) -> Forcing:
    """The rig's peak dp (:func:`peak_dp_quasi_steady`) and the chamber's fill time."""
    from rom.sources.rig import test_pressure_abs_pa
    from rom.transient.inputs import load_scene_table, scene_gas_tables

    table = load_scene_table(scene)
    gas = scene_gas_tables(scene, table)
    s, p1 = scene.source, scene.gas.ambient_pressure_pa
    a_bore = st.seat.bore_area_m2
    x_max = scene.retainer.lift_at_bore_m if scene.retainer.present else math.inf
    a_tab = np.asarray(flow_area_m2(table.lift_m, st.seat.bore_diameter_m, a_bore))
    flux_tab = np.asarray(gas.flux(p1 + table.dp_pa, np.full(table.dp_pa.size, p1)))
    cd = table.mdot_kg_s / (a_tab[:, None] * flux_tab[None, :])
    p_line = test_pressure_abs_pa(scene)

    def lift(dp: float) -> float:
        return quasi_static_lift_m(table, a_bore, k_bore, x_max, dp)

    def inflow(dp: float) -> float:
        return s.solenoid_area_m2 * float(gas.flux(p_line, p1 + dp))

    def outflow(dp: float) -> float:
        x = lift(dp)
        return (_bilinear(x, dp, table.lift_m, table.dp_pa, cd)
                * float(flow_area_m2(x, st.seat.bore_diameter_m, a_bore))
                * float(gas.flux(p1 + dp, p1)))

    dp = peak_dp_quasi_steady(p_line, p1, inflow, outflow)
    # the chamber fills to dp in about its gas mass over the inflow; never faster than
    # the solenoid opens
    m_fill = s.chamber_volume_m3 * (float(gas.density(p1 + dp)) - float(gas.density(p1)))
    rise = max(s.solenoid_ramp_s, m_fill / max(inflow(0.0), 1e-30))
    return Forcing(dp, rise, "quasi-steady balance of solenoid inflow (line at the test "
                   "pressure) and valve outflow at the reed's static lift")


def scene_forcing(scene: Scene, st: Structure, k_bore: float) -> Forcing:
    """The pressure load's envelope for each source kind."""
    s, p1 = scene.source, scene.gas.ambient_pressure_pa
    if s.kind == "test_rig":
        return test_rig_forcing(scene, st, k_bore)
    if s.kind == "surge":
        return Forcing(s.surge_dp_max_pa, s.surge_rise_s, "the surge's peak and rise time")
    if s.kind == "prescribed":
        from rom.sources.arrays import source_arrays

        src = source_arrays(scene)
        dp = np.asarray(src.p0_pa) - p1
        top = float(dp.max())
        if top <= 0.0:
            return Forcing(0.0, math.inf, "the prescribed p0(t) never exceeds p1")
        t = np.asarray(src.t_s)
        t10 = float(t[np.argmax(dp >= 0.1 * top)])
        t90 = float(t[np.argmax(dp >= 0.9 * top)])
        rise = max(t90 - t10, float(np.min(np.diff(t))) if t.size > 1 else 0.0) / 0.8
        return Forcing(top, rise, "the prescribed p0(t): its peak and 10-90 % rise / 0.8")
    return Forcing(0.0, math.inf, "no pressure source (free oscillation)")


def estimate_inputs(scene: Scene) -> EstimateInputs:
    """Gather :class:`EstimateInputs` from the scene (all FE modes, static solves)."""
    from rom.transient.inputs import load_scene_table

    full = scene.with_changes({"fidelity.model": "modal", "fidelity.reed_modes": 0,
                               "fidelity.retainer_modes": 0, "fidelity.retainer": "flexible"})
    st = build_structure(full)
    reed = st.reed
    row_b = reed.rows(np.array([st.planform.bore_axis_s_m]))[0]
    u = static_solve(reed.k, row_b.copy(), reed.fixed)
    k_bore = 1.0 / float(row_b @ u)
    per_n = reed.rows(st.contact_s_m) @ u  # u: the deflection under 1 N at the bore
    forcing = scene_forcing(scene, st, k_bore)
    x_max = scene.retainer.lift_at_bore_m if scene.retainer.present else math.inf
    w = reed.modes.omega_rad_s
    if scene.source.kind == "free":
        # a free oscillation from the initial state: its amplitude A = sqrt(x0^2 +
        # (v0/w1)^2) is what a force F = k A / DYNAMIC_LOAD_FACTOR would reach
        amp = math.hypot(scene.initial.bore_lift_m, scene.initial.bore_velocity_m_s / w[0])
        force = 0.5 * k_bore * amp
    else:
        # the pressure force at the peak dp, with c_pv where the reed then lies (the
        # closed valve's c_pv, larger, acts only at the small dp that opens it)
        table = load_scene_table(scene)
        dp = forcing.dp_max_pa
        x = quasi_static_lift_m(table, st.seat.bore_area_m2, k_bore, x_max, dp)
        force = (_bilinear(x, dp, table.lift_m, table.dp_pa, table.c_pv)
                 * st.seat.bore_area_m2 * dp)
    lift_ref = min(force / k_bore, x_max)
    if scene.contact.seat and lift_ref > 0.0:
        b1 = float(st.phi_bore[0])
        k_h = scene.contact.stiffness_n_m25 * float(np.sum(st.contact_ds_m * st.plate_fraction))
        from rom.auto.estimates import hertz_contact_duration_s

        t_c = hertz_contact_duration_s(1.0 / b1**2, k_h, float(w[0]) * lift_ref)
    else:
        t_c = math.inf
    body = st.retainer
    psi = np.asarray(st.psi_bore) if body is not None else np.zeros(0)
    w_r = body.modes.omega_rad_s if body is not None else np.zeros(0)
    return EstimateInputs(forcing, force, k_bore, per_n, st.retainer_gap_m, lift_ref,
                          np.asarray(st.phi_bore), np.asarray(w), np.asarray(st.phi_contact),
                          psi, np.asarray(w_r),
                          scene.retainer.stiffness_n_m, t_c)
