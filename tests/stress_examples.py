"""Scenes the stress campaigns found failing, pinned as ``@example`` of
tests/test_stress.py (each with its cause and fix).

Since run.output_interval_s must divide run.duration_s (rom.scene.model), seven
examples keep their drawn interval and end at their last whole interval (duration =
floor(duration / interval) x interval): the samples they had, the same sample times."""

from __future__ import annotations

from typing import Any

# contact.restitution = 5e-324 (allowed then: > 0) crashed with scipy's ValueError
# (the damping factor 1/e overflows): the key's range is now 0.05 ... 1 (SceneError).
RESTITUTION_SUBNORMAL: dict[str, Any] = {'base': 'discharge-surge',
 'set': {'outputs.plots': False,
         'reed.thickness_m': 0.0003835630229921468,
         'reed.coating_mass_ratio': 1.7769587726769824,
         'reed.damping_ratio': 0.7137133616396715,
         'reed.clamp_effective_length_m': 0.004311265436778137,
         'retainer.youngs_modulus_pa': 644952155736.1134,
         'retainer.density_kg_m3': 100.0,
         'retainer.elements': 28,
         'contact.stiffness_n_m25': 20648723808.472122,
         'contact.restitution': 5e-324,
         'contact.penetration_tolerance_m': 9.39498221231633e-05,
         'tables.extrapolate': True,
         'source.surge_dp_max_pa': 0.0,
         'source.surge_start_s': 0.00010031329855005536,
         'source.surge_rise_s': 0.0001,
         'source.surge_hold_s': 0.0006766687034171227,
         'source.surge_fall_s': 0.00013577153788682728,
         'initial.bore_lift_m': -0.0001060883098932357,
         'run.duration_s': 0.0009984748317285988,
         'run.output_interval_s': 7.621945280370983e-06,
         'run.rtol': 0.001,
         'run.max_step_s': 7.621945280370983e-06,
         'fidelity.reed_modes': 9,
         'fidelity.retainer_modes': 1,
         'fidelity.contact_points': 21,
         'fidelity.retainer': 'rigid'},
 'csv': None}

# A reed resting on its seat without load stored 1e-20 J of integrator noise and warned
# of an energy residual 95 times that (1e-18 J): a false warning. The residual's scale
# now has a floor, the energy of a state error at run.atol_lift_m
# (rom.transient.simulate.energy_resolution_j).
RESTING_NOISE_ENERGY: dict[str, Any] = {'base': 'discharge-surge',
 'set': {'outputs.plots': False,
         'reed.thickness_m': 0.00012541269118774816,
         'reed.youngs_modulus_pa': 23231151884.719967,
         'reed.density_kg_m3': 533.816600580074,
         'reed.coating_mass_ratio': 0.5017863424335741,
         'reed.damping_ratio': 6.103515625e-05,
         'reed.clamp_effective_length_m': 0.0006531393818644739,
         'retainer.present': False,
         'tables.extrapolate': True,
         'source.surge_dp_max_pa': 0.0,
         'source.surge_start_s': 0.008084798109410006,
         'source.surge_rise_s': 0.01,
         'source.surge_hold_s': 5.960464477539063e-08,
         'source.surge_fall_s': 0.0021986811964240633,
         'run.duration_s': 0.02865682291167959,
         'run.output_interval_s': 0.0013025828596217996,
         'run.rtol': 1.7391499537278184e-09,
         'run.atol_lift_m': 2.0904986901585758e-10,
         'run.max_step_s': 0.0005473865290283706,
         'fidelity.reed_modes': 10,
         'fidelity.retainer_modes': 4,
         'fidelity.contact_points': 19,
         'fidelity.retainer': 'rigid'},
 'csv': None}

