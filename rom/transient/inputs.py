"""What every model level reads beyond the scene file, checked before a run.

The modal ROM (:mod:`rom.transient.assembly`) and the 1D baseline
(:mod:`rom.baseline.model1d`) both start from :func:`check_scene_resources`: it
checks the scene against the fluid's equation of state, the reed mesh, the
lookup table and the source's pressure range, and returns the table it read. It
runs nothing (no gas tables, no modes, no integration), so the CLI can call it
before announcing a run. :func:`scene_gas_tables` builds the gas tables both
models use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rom.scene import Scene, SceneError
from rom.sources.arrays import max_source_pressure_pa
from rom.sources.prescribed import prescribed_csv_path, read_pressure_csv
from rom.sources.rig import test_pressure_abs_pa
from rom.structure.bodies import reed_system, retainer_mesh
from rom.tables.table_file import LookupTable, read_table

if TYPE_CHECKING:  # CoolProp and numba come with it: imported only when tables are built
    from rom.flow.gas_tables import GasTables
    from rom.flow.volume_gas import VolumeGas

GEOMETRY_RTOL = 1e-9
"""Relative tolerance on table vs scene geometry: tables record the scene's floats
as they were (JSON round-trips a float exactly), so only round-off may differ."""
STATE_RTOL = 1e-6
"""Relative tolerance on table vs scene temperature and back pressure (stored as
float64 attributes, not rounded)."""


@dataclass(frozen=True)
class SceneResources:
    """What :func:`check_scene_resources` read and accepted.

    Attributes
    ----------
    table : LookupTable
        The scene's lookup table (``tables.file``).
    table_mismatches : tuple of str
        Table/scene differences accepted because ``tables.accept_mismatch`` is
        true (empty otherwise: a mismatch is then an error).
    """

    table: LookupTable
    table_mismatches: tuple[str, ...]


def same_fluid(a: str, b: str) -> bool:
    """Whether two fluid names name the same CoolProp fluid (``"N2"`` is ``"Nitrogen"``).

    Names CoolProp does not know are compared as they are written.
    """
    from rom.flow.eos_cache import canonical_name

    if a == b:
        return True
    try:
        return canonical_name(a) == canonical_name(b)
    except ValueError:
        return False


def table_scene_mismatches(scene: Scene, table: LookupTable) -> list[str]:
    """Differences between what the table was computed for and the scene.

    Compared: gas (fluid by its canonical CoolProp name, :func:`same_fluid`;
    temperature, back pressure) and the
    valve geometry the CFD saw (bore, seat outer diameter, reed head diameter),
    with :data:`GEOMETRY_RTOL` and :data:`STATE_RTOL`. A geometry key the table does
    not record (``reed_head_diameter_m`` is optional in the table schema) is not
    compared.

    Returns
    -------
    list of str
        One sentence per differing field, naming the scene key and both values;
        empty when the table belongs to the scene.
    """
    where = f"tables.file = '{scene.tables.file}'"
    out = []
    if not same_fluid(table.gas, scene.gas.fluid):
        out.append(f"{where} was made for gas {table.gas!r}, the scene has "
                   f"gas.fluid = {scene.gas.fluid!r}")
    g = table.geometry
    for table_key, scene_key, scene_value, rtol in (
            ("T0_K", "gas.temperature_k", scene.gas.temperature_k, STATE_RTOL),
            ("p1_pa", "gas.ambient_pressure_pa", scene.gas.ambient_pressure_pa, STATE_RTOL),
            ("bore_diameter_m", "valve.bore_diameter_m", scene.valve.bore_diameter_m,
             GEOMETRY_RTOL),
            ("seat_outer_diameter_m", "valve.seat_outer_diameter_m",
             scene.valve.seat_outer_diameter_m, GEOMETRY_RTOL),
            ("reed_head_diameter_m", "reed.head_diameter_m", scene.reed.head_diameter_m,
             GEOMETRY_RTOL)):
        if table_key in ("T0_K", "p1_pa"):
            recorded = getattr(table, table_key)
        elif table_key in g:
            recorded = g[table_key]
        else:
            continue
        if not math.isclose(float(recorded), scene_value, rel_tol=rtol, abs_tol=0.0):
            out.append(f"{where} was made for {table_key} = {float(recorded)!r}, the scene "
                       f"has {scene_key} = {scene_value!r} (relative tolerance {rtol:g})")
    return out


def load_scene_table(scene: Scene) -> LookupTable:
    """Read the scene's table and refuse it if it was made for another valve or gas.

    Raises
    ------
    SceneError
        The table differs from the scene (see :func:`table_scene_mismatches`) and
        the scene does not set ``tables.accept_mismatch = true``.
    TableError
        The file is missing or not a valid table.
    """
    table = read_table(scene.tables_path())
    mismatches = table_scene_mismatches(scene, table)
    if mismatches and not scene.tables.accept_mismatch:
        raise SceneError("; ".join(mismatches) + ": use a table of this valve and gas, or "
                         "set tables.accept_mismatch = true to run with it anyway")
    return table


def _check_fluid(scene: Scene) -> float:
    """Check ``gas.fluid`` and ``gas.temperature_k``; return the EOS's highest pressure."""
    from rom.flow.eos_cache import eos_limits

    g = scene.gas
    try:
        lim = eos_limits(g.fluid)
    except ValueError as exc:
        raise SceneError(f"gas.fluid = {g.fluid!r}: allowed a CoolProp fluid name ({exc})"
                         ) from None
    t_lo, t_hi = lim.t_min_k, lim.t_max_k
    if not t_lo <= g.temperature_k <= t_hi:
        raise SceneError(f"gas.temperature_k = {g.temperature_k!r} is outside the range of "
                         f"the {g.fluid} equation of state: allowed {t_lo:.6g} to {t_hi:.6g} K")
    return lim.p_max_pa


