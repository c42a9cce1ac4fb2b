"""The published one-degree-of-freedom valve model (the baseline).

    m(x) x'' + b(x) x' + F_s(x) = c_pv(x) (pi/4) d_v^2 dp
    mdot = A_flow(x) * coefficient * flux(p0, p1)
    x_tot = x_v + x_ret,  x_ret = c_pv (pi/4) d_v^2 dp / k_ret   (retainer superposition)

m(x), F_s(x) and b(x) are derived from the *same* reed and retainer as the
modal ROM, by static contact solutions under a bore-axis load
(:mod:`rom.structure.statics`): F_s is the load that holds the reed at bore lift x
(linear until the reed touches the retainer at x/x_max = 2/3, then stiffening),
m the Rayleigh mass of the tangent static shape of the reed held where it lies
on the retainer (k_t its bore stiffness), b = 2 zeta sqrt(k_t m) plus the squeeze
film of the contact strips on the static shape (local maxima near seat and
retainer). The films act as in the modal ROM (:mod:`rom.transient.contact`): one
Maxwell element each for seat and retainer, its damping b's film part and its gas
spring the strips' ``p_a A / h`` summed on the static shape (:func:`lumped_film`),
whose force is a state; b(x) is the films' low-squeeze-number limit. As published,
the retainer superposition adds x_ret = F_p / k_ret
whenever a pressure force F_p acts (``fidelity.retainer = "rigid"`` or
``fidelity.retainer_superposition = false`` switch it off). Integrated, as
published, with an implicit Runge-Kutta method for stiff systems (scipy's Radau IIA).

The source, gas tables, mass-flow law and lookup tables are those of the ROM.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from rom.baseline import energy1d
from rom.baseline.events import counting_radau, integrate_with_contact_events
from rom.baseline.rig_1d import Rig1D
from rom.baseline.sampling import output_times
from rom.baseline.steps1d import max_step_s as _max_step_s
from rom.baseline.steps1d import step_budget as _step_budget
from rom.errors import SolveFailed
from rom.flow.forcing import build_fluid_grids
from rom.results.energy import energy_note
from rom.results.result import Result
from rom.scene import Scene, SceneError
from rom.sources.arrays import source_arrays
from rom.sources.codes import SourceCode
from rom.structure.area import flow_area_m2
from rom.structure.bodies import build_structure
from rom.structure.statics import rayleigh_mass, solve_static, tangent_modes
from rom.transient.budget import LIFT_BOUND_LOAD_NOTE
from rom.transient.contact import (
    approach_speed_floor_coefficient,
    contact_force,
    scene_chi,
    squeeze_film_areas,
    squeeze_film_coefficients,
)
from rom.transient.extrapolation import (
    refuse_unallowed,
    sampled_extrapolation,
    table_notes,
)
from rom.transient.initial_contact import check_initial_lift_1d
from rom.transient.inputs import check_scene_resources, scene_gas_tables
from rom.transient.lookup import bilinear_lookup

# The state: x, dx/dt, the rig's m_line, m_chamber, m_out, U_line, U_chamber
# (rom.baseline.rig_1d; zeros without a rig), then the seat's and the retainer's film force,
# then the energy balance's quadratures (rom.baseline.energy1d, from I_ENERGY = 9).
I_FSEAT, I_FRET = 7, 8


@dataclass(frozen=True)
class OneDofParameters:
    """Lift-dependent parameters of the 1D model on a lift grid."""

    lift_m: np.ndarray
    spring_force_n: np.ndarray
    mass_kg: np.ndarray
    damping_n_s_m: np.ndarray  # b(x): structural + the squeeze films' Reynolds damping
    seat_stiffness: float      # Hertz stiffness of the whole seat, N/m^1.5
    x_max_m: float
    end_stiffness: float       # Hertz stiffness beyond x_max, N/m^1.5
    structural_damping_n_s_m: np.ndarray  # 2 zeta sqrt(k_t m), the part of b(x) not film
    strip_shape: np.ndarray    # (n_lift, nc): contact-strip deflection per bore lift
    film_strips: tuple         # (c_seat, c_ret, area_seat, area_ret, retainer_gap_m), (nc,) each


def one_dof_parameters(scene: Scene, n_lift: int = 60) -> OneDofParameters:
    """Spring force, mass and damping of the 1D model from static contact solutions.

    Parameters
    ----------
    scene : Scene
        The scene (its retainer is taken as rigid for the static solutions).
    n_lift : int
        Bore loads between 1e-2 and 1e3 N (geometric) at which the statics are solved;
        the sweep stops when the reed reaches the retainer.
    """
    rigid = scene.with_changes({"fidelity.retainer": "rigid"})
    st = build_structure(rigid)
    x_max = scene.retainer.lift_at_bore_m if scene.retainer.present else np.inf
    loads = np.concatenate([[0.0], np.geomspace(1e-2, 1e3, n_lift)])
    lifts: list[float] = []
    forces, masses, damps, structural, shapes = [], [], [], [], []
    zeta = scene.reed.damping_ratio
    gas_mu = scene_gas_tables(scene).mu_pa_s if scene.contact.squeeze_film else 0.0
    hmin = scene.contact.penetration_tolerance_m
    c = scene.contact
    c_seat, c_ret = squeeze_film_coefficients(st, gas_mu, c.seat)
    area_seat, area_ret = squeeze_film_areas(st, c.seat)
    for p in loads:
        s = solve_static(st, max(p, 1e-6))
        _, kt = tangent_modes(st, s)
        if not np.isfinite(kt) and lifts:
            # the reed lies on the retainer over the bore station itself: the bore cannot
            # rise further and its Rayleigh mass (unit bore lift) does not exist
            break
        m = rayleigh_mass(st, s)
        shape = st.reed.rows(st.contact_s_m) @ s.u
        shape = shape / s.lift_m
        x = p / kt if p == 0 else s.lift_m
        h_seat = np.maximum(shape * x, hmin)
        b_sq = np.sum(c_seat * shape**2 / h_seat**3)
        if np.isfinite(st.retainer_gap_m).all():
            h_ret = np.maximum(st.retainer_gap_m - shape * x, hmin)
            b_sq += np.sum(c_ret * shape**2 / h_ret**3)
        lifts.append(x)
        forces.append(p)
        masses.append(m)
        damps.append(2 * zeta * np.sqrt(kt * m) + b_sq)
        structural.append(2 * zeta * np.sqrt(kt * m))
        shapes.append(shape)
        if s.lift_m > 0.9995 * x_max:
            break
    if len(lifts) < 2:
        raise SceneError(
            f"fidelity.model = '1d': the reed lies on the retainer over the bore station at "
            f"the load sweep's first load ({loads[1]:g} N), so the 1D model has no lift curve "
            f"(retainer.lift_at_bore_m = {x_max:g} m; reed.youngs_modulus_pa = "
            f"{scene.reed.youngs_modulus_pa:g} Pa): use the modal model, a stiffer reed or "
            "a higher retainer")
    lift_arr = np.array(lifts)
    order = np.argsort(lift_arr)
    k_seat = (c.stiffness_n_m25 * float(np.sum(st.contact_ds_m * st.plate_fraction))
              if c.seat else 0.0)
    head = np.abs(st.contact_s_m - st.planform.bore_axis_s_m) <= 0.5 * st.seat.bore_diameter_m
    k_end = c.stiffness_n_m25 * float(np.sum(st.contact_ds_m[head]))
    return OneDofParameters(lift_arr[order], np.array(forces)[order], np.array(masses)[order],
                            np.array(damps)[order], k_seat, float(x_max), k_end,
                            np.array(structural)[order], np.array(shapes)[order],
                            (c_seat, c_ret, area_seat, area_ret, st.retainer_gap_m))


def lumped_film(prm: OneDofParameters, x: float, h_floor_m: float, p_a: float
                ) -> tuple[float, float, float, float]:
    """Squeeze films of the 1D model at bore lift x, on the static shape there.

    Each strip's Reynolds damping ``c / h^3`` and gas spring ``p_a A / h``
    (:mod:`rom.transient.contact`, the gap held at ``h_floor_m`` below it) times the
    square of its deflection per bore lift, summed over the strips.

    Returns
    -------
    c_seat, k_seat, c_ret, k_ret : float
        Damping [N s/m] and spring [N/m] of the seat film and of the retainer film.
    """
    xq = min(max(x, 0.0), float(prm.lift_m[-1]))
    i = int(np.clip(np.searchsorted(prm.lift_m, xq) - 1, 0, len(prm.lift_m) - 2))
    w = (xq - prm.lift_m[i]) / (prm.lift_m[i + 1] - prm.lift_m[i])
    shape = (1.0 - w) * prm.strip_shape[i] + w * prm.strip_shape[i + 1]
    c_s, c_r, a_s, a_r, gap = prm.film_strips
    s2 = shape * shape
    h = np.maximum(shape * xq, h_floor_m)
    out = [float(np.sum(c_s * s2 / h**3)), float(np.sum(p_a * a_s * s2 / h))]
    if np.isfinite(gap).all():
        h = np.maximum(gap - shape * xq, h_floor_m)
        out += [float(np.sum(c_r * s2 / h**3)), float(np.sum(p_a * a_r * s2 / h))]
    else:
        out += [0.0, 0.0]
    return out[0], out[1], out[2], out[3]


def simulate_1d(scene: Scene) -> Result:
    """Run the published 1D model on the scene (same source, gas and tables).

    ``Result.stats`` holds ``extrapolation`` (counted on the output samples, see
    :mod:`rom.transient.extrapolation`), ``table_mismatches`` and ``energy_notes`` as the
    modal ROM's; ``Result.energy`` is its energy balance (:mod:`rom.baseline.energy1d`).

    ``stats["n_steps"]`` is the number of accepted Radau steps, ``n_rhs`` the
    right-hand-side evaluations, ``contacts`` one entry per contact of the reed with
    the seat or the retainer (``surface``, ``t_in_s``, ``v_in_m_s`` the approach speed
    its impact law used, and where it ended ``t_out_s``, ``v_out_m_s``).

    Raises
    ------
    SceneError
        From :func:`rom.transient.inputs.check_scene_resources`, before the run.
    rom.errors.SolveFailed
        scipy's Radau gave up, or a sample holds a non-finite value.
    """
    t_setup = time.perf_counter()
    resources = check_scene_resources(scene)
    table = resources.table
    st = build_structure(scene)
    gas = scene_gas_tables(scene, table)
    fluid = build_fluid_grids(st, table, gas)
    prm = one_dof_parameters(scene)
    src = source_arrays(scene)
    p1 = scene.gas.ambient_pressure_pa
    t_ref = scene.gas.temperature_k
    rig = Rig1D(scene, gas) if src.code == SourceCode.RIG else None
    d_bore, a_bore = st.seat.bore_diameter_m, st.seat.bore_area_m2
    # The impact law of the modal ROM (rom.transient.contact): chi from the restitution,
    # v_in the speed at the onset of each contact (an event of the integration below),
    # the floor's mass the 1D model's mass at the seat and at x_max.
    chi = scene_chi(scene)
    a_seat = float(approach_speed_floor_coefficient(
        chi, prm.seat_stiffness, float(np.interp(0.0, prm.lift_m, prm.mass_kg))))
    a_end = float(approach_speed_floor_coefficient(
        chi, prm.end_stiffness, float(np.interp(prm.x_max_m, prm.lift_m, prm.mass_kg))))
    v_in = {"seat": 0.0, "end": 0.0}  # approach speeds at the onset of the current contacts
    k_ret = scene.retainer.stiffness_n_m
    # The published superposition: the retainer deflects by F_p / k_ret whenever a pressure
    # force acts, touching or not (the paper reports deflections at 10 and 30 bar, where
    # the reed never reaches the retainer); a rigid retainer switches it off.
    superpose = (scene.fidelity.retainer_superposition and scene.retainer.present
                 and scene.fidelity.retainer == "flexible")
    form = scene.fidelity.mass_flow
    coef_tab = fluid.mass_flow_coefficient(form)
    lg, dg = fluid.lift_grid_m, fluid.dp_grid_pa
    k_linear = float((prm.spring_force_n[1] - prm.spring_force_n[0])
                     / (prm.lift_m[1] - prm.lift_m[0]))  # the spring's slope at x = 0
    h_floor = scene.contact.penetration_tolerance_m
    f_atol = scene.run.atol_lift_m * k_linear
    slopes = energy1d.FilmSpringSlopes.build(prm, h_floor, p1)

    def pressures(t: float, y: np.ndarray) -> tuple[float, float, float, float]:
        if rig is not None:
            return rig.states(y)
        if src.code == SourceCode.TABLE:
            return 0.0, t_ref, float(np.interp(t, src.t_s, src.p0_pa)), t_ref
        return 0.0, t_ref, p1, t_ref

    def evaluate(t: float, y: np.ndarray) -> dict[str, float]:
        x, v = y[0], y[1]
        p_line, t_line, p0, t_ch = pressures(t, y)
        dp = p0 - p1
        xq = min(max(x, 0.0), prm.lift_m[-1])
        fs = float(np.interp(xq, prm.lift_m, prm.spring_force_n))
        f_seat = f_end = 0.0
        if x > prm.x_max_m:
            f_end = contact_force(prm.end_stiffness, x - prm.x_max_m, v, chi, v_in["end"],
                                  a_end)
            fs += f_end
        elif x < 0.0:
            # below the seat plane the reed is still the linear spring it is above it
            # (F_s is tabulated for x >= 0 only); a seat, where there is one, adds its
            # contact force
            fs += k_linear * x
            if prm.seat_stiffness > 0.0:
                f_seat = contact_force(prm.seat_stiffness, -x, -v, chi, v_in["seat"], a_seat)
                fs -= f_seat
        m = float(np.interp(xq, prm.lift_m, prm.mass_kg))
        b = float(np.interp(xq, prm.lift_m, prm.structural_damping_n_s_m))
        # The films as in the modal ROM, one Maxwell element each (rom.transient.contact):
        # force states y[I_FSEAT] (seat, pushing up) and y[I_FRET] (retainer, pushing down).
        c_fs, k_fs, c_fr, k_fr = lumped_film(prm, x, h_floor, p1)
        dfs = (-c_fs * v - y[I_FSEAT]) * k_fs / c_fs if c_fs > 0.0 else 0.0
        dfr = (c_fr * v - y[I_FRET]) * k_fr / c_fr if c_fr > 0.0 else 0.0
        f_fluid = dp * bilinear_lookup(xq, abs(dp), lg, dg, fluid.force_per_pa)
        x_ret = f_fluid / k_ret if (superpose and f_fluid > 0) else 0.0
        x_tot = x + x_ret
        a_flow = float(flow_area_m2(x_tot, d_bore, a_bore))
        mdot = 0.0
        if a_flow > 0 and dp != 0:
            mdot = (bilinear_lookup(xq, abs(dp), lg, dg, coef_tab) * a_flow
                    * float(gas.flux(p0, p1, form=form))
                    * (rig.chamber_flux_scale(y, p0) if (dp > 0 and rig is not None)
                       else 1.0))
        return {"x": x, "v": v, "acc": (f_fluid - b * v - fs + y[I_FSEAT] - y[I_FRET]) / m,
                "dfs": dfs, "dfr": dfr, "p0": p0, "dp": dp,
                "p_line": p_line, "t_line": t_line, "t_ch": t_ch, "mdot": mdot,
                "x_ret": x_ret, "x_tot": x_tot,
                "f_fluid": f_fluid, "f_seat": f_seat,
                "f_ret": max(f_fluid, 0.0) if x >= prm.x_max_m else 0.0,
                "b": b, "f_end": f_end, "c_fs": c_fs, "k_fs": k_fs, "c_fr": c_fr, "k_fr": k_fr}

    reached = [0.0]  # the latest time the RHS was evaluated at: how far the solve got

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        reached[0] = max(reached[0], t)
        e = evaluate(t, y)
        dm_line = dm_ch = du_line = du_ch = 0.0
        if rig is not None:
            dm_line, du_line, dm_ch, du_ch = rig.rates(t, y, e["p_line"], e["t_line"], e["p0"],
                                                       e["t_ch"], e["mdot"])
        return np.concatenate([[e["v"], e["acc"], dm_line, dm_ch, e["mdot"], du_line, du_ch,
                                e["dfs"], e["dfr"]], energy1d.energy_powers(prm, e, y, slopes)])

    x0 = scene.initial.bore_lift_m
    check_initial_lift_1d(scene)
    rig0 = rig.initial() if rig is not None else [0.0] * 5
    y0 = np.array([x0, scene.initial.bore_velocity_m_s, *rig0, 0.0, 0.0,
                   *[0.0] * energy1d.N_ENERGY])
    t_eval = output_times(scene.run.duration_s, scene.run.output_interval_s)
    setup = time.perf_counter() - t_setup
    t0 = time.perf_counter()
    accepted = [0]
    steps: list[np.ndarray] = [y0[:2].copy()]  # lift and rate at every accepted step
    budget = _step_budget(scene)

    sol = integrate_with_contact_events(
        rhs, y0, t_eval, scene, counting_radau(scene, budget, accepted, steps),
        prm.seat_stiffness > 0.0, prm.x_max_m, v_in,
        # a film force's tolerance: the force that deflects the bore by the lift tolerance
        # (with the energy quadratures': energy1d.solver_tolerances)
        dict(zip(("rtol", "atol"), energy1d.solver_tolerances(
            scene.run.rtol, [scene.run.atol_lift_m, 1e-6, 1e-12, 1e-12, 1e-12, 1e-7, 1e-7,
                             f_atol, f_atol], k_linear * scene.retainer.lift_at_bore_m
            * scene.run.atol_lift_m), strict=True), max_step=_max_step_s(scene)))
    wall = time.perf_counter() - t0
    where = (f"1D model ({scene.name}, scipy Radau): the integration reached "
             f"t = {reached[0]:.6g} s of run.duration_s = {scene.run.duration_s:.6g} s")
    keys = "run.rtol, run.atol_lift_m, run.max_step_s, contact.stiffness_n_m25"
    if not sol.success:
        raise SolveFailed(f"{where} and gave up after {accepted[0]} accepted steps: "
                          f"{sol.message}. Change {keys}")
    if not np.isfinite(sol.y).all():
        raise SolveFailed(f"{where}, but its state is not finite: the solution diverged. "
                          f"Change {keys}")
    bound = scene.reed.free_length_m  # as the modal ROM's (rom.transient.simulate.lift_bound_m)
    if np.abs(sol.y[0]).max() > bound:
        raise SolveFailed(f"{where}, but its lift reached {np.abs(sol.y[0]).max():.3g} m, "
                          f"beyond the bound +-{bound:.3g} m (reed.free_length_m: no "
                          f"small-deflection beam gets there): the solution diverged. "
                          f"Change {keys}; {LIFT_BOUND_LOAD_NOTE}")
    if rig is not None:
        rig.outside = 0.0  # judged on the solution's samples, not on trial stages
    ev = []
    for i, t in enumerate(sol.t):  # each sample with the approach speeds in use there
        v_in["seat"], v_in["end"] = sol.v_in[:, i]
        ev.append(evaluate(t, sol.y[:, i]))
    if rig is not None and rig.outside > 0.0:
        raise SolveFailed(f"{where}, but a rig volume's gas state left its equation-of-state "
                          f"table (by {rig.outside:.3g} grid cells; rom.flow.volume_gas). Check "
                          f"source.line_volume_m3, source.chamber_volume_m3 and the valve areas")

    def col(k: str) -> np.ndarray:
        return np.array([e[k] for e in ev])

    n = len(sol.t)
    x_tot = col("x_tot")
    if not all(np.isfinite(col(k)).all() for k in ev[0]):
        raise SolveFailed(f"{where}, but its outputs are not finite. Change {keys}")
    # without a seat (contact.seat = false) the reed swings through the seat plane: no
    # impact and no penetration there
    seat = prm.seat_stiffness > 0.0
    impacts = int(np.sum(np.diff((col("x") < 0).astype(int)) == 1)) if seat else 0
    extrapolation = sampled_extrapolation(col("x"), col("dp"), lg, dg)
    refuse_unallowed(extrapolation, extrapolate=scene.tables.extrapolate,
                     source_kind=scene.source.kind, where=where)
    impacts_r = int(np.sum(np.diff((col("x") >= prm.x_max_m).astype(int)) == 1))
    energy = energy1d.energy_balance_1d(prm, k_linear, sol.y, np.array([col("k_fs"), col("k_fr")]),
                                        steps=np.array(steps).T)
    return Result(
        scene=scene, model="1d", t_s=sol.t, lift_m=x_tot, tip_lift_m=np.full(n, np.nan),
        retainer_deflection_m=col("x_ret"), p0_pa=col("p0"), dp_pa=col("dp"),
        mdot_kg_s=col("mdot"), mass_kg=sol.y[4], seat_force_n=col("f_seat"),
        retainer_force_n=col("f_ret"), fluid_force_n=col("f_fluid"),
        line_pressure_pa=col("p_line"), line_temperature_k=col("t_line"),
        chamber_temperature_k=col("t_ch"),
        # one contact point, at the bore axis
        seat_contact_points=(col("f_seat") > 0.0).astype(np.int32),
        retainer_contact_points=(col("f_ret") > 0.0).astype(np.int32),
        modal_reed=np.zeros((n, 0)),
        modal_reed_velocity=np.zeros((n, 0)), modal_retainer=np.zeros((n, 0)),
        modal_retainer_velocity=np.zeros((n, 0)), reed_omega_rad_s=np.zeros(0),
        retainer_omega_rad_s=np.zeros(0),
        stats={"n_steps": accepted[0], "n_rhs": int(sol.nfev),
               "n_jacobian": int(sol.njev), "solver": "scipy Radau", "success": bool(sol.success),
               "contacts": sol.contacts,
               "impacts_seat": impacts, "impacts_retainer": impacts_r,
               "setup_time_s": setup,
               "max_seat_penetration_m": float(max(0.0, -col("x").min())) if seat else 0.0,
               "max_retainer_penetration_m": float(max(0.0, col("x").max() - prm.x_max_m)),
               "extrapolation": extrapolation,
               "extrapolation_notes": table_notes(extrapolation, "output samples", t_eval,
                                                  col("x"), col("dp"), dg, lg, coef_tab),
               "table_mismatches": list(resources.table_mismatches),
               "energy_notes": energy_note(energy, f"the 1D model ({scene.name})")},
        table_sha256=table.file_sha256 or "", wall_time_s=wall, energy=energy,
    )