# zeta = 0.98 on a short free reed decaying in 8 steps of 0.9 ms: the damping
# quadrature's limit then (rom.results.energy), residual 1.6e-2; fixed by the exact
# dissipation of modes rung over a step (rom.transient.damping_energy): 1.7e-6. Its clamp
# was 5e-324 m, refused since (CLAMP_TINY below): now rigid, so that it runs.
HEAVY_DAMPING_LONG_STEPS: dict[str, Any] = {'base': 'free-oscillation',
 'set': {'outputs.plots': False,
         'valve.bore_diameter_m': 0.006467874028787072,
         'valve.seat_outer_diameter_m': 0.007498797477910354,
         'reed.head_diameter_m': 0.00797306230793093,
         'reed.neck_width_m': 0.0016916152612711098,
         'reed.free_length_m': 0.00807289475976584,
         'retainer.land_length_m': 0.0003169648668451975,
         'tables.accept_mismatch': True,
         'reed.thickness_m': 0.00018874722043264654,
         'reed.coating_mass_ratio': 0.22047547022957398,
         'reed.damping_ratio': 0.9802957784104604,
         'reed.clamp_effective_length_m': 0.0,
         'contact.restitution': 0.9601339764062253,
         'contact.penetration_tolerance_m': 3.994773093452261e-05,
         'tables.extrapolate': False,
         'initial.bore_velocity_m_s': -3.391465900321353e-98,
         'run.duration_s': 0.0009804445577872775,
         'run.output_interval_s': 2.9710441145069017e-05,
         'run.rtol': 4.146115419016624e-05,
         'run.max_step_s': 0.0008796118479365953,
         'fidelity.contact_points': 71},
 'csv': None}

# reed.clamp_effective_length_m = 1.8e-36 m (allowed then: any >= 0) gave all-zero modes and a
# ZeroDivisionError in the assembly: now 0 or >= 1e-3 x reed.free_length_m (SceneError).
CLAMP_TINY: dict[str, Any] = {'base': 'discharge-surge',
 'set': {'outputs.plots': False,
         'reed.clamp_effective_length_m': 1.7926973684144413e-36,
         'retainer.present': False,
         'contact.stiffness_n_m25': 1299201605840.4622,
         'contact.restitution': 0.2094347296443822,
         'contact.penetration_tolerance_m': 1.2063953232674058e-06,
         'contact.seat': False,
         'tables.extrapolate': True,
         'source.surge_dp_max_pa': 0.0,
         'source.surge_start_s': 0.0011079711333505957,
         'source.surge_rise_s': 0.00018800011523984858,
         'source.surge_hold_s': 0.003469130414618805,
         'source.surge_fall_s': 0.00425031736692043,
         'initial.bore_lift_m': 0.00021427089027356377,
         'run.duration_s': 0.005391698331702434,
         'run.output_interval_s': 6.656417693459795e-05,
         'run.rtol': 0.0007207530325040256,
         'run.atol_lift_m': 7.31531903912318e-13,
         'run.max_step_s': 1.6158589608779116e-06,
         'fidelity.reed_modes': 4,
         'fidelity.retainer_modes': 3},
 'csv': None}

# reed.elements = 2000 (allowed then) gave a rigid-clamped first mode of 446 Hz against
# 400 (round-off): reed.elements <= 240, retainer.elements <= 96 (SceneError).
ELEMENTS_ROUNDOFF: dict[str, Any] = {'base': 'free-oscillation',
 'set': {'outputs.plots': False,
         'reed.elements': 2000,
         'run.duration_s': 0.005,
         'run.rtol': 1e-05},
 'csv': None}
# The 1D model's load sweep with a 4-element reed lying on a 50 um retainer over the bore
# station: ZeroDivisionError in rom.structure.statics.tangent_modes (bore compliance 0):
# the bore stiffness is now unbounded there (math.inf).
HELD_AT_BORE_1D: dict[str, Any] = {'base': 'discharge-surge',
 'set': {'outputs.plots': False,
         'reed.youngs_modulus_pa': 1000000000.0,
         'reed.density_kg_m3': 100.0,
         'reed.elements': 4,
         'retainer.lift_at_bore_m': 4.9999999999999996e-05,
         'retainer.profile_exponent': 1.0,
         'retainer.width_m': 0.0020000000000000005,
         'retainer.youngs_modulus_pa': 1000000000.0,
         'retainer.density_kg_m3': 100.0,
         'retainer.elements': 4,
         'contact.seat': False,
         'contact.squeeze_film': False,
         'gas.fluid': 'Nitrogen',
         'gas.temperature_k': 200.0,
         'gas.ambient_pressure_pa': 20000.000000000004,
         'tables.accept_mismatch': True,
         'tables.extrapolate': False,
         'source.surge_dp_max_pa': 4999.999999999999,
         'source.surge_start_s': 0.0,
         'source.surge_rise_s': 0.000122604007603162,
         'source.surge_hold_s': 0.0,
         'source.surge_fall_s': 0.0001,
         'run.duration_s': 0.00037840339624943336,
         'run.output_interval_s': 1.8920169812471685e-08,
         'run.rtol': 1.8920169812471685e-08,
         'fidelity.model': '1d'},
 'csv': None}

