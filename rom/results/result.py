"""The result of one run: time series and run statistics, the same for every model level."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rom.scene import Scene


@dataclass(frozen=True)
class Result:
    """Time series of one run (all SI) and run statistics.

    Every model level fills the same fields; modal arrays have zero columns
    where a level has no modes (the 1D model) and the tip lift is NaN where a
    level has no tip (the 1D model).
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
