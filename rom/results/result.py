"""The result of one run: time series and run statistics, the same for every model level."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rom.results.energy import EnergyBalance
from rom.scene import Scene


@dataclass(frozen=True)
class Result:
    """Time series of one run (all SI) and run statistics.

    Every model level fills the same fields; modal arrays have zero columns
    where a level has no modes (the 1D model) and the tip lift is NaN where a
    level has no tip (the 1D model).

    Attributes
    ----------
    scene : Scene
        The scene that ran.
    model : str
        ``"modal"`` or ``"1d"``.
    t_s : numpy.ndarray
        Sample times [s]; every series below has this length.
    lift_m, tip_lift_m : numpy.ndarray
        Reed lift at the bore axis and at the tip [m].
    retainer_deflection_m : numpy.ndarray
        Retainer deflection at the bore axis [m].
    p0_pa, dp_pa, line_pressure_pa : numpy.ndarray
        Chamber pressure, pressure difference across the reed, rig line pressure [Pa].
    line_temperature_k, chamber_temperature_k : numpy.ndarray
        The rig's line and chamber gas temperatures [K] (``gas.temperature_k`` without
        a rig).
    mdot_kg_s, mass_kg : numpy.ndarray
        Mass flow through the valve [kg/s] and its time integral [kg].
    seat_force_n, retainer_force_n, fluid_force_n : numpy.ndarray
        Contact forces of seat and retainer on the reed, and the gas force [N].
    seat_contact_points, retainer_contact_points : numpy.ndarray
        The most contact points touching seat / retainer since the previous sample.
    modal_reed, modal_reed_velocity, modal_retainer, modal_retainer_velocity : numpy.ndarray
        Modal coordinates [m] and their rates [m/s], (samples x modes).
    reed_omega_rad_s, retainer_omega_rad_s : numpy.ndarray
        Angular frequencies of the kept modes [rad/s].
    stats : dict
        Integrator counters, penetrations, extrapolations, accepted table mismatches.
    table_sha256 : str
        SHA-256 of the lookup table's content.
    wall_time_s : float
        Time of the integration itself [s] (no set-up, no output).
    energy : EnergyBalance or None
        The energy balance at the samples (:mod:`rom.results.energy`); None where a
        level or a file does not have it.
    """

    scene: Scene
    model: str
    t_s: np.ndarray
    lift_m: np.ndarray
    tip_lift_m: np.ndarray
    retainer_deflection_m: np.ndarray
    p0_pa: np.ndarray
    dp_pa: np.ndarray
    mdot_kg_s: np.ndarray
    mass_kg: np.ndarray
    seat_force_n: np.ndarray
    retainer_force_n: np.ndarray
    fluid_force_n: np.ndarray
    line_pressure_pa: np.ndarray
    #: the rig's gas temperatures (the gas temperature without a rig)
    line_temperature_k: np.ndarray
    chamber_temperature_k: np.ndarray
    #: most contact points touching the seat / retainer since the previous sample
    seat_contact_points: np.ndarray
    retainer_contact_points: np.ndarray
    modal_reed: np.ndarray
    modal_reed_velocity: np.ndarray
    modal_retainer: np.ndarray
    modal_retainer_velocity: np.ndarray
    reed_omega_rad_s: np.ndarray
    retainer_omega_rad_s: np.ndarray
    stats: dict[str, Any] = field(default_factory=dict)
    table_sha256: str = ""
    wall_time_s: float = 0.0
    energy: EnergyBalance | None = None
