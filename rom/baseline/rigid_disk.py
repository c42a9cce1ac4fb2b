"""The quasi-steady ROM of a rigid disk on a linear spring (``fidelity.model = "rigid_disk"``).

    m x'' = F(x, dp) - k (x - x_rest),   F = dp * (c_pv A_bore)(x, dp)
    mdot  = A_flow(x) * coefficient(x, dp) * flux(p0, p1)

the body of the OpenFOAM FSI reference (:mod:`rom.cfd.fsi`, scene ``fsi-disk``) with the
fluid reduced to the steady lookup tables: force and mass flow at each instant are those
of the steady flow at that lift and pressure difference (the quasi-steady assumption),
from the same bilinear table lookup and mass-flow law as the modal ROM and the 1D model.
Nothing else acts on the disk: no structural damping, squeeze film or contact (the disk
must stay above ``rigid_disk.min_lift_m``, where the FSI mesh keeps its gap layers; a
run that goes below fails).  The source must be prescribed (p0(t) from a CSV file).
Integrated with scipy's DOP853 (explicit, 8th order: the system is not stiff) at the
scene's tolerances.

Energy balance (:mod:`rom.results.energy`): the gas's work ``int F v dt`` along the
solver's own dense output (Gauss-Legendre on every piece between its steps and the
samples) against the kinetic and spring energy from the state; nothing dissipates.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from scipy.integrate import DOP853, solve_ivp

from rom.baseline.sampling import output_times
from rom.errors import SolveFailed
from rom.flow.forcing import build_fluid_grids
from rom.results.energy import EnergyBalance, energy_note
from rom.results.result import Result
from rom.scene import Scene, SceneError
from rom.sources.arrays import source_arrays
from rom.sources.codes import SourceCode
from rom.structure.area import flow_area_m2
from rom.structure.bodies import build_structure
from rom.transient.extrapolation import sampled_extrapolation, table_notes
from rom.transient.inputs import check_scene_resources, scene_gas_tables
from rom.transient.lookup import bilinear_lookup

__all__ = ["simulate_rigid_disk"]


def simulate_rigid_disk(scene: Scene) -> Result:
    """Run the quasi-steady rigid-disk model on the scene.

    Parameters
    ----------
    scene : Scene
        ``rigid_disk`` section (mass, spring, its unloaded lift, the lowest lift
        allowed), a prescribed source, the tables.

    Returns
    -------
    Result
        ``model = "rigid_disk"``; ``fluid_force_n`` is the quasi-steady force on the
        disk; no contact forces, no modes.

    Raises
    ------
    SceneError
        From :func:`rom.transient.inputs.check_scene_resources`, or the source is not
        prescribed; before the run.
    rom.errors.SolveFailed
        The integration failed, a value is not finite, or the lift went below
        ``rigid_disk.min_lift_m``.
    """
    t_setup = time.perf_counter()
    resources = check_scene_resources(scene)
    src = source_arrays(scene)
    if src.code != SourceCode.TABLE:
        raise SceneError(f"source.kind = {scene.source.kind!r}: fidelity.model = "
                         "'rigid_disk' needs source.kind = 'prescribed' (p0(t) from a CSV)")
    table = resources.table
    st = build_structure(scene)
    gas = scene_gas_tables(scene, table)
    fluid = build_fluid_grids(st, table, gas)
    rd = scene.rigid_disk
    p1 = scene.gas.ambient_pressure_pa
    t_ref = scene.gas.temperature_k
    d_bore, a_bore = st.seat.bore_diameter_m, st.seat.bore_area_m2
    form = scene.fidelity.mass_flow
    coef_tab = fluid.mass_flow_coefficient(form)
    lg, dg = fluid.lift_grid_m, fluid.dp_grid_pa

    def loads(t: float, x: float) -> tuple[float, float, float]:
        """(p0, quasi-steady force, mass flow) at time t and lift x."""
        p0 = float(np.interp(t, src.t_s, src.p0_pa))
        dp = p0 - p1
        xq = min(max(x, 0.0), float(lg[-1]))
        force = dp * bilinear_lookup(xq, abs(dp), lg, dg, fluid.force_per_pa)
        a_flow = float(flow_area_m2(max(x, 0.0), d_bore, a_bore))
        mdot = 0.0
        if a_flow > 0.0 and dp != 0.0:
            mdot = (bilinear_lookup(xq, abs(dp), lg, dg, coef_tab) * a_flow
                    * float(gas.flux(p0, p1, form=form)))
        return p0, force, mdot

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        _, force, mdot = loads(t, float(y[0]))
        acc = (force - rd.stiffness_n_m * (y[0] - rd.rest_lift_m)) / rd.mass_kg
        return np.array([y[1], acc, mdot])

    run = scene.run
    t_eval = output_times(run.duration_s, run.output_interval_s)
    y0 = np.array([scene.initial.bore_lift_m, scene.initial.bore_velocity_m_s, 0.0])
    setup = time.perf_counter() - t_setup
    accepted = [0]

    class CountingDOP853(DOP853):
        """scipy's DOP853, counting accepted steps (a successful ``_step_impl`` is one)."""

        def _step_impl(self) -> tuple[bool, str | None]:
            ok, message = super()._step_impl()
            if ok:
                accepted[0] += 1
            return ok, message

    t0 = time.perf_counter()
    # dense_output only keeps the steps' interpolants (the samples are taken from them
    # either way): the energy balance integrates the gas's work along them
    sol = solve_ivp(rhs, (0.0, run.duration_s), y0, method=CountingDOP853, t_eval=t_eval,
                    rtol=run.rtol, atol=[run.atol_lift_m, 1e-6, 1e-12],
                    max_step=run.max_step_s, dense_output=True)
    wall = time.perf_counter() - t0
    where = f"rigid-disk model ({scene.name}, scipy DOP853)"
    if not sol.success:
        raise SolveFailed(f"{where} gave up: {sol.message}. Change run.rtol, run.atol_lift_m, "
                          "run.max_step_s")
    x, v, mass = sol.y
    if not np.all(np.isfinite(sol.y)):
        raise SolveFailed(f"{where}: the state is not finite (diverged)")
    if x.min() < rd.min_lift_m:
        i = int(np.argmin(x))
        raise SolveFailed(f"{where}: the lift went down to {x.min():.4g} m at t = "
                          f"{sol.t[i]:.4g} s, below rigid_disk.min_lift_m = {rd.min_lift_m:g} m "
                          "(this model has no seat contact)")
    ev = np.array([loads(t, xi) for t, xi in zip(sol.t, x, strict=True)])
    p0, force, mdot = ev[:, 0], ev[:, 1], ev[:, 2]
    dp = p0 - p1
    n = sol.t.size
    zeros = np.zeros(n)
    extrapolation = sampled_extrapolation(x, dp, lg, dg)
    work = _gas_work(sol, lambda t, xi: loads(t, xi)[1])

    def stored(xs: np.ndarray, vs: np.ndarray) -> np.ndarray:
        return 0.5 * rd.mass_kg * vs**2 + 0.5 * rd.stiffness_n_m * (xs - rd.rest_lift_m) ** 2

    steps = sol.sol(sol.sol.ts)  # the state at every step's end (the samples may miss it)
    energy = EnergyBalance(
        work_gas_j=work, work_film_stiffness_j=zeros, stored_modal_j=stored(x, v),
        stored_contact_j=zeros, stored_film_j=zeros, dissipated_damping_j=zeros,
        dissipated_film_j=zeros, dissipated_contact_j=zeros,
        stored_peak_j=float(np.max(stored(steps[0], steps[1]))))
    return Result(
        scene=scene, model="rigid_disk", t_s=sol.t, lift_m=x, tip_lift_m=np.full(n, np.nan),
        retainer_deflection_m=zeros, p0_pa=p0, dp_pa=dp, mdot_kg_s=mdot, mass_kg=mass,
        seat_force_n=zeros, retainer_force_n=zeros, fluid_force_n=force,
        line_pressure_pa=zeros, line_temperature_k=np.full(n, t_ref),
        chamber_temperature_k=np.full(n, t_ref),
        seat_contact_points=np.zeros(n, dtype=np.int32),
        retainer_contact_points=np.zeros(n, dtype=np.int32),
        modal_reed=np.zeros((n, 0)), modal_reed_velocity=np.zeros((n, 0)),
        modal_retainer=np.zeros((n, 0)), modal_retainer_velocity=np.zeros((n, 0)),
        reed_omega_rad_s=np.zeros(0), retainer_omega_rad_s=np.zeros(0),
        stats={"n_steps": accepted[0], "n_rhs": int(sol.nfev), "solver": "scipy DOP853",
               "success": True,
               "setup_time_s": setup, "max_velocity_m_s": float(np.abs(v).max()),
               "extrapolation": extrapolation,
               "extrapolation_notes": table_notes(extrapolation, "output samples", sol.t, x,
                                                  dp, dg, lg, coef_tab),
               "table_mismatches": list(resources.table_mismatches),
               "energy_notes": energy_note(energy, where)},
        table_sha256=table.file_sha256 or "", wall_time_s=wall, energy=energy,
    )


# 5-point Gauss-Legendre: exact for polynomials of degree 9, beyond DOP853's 7th-order
# dense output (the force is smooth between the table's grid lines)
_GL_X, _GL_W = np.polynomial.legendre.leggauss(5)


def _gas_work(sol: object, force: Callable[[float, float], float]) -> np.ndarray:
    """``int_0^t F(x) v dt`` at the samples ``sol.t``, along the dense output ``sol.sol``."""
    dense = sol.sol  # type: ignore[attr-defined]
    t_s = sol.t  # type: ignore[attr-defined]
    edges = np.union1d(dense.ts, t_s)
    cum = np.zeros(edges.size)
    for i in range(edges.size - 1):
        a, b = edges[i], edges[i + 1]
        tq = 0.5 * (a + b) + 0.5 * (b - a) * _GL_X
        yq = dense(tq)
        p = np.array([force(t, xi) for t, xi in zip(tq, yq[0], strict=True)]) * yq[1]
        cum[i + 1] = cum[i] + 0.5 * (b - a) * float(np.dot(_GL_W, p))
    return cum[np.searchsorted(edges, t_s)]
