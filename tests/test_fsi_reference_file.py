"""The shipped OpenFOAM FSI reference (tables/reference/openfoam-fsi-disk.h5): the
corner-fine level run to 2 ms, what its metadata say it is, and its series a consistent
rigid-body motion under its own force."""

from __future__ import annotations

import json
import math

import h5py
import numpy as np
import pytest

from rom.cfd.axisymmetric_mesh import mesh_layout
from rom.cfd.fsi.history import FsiHistory, oscillation_figures
from rom.cfd.fsi.levels import LEVELS, REFERENCE_LEVEL, fsi_case, reference_corner_cell_m
from rom.compare.against import resolve_reference
from rom.compare.reference import read_reference
from rom.scene import load_scene


@pytest.fixture(scope="module")
def scene():
    return load_scene("fsi-disk")


@pytest.fixture(scope="module")
def stored() -> tuple[dict, dict[str, np.ndarray]]:
    with h5py.File(resolve_reference("openfoam-fsi-disk"), "r") as f:
        return dict(f.attrs), {k: f[k][:] for k in f}


def test_it_is_the_reference_level_on_the_scene(scene, stored) -> None:
    """Mesh, body, step and end time are the scene's and the reference level's, as the
    case generator makes them today."""
    attrs, data = stored
    lvl = LEVELS[REFERENCE_LEVEL]
    case = fsi_case(scene, REFERENCE_LEVEL)
    assert attrs["level"] == REFERENCE_LEVEL == "corner-fine"
    assert attrs["resolution"] == lvl.resolution
    assert attrs["corner_cell_ratio"] == lvl.corner_cell_ratio
    assert attrs["n_cells"] == mesh_layout(case.base).n_cells == 5376
    assert mesh_layout(case.base).corner_cell_m == pytest.approx(
        reference_corner_cell_m(scene), rel=1e-12)
    assert attrs["disk_mass_kg"] == scene.rigid_disk.mass_kg
    assert attrs["spring_stiffness_n_m"] == scene.rigid_disk.stiffness_n_m
    assert attrs["initial_lift_m"] == scene.initial.bore_lift_m
    assert attrs["n_outer_correctors"] == case.n_outer_correctors
    assert json.loads(attrs["case_json"])["base"]["scheme"] == case.base.scheme
    # the whole scene duration, to within one of its time steps
    assert abs(data["t"][-1] - scene.run.duration_s) <= attrs["dt_max_s"]
    assert attrs["t_end_s"] == data["t"][-1]
    assert attrs["n_steps"] == data["t"].size
    for key in ("wall_time_s", "cpu_time_s"):
        assert math.isfinite(attrs[key]) and attrs[key] > 0.0
    ref = read_reference(resolve_reference("openfoam-fsi-disk"))
    assert ref.wall_time_s == attrs["wall_time_s"]


def test_energy_balance_of_the_stored_motion(stored) -> None:
    """d/dt (m v^2 / 2 + k (x - x0)^2 / 2) = F v: the stored lift, velocity and force with
    the stored mass and spring are one rigid-body motion (a wrong sector scale, mass or
    sign breaks it by orders of magnitude).  Tolerance: 1 % of the energy one period's
    damping removes (4 pi zeta E_max, zeta from the lift's decay), so that the book-keeping
    error is below 1 % of the damping ratio the reference is used for; the trapezoidal
    quadrature of F v itself errs by about (omega dt)^2 / 12 = 3e-7 relative."""
    attrs, d = stored
    m, k, x0 = attrs["disk_mass_kg"], attrs["spring_stiffness_n_m"], attrs["initial_lift_m"]
    t, x, v, f = d["t"], d["lift"], d["velocity"], d["force"]
    energy = 0.5 * m * v**2 + 0.5 * k * (x - x0) ** 2
    work = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] * v[1:] + f[:-1] * v[:-1])
                                            * np.diff(t))])
    zeta = _figures(stored)["damping_ratio"]
    per_period = 4.0 * math.pi * zeta * float(energy.max())
    assert float(np.abs(energy - energy[0] - work).max()) < 0.01 * per_period


def _figures(stored) -> dict[str, float]:
    attrs, d = stored
    hist = FsiHistory(t_s=d["t"], lift_m=d["lift"], velocity_m_s=d["velocity"],
                      force_n=d["force"], mdot_in_kg_s=d["mdot"],
                      mdot_out_kg_s=d["mdot_outlet"], dt_s=np.diff(d["t"], prepend=0.0),
                      record=json.loads(attrs["case_json"]),
                      cpu_time_s=attrs["cpu_time_s"], wall_time_s=attrs["wall_time_s"])
    return oscillation_figures(hist)


def test_figures_of_the_shipped_file(stored) -> None:
    """The figures docs/openfoam_fsi.md and the README quote for the reference (0-2 ms),
    pinned: the data are fixed and the analysis deterministic, so each tolerance is only
    the rounding of the digits written here (a few units of the last one).  A changed
    file or analysis fails here and must be re-documented.  Not a calibration: nothing
    in the ROM is fitted to these."""
    fig = _figures(stored)
    assert fig["frequency_hz"] == pytest.approx(1965.530629, rel=1e-9)
    assert fig["damping_ratio"] == pytest.approx(0.025403238, rel=1e-7)
    assert fig["gas_damping_ratio"] == pytest.approx(0.025538158, rel=1e-7)
    assert fig["first_swing_m"] == pytest.approx(1.14398630e-4, rel=1e-8)
    assert fig["peak_lift_m"] == pytest.approx(2.67508221e-4, rel=1e-8)
    assert fig["mean_mdot_kg_s"] == pytest.approx(1.04234719e-3, rel=1e-8)
    assert fig["n_extrema"] == 7


def test_the_scene_table_is_on_the_reference_mesh(scene, stored) -> None:
    """The ROM's steady table (scene ``fsi-disk``) is meshed as the reference level: the
    same resolution, the same fixed corner cells, the same scheme, the same cell count at
    every lift; and it spans the reference's lifts and its pressure step, so the ROM
    interpolates and never extrapolates (the scene refuses extrapolation)."""
    from rom.api_tables import resolve_table_path
    from rom.tables.table_file import read_table

    attrs, data = stored
    table = read_table(resolve_table_path(scene.tables.file))
    prov = table.attrs["provenance"]
    lvl = LEVELS[REFERENCE_LEVEL]
    case = fsi_case(scene, REFERENCE_LEVEL)
    assert f" resolution={lvl.resolution:g} " in prov
    assert f" corner_cell_m={reference_corner_cell_m(scene):.6g}" in prov
    assert f" scheme={case.base.scheme} " in prov
    assert "corner_cell_ratio" not in prov
    assert json.loads(table.attrs["mesh_cells"])["per_case"] == [attrs["n_cells"]]
    assert not scene.tables.extrapolate
    assert table.lift_m[0] <= data["lift"].min() and data["lift"].max() <= table.lift_m[-1]
    assert table.dp_pa[0] <= attrs["dp_pa"] <= table.dp_pa[-1]
