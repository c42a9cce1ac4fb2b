"""The test rig's line and chamber for the 1D model (Python, scipy Radau).

The same formulas as the compiled kernel (:mod:`rom.transient.rig_kernel`):
:func:`rom.sources.rig.energy_rates`, :func:`rom.sources.rig.flux_scale` and the
equation-of-state table :mod:`rom.flow.volume_gas`. The 1D model's state holds the
rig at ``y[2:7] = m_line, m_chamber, m_out, U_line, U_chamber``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rom.flow.gas_tables import GasTables
from rom.flow.volume_gas import volume_state
from rom.scene import Scene
from rom.sources.rig import energy_rates, flux_scale, solenoid_opening, test_pressure_abs_pa
from rom.transient.inputs import RigState, initial_rig_state, scene_volume_gas


@dataclass
class Rig1D:
    """The rig of one scene: its states from ``y`` and their rates.

    ``outside`` keeps the largest excursion of a state beyond its table since it was
    last reset (the caller judges it on the solution's samples, not on trial stages).
    """

    scene: Scene
    gas: GasTables
    vg: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] = field(init=False)
    r0: RigState = field(init=False)
    outside: float = 0.0

    def __post_init__(self) -> None:
        self.vg = scene_volume_gas(self.scene).arrays()
        self.r0 = initial_rig_state(self.scene)

    def initial(self) -> list[float]:
        """``m_line, m_chamber, m_out, U_line, U_chamber`` at t = 0."""
        r0 = self.r0
        return [r0.m_line_kg, r0.m_chamber_kg, 0.0, r0.u_line_j, r0.u_chamber_j]

    def states(self, y: np.ndarray) -> tuple[float, float, float, float]:
        """``p_line, T_line, p0, T_chamber`` from the rig's masses and energies."""
        s = self.scene.source
        p_l, t_l, o_l = volume_state(*self.vg, y[2] / s.line_volume_m3, y[5] / y[2])
        p_c, t_c, o_c = volume_state(*self.vg, y[3] / s.chamber_volume_m3, y[6] / y[3])
        self.outside = max(self.outside, o_l + o_c)
        return p_l, t_l, p_c, t_c

    def chamber_flux_scale(self, y: np.ndarray, p0: float) -> float:
        """:func:`rom.sources.rig.flux_scale` of the chamber's gas."""
        return flux_scale(y[3] / self.scene.source.chamber_volume_m3, float(self.gas.density(p0)))

    def rates(self, t: float, y: np.ndarray, p_l: float, t_l: float, p_c: float, t_c: float,
              mdot: float) -> tuple[float, float, float, float]:
        """``dm_line, dU_line, dm_chamber, dU_chamber`` [kg/s, W]."""
        s, gas, r0 = self.scene.source, self.gas, self.r0
        t_ref = self.scene.gas.temperature_k
        p_test = test_pressure_abs_pa(self.scene)
        rho_l, rho_c = y[2] / s.line_volume_m3, y[3] / s.chamber_volume_m3
        m_dec = s.decompression_area_m2 * float(gas.flux(p_test, p_l))
        if p_l > p_test:  # the supply is at the reference temperature
            m_dec *= flux_scale(rho_l, float(gas.density(p_l)))
        m_sol = (s.solenoid_area_m2 * solenoid_opening(t, s.solenoid_open_s,
                                                       s.solenoid_duration_s, s.solenoid_ramp_s)
                 * float(gas.flux(p_l, p_c))
                 * (flux_scale(rho_l, float(gas.density(p_l))) if p_l >= p_c
                    else flux_scale(rho_c, float(gas.density(p_c)))))
        h_l = (y[5] + p_l * s.line_volume_m3) / y[2]
        h_c = (y[6] + p_c * s.chamber_volume_m3) / y[3]
        return energy_rates(m_dec, m_sol, mdot, r0.h_supply_j_kg, h_l, h_c, r0.h_ambient_j_kg,
                            s.line_heat_transfer_w_k * (t_ref - t_l),
                            s.chamber_heat_transfer_w_k * (t_ref - t_c))
