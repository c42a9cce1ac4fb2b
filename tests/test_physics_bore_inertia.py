"""The bore's gas column (fidelity.bore_gas_inertia): its inertial pressure in the kernel.

The kernel's pressure under the reed is the chamber's minus ``(L_eff / A_b) dmdot/dt``
with ``dmdot/dt = (dmdot/dx) dx/dt`` (rom.flow.bore_inertia). Checked against an
independent slope: the central difference of the kernel's own mass flow in the lift,
which is exact for it (inside a table cell the flow coefficient is linear in the lift
and the curtain area too, so the flow is a quadratic of the lift), up to round-off:
with a step of 1e-3 of the cell the difference quotient keeps about 1e-13 of its
value, so 1e-9 relative leaves four orders for the modal sums of the lift.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from rom.flow.bore_inertia import END_CORRECTION_RADII, inertia_length_per_area_1_m, load_dp
from rom.scene import SceneError, load_scene
from rom.transient import kernel as kn
from rom.transient import layout as ly
from rom.transient.assembly import assemble, initial_modal_state

#: central difference of a quadratic: exact but for round-off (module docstring)
SLOPE_REL_TOL = 1e-9


def test_length_per_area_is_the_end_corrected_column() -> None:
    r = 1.9e-3
    assert inertia_length_per_area_1_m(6e-3, 2 * r) == pytest.approx(
        (6e-3 + END_CORRECTION_RADII * r) / (math.pi * r * r), rel=1e-15)
    # an opening flow (positive slope and rate) lowers the pressure under the reed
    assert load_dp(1e5, 500.0, 4.0, 0.5) == pytest.approx(1e5 - 1000.0, rel=1e-15)


def _aux(asm, lift_m: float, rate_m_s: float) -> np.ndarray:
    """aux of the kernel at a bore lift and lift rate, the chamber at twice its
    initial (ambient) density and the same specific energy (about 2 bar)."""
    nr = asm.structure.n_reed_modes
    nt = asm.st[2].shape[0]
    ib = ly.rig_start(nr, nt)
    y = asm.y0.copy()
    q, qd = initial_modal_state(asm.structure, lift_m, rate_m_s)
    y[:nr], y[nr:2 * nr] = q, qd
    y[ib + ly.Y_MCH] *= 2.0
    y[ib + ly.Y_UCH] *= 2.0
    dy = np.zeros_like(y)
    aux = np.zeros(ly.N_AUX)
    vin = np.zeros((2, asm.structure.contact_s_m.size))
    kn.rhs(0.0, y, asm.par, asm.st, asm.fl, asm.gs, asm.src, vin, dy, aux)
    return aux


def test_the_kernel_s_inertial_pressure_is_the_column_s() -> None:
    asm = assemble(load_scene("discharge-30bar", {"fidelity.bore_gas_inertia": True}))
    grid = asm.fluid.lift_grid_m
    i = int(np.searchsorted(grid, 0.2e-3)) - 1
    x, h = 0.5 * (grid[i] + grid[i + 1]), 1e-3 * (grid[i + 1] - grid[i])
    lo, hi = _aux(asm, x - h, 0.0), _aux(asm, x + h, 0.0)
    slope = (hi[ly.A_MDOT] - lo[ly.A_MDOT]) / (hi[ly.A_LIFT] - lo[ly.A_LIFT])
    v_set = 0.5  # m/s, an opening reed
    a = _aux(asm, x, v_set)
    # the lift rate the kernel sees: the modes' sum (the shape's projection on the kept
    # modes reproduces the set rate to about 3e-5)
    nr = asm.structure.n_reed_modes
    v = float(asm.st[5] @ initial_modal_state(asm.structure, x, v_set)[1][:nr])
    dp = a[ly.A_DP]
    assert 0.5e5 < dp < 2e5 and slope > 0.0
    l_a = inertia_length_per_area_1_m(asm.scene.valve.bore_length_m,
                                      asm.scene.valve.bore_diameter_m)
    assert asm.par[ly.P_LINERT] == pytest.approx(l_a, rel=1e-15)
    expected = l_a * slope * v
    assert dp - a[ly.A_DPLOAD] == pytest.approx(expected, rel=SLOPE_REL_TOL)
    # a damping: the pressure under the opening reed is lower, under the closing higher
    b = _aux(asm, x, -v_set)
    assert b[ly.A_DPLOAD] - dp == pytest.approx(expected, rel=SLOPE_REL_TOL)
    # at rest the reed sees the chamber
    assert _aux(asm, x, 0.0)[ly.A_DPLOAD] == dp


def test_off_by_default_the_reed_sees_the_chamber() -> None:
    asm = assemble(load_scene("discharge-30bar"))
    assert asm.par[ly.P_LINERT] == 0.0
    a = _aux(asm, 0.2e-3, 0.5)
    assert a[ly.A_DPLOAD] == a[ly.A_DP]


def test_the_term_needs_the_modal_model_on_the_rig() -> None:
    with pytest.raises(SceneError, match="fidelity.bore_gas_inertia"):
        load_scene("discharge-30bar", {"fidelity.bore_gas_inertia": True,
                                       "fidelity.model": "1d"})
    with pytest.raises(SceneError, match="valve.bore_length_m"):
        load_scene("discharge-30bar", {"valve.bore_length_m": 0.2})


@pytest.mark.slow
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(test_pressure_bar=st.floats(1.0, 300.0), bore_length_m=st.floats(1e-4, 5e-2),
       chamber_m3=st.floats(1e-6, 1e-4), bore_m=st.floats(2e-3, 8e-3))
def test_rig_runs_with_the_column_over_its_keys_ranges(test_pressure_bar, bore_length_m,
                                                        chamber_m3, bore_m) -> None:
    """Random test-rig openings (20 ms) with the column on, over the key's whole range:
    each runs with finite series and an energy balance within its tolerance, or is
    refused naming a key; a run that fails to solve is an error, not a result."""
    from rom.api import run
    from rom.errors import SolveFailed
    from rom.results.energy import ENERGY_TOLERANCE_REL

    sc = load_scene("discharge-60bar", {
        "fidelity.bore_gas_inertia": True, "valve.bore_length_m": bore_length_m,
        "source.test_pressure_bar": test_pressure_bar, "source.chamber_volume_m3": chamber_m3,
        "valve.bore_diameter_m": bore_m, "valve.seat_outer_diameter_m": 1.3 * bore_m,
        "reed.head_diameter_m": max(9e-3, 1.3 * bore_m), "tables.accept_mismatch": True,
        "tables.extrapolate": True, "run.duration_s": 0.02, "outputs.plots": False})
    try:
        out = run(sc, write=False)
    except (SceneError, SolveFailed) as exc:
        assert any(k in str(exc) for k in ("source.", "valve.", "run.", "tables.")), exc
        event(f"refused: {type(exc).__name__}")
        return
    event("ran")
    res = out.result
    for a in (res.lift_m, res.dp_pa, res.mdot_kg_s, res.fluid_force_n):
        assert np.isfinite(a).all()
    assert out.summary["energy_residual_rel"] <= ENERGY_TOLERANCE_REL