def _refuse_modes(body: str, n: int, n_free: int, elements: int) -> None:
    """Refuse ``fidelity.<body>_modes = n`` above the mesh's free DOFs, naming the keys."""
    if n > n_free:
        raise SceneError(
            f"fidelity.{body}_modes = {n}: the {body} mesh ({body}.elements = {elements}) "
            f"has {n_free} free degrees of freedom; allowed 0 (all) or 1 to {n_free}, or "
            f"more {body}.elements")


def _check_reed_modes(scene: Scene) -> None:
    """Refuse more reed modes than the mounted reed's mesh has free DOFs."""
    mesh, _, _, fixed = reed_system(scene, mounted=True)
    _refuse_modes("reed", scene.fidelity.reed_modes, mesh.n_dof - len(fixed),
                  scene.reed.elements)


def _check_retainer_modes(scene: Scene) -> None:
    """Refuse more retainer modes than a flexible retainer's mesh has free DOFs."""
    n = scene.fidelity.retainer_modes
    if not scene.retainer.present or scene.fidelity.retainer == "rigid" or n == 0:
        return
    mesh, fixed = retainer_mesh(scene)
    _refuse_modes("retainer", n, mesh.n_dof - len(fixed), scene.retainer.elements)


def _check_source_range(scene: Scene, table: LookupTable, eos_p_max_pa: float) -> None:
    """Refuse a known source pressure beyond the table's dp levels or the EOS.

    Only sources whose pressure is known before the run (prescribed, surge) can
    be checked against the table; the rig's dp follows from the run, and the
    kernel records any extrapolation (``Result.stats['extrapolation']``).
    """
    s = scene.source
    p1 = scene.gas.ambient_pressure_pa
    dp_max_table = float(table.dp_pa[-1])
    covers = (f"the table (tables.file = '{scene.tables.file}') covers |dp| up to "
              f"{dp_max_table:.6g} Pa")
    if s.kind == "prescribed":
        path = prescribed_csv_path(scene)
        _, p0 = read_pressure_csv(path)
        k = int(np.argmax(np.abs(p0 - p1)))
        dp = abs(float(p0[k]) - p1)
        what = (f"source.csv = '{path}': p0_pa = {float(p0[k]):.6g} Pa (|dp| = {dp:.6g} Pa "
                f"to gas.ambient_pressure_pa)")
    elif s.kind == "surge":
        dp = s.surge_dp_max_pa
        what = f"source.surge_dp_max_pa = {dp!r}"
    else:
        dp = -math.inf
        what = ""
    if dp > dp_max_table and not scene.tables.extrapolate:
        raise SceneError(f"{what} is beyond the table's dp range: {covers}; set "
                         "tables.extrapolate = true to run with the coefficients held at "
                         "the table edge")
    p_top = 1.2 * max(max_source_pressure_pa(scene), 2.0 * p1)
    if p_top > eos_p_max_pa:
        key = {"test_rig": "source.test_pressure_bar", "prescribed": "source.csv",
               "surge": "source.surge_dp_max_pa"}.get(s.kind, "gas.ambient_pressure_pa")
        raise SceneError(f"{key}: the gas tables would reach {p_top:.6g} Pa (1.2 x the "
                         f"highest source pressure), beyond the {scene.gas.fluid} equation "
                         f"of state's {eos_p_max_pa:.6g} Pa: allowed source pressures up to "
                         f"{eos_p_max_pa / 1.2:.6g} Pa")


def check_scene_resources(scene: Scene) -> SceneResources:
    """Check everything a run of the scene reads from outside the scene file.

    The fluid and temperature against CoolProp, ``fidelity.reed_modes`` and
    ``retainer_modes`` against the meshes, the table against the scene
    (:func:`load_scene_table`), and a prescribed or surge source against the table's dp
    range and the equation of state. Builds nothing expensive; call it before announcing a run.

    Returns
    -------
    SceneResources
        The table (so the run need not read it again) and the accepted mismatches.

    Raises
    ------
    SceneError
        Naming the scene key, its value and what is allowed.
    """
    eos_p_max_pa = _check_fluid(scene)
    _check_reed_modes(scene)
    _check_retainer_modes(scene)
    table = load_scene_table(scene)
    _check_source_range(scene, table, eos_p_max_pa)
    return SceneResources(table, tuple(table_scene_mismatches(scene, table)))


