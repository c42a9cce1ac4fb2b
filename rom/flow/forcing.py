"""Quasi-steady fluid forcing: lookup table -> modal loads and flow coefficients.

The table gives, at each (lift, dp), the pressure distribution
``p* = (p - p1)/(p0 - p1)`` on the reed. Here it is integrated over the real
reed planform, turned into consistent finite-element loads and projected onto
the mode shapes, once per table point; the kernel then only interpolates. The
projected load is rescaled so that its resultant equals the table's measured
reed force ``c_pv * A_bore * dp`` exactly: the distribution decides *where* the
load acts, the force coefficient *how much* (the scale factors are reported; far
from 1 means the table's force and distribution disagree).

Below the smallest tabulated lift a closed-valve row at lift 0 is added: p* = 1
over the bore, falling linearly to 0 across the seat land, the standard
assumption for a reed resting on its seat.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rom.structure.area import flow_area_m2
from rom.structure.bodies import Structure
from rom.tables.schema import LookupTable

if TYPE_CHECKING:  # building GasTables needs CoolProp; this module must not import it
    from rom.flow.gas_tables import GasTables

N_WIDTH = 64  # Gauss points across the width: a radial p*(r) has kinks there (bore edge)


@dataclass(frozen=True)
class FluidGrids:
    """Arrays the transient kernel interpolates, on a (lift, dp) grid.

    Attributes
    ----------
    lift_grid_m : (nl,) lifts, starting with the closed-valve row at 0
    dp_grid_pa : (nd,) the table's dp levels
    modal_load : (nl, nd, n_modes) modal force per Pa of dp
    force_per_pa : (nl, nd) resultant reed force per Pa of dp, c_pv * A_bore
    cd_nozzle : (nl, nd) mdot / (A_flow * G_nozzle): coefficient of the real-gas nozzle form
    alpha : (nl, nd) incompressible alpha = mdot / (A_flow eps sqrt(2 dp rho0)) of the
        published law (the table's alpha over eps)
    projection_scale : (nl, nd) table force / planform integral of the distribution
    """

    lift_grid_m: np.ndarray
    dp_grid_pa: np.ndarray
    modal_load: np.ndarray
    force_per_pa: np.ndarray
    cd_nozzle: np.ndarray
    alpha: np.ndarray
    projection_scale: np.ndarray

    def mass_flow_coefficient(self, form: str) -> np.ndarray:
        """The coefficient grid of ``fidelity.mass_flow`` = ``form`` ("nozzle": cd_nozzle,
        "published": alpha)."""
        return self.cd_nozzle if form == "nozzle" else self.alpha


def closed_valve_pressure(r_m: np.ndarray, bore_d_m: float, seat_d_m: float) -> np.ndarray:
    """p* of a reed resting on its seat: 1 over the bore, linear to 0 across the land."""
    rb, rs = 0.5 * bore_d_m, 0.5 * seat_d_m
    return np.clip((rs - np.asarray(r_m)) / (rs - rb), 0.0, 1.0)


def line_load_star(structure: Structure, table: LookupTable, p_star: np.ndarray) -> np.ndarray:
    """Load per length per Pa of dp, ``q*(s)``, at the reed mesh Gauss points.

    ``p_star`` is one distribution: (k,) on ``table.s_m`` for a radial table, or
    (k,) / (k, l) along the reed for a ``reed_s`` table.
    """
    _, sg, _ = structure.reed.mesh.gauss_points()
    pf = structure.planform
    half = 0.5 * pf.width_m(sg)
    yg, wg = np.polynomial.legendre.leggauss(N_WIDTH)
    y = half[:, None] * yg[None, :]
    if table.pressure_axis == "radius":
        r = np.hypot(sg[:, None] - pf.bore_axis_s_m, y)
        p = np.interp(r, table.s_m, p_star, right=p_star[-1])
    elif table.y_m is None:
        p = np.interp(sg, table.s_m, p_star)[:, None] * np.ones_like(y)
    else:
        # Sampled on half the width (symmetry plane at y = 0): interpolate in s, then |y|.
        ps = np.array([np.interp(sg, table.s_m, p_star[:, j]) for j in range(len(table.y_m))]).T
        p = np.array([np.interp(np.abs(y[i]), table.y_m, ps[i]) for i in range(len(sg))])
    return (p * wg[None, :]).sum(axis=1) * half


def build_fluid_grids(structure: Structure, table: LookupTable, gas: GasTables) -> FluidGrids:
    """Project every table distribution onto the reed modes (see module docstring)."""
    return fluid_grids_from(structure, table, gas, projected_loads(structure, table))


def projected_loads(structure: Structure, table: LookupTable
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The table's distributions as modal loads: the costly part of the fluid grids.

    It needs no gas properties, so a sweep over the source pressure (whose gas tables
    differ) reuses it (:mod:`rom.sweeps.setup_cache`).

    Returns
    -------
    modal_load, force_per_pa, projection_scale : numpy.ndarray
        As in :class:`FluidGrids`.
    """
    mesh = structure.reed.mesh
    phi = structure.reed.modes.phi
    _, sg, wj = mesh.gauss_points()
    moving = sg >= structure.clamp_end_s_m  # load on the clamped part goes into the clamp
    a_bore = structure.seat.bore_area_m2
    n, m = table.lift_m.size, table.dp_pa.size
    nl = n + 1
    modal = np.zeros((nl, m, phi.shape[1]))
    force = np.zeros((nl, m))
    scale = np.ones((nl, m))
    if table.pressure_axis == "radius":
        closed = closed_valve_pressure(table.s_m, structure.seat.bore_diameter_m,
                                       structure.seat.seat_outer_diameter_m)
    else:
        r = np.abs(table.s_m - structure.planform.bore_axis_s_m)
        closed = closed_valve_pressure(r, structure.seat.bore_diameter_m,
                                       structure.seat.seat_outer_diameter_m)
        if table.y_m is not None:
            rr = np.hypot(r[:, None], table.y_m[None, :])
            closed = closed_valve_pressure(rr, structure.seat.bore_diameter_m,
                                           structure.seat.seat_outer_diameter_m)
    q_closed = line_load_star(structure, table, closed)
    f_closed = mesh.load_vector(np.where(moving, q_closed, 0.0))
    for j in range(m):
        modal[0, j] = phi.T @ f_closed
        force[0, j] = float(np.sum(np.where(moving, q_closed, 0.0) * wj))
    for i in range(n):
        for j in range(m):
            q = np.where(moving, line_load_star(structure, table, table.pressure_star[i, j]), 0.0)
            raw = float(np.sum(q * wj))
            target = float(table.c_pv[i, j]) * a_bore
            s = target / raw if raw != 0.0 else 1.0
            scale[i + 1, j] = s
            modal[i + 1, j] = s * (phi.T @ mesh.load_vector(q))
            force[i + 1, j] = target
    return modal, force, scale


def fluid_grids_from(structure: Structure, table: LookupTable, gas: GasTables,
                     loads: tuple[np.ndarray, np.ndarray, np.ndarray]) -> FluidGrids:
    """The fluid grids from :func:`projected_loads` and the gas tables' flow coefficients.

    Parameters
    ----------
    structure, table, gas
        As for :func:`build_fluid_grids`.
    loads : tuple of numpy.ndarray
        :func:`projected_loads` of ``structure`` and ``table``.
    """
    modal, force, scale = loads
    a_bore = structure.seat.bore_area_m2
    m = table.dp_pa.size
    # The coefficient of each mass-flow law, rebuilt from the table's raw mass flow, so
    # that both laws give the CFD's mass flow at the table's points. The published law,
    # alpha * eps * sqrt(2 dp rho0), takes the incompressible alpha = mdot / (A eps
    # sqrt(2 dp rho0)): the table's own alpha, mdot / (A sqrt(2 dp rho0)), already holds
    # the compressibility, and multiplying it by eps again counted it twice.
    a_flow = np.asarray(flow_area_m2(table.lift_m, table.bore_diameter_m, a_bore))
    p0 = table.p1_pa + table.dp_pa
    p1 = np.full((1, m), table.p1_pa)
    cd = table.mdot_kg_s / (a_flow[:, None] * gas.flux(p0[None, :], p1, form="nozzle"))
    cd = np.vstack([cd[:1], cd])
    alpha = table.mdot_kg_s / (a_flow[:, None] * gas.flux(p0[None, :], p1, form="published"))
    alpha = np.vstack([alpha[:1], alpha])
    lift = np.concatenate([[0.0], table.lift_m])
    return FluidGrids(lift, np.asarray(table.dp_pa, float), modal, force, cd, alpha, scale)
