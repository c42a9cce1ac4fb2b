"""The scene schema: one frozen dataclass per section of a scene file.

The dataclass fields *are* the schema (type, default, allowed range or choices,
documentation), so the loader, the validator and ``--set KEY=VALUE`` overrides all
read one source. A field typed ``Literal[...]`` allows exactly its arguments.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal


class SceneError(ValueError):
    """A scene key has a wrong, missing or inconsistent value."""


def _f(default: Any, doc: str, *, lo: float | None = None, hi: float | None = None,
       lo_open: bool = False, path: bool = False) -> Any:
    # choices are not given here: a field typed Literal[...] allows exactly its arguments.
    # path: a file name; relative values resolve against the scene file that sets them,
    # or against the working directory when given with --set.
    meta = {"doc": doc, "lo": lo, "hi": hi, "lo_open": lo_open, "path": path}
    return field(default=default, metadata=meta)


SourceKind = Literal["test_rig", "prescribed", "surge", "free"]
StructuralModel = Literal["modal", "1d", "rigid_disk"]
RetainerModel = Literal["flexible", "rigid"]
MassFlowLaw = Literal["nozzle", "published"]


@dataclass(frozen=True)
class ValveSection:
    bore_diameter_m: float = _f(3.8e-3, "bore (port) diameter d_v", lo=0.0, lo_open=True)
    seat_outer_diameter_m: float = _f(5.067e-3, "outer diameter of the seat land",
                                      lo=0.0, lo_open=True)
    bore_length_m: float = _f(
        6.0e-3, "length of the bore through the valve plate (not published; the CFD cases' "
        "6 mm). Used only by fidelity.bore_gas_inertia, with the end correction 0.85 r of its "
        "opening into the chamber; the CFD cases set their own. Within 0.1 ... 50 mm: below, "
        "no plate; above 50 mm the bore's quarter-wave mode (c / 4 L, 1.7 kHz at 50 mm) falls "
        "into the reed's band and a lumped column no longer holds", lo=1e-4, hi=5e-2)


@dataclass(frozen=True)
class ReedSection:
    free_length_m: float = _f(20.0e-3, "clamp edge to reed tip", lo=0.0, lo_open=True)
    neck_width_m: float = _f(5.0e-3, "width of the reed neck", lo=0.0, lo_open=True)
    head_diameter_m: float = _f(9.0e-3, "diameter of the round head centred on the bore",
                                lo=0.0, lo_open=True)
    thickness_m: float = _f(0.25e-3, "reed thickness", lo=0.0, lo_open=True)
    youngs_modulus_pa: float = _f(206e9, "Young's modulus", lo=1e9, hi=1e12)
    density_kg_m3: float = _f(7800.0, "density", lo=100.0, hi=30000.0)
    coating_mass_ratio: float = _f(0.0, "coating mass over bare reed mass (adds mass only)",
                                   lo=0.0, hi=2.0)
    damping_ratio: float = _f(0.02, "modal damping ratio of every reed mode", lo=0.0, hi=1.0)
    elements: int = _f(
        40, "beam elements along the reed. At most 240: beyond, round-off in the beam "
        "matrices outgrows the discretisation error and the modes move away from their "
        "converged values (reference reed, first mode: 366.027 / 366.011 / 366.008 Hz at "
        "80 / 160 / 240 elements, 365.958 at 320, 351.7 at 800; rigid clamp 446 Hz at "
        "2000 against 400.0; found by the stress suite)", lo=4, hi=240)
    clamp_effective_length_m: float = _f(
        0.0, "effective clamp length l_c: the clamp resists the reed's slope at its edge with "
        "a rotational spring k_theta = E I / l_c (E I of the reed there), as if the reed went "
        "on l_c beyond a rigid clamp; it acts at the valve-plate clamp (s = 0) without a "
        "retainer and at the end of the retainer land when mounted; 0 = rigid clamp",
        lo=0.0)


@dataclass(frozen=True)
class RetainerSection:
    present: bool = _f(True, "false: no retainer (reed free, as in the manual excitation test)")
    land_length_m: float = _f(6.0e-3, "length over which the retainer clamps the reed flat",
                              lo=0.0)
    lift_at_bore_m: float = _f(0.642e-3, "maximum mechanical lift at the bore axis",
                               lo=0.0, lo_open=True)
    profile_exponent: float = _f(2.0, "exponent of the retainer gap profile", lo=1.0, hi=6.0)
    width_m: float = _f(8.0e-3, "retainer width (contact and squeeze-film width)",
                        lo=0.0, lo_open=True)
    stiffness_n_m: float = _f(3.2e5, "static stiffness at the bore axis (calibrates thickness)",
                              lo=0.0, lo_open=True)
    youngs_modulus_pa: float = _f(206e9, "Young's modulus", lo=1e9, hi=1e12)
    density_kg_m3: float = _f(7800.0, "density", lo=100.0, hi=30000.0)
    damping_ratio: float = _f(0.02, "modal damping ratio of every retainer mode", lo=0.0, hi=1.0)
    elements: int = _f(
        24, "beam elements along the retainer. At most 96: beyond, round-off outgrows "
        "the discretisation error (reference retainer, first mode: 3597.5021 / "
        "3597.5021 / 3597.4996 Hz at 24 / 48 / 96 elements, 3597.31 at 192, 3593.5 at "
        "800; found by the stress suite)", lo=4, hi=96)


@dataclass(frozen=True)
class ContactSection:
    stiffness_n_m25: float = _f(
        2.4e12, "Hertz contact stiffness per reed length, force/length = k * delta^1.5. "
        "Within 1e9 ... 1e15: the contact's frequency, sqrt(1.5 k d^0.5 / (rho t b)), grows "
        "as sqrt(k) and sets the step in contact; at 1e15 it is 20 times the reference's "
        "(1.1e6 rad/s at 2.4e12), 2.2e7 rad/s (first 12 ms of discharge-60bar: 2.5k steps "
        "at 2.4e9, 4.3k at 2.4e12, 8.8k at 2.4e14, 25k at 2.4e16); below 1e9 the reed sinks "
        "into the seat by more than 0.1 mm under a 10 bar load (penetration ~ (p b / "
        "k)^(2/3)), no contact of steel", lo=1e9, hi=1e15)
    restitution: float = _f(
        0.7, "coefficient of restitution of an impact, at every impact speed (the contact "
        "damping is scaled by each contact's own approach speed). At least 0.05: the "
        "damping factor grows as 1 / e (20 at 0.05, 1000 at 1e-3) and with it the step "
        "in contact (first 12 ms of discharge-60bar: 4.3k steps at 0.7, 46k at 0.05; at "
        "1e-3 the automatic step budget stops it at 7.6 ms; below 1e-308 the damping "
        "factor is not representable); steel on steel, with or without a gas film, "
        "rebounds with 0.5-0.95 at valve impact speeds", lo=0.05, hi=1.0)
    penetration_tolerance_m: float = _f(
        10e-6, "largest penetration accepted (a run exceeding it is flagged), and the gap "
        "down to which the squeeze film grows (held below it). At least 1 um: below it the "
        "gap is within 15 mean free paths of the gas at 1 bar (nitrogen: 65 nm), where slip "
        "lowers the film's damping by 30 % and more (Veijola's mu / (1 + 9.638 Kn^1.159)), "
        "which the continuum film law does not model, and the film's stiffness p_a A / h "
        "grows the steps (first 12 ms of discharge-60bar: 4.3k steps at 10 um, 10k at "
        "1 um, 23k at 0.1 um). At most 0.1 mm: above it the film is held over a sixth of "
        "the reference stroke, and a penetration that deep is no contact",
        lo=1e-6, hi=1e-4)
    seat: bool = _f(True, "false: no valve plate under the reed (free swing through the seat "
                    "plane, as in a manual excitation test of the bare reed)")
    squeeze_film: bool = _f(True, "gas squeeze film between reed and seat and between reed "
                            "and retainer (compressible: a damper at large gaps, a gas spring "
                            "at small; it grows down to penetration_tolerance_m)")


@dataclass(frozen=True)
class TablesSection:
    file: str = _f("@tables/reference_valve_axisymmetric.h5",
                   "lookup table (HDF5); '@tables/' = the shipped tables, other relative "
                   "paths are relative to the scene file (to the working directory with --set)",
                   path=True)
    extrapolate: bool = _f(False, "allow a source pressure beyond the table's dp range, with "
                           "the coefficients held at the table edge (every extrapolation is "
                           "recorded in the result); false: such a scene is refused before it "
                           "runs (a test rig, whose dp is known only once it ran: its run "
                           "fails where the dp goes beyond). A pressure beyond the fluid's "
                           "equation of state is always refused")
    accept_mismatch: bool = _f(False, "run although the table was built for another gas, "
                               "temperature, back pressure or valve geometry (the mismatches "
                               "are recorded in the result); false: refused")


@dataclass(frozen=True)
class GasSection:
    fluid: str = _f("Nitrogen", "CoolProp fluid name")
    temperature_k: float = _f(293.15, "gas temperature: supply, walls and the initial rig "
                              "volumes; the stagnation temperature of the flux tables",
                              lo=1.0, hi=2000.0)
    ambient_pressure_pa: float = _f(101325.0, "downstream (ambient) pressure p1",
                                    lo=0.0, lo_open=True)


@dataclass(frozen=True)
class SourceSection:
    kind: SourceKind = _f("test_rig", "pressure source")
    test_pressure_bar: float = _f(60.0, "test-rig: pressure set by the decompression valve "
                                  "(gauge, bar)", lo=0.0, lo_open=True, hi=300.0)
    line_volume_m3: float = _f(20e-6, "test-rig: volume between decompression and solenoid valve",
                               lo=0.0, lo_open=True)
    chamber_volume_m3: float = _f(20e-6, "test-rig: valve chamber volume", lo=0.0, lo_open=True)
    decompression_area_m2: float = _f(1.0e-6, "test-rig: effective flow area of the "
                                      "decompression valve", lo=0.0, lo_open=True)
    solenoid_area_m2: float = _f(4.0e-6, "test-rig: effective flow area of the open solenoid "
                                 "(an orifice: the same at every test pressure)",
                                 lo=0.0, lo_open=True)
    line_heat_transfer_w_k: float = _f(0.0, "test-rig: wall heat transfer UA of the line "
                                       "(0: adiabatic); the walls stay at gas.temperature_k",
                                       lo=0.0)
    chamber_heat_transfer_w_k: float = _f(0.0, "test-rig: wall heat transfer UA of the valve "
                                          "chamber (0: adiabatic)", lo=0.0)
    solenoid_open_s: float = _f(0.006, "test-rig: time the solenoid opens", lo=0.0)
    solenoid_duration_s: float = _f(0.1, "test-rig: time the solenoid stays open",
                                    lo=0.0, lo_open=True)
    solenoid_ramp_s: float = _f(1.0e-3, "test-rig: opening/closing time of the solenoid",
                                lo=0.0, lo_open=True)
    csv: str = _f("", "prescribed: CSV file with columns t_s,p0_pa (relative to the scene "
                  "file; to the working directory with --set)", path=True)
    surge_dp_max_pa: float = _f(3.4e5, "surge: peak dp", lo=0.0)
    surge_start_s: float = _f(0.006, "surge: start time", lo=0.0)
    surge_rise_s: float = _f(0.02, "surge: rise time (sin^2 ramp)", lo=0.0, lo_open=True)
    surge_hold_s: float = _f(0.02, "surge: time at peak", lo=0.0)
    surge_fall_s: float = _f(0.06, "surge: fall time (sin^2 ramp)", lo=0.0, lo_open=True)


@dataclass(frozen=True)
class InitialSection:
    bore_lift_m: float = _f(0.0, "initial lift at the bore axis (static deflection shape)")
    bore_velocity_m_s: float = _f(
        0.0, "initial velocity at the bore axis (same shape). Within +-50 m/s: steel striking "
        "steel at v has a contact stress of about v sqrt(E rho) = 40 MPa per m/s, beyond "
        "the yield stress of spring steel (~2 GPa) above 50 m/s, where no elastic contact "
        "law holds (a reed valve strikes at 0.1-5 m/s)", lo=-50.0, hi=50.0)


@dataclass(frozen=True)
class RunSection:
    duration_s: float = _f(0.16, "simulated time", lo=0.0, lo_open=True, hi=10.0)
    output_interval_s: float = _f(
        1.0e-5, "sampling interval of the time series. At least 1e-8 s: the fastest motion "
        "an allowed scene has, a contact at contact.stiffness_n_m25 = 1e15 (2.2e7 rad/s), "
        "has a period of 2.9e-7 s, sampled 29 times by 1e-8 s; closer samples resolve "
        "nothing, and each costs a load evaluation and a row of output (about 33 us: 1e-8 s "
        "over the first 12 ms of discharge-60bar took 40 s of integration against 0.16 s at "
        "1e-5 s; the scene is also refused when the samples would not fit in half the "
        "memory). It must divide run.duration_s (the last sample is the run's end)", lo=1e-8)
    rtol: float = _f(
        1e-5, "integrator relative tolerance. Within 1e-12 ... 0.1: 1e-12 takes 95 times the "
        "default's steps (first 12 ms of discharge-60bar: 408k against 4.3k at 1e-5), "
        "tighter ones near the states' round-off (1e-16 relative), which no step size "
        "can meet; above 0.1 a tolerance asks for no accuracy (10 % of every state)",
        lo=1e-12, hi=1e-1)
    atol_lift_m: float = _f(1e-9, "integrator absolute tolerance on deflections",
                            lo=1e-15, hi=1e-4)
    max_step_s: float = _f(
        2e-5, "largest integrator step. At least 1e-8 s: nothing an allowed scene has needs "
        "a smaller one (the fastest contact, 2.2e7 rad/s, is resolved at omega h = 0.22), "
        "and a run takes at least run.duration_s / max_step_s steps (1.6e7 for 0.16 s at "
        "1e-8 s, some minutes)", lo=1e-8)
    max_steps: int = _f(
        0, "step budget: a run taking more steps (accepted and rejected) fails with an "
        "error instead of running on with a collapsed step. 0 = automatic: 10 times the "
        "steps the scene should need at most, run.duration_s * max(1 / run.max_step_s, "
        "omega / 1 * max(1, (1e-5 / run.rtol)^(1/3))) with omega the fastest of the highest "
        "kept mode and the contact frequency (rom.transient.simulate.expected_steps; the "
        "shipped scenes take 5-11 % of that figure, a hundredth of the budget). Must allow "
        "run.duration_s / run.max_step_s", lo=0)


@dataclass(frozen=True)
class FidelitySection:
    model: StructuralModel = _f("modal", "structural model")
    retainer: RetainerModel = _f("flexible", "retainer body")
    reed_modes: int = _f(8, "reed modes kept; 0 = all (unreduced finite-element model)", lo=0)
    retainer_modes: int = _f(3, "retainer modes kept; 0 = all", lo=0)
    contact_points: int = _f(24, "contact points along the reed", lo=2, hi=2000)
    mass_flow: MassFlowLaw = _f("nozzle", "mass-flow law: real-gas nozzle with choking, or "
                                "the published alpha*eps*sqrt(2 dp rho0)")
    auto: bool = _f(False, "choose the cheapest model meeting fidelity.auto_tol: a priori "
                    "estimates drop reed modes, the retainer's modes or its flexibility where "
                    "the scene does not need them (this section's values are the finest "
                    "considered), then an a posteriori check against the next finer model "
                    "over the first 10 ms of the surge (rom.auto); needs model = 'modal'")
    auto_tol: float = _f(0.01, "fidelity.auto: relative lift tolerance, the RMS of the lift "
                         "difference at the bore axis against the next finer model over "
                         "that model's maximum lift (CLI: flapper run --tol)",
                         lo=0.0, lo_open=True, hi=0.5)
    bore_gas_inertia: bool = _f(
        False, "modal model with the test rig: the gas column in the bore between chamber "
        "and reed has inertia, so the pressure under the reed is the chamber's minus "
        "(L_eff / A_bore) dmdot/dt, with dmdot/dt the valve flow's rate from the reed's lift "
        "rate (rom.flow.bore_inertia; L_eff = valve.bore_length_m + 0.85 r_bore). A damping of "
        "the reed: about 80 % of the full-FSI reference's damping under the bore "
        "(docs/surge_phases.md); false: the quasi-steady valve at the chamber pressure")
    retainer_superposition: bool = _f(True, "1d model: add the retainer deflection F_p/k_ret "
                                      "to the lift whenever a pressure force acts (as "
                                      "published; fidelity.retainer = rigid also switches "
                                      "it off)")


@dataclass(frozen=True)
class RigidDiskSection:
    """The valve as a rigid disk on a linear spring (``fidelity.model = "rigid_disk"``):
    the body of the OpenFOAM FSI reference (:mod:`rom.cfd.fsi`), whose ROM is
    :mod:`rom.baseline.rigid_disk`."""

    mass_kg: float = _f(1.2405e-4, "mass of the disk (default: the 9 mm x 0.25 mm steel "
                        "reed head, 7800 kg/m3)", lo=0.0, lo_open=True, hi=1.0)
    stiffness_n_m: float = _f(2.0e4, "stiffness of the linear spring on the disk",
                              lo=0.0, lo_open=True, hi=1e9)
    rest_lift_m: float = _f(0.15e-3, "lift at which the spring exerts no force",
                            lo=0.0, hi=2.0e-3)
    min_lift_m: float = _f(2.0e-5, "smallest lift the run may reach (the FSI mesh keeps its "
                           "gap layers only above it): a run going below fails",
                           lo=0.0, lo_open=True, hi=2.0e-3)


@dataclass(frozen=True)
class OutputsSection:
    plots: bool = _f(True, "write PNG plots")
    modal_coordinates: bool = _f(True, "store modal coordinates in the result file")


SECTIONS: dict[str, type] = {
    "valve": ValveSection, "reed": ReedSection, "retainer": RetainerSection,
    "contact": ContactSection, "tables": TablesSection, "gas": GasSection,
    "source": SourceSection, "initial": InitialSection, "run": RunSection,
    "fidelity": FidelitySection, "outputs": OutputsSection, "rigid_disk": RigidDiskSection,
}