# R134a at 200 K (saturation 6.3 kPa) under 1 bar: the gas tables' ValueError crashed
# the run; rom.transient.inputs.scene_gas_tables now raises SceneError naming gas.fluid,
# gas.temperature_k and the pressures (ci profile, shrunk).
CONDENSING_GAS: dict[str, Any] = {'base': 'free-oscillation',
 'set': {'outputs.plots': False,
         'reed.youngs_modulus_pa': 1000000000.0,
         'reed.density_kg_m3': 100.0,
         'reed.elements': 4,
         'retainer.youngs_modulus_pa': 1000000000.0,
         'retainer.density_kg_m3': 100.0,
         'retainer.elements': 4,
         'contact.seat': False,
         'contact.squeeze_film': False,
         'gas.fluid': 'R134a',
         'gas.temperature_k': 200.0,
         'gas.ambient_pressure_pa': 100000.0,
         'tables.accept_mismatch': True,
         'tables.extrapolate': False,
         'run.duration_s': 0.005,
         'run.output_interval_s': 0.001,
         'run.rtol': 0.01,
         'fidelity.model': '1d'},
 'csv': None}

# The 1D model's static load sweep did not converge (4 reed and 4 retainer elements, a
# 1e9 Pa retainer) and raised a bare RuntimeError: now SolveFailed naming the keys.
STATIC_CONTACT_CYCLES: dict[str, Any] = {'base': 'discharge-surge',
 'set': {'outputs.plots': False,
         'reed.coating_mass_ratio': 1.6347311001262717,
         'reed.damping_ratio': 0.0,
         'reed.elements': 4,
         'retainer.youngs_modulus_pa': 1000000000.0,
         'retainer.density_kg_m3': 100.0,
         'retainer.elements': 4,
         'contact.restitution': 0.05,
         'contact.penetration_tolerance_m': 1e-06,
         'tables.extrapolate': True,
         'source.surge_dp_max_pa': 4999.999999999999,
         'source.surge_start_s': 0.0,
         'source.surge_rise_s': 0.0001,
         'source.surge_hold_s': 0.0,
         'source.surge_fall_s': 0.0001,
         'run.duration_s': 0.00038704,
         'run.output_interval_s': 1e-08,
         'run.rtol': 1e-09,
         'run.atol_lift_m': 1e-13,
         'fidelity.model': '1d'},
 'csv': None}

# A 1D run whose largest lift (6.7 nm) is a few run.atol_lift_m (1 nm): the energy
# balance resolves only 2 atol / x_max of itself (residual 1.8 %, found by the ci profile
# after the 1D model gained its energy balance).
TINY_LIFT_1D: dict[str, Any] = {'base': 'discharge-60bar',
 'set': {'outputs.plots': False, 'reed.youngs_modulus_pa': 1e9, 'reed.density_kg_m3': 100.0,
         'reed.elements': 4, 'retainer.present': False, 'contact.seat': False,
         'contact.squeeze_film': False, 'gas.fluid': 'Nitrogen', 'gas.temperature_k': 200.0,
         'gas.ambient_pressure_pa': 20000.000000000004, 'tables.accept_mismatch': True,
         'tables.extrapolate': False, 'source.test_pressure_bar': 1.0,
         'source.solenoid_open_s': 0.0, 'run.duration_s': 0.0001,
         'run.output_interval_s': 1e-08, 'run.rtol': 0.0001, 'fidelity.model': '1d'},
 'csv': None}

# A 0.2 ms surge of 0.05 bar on the 1D model, sampled once a second: its two samples
# stored 2e-30 J while the gas did 2.1e-7 J of work between them, and the residual
# (1.5e-11 J) was 7e18 of the largest sampled stored energy. Fixed: the scale is the largest
# stored energy at the model's own steps too (EnergyBalance.stored_peak_j): 7e-5.
SPARSE_SAMPLES_1D: dict[str, Any] = {'base': 'discharge-surge',
 'set': {'outputs.plots': False,
         'reed.coating_mass_ratio': 1.192092896e-07,
         'reed.damping_ratio': 0.01150643286589559,
         'retainer.present': False,
         'contact.restitution': 0.05,
         'contact.penetration_tolerance_m': 1e-06,
         'contact.seat': False,
         'contact.squeeze_film': False,
         'gas.fluid': 'Nitrogen',
         'gas.temperature_k': 200.0,
         'gas.ambient_pressure_pa': 20000.000000000004,
         'tables.accept_mismatch': True,
         'tables.extrapolate': True,
         'source.surge_dp_max_pa': 4999.999999999999,
         'source.surge_start_s': 0.0,
         'source.surge_rise_s': 0.0001,
         'source.surge_hold_s': 0.0,
         'source.surge_fall_s': 0.0001,
         'run.duration_s': 1.0,
         'run.output_interval_s': 1.0,
         'run.rtol': 1e-09,
         'fidelity.model': '1d'},
 'csv': None}

