"""rom.tables.merge (``flapper tables merge``): two tables of the same case joined along dp.

The identity a merge must keep: a table split into two sets of dp columns and merged
again is the table, value for value (pressure distributions, convergence flags, the mesh
study, the point lists in their indices), through the HDF5 file as well.
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rom.api import merge_tables
from rom.tables.merge import case_settings, merge_dp_levels
from rom.tables.provenance import completed
from rom.tables.schema import LookupTable, TableError
from rom.tables.table_file import read_table, write_table
from rom.tables.trim import _remap_points
from tests.test_tables import small_table
from tests.test_tables_uncertainty import table_with_uncertainty

ARRAYS = ("alpha", "c_pv", "mdot_kg_s", "force_n", "converged", "pressure_star")


def wide_table() -> LookupTable:
    """small_table's 3 lifts at 4 dp levels (two copies of its 2 levels, the second at
    other pressures), with time-averaged points and an LTS-mean point, as a batch
    writes them."""
    t = small_table()
    dp = np.array([0.5e5, 1.0e5, 2.0e5, 4.0e5])
    # the raw values from the coefficients' definitions, as small_table makes them
    d_bore = 6e-3
    a_bore = 0.25 * np.pi * d_bore**2
    rho0 = (101325.0 + dp) * 28.0134e-3 / (8.314462618 * 293.15)
    a_flow = np.minimum(np.pi * d_bore * t.lift_m, a_bore)[:, None]
    alpha, c_pv = np.tile(t.alpha, 2), np.tile(t.c_pv, 2)
    pts = [[0, 1], [2, 3]]
    attrs = {**t.attrs, "provenance": "CFD batch 'axisymmetric' (/w): solver settings S",
             "time_averaged_points": json.dumps(pts),
             "time_average_windows": json.dumps([[0, 1, 1e-4, 3e-4], [2, 3, 1e-4, 5e-4]]),
             "lts_mean_points": json.dumps([[1, 2]])}
    return replace(
        t, dp_pa=dp, alpha=alpha, c_pv=c_pv,
        mdot_kg_s=alpha * a_flow * np.sqrt(2.0 * dp * rho0), force_n=c_pv * a_bore * dp,
        converged=np.array([[True, True, False, True]] * 3),
        pressure_star=np.concatenate([t.pressure_star, t.pressure_star[:, ::-1]], axis=1),
        attrs=attrs)


def columns(t: LookupTable, cols: list[int]) -> LookupTable:
    """The table of the dp columns ``cols`` (as a batch of those levels would write it)."""
    c = np.array(cols)
    rows = np.arange(t.lift_m.size)
    attrs = dict(t.attrs)
    for key in ("time_averaged_points", "time_average_windows", "lts_mean_points"):
        attrs[key] = _remap_points(attrs[key], rows, c) if key in attrs else None
        if attrs[key] is None:
            attrs.pop(key)
    return replace(t, dp_pa=t.dp_pa[c], **{a: getattr(t, a)[:, c] for a in ARRAYS},
                   attrs=attrs,
                   uncertainty=None if t.uncertainty is None
                   else t.uncertainty.subset(rows, c))


def assert_same_points(a: LookupTable, b: LookupTable) -> None:
    np.testing.assert_array_equal(a.dp_pa, b.dp_pa)
    np.testing.assert_array_equal(a.lift_m, b.lift_m)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    for key in ("time_averaged_points", "time_average_windows", "lts_mean_points"):
        assert json.loads(a.attrs.get(key, "[]")) == json.loads(b.attrs.get(key, "[]")), key


@pytest.mark.parametrize("split", [([0, 2], [1, 3]), ([1, 2, 3], [0]), ([3], [0, 1, 2])])
def test_split_and_merged_again_is_the_table(tmp_path: Path, split) -> None:
    t = wide_table()
    a, b = (columns(t, s) for s in split)
    merged = merge_dp_levels(a, b)
    assert_same_points(merged, t)
    # and through the files, read as the ROM reads them
    pa, pb = write_table(tmp_path / "a.h5", a), write_table(tmp_path / "b.h5", b)
    table, out = merge_tables(pa, pb, tmp_path / "m.h5")
    back = read_table(out, allow_unconverged=True)
    assert_same_points(back, t)
    prov = back.attrs["provenance"]
    assert str(pa) in prov and str(pb) in prov and "solver settings S" in prov


def test_the_mesh_uncertainty_is_kept_point_for_point(tmp_path: Path) -> None:
    t = table_with_uncertainty()  # 3 lifts x 2 dp, GCI, two-mesh and no-estimate points
    a, b = columns(t, [1]), columns(t, [0])
    merged = merge_dp_levels(a, b)
    back = read_table(write_table(tmp_path / "m.h5", merged), allow_unconverged=True)
    u0, u1 = t.uncertainty, back.uncertainty
    assert u0 is not None and u1 is not None
    assert u1.resolutions == u0.resolutions
    for name in ("values", "u", "method", "order"):
        for q in ("alpha", "c_pv"):
            np.testing.assert_array_equal(getattr(u1, name)[q], getattr(u0, name)[q])
    np.testing.assert_array_equal(u1.n_cells, u0.n_cells)
    np.testing.assert_array_equal(u1.h_rel, u0.h_rel)


def _with(t: LookupTable, **changes) -> LookupTable:
    return replace(t, **changes)


@pytest.mark.parametrize(("edit", "fragment"), [
    (lambda b: _with(b, lift_m=b.lift_m * 1.01), "the lifts differ"),
    (lambda b: _with(b, dp_pa=np.array([1.0e5, 2.0e5])), r"hold the dp level\(s\) \[2.0\] bar"),
    (lambda b: _with(b, gas="Air"), "gas differs"),
    (lambda b: _with(b, T0_K=300.0), "T0_K differs"),
    (lambda b: _with(b, geometry={**b.geometry, "bore_diameter_m": 4e-3}), "geometry differs"),
    (lambda b: _with(b, attrs={**b.attrs, "provenance": "CFD batch 'axisymmetric' (/v): "
                                                        "solver settings T"}),
     "case settings differs"),
    (lambda b: _with(b, s_m=b.s_m * 2.0), "pressure stations s_m"),
])
def test_tables_that_do_not_belong_together_are_refused(edit, fragment) -> None:
    t = wide_table()
    a, b = columns(t, [0, 2]), columns(t, [1, 3])
    with pytest.raises(TableError, match=fragment):
        merge_dp_levels(a, edit(b))


def test_a_mesh_study_in_one_table_only_is_refused() -> None:
    t = table_with_uncertainty()
    a, b = columns(t, [0]), columns(t, [1])
    with pytest.raises(TableError, match="carries a mesh uncertainty and"):
        merge_dp_levels(a, replace(b, uncertainty=None))


def test_case_settings_is_the_provenance_after_the_work_folder() -> None:
    t = wide_table()
    assert case_settings(t) == "solver settings S"
    assert case_settings(replace(t, attrs={**t.attrs, "provenance": "unit test"})) == "unit test"


def test_a_merged_table_merges_again() -> None:
    t = wide_table()
    ab = merge_dp_levels(columns(t, [0]), columns(t, [2]))
    assert case_settings(ab) == "solver settings S"
    assert_same_points(merge_dp_levels(ab, columns(t, [1, 3])), t)
    bad = columns(t, [1, 3])
    bad = replace(bad, attrs={**bad.attrs, "provenance": "CFD batch 'axisymmetric' (/v): T"})
    with pytest.raises(TableError, match="case settings differs"):
        merge_dp_levels(ab, bad)


def test_cli_merges_and_refuses_to_overwrite_a_source(tmp_path: Path) -> None:
    t = wide_table()
    pa = write_table(tmp_path / "a.h5", completed(columns(t, [0, 1]), tmp_path / "a.h5"))
    pb = write_table(tmp_path / "b.h5", completed(columns(t, [2, 3]), tmp_path / "b.h5"))
    cmd = [sys.executable, "-m", "rom.cli", "tables", "merge", str(pa), str(pb)]
    ok = subprocess.run([*cmd, "--out", str(tmp_path / "m.h5")], capture_output=True,
                        text=True)
    assert ok.returncode == 0, ok.stderr
    assert "3 lifts x 4 dp levels [0.5, 1.0, 2.0, 4.0] bar, 9 of 12 points" in ok.stdout
    bad = subprocess.run([*cmd, "--out", str(pa)], capture_output=True, text=True)
    assert bad.returncode != 0 and "must differ from both source tables" in bad.stderr
    assert read_table(pa, allow_unconverged=True).dp_pa.size == 2  # the source is intact
