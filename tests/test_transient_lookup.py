"""The shared table lookup: interpolation, and what counts as extrapolation."""

from __future__ import annotations

import numpy as np
import pytest

from rom import load_scene
from rom.transient import kernel as kn
from rom.transient import layout as ly
from rom.transient.assembly import assemble, initial_modal_state
from rom.transient.extrapolation import sampled_extrapolation
from rom.transient.lookup import bilinear_lookup, table_excess

LIFTS = np.array([0.0, 0.1e-3, 0.3e-3])
DPS = np.array([1e4, 1e5, 3e5])


def test_bilinear_lookup_reproduces_a_bilinear_function_and_clamps() -> None:
    def f(x, y):
        return 2.0 + 3e3 * x - 1e-5 * y + 7e-3 * x * y

    v = f(LIFTS[:, None], DPS[None, :])
    # exact for a bilinear function inside (up to round-off of a few ulps of |f|)
    for x, y in ((0.05e-3, 2e4), (0.2e-3, 2.5e5), (0.1e-3, 1e5)):
        assert bilinear_lookup(x, y, LIFTS, DPS, v) == pytest.approx(f(x, y), rel=1e-13)
    # outside: held at the edge
    assert bilinear_lookup(-1e-6, 5e5, LIFTS, DPS, v) == pytest.approx(f(0.0, 3e5), rel=1e-13)


def test_a_seat_penetration_below_a_closed_valve_row_is_no_extrapolation() -> None:
    assert table_excess(-3.5e-12, 2e4, LIFTS, DPS) == (0.0, 0.0, 0.0)
    # a lowest row above 0 is not the closed valve: below it is extrapolated
    raised = LIFTS + 0.01e-3
    below, above, dp_above = table_excess(-3.5e-12, 2e4, raised, DPS)
    assert below == pytest.approx(0.01e-3 + 3.5e-12, rel=1e-12)
    assert (above, dp_above) == (0.0, 0.0)
    assert table_excess(0.4e-3, 4e5, LIFTS, DPS) == pytest.approx((0.0, 0.1e-3, 1e5))
    assert table_excess(0.1e-3, 1e3, LIFTS, DPS) == (0.0, 0.0, 0.0)  # below the lowest dp


def test_sampled_record_counts_the_same_way() -> None:
    lift = np.array([-1e-9, 0.0, 0.2e-3, 0.35e-3])
    dp = np.array([1e4, 1e5, 4e5, 1e5])
    rec = sampled_extrapolation(lift, dp, LIFTS, DPS)
    assert set(rec) == {"lift_high", "dp_high"}
    rec = sampled_extrapolation(lift, dp, LIFTS + 1e-6, DPS)
    assert rec["lift_low"]["count"] == 2
    assert rec["lift_low"]["max_excess"] == pytest.approx(1e-6 + 1e-9, rel=1e-12)


def test_the_kernel_counts_a_seat_penetration_as_inside_the_table() -> None:
    asm = assemble(load_scene("discharge-60bar"))
    assert asm.fluid.lift_grid_m[0] == 0.0
    q, qd = initial_modal_state(asm.structure, -1e-9, 0.0)
    y = asm.y0.copy()
    nr = asm.structure.n_reed_modes
    y[:nr], y[nr:2 * nr] = q, qd
    dy = np.zeros_like(y)
    aux = np.zeros(ly.N_AUX)
    vin = np.zeros((2, asm.structure.contact_s_m.size))  # no contact memory: none is touched
    kn.rhs(0.0, y, asm.par, asm.st, asm.fl, asm.gs, asm.src, vin, dy, aux)
    assert aux[ly.A_LIFT] == pytest.approx(-1e-9, rel=1e-9)
    assert aux[ly.A_LIFT_BELOW] == 0.0
    fl = list(asm.fl)
    fl[0] = asm.fl[0] + 1e-6  # the same table with its lowest row at 1 um
    kn.rhs(0.0, y, asm.par, asm.st, tuple(fl), asm.gs, asm.src, vin, dy, aux)
    assert aux[ly.A_LIFT_BELOW] == pytest.approx(1e-6 + 1e-9, rel=1e-9)