# An undamped reed thrown at 32 m/s against a rigid retainer 0.128 mm away, sampled every
# 12 ms (the run now ends at its second sample, 12.2 ms): its sampled max lifts at
# rtol and rtol/10 differed by 2.34e-9 m, 9 % beyond the sum of the runs' local estimates
# (2.15e-9 m); the impacts amplify errors (propagated estimate 2.8e-4 m). Now judged
# against the propagated estimates (test_stress, 'Convergence').
AMPLIFIED_THROWN_REED: dict[str, Any] = {'base': 'discharge-60bar',
 'set': {'outputs.plots': False,
         'valve.bore_diameter_m': 0.009999769744141627,
         'valve.seat_outer_diameter_m': 0.01739134414488795,
         'reed.head_diameter_m': 0.02608701621733192,
         'reed.neck_width_m': 0.023828942704885267,
         'reed.free_length_m': 0.02983694222390497,
         'retainer.land_length_m': 0.008097762042795031,
         'tables.accept_mismatch': True,
         'reed.thickness_m': 0.00013241753081318251,
         'reed.youngs_modulus_pa': 9759994341.59148,
         'reed.density_kg_m3': 10000.0,
         'reed.coating_mass_ratio': 0.0,
         'reed.damping_ratio': 0.0,
         'retainer.lift_at_bore_m': 0.0001284822765270185,
         'retainer.profile_exponent': 3.052959564009724,
         'retainer.width_m': 0.0026145595948823567,
         'retainer.stiffness_n_m': 986521.4144719176,
         'retainer.damping_ratio': 0.25086450397415244,
         'tables.extrapolate': True,
         'source.test_pressure_bar': 1.0,
         'source.solenoid_open_s': 0.002512093991284528,
         'source.chamber_volume_m3': 1.0862594851855726e-06,
         'source.solenoid_area_m2': 1e-05,
         'initial.bore_velocity_m_s': 32.17744303773881,
         'run.duration_s': 0.012155987316287637,
         'run.output_interval_s': 0.012155987316287637,
         'run.rtol': 9.205009760924198e-05,
         'run.atol_lift_m': 3.4678236747379715e-13,
         'fidelity.contact_points': 36,
         'fidelity.retainer': 'rigid'},
 'csv': None}


# The 1D model took one Radau step over a 0.13 ms run (its step limit, 10 run.max_step_s,
# was longer than the run): the samples are that step's dense output, which no error
# estimate checks, and the energy balance at them was 37 % off the peak stored energy
# (lift resolution 9 %). The 1D model now cuts a run into at least 20 steps
# (rom.baseline.steps1d.MIN_STEPS): residual 1.5e-5. Seed-11 campaign.
ONE_STEP_1D: dict[str, Any] = {'base': 'discharge-60bar',
 'set': {'outputs.plots': False,
         'reed.youngs_modulus_pa': 5354156931.31442,
         'reed.density_kg_m3': 9114.670821565447,
         'reed.elements': 13,
         'retainer.lift_at_bore_m': 0.0015713504642916472,
         'retainer.profile_exponent': 2.874056629453772,
         'retainer.width_m': 0.003651952774678171,
         'retainer.stiffness_n_m': 1935.0665045304008,
         'retainer.damping_ratio': 0.3333333333333333,
         'contact.seat': False,
         'contact.squeeze_film': False,
         'gas.fluid': 'Nitrogen',
         'gas.temperature_k': 200.0,
         'gas.ambient_pressure_pa': 20000.000000000004,
         'tables.accept_mismatch': True,
         'tables.extrapolate': False,
         'source.test_pressure_bar': 1.0000957216208812,
         'source.solenoid_open_s': 0.0,
         'run.duration_s': 0.00013081,
         'run.output_interval_s': 1e-08,
         'run.rtol': 1e-09,
         'fidelity.model': '1d'},
 'csv': None}
