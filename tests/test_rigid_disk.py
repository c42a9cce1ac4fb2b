"""The quasi-steady rigid-disk ROM (fidelity.model = "rigid_disk")."""

from __future__ import annotations

import numpy as np
import pytest

from rom import api
from rom.errors import SolveFailed
from rom.scene import SceneError, load_scene
from rom.tables.table_file import read_table


@pytest.fixture(scope="module")
def scene():
    return load_scene("fsi-disk").with_changes({"run.duration_s": 5e-4})


def test_static_balance_holds(scene) -> None:
    """Started where the table's force balances the spring, the disk stays there.

    At a table grid point and the table's own dp level the bilinear lookup returns the
    tabulated force exactly, so the balance is exact; the integrator then holds the
    lift to its tolerances (rtol 1e-5 on 0.2 mm: 2 nm; atol 1 nm): within 1e-8 m."""
    table = read_table(scene.tables_path())
    i = table.lift_m.size // 2  # an interior grid row
    j = int(np.flatnonzero(table.dp_pa == 5e4)[0])
    x_i = float(table.lift_m[i])
    k = scene.rigid_disk.stiffness_n_m
    rest = x_i - float(table.force_n[i, j]) / k
    res = api.simulate(scene.with_changes({"initial.bore_lift_m": x_i,
                                           "rigid_disk.rest_lift_m": rest}))
    assert res.model == "rigid_disk"
    assert np.max(np.abs(res.lift_m - x_i)) < 1e-8
    assert res.fluid_force_n[0] == pytest.approx(float(table.force_n[i, j]), rel=1e-9)
    assert np.all(res.mdot_kg_s > 0)


def test_step_response_oscillates_undamped(scene) -> None:
    """The quasi-steady force depends on lift alone: the motion is conservative, so the
    swings neither grow nor decay (to the integrator's rtol 1e-5, far below 1e-3)."""
    from rom.results.oscillation import damped_oscillation

    res = api.simulate(scene.with_changes({"run.duration_s": 2e-3}))
    osc = damped_oscillation(res.t_s, res.lift_m)
    assert osc.n_extrema >= 6
    assert abs(osc.damping_ratio) < 1e-3
    # it opens: the first peak is above the static balance (about 0.22 mm)
    assert res.lift_m.max() > 0.25e-3


def test_below_min_lift_fails(scene) -> None:
    # an unloaded spring at the seat: the disk swings down through min_lift_m
    with pytest.raises(SolveFailed, match="rigid_disk.min_lift_m"):
        api.simulate(scene.with_changes({"rigid_disk.rest_lift_m": 0.0}))


def test_needs_prescribed_source(scene) -> None:
    with pytest.raises(SceneError, match="prescribed"):
        api.simulate(scene.with_changes({"source.kind": "free"}))
