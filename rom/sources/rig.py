"""The nitrogen test rig: supply, orifices, solenoid opening, mass and energy balance.

A supply held at the test pressure and the gas temperature by the decompression
valve (an effective orifice), a line volume, the solenoid valve (an orifice of
fixed area that opens in ``solenoid_ramp_s`` from ``solenoid_open_s`` and closes
``solenoid_duration_s`` later), the valve chamber, the reed valve and ambient.
Line and chamber are open systems with a mass and an energy balance
(:func:`energy_rates`): adiabatic by default, or with a wall heat flow
``UA (T_wall - T)`` (``source.line_heat_transfer_w_k``,
``source.chamber_heat_transfer_w_k``), real-gas states from CoolProp
(:mod:`rom.flow.volume_gas`). The thermal time constant of the gas in a small
line, ``rho c_p / (h A / V)``, is of order a second for laminar convection in a
4 mm tube, against a blowdown of about 30 ms: adiabatic is the limit that holds.
Throttling in both valves is what keeps the chamber far below the test pressure;
the line empties (and cools) during the surge, so the chamber pressure peaks and
falls while the solenoid is still open, and a higher test pressure stores more
gas, so the open period grows with it. After the solenoid closes the chamber
empties through the reed valve.

The transient kernel integrates the rig's volumes itself; this module holds the
rig's formulas so that the kernel, the 1D model and the calibration share them.
"""

from __future__ import annotations

import numpy as np

from rom.scene import Scene


def test_pressure_abs_pa(scene: Scene) -> float:
    """Absolute supply pressure [Pa]: the test pressure is a gauge reading."""
    return scene.gas.ambient_pressure_pa + scene.source.test_pressure_bar * 1e5


def flux_scale(rho_up: float, rho_ref: float) -> float:
    """Factor from the tabulated mass flux to that of the actual upstream state [-].

    The flux tables are real-gas nozzle fluxes from stagnation ``(p_up, T_ref)``
    (``gas.temperature_k``). At the same pressures and another upstream temperature
    the flux scales as ``sqrt(rho_up / rho_ref)``, the square root of the ratio of
    the actual upstream density to that at ``(p_up, T_ref)``: exact for an ideal gas
    (``G = sqrt(p_up rho_up) f(p_down / p_up, kappa)``), and for nitrogen within
    2.5 % of CoolProp's isentropic nozzle at the states of
    ``tests/test_physics_rig.py`` (120 bar at 250-293 K, 80 bar at 200 K, 50 bar and
    less at 150-400 K: the states a blowdown from room temperature passes), where the
    ideal-gas ``sqrt(T_ref / T_up)`` is 20 % off at 50 bar and 150 K. Not a bound off
    that path: at 120 bar it is 5 % off at 200 K and 35 % at 150 K.
    """
    return np.sqrt(rho_up / rho_ref)


def energy_rates(m_dec: float, m_sol: float, mdot: float, h_sup: float, h_line: float,
                 h_ch: float, h_amb: float, q_line_w: float, q_ch_w: float
                 ) -> tuple[float, float, float, float]:
    """Mass and energy balance of the rig's line and chamber (open systems, one formula).

    ``dm/dt`` is inflow minus outflow; ``dU/dt`` is the stagnation enthalpy carried in
    minus that carried out plus the heat from the walls (no shaft work; the gas
    velocity in the volumes is small, so stagnation and static enthalpy agree). Each
    flow carries the enthalpy of the volume it leaves: the supply's ``h_sup`` into
    the line, the line's into the chamber (the chamber's when the solenoid flow
    reverses), the chamber's to ambient (ambient gas ``h_amb`` on backflow).
    Plain scalar code so that numba compiles the same function for the kernel.

    Parameters
    ----------
    m_dec, m_sol, mdot : float
        Mass flows [kg/s] through the decompression valve (supply -> line), the
        solenoid (line -> chamber) and the reed valve (chamber -> ambient).
    h_sup, h_line, h_ch, h_amb : float
        Specific enthalpies [J/kg] of supply, line, chamber and ambient gas.
    q_line_w, q_ch_w : float
        Heat flow from the walls into line and chamber [W].

    Returns
    -------
    dm_line, du_line, dm_ch, du_ch : float
        [kg/s] and [W].
    """
    h_dec = h_sup if m_dec > 0.0 else h_line
    h_s = h_line if m_sol > 0.0 else h_ch
    h_v = h_ch if mdot > 0.0 else h_amb
    return (m_dec - m_sol, m_dec * h_dec - m_sol * h_s + q_line_w,
            m_sol - mdot, m_sol * h_s - mdot * h_v + q_ch_w)


def solenoid_opening(t_s: float, open_s: float, duration_s: float, ramp_s: float) -> float:
    """Opening fraction of the solenoid at ``t_s`` [-], 0 (shut) to 1 (open).

    sin^2 ramps of ``ramp_s`` at opening and closing, so the forcing stays smooth
    (C1) for the explicit integrator. Plain numpy on scalars so that numba can
    compile the same function for the kernel (:mod:`rom.transient.kernel`).

    Parameters
    ----------
    t_s : float
        Time [s].
    open_s : float
        Time the solenoid starts to open [s].
    duration_s : float
        Time from the start of opening to the start of closing [s].
    ramp_s : float
        Opening (and closing) time [s], > 0.
    """
    if t_s <= open_s or t_s >= open_s + duration_s + ramp_s:
        return 0.0
    if t_s < open_s + ramp_s:
        return np.sin(0.5 * np.pi * (t_s - open_s) / ramp_s) ** 2
    if t_s <= open_s + duration_s:
        return 1.0
    return np.cos(0.5 * np.pi * (t_s - open_s - duration_s) / ramp_s) ** 2