def scene_gas_tables(scene: Scene, table: LookupTable | None = None) -> GasTables:
    """Gas tables covering every pressure of the run (cached by their arguments).

    The flux tables span 0.5 p1 to 1.2 x the highest of: the source's pressure,
    2 p1 and, given a table, its highest p0.
    """
    from rom.flow.gas_tables import build_gas_tables

    p1 = scene.gas.ambient_pressure_pa
    p_hi = max(max_source_pressure_pa(scene), 2.0 * p1)
    if table is not None:
        p_hi = max(p_hi, table.p1_pa + float(table.dp_pa[-1]))
    try:
        return build_gas_tables(scene.gas.fluid, scene.gas.temperature_k, 0.5 * p1,
                                1.2 * p_hi)
    except ValueError as exc:
        # the equation of state refuses the span (a vapour that condenses in it: the
        # stress suite found R134a at 200 K, p_sat 6.3 kPa, crashing with ValueError)
        raise SceneError(
            f"gas.fluid = {scene.gas.fluid!r}, gas.temperature_k = "
            f"{scene.gas.temperature_k!r}: the gas tables from 0.5 x gas.ambient_pressure_pa "
            f"to 1.2 x the run's highest pressure ({1.2 * p_hi:.6g} Pa: the source's peak, "
            f"2 x ambient or the lookup table's highest p0) cannot be built: {exc}. Allowed: "
            f"a fluid and temperature at which the gas stays gas over that span (a higher "
            f"gas.temperature_k, a lower source pressure or gas.ambient_pressure_pa)"
        ) from None


def scene_volume_gas(scene: Scene) -> VolumeGas:
    """Equation-of-state table of the rig's volumes (cached by its arguments).

    Densities from half the back pressure at 1.6 T to twice the supply's density;
    temperatures from a quarter of the gas temperature (or just above the triple
    point) to 1.6 times it: an adiabatic line emptying from 120 bar to the chamber
    cools to about half the gas temperature, a chamber filled by gas at T heats
    towards kappa T. A state beyond the table fails the run (it is not held).
    """
    from rom.flow.eos_cache import eos_limits, eos_points
    from rom.flow.volume_gas import build_volume_gas

    lim = eos_limits(scene.gas.fluid)
    t_gas = scene.gas.temperature_k
    t_lo = max(0.25 * t_gas, 1.05 * lim.t_triple_k, lim.t_min_k)
    t_hi = min(1.6 * t_gas, lim.t_max_k)
    states = eos_points(scene.gas.fluid, (
        (0.5 * scene.gas.ambient_pressure_pa, t_hi),
        (max(test_pressure_abs_pa(scene), 2.0 * scene.gas.ambient_pressure_pa), t_gas)))
    rho_lo = states[0, 0]
    rho_hi = 2.0 * states[1, 0]
    return build_volume_gas(scene.gas.fluid, float(rho_lo), float(rho_hi), float(t_lo),
                            float(t_hi))


@dataclass(frozen=True)
class RigState:
    """The rig's initial gas state and the enthalpies of supply and ambient.

    Attributes
    ----------
    m_line_kg, u_line_j, m_chamber_kg, u_chamber_j : float
        Mass [kg] and internal energy [J] of line and chamber at t = 0: the line at
        the test pressure, the chamber at the back pressure (the solenoid is shut),
        both at ``gas.temperature_k``.
    h_supply_j_kg, h_ambient_j_kg : float
        Specific enthalpy of the gas the decompression valve delivers (test
        pressure, gas temperature) and of ambient gas [J/kg].
    """

    m_line_kg: float
    u_line_j: float
    m_chamber_kg: float
    u_chamber_j: float
    h_supply_j_kg: float
    h_ambient_j_kg: float


def initial_rig_state(scene: Scene) -> RigState:
    """The rig's initial masses, energies and boundary enthalpies (CoolProp states,
    through :func:`rom.flow.eos_cache.eos_points`)."""
    from rom.flow.eos_cache import eos_points

    t_gas, s = scene.gas.temperature_k, scene.source
    (rho_l, u_l, h_sup), (rho_c, u_c, h_amb) = eos_points(
        scene.gas.fluid, ((test_pressure_abs_pa(scene), t_gas),
                          (scene.gas.ambient_pressure_pa, t_gas)))
    m_line = float(rho_l) * s.line_volume_m3
    u_line = m_line * float(u_l)
    m_ch = float(rho_c) * s.chamber_volume_m3
    return RigState(float(m_line), float(u_line), float(m_ch), float(m_ch * float(u_c)),
                    float(h_sup), float(h_amb))
