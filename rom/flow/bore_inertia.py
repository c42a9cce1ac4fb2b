"""The gas column in the bore: its inertia between the chamber and the reed.

The steady tables give the valve's force and flow at the pressure just upstream of the
gap. Between the chamber and the gap lies the bore, a gas column of length ``L`` and
area ``A_b``; accelerating it takes a pressure difference (the momentum balance of an
incompressible column, its density held over the column)

    p_chamber - p_bore = (L_eff / A_b) dmdot/dt,

with ``L_eff = L + 0.85 r_b``, the end correction of a flanged opening into the
chamber (Kinsler, Frey, Coppens, Sanders, Fundamentals of Acoustics, 4th ed., 2000,
sec. 10.8). The reed and the valve then see ``p_bore`` instead of the chamber's
pressure. ``dmdot/dt`` is taken as ``(dmdot/dx) dx/dt``, the flow's change with the
reed's lift rate at the bore axis (:func:`load_dp`): the part that the reed's own
motion drives, a damping of the reed (docs/surge_phases.md). Left out, and why:

- The column's acceleration by the chamber's own pressure change, ``(dmdot/ddp)
  ddp/dt``: over the 60 bar opening the whole inertial pressure is at most 3 % of dp
  (tools/surge_estimates.py), and in an oscillation this part is smaller than the
  lift-rate part by ``1 / (omega R C)``, about 0.03 at 750 Hz (R the valve's
  resistance, C the chamber's compliance).
- The lag of the flow behind the bore pressure, ``tau = L_eff / A_b * dmdot/ddp``,
  some 10 us against reed periods of 0.3-1.4 ms.
- Compressibility of the column: its quarter-wave mode, ``c / (4 L_eff)`` (11.5 kHz at
  7.6 mm), lies far above the reed's 0.7-3.3 kHz, so a lumped column holds.
- The gap's own inertia (radial flow between bore and seat edge): its pressure acts on
  the seat land with a distribution the steady tables do not give.

Plain scalar functions, compiled by the kernel as they are.
"""

from __future__ import annotations

import math

#: end correction of a flanged pipe opening, in bore radii (Kinsler et al., sec. 10.8)
END_CORRECTION_RADII = 0.85


def inertia_length_per_area_1_m(bore_length_m: float, bore_diameter_m: float) -> float:
    """``L_eff / A_b`` [1/m]: the column's inertance times its density.

    Parameters
    ----------
    bore_length_m, bore_diameter_m : float
        Length and diameter of the bore [m].
    """
    r = 0.5 * bore_diameter_m
    return (bore_length_m + END_CORRECTION_RADII * r) / (math.pi * r * r)


def load_dp(dp_pa: float, length_per_area_1_m: float, dmdot_dlift_kg_s_m: float,
            lift_rate_m_s: float) -> float:
    """The dp that loads the reed and drives the valve flow, ``p_bore - p1`` [Pa].

    Parameters
    ----------
    dp_pa : float
        Chamber minus ambient pressure [Pa].
    length_per_area_1_m : float
        :func:`inertia_length_per_area_1_m` (0: no column).
    dmdot_dlift_kg_s_m : float
        Slope of the valve's mass flow in the bore-axis lift at the chamber's dp [kg/(s m)].
    lift_rate_m_s : float
        The bore-axis lift rate [m/s].
    """
    return dp_pa - length_per_area_1_m * dmdot_dlift_kg_s_m * lift_rate_m_s
