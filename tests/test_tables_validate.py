"""Physical checks of rom.tables.validate on real HDF5 files (copies of a shipped table)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import h5py
import numpy as np
import pytest

from rom.resources import tables_dir
from rom.tables.schema import LookupTable, TableError
from rom.tables.table_file import read_table, write_table
from rom.tables.validate import (
    ALPHA_AREA_MARGIN,
    CHOKED_FLUX_FACTOR,
    alpha_ceiling,
    validate_table,
)

DATA = Path(__file__).resolve().parent / "data"  # test tables (superseded, not shipped)
# every table the package ships, and the superseded ones the tests keep
SHIPPED = (tables_dir() / "reference_valve_axisymmetric.h5",
           tables_dir() / "fsi_disk_axisymmetric_corner_fine.h5",
           DATA / "reference_discharge.h5", DATA / "reference_discharge_flapper3d.h5",
           DATA / "fsi_disk_axisymmetric.h5")


def reference() -> LookupTable:
    return read_table(DATA / "reference_discharge.h5")


def edited_copy(tmp_path: Path, name: str, idx: tuple[int, ...], value: float) -> Path:
    """A valid copy of the reference table with one value of dataset ``name`` replaced."""
    path = write_table(tmp_path / "edited.h5", reference())
    with h5py.File(path, "r+") as f:
        data = f[name][()]
        data[idx] = value
        f[name][...] = data
    return path


def refused(path: Path, **kwargs: bool) -> str:
    with pytest.raises(TableError) as info:
        read_table(path, **kwargs)
    msg = str(info.value)
    assert msg.startswith(f"{path}: "), msg
    return msg


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_tables_pass(path: Path) -> None:
    table = read_table(path, allow_unconverged=True)
    assert table.converged.any()


def test_choked_flux_factor() -> None:
    k = 5.0 / 3.0
    g_star = math.sqrt(k) * (2 / (k + 1)) ** ((k + 1) / (2 * (k - 1)))
    assert CHOKED_FLUX_FACTOR == pytest.approx(g_star) == pytest.approx(0.7262, abs=1e-4)
    # nitrogen at 1 atm: 1.34 at 0.3 bar, 0.68 at 7.6 bar (the incompressible reference
    # flux sqrt(2 dp rho0) overestimates more and more as dp grows)
    np.testing.assert_allclose(alpha_ceiling(np.array([3e4, 7.6e5]), 101325.0),
                               [1.34, 0.687], atol=0.005)
    assert ALPHA_AREA_MARGIN > 1.0


def test_shipped_alpha_is_well_below_the_ceiling() -> None:
    """The margin is not tuned to the data: the tables stay below 80 % of the bound."""
    for path in SHIPPED:
        t = read_table(path, allow_unconverged=True)
        ratio = t.alpha / alpha_ceiling(t.dp_pa, t.p1_pa)[np.newaxis, :]
        assert ratio[t.converged].max() < 0.8, path.name


@pytest.mark.parametrize("name, idx, value, allowed", [
    ("alpha", (2, 3), -0.1, "0 < alpha <= 0.7"),
    ("alpha", (2, 3), 0.0, "0 < alpha <= 0.7"),
    ("alpha", (0, 0), 1.5, "choked-flux ceiling"),
    ("c_pv", (1, 1), 0.0, "c_pv > 0"),
    ("c_pv", (4, 2), -1.4, "c_pv > 0"),
    ("force_n", (4, 2), -2.0, "force_n > 0"),
    ("mdot_kg_s", (0, 4), -1e-4, "mdot_kg_s > 0"),
    ("pressure_star", (3, 2, 10), -10.0, "absolute pressure >= 0"),
    ("pressure_star", (3, 2, 10), 2.0, "pressure_star <= 1.25"),
])
def test_non_physical_value_is_refused(tmp_path: Path, name: str, idx: tuple[int, ...],
                                       value: float, allowed: str) -> None:
    path = edited_copy(tmp_path, name, idx, value)
    msg = refused(path, allow_unconverged=True)
    ref = reference()
    point = f"(lift={ref.lift_m[idx[0]]:.6g} m, dp={ref.dp_pa[idx[1]]:.6g} Pa"
    assert f"dataset {name!r}" in msg and point in msg and repr(value) in msg, msg
    assert "allowed: " in msg and allowed in msg, msg


def test_alpha_in_wrong_units_is_refused(tmp_path: Path) -> None:
    """A whole table off by a factor of 2 (e.g. the bore radius taken for the diameter)."""
    path = write_table(tmp_path / "t.h5", reference())
    with h5py.File(path, "r+") as f:
        f["alpha"][...] = 2.0 * f["alpha"][()]
    msg = refused(path)
    assert "'alpha'" in msg and "non-physical" in msg and "choked-flux ceiling" in msg


@pytest.mark.parametrize("edit, words", [
    # the raw values in other units than the coefficients (review finding: a table with
    # its mass flow and force in g/s and mN read as valid, and the run used them)
    ({"force_n": 1e3}, "c_pv is not force_n / (A_bore dp)"),
    ({"mdot_kg_s": 1e3}, "a mass flow in other units?"),
    ({"mdot_kg_s": 1e3, "force_n": 1e3}, "c_pv is not force_n / (A_bore dp)"),
])
def test_raw_values_that_disagree_with_the_coefficients_are_refused(
        tmp_path: Path, edit: dict[str, float], words: str) -> None:
    path = write_table(tmp_path / "t.h5", reference())
    with h5py.File(path, "r+") as f:
        for name, factor in edit.items():
            f[name][...] = factor * f[name][()]
    assert words in refused(path, allow_unconverged=True)


def test_one_mass_flow_off_its_alpha_is_refused(tmp_path: Path) -> None:
    """alpha and mdot of one point 1 % apart: the upstream density they imply differs from
    that of the other lifts of its dp level (one upstream state)."""
    ref = reference()
    i, j = 5, 3
    path = edited_copy(tmp_path, "mdot_kg_s", (i, j), 1.01 * float(ref.mdot_kg_s[i, j]))
    msg = refused(path, allow_unconverged=True)
    assert "imply an upstream density" in msg, msg
    assert f"lift={ref.lift_m[i]:.6g} m, dp={ref.dp_pa[j]:.6g} Pa" in msg, msg


def test_non_finite_names_the_point(tmp_path: Path) -> None:
    path = edited_copy(tmp_path, "mdot_kg_s", (1, 2), np.nan)
    msg = refused(path)
    ref = reference()
    assert "'mdot_kg_s'" in msg and "NaN/inf" in msg and "(1, 2)" in msg, msg
    assert f"lift={ref.lift_m[1]:.6g} m, dp=200000 Pa" in msg, msg
    assert "allowed: finite" in msg, msg


@pytest.mark.parametrize("name", ["lift_m", "dp_pa"])
def test_decreasing_grid_is_refused(tmp_path: Path, name: str) -> None:
    path = write_table(tmp_path / "t.h5", reference())
    with h5py.File(path, "r+") as f:
        f[name][...] = f[name][()][::-1]
    msg = refused(path)
    assert f"dataset {name!r}" in msg and "not strictly increasing" in msg, msg


def test_negative_radius_is_refused(tmp_path: Path) -> None:
    path = edited_copy(tmp_path, "s_m", (0,), -1e-4)
    msg = refused(path)
    assert "'s_m' must be >= 0" in msg and "s_m[0] = -0.0001" in msg, msg


def test_unconverged_placeholders_are_not_checked(tmp_path: Path) -> None:
    """The batch writes 0 at unconverged points: allowed where unconverged points are."""
    ref = reference()
    conv = np.array(ref.converged)
    conv[2, 3] = False
    arrays = {name: np.array(getattr(ref, name)) for name in
              ("alpha", "c_pv", "mdot_kg_s", "force_n", "pressure_star")}
    for name, arr in arrays.items():
        arr[2, 3] = -5.0 if name == "alpha" else 0.0  # even garbage, not only zeros
    table = dataclasses.replace(ref, converged=conv, **arrays)
    path = write_table(tmp_path / "t.h5", table)
    assert int((~read_table(path, allow_unconverged=True).converged).sum()) == 1
    msg = refused(path)
    assert "1 of 75 point(s) unconverged" in msg and "non-physical" not in msg, msg


def test_write_refuses_non_physical(tmp_path: Path) -> None:
    ref = reference()
    c_pv = np.array(ref.c_pv)
    c_pv[0, 0] = -1.0
    with pytest.raises(TableError, match=r"bad\.h5: dataset 'c_pv' is non-physical"):
        write_table(tmp_path / "bad.h5", dataclasses.replace(ref, c_pv=c_pv))
    assert list(tmp_path.iterdir()) == []


def test_in_memory_table_is_named() -> None:
    ref = reference()
    mdot = -np.array(ref.mdot_kg_s)
    table = dataclasses.replace(ref, mdot_kg_s=mdot, path=None)
    with pytest.raises(TableError, match=r"^<in-memory table>: dataset 'mdot_kg_s'"):
        validate_table(table)
