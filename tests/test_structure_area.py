"""One formula, one place: flow area, solenoid opening, source codes.

Each shared formula is defined once and the kernel calls a numba compilation of
the same function; these tests hold the copies to exact (bit) equality, since
they are the same operations in the same order.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rom.scene import field_choices, load_scene
from rom.sources.codes import SOURCE_CODES, SourceCode, source_code
from rom.sources.rig import solenoid_opening
from rom.structure.area import bore_area_m2, flow_area_m2
from rom.structure.geometry import SeatGeometry
from rom.transient import kernel as kn
from rom.transient import rig_kernel as rk

D_BORE = 6e-3
A_BORE = bore_area_m2(D_BORE)
# Negative (seat penetration), zero, curtain-limited and bore-limited lifts:
# the curtain area equals the bore area at lift d/4 = 1.5 mm.
LIFTS = np.array([-1e-5, 0.0, 1e-9, 2e-4, 6.42e-4, 1.5e-3, 2e-3])


def test_flow_area_formula() -> None:
    assert A_BORE == math.pi / 4 * D_BORE**2
    expected = [0.0, 0.0] + [min(math.pi * D_BORE * x, A_BORE) for x in LIFTS[2:]]
    np.testing.assert_array_equal(flow_area_m2(LIFTS, D_BORE, A_BORE), expected)


def test_kernel_and_seat_use_the_same_flow_area() -> None:
    py = flow_area_m2(LIFTS, D_BORE, A_BORE)
    jit = [kn.flow_area_m2_jit(float(x), D_BORE, A_BORE) for x in LIFTS]
    np.testing.assert_array_equal(jit, py)
    seat = SeatGeometry(D_BORE, 8e-3)
    assert seat.bore_area_m2 == A_BORE
    np.testing.assert_array_equal(seat.flow_area_m2(LIFTS), py)


def test_kernel_and_rig_use_the_same_solenoid_opening() -> None:
    open_s, dur_s, ramp_s = 6e-3, 0.1, 1e-3
    t = np.concatenate([np.linspace(0.0, 0.12, 1201), [open_s, open_s + ramp_s,
                                                       open_s + dur_s + ramp_s]])
    py = np.array([solenoid_opening(float(ti), open_s, dur_s, ramp_s) for ti in t])
    jit = np.array([rk.solenoid_opening_jit(float(ti), open_s, dur_s, ramp_s) for ti in t])
    np.testing.assert_array_equal(jit, py)
    assert py.min() == 0.0 and py.max() == 1.0
    # C1 ramps: half open at mid-ramp (sin^2(pi/4) = 1/2 to round-off: the phase
    # (t - open_s) / ramp_s carries ~1e-13 relative from the subtraction at t ~ 6e-3,
    # moving sin^2 by pi/2 of that; 1e-12 covers it).
    assert solenoid_opening(open_s + 0.5 * ramp_s, open_s, dur_s, ramp_s) == pytest.approx(
        0.5, abs=1e-12)


def test_source_codes_cover_every_scene_kind() -> None:
    assert set(SOURCE_CODES) == set(field_choices("source", "kind"))
    # The kernel receives plain ints: the enum's values are those ints.
    assert [int(c) for c in SourceCode] == [0, 1, 2]
    assert source_code(load_scene()) is SourceCode.RIG
