"""Tests for rom.tables (schema, validate, table_file): round trip, refusals, atomic write,
shipped table."""

from __future__ import annotations

import math
from pathlib import Path

import h5py
import numpy as np
import pytest

from rom.tables.schema import DEFINITIONS, SCHEMA_VERSION, LookupTable, TableError
from rom.tables.table_file import read_table, write_table
from rom.tables.validate import validate_table

REFERENCE = Path(__file__).resolve().parent / "data" / "reference_discharge.h5"  # not shipped


def small_table(*, with_y: bool = False) -> LookupTable:
    rng = np.random.default_rng(1)
    n, m, k, n_y = 3, 2, 4, 2
    p_shape = (n, m, k, n_y) if with_y else (n, m, k)
    lift, dp, d_bore = np.array([0.1e-3, 0.2e-3, 0.4e-3]), np.array([1.0e5, 2.0e5]), 6e-3
    alpha = rng.uniform(0.4, 0.7, (n, m))  # below the choked-flux ceiling (0.79 at 2 bar)
    c_pv = rng.uniform(0.9, 1.2, (n, m))
    # the raw values the coefficients' definitions give (rom.tables.consistency): the
    # ideal nitrogen's upstream density at (p1 + dp, 293.15 K)
    a_bore = 0.25 * np.pi * d_bore**2
    rho0 = (101325.0 + dp) * 28.0134e-3 / (8.314462618 * 293.15)
    a_flow = np.minimum(np.pi * d_bore * lift, a_bore)[:, None]
    return LookupTable(
        lift_m=lift,
        dp_pa=dp,
        alpha=alpha,
        c_pv=c_pv,
        mdot_kg_s=alpha * a_flow * np.sqrt(2.0 * dp * rho0),
        force_n=c_pv * a_bore * dp,
        converged=np.ones((n, m), dtype=bool),
        pressure_star=rng.uniform(-0.1, 1.0, p_shape),
        s_m=np.linspace(0.0, 4e-3, k),
        y_m=np.array([-1e-3, 1e-3]) if with_y else None,
        pressure_axis="reed_s" if with_y else "radius",
        geometry={"bore_diameter_m": 6e-3, "seat_outer_diameter_m": 8e-3, "note": "test"},
        gas="Nitrogen",
        T0_K=293.15,
        p1_pa=101325.0,
        attrs={
            "solver": "testSolver",
            "openfoam_version": "v1912",
            "mesh_cells": '{"coarse": 1000}',
            "provenance": "unit test",
            "extra_int": 7,
            "extra_flag": True,
        },
    )


def write_good(tmp_path: Path, name: str = "good.h5") -> Path:
    return write_table(tmp_path / name, small_table())


def assert_refused(path: Path, *fragments: str, **kwargs: bool) -> TableError:
    with pytest.raises(TableError) as info:
        read_table(path, **kwargs)
    msg = str(info.value)
    assert path.name in msg, msg
    for frag in fragments:
        assert frag in msg, msg
    return info.value


# --------------------------------------------------------------------------- round trip


@pytest.mark.parametrize("with_y", [False, True])
def test_round_trip_exact(tmp_path: Path, with_y: bool) -> None:
    table = small_table(with_y=with_y)
    path = write_table(tmp_path / "sub" / "dir" / "t.h5", table)
    assert path == tmp_path / "sub" / "dir" / "t.h5"
    back = read_table(path)
    for name in ("lift_m", "dp_pa", "alpha", "c_pv", "mdot_kg_s", "force_n", "converged",
                 "pressure_star", "s_m"):
        a, b = getattr(table, name), getattr(back, name)
        assert a.dtype == b.dtype, name
        np.testing.assert_array_equal(a, b, err_msg=name)
    if with_y:
        np.testing.assert_array_equal(table.y_m, back.y_m)
    else:
        assert back.y_m is None
    assert back.pressure_axis == table.pressure_axis
    assert back.geometry == table.geometry
    assert back.gas == table.gas
    assert back.T0_K == table.T0_K
    assert back.p1_pa == table.p1_pa
    assert back.bore_diameter_m == 6e-3
    for key, value in table.attrs.items():
        assert back.attrs[key] == value and type(back.attrs[key]) is type(value), key
    assert back.attrs["schema_version"] == SCHEMA_VERSION
    for key, text in DEFINITIONS.items():
        assert back.attrs[key] == text
    assert back.attrs["created_utc"]
    assert back.attrs["project_revision"]
    assert back.path == path
    assert len(back.sha256()) == 64
    # a second read of the same bytes gives the same hash; write->read->write is stable
    assert read_table(path).sha256() == back.sha256()
    again = read_table(write_table(tmp_path / "again.h5", back))
    assert again.attrs == back.attrs


def test_arrays_are_read_only(tmp_path: Path) -> None:
    back = read_table(write_good(tmp_path))
    with pytest.raises(ValueError):
        back.c_pv[0, 0] = 0.0


# --------------------------------------------------------------------------- refusals


def test_missing_file(tmp_path: Path) -> None:
    assert_refused(tmp_path / "nope.h5", "not found")


def test_not_hdf5(tmp_path: Path) -> None:
    path = tmp_path / "junk.h5"
    path.write_text("not an hdf5 file")
    assert_refused(path, "HDF5")


def test_missing_dataset(tmp_path: Path) -> None:
    path = write_good(tmp_path)
    with h5py.File(path, "r+") as f:
        del f["mdot_kg_s"]
    assert_refused(path, "missing dataset", "mdot_kg_s")


def test_wrong_schema_version(tmp_path: Path) -> None:
    path = write_good(tmp_path)
    with h5py.File(path, "r+") as f:
        f.attrs["schema_version"] = 99
    assert_refused(path, "schema_version", "found 99", f"expected {SCHEMA_VERSION}")


@pytest.mark.parametrize("name", ["lift_m", "dp_pa", "s_m"])
def test_non_increasing_grid(tmp_path: Path, name: str) -> None:
    path = write_good(tmp_path)
    with h5py.File(path, "r+") as f:
        data = f[name][()]
        data[-1] = data[-2]
        f[name][...] = data
    assert_refused(path, name, "not strictly increasing", f"{name}[{len(data) - 2}]")


def test_nan(tmp_path: Path) -> None:
    path = write_good(tmp_path)
    with h5py.File(path, "r+") as f:
        data = f["c_pv"][()]
        data[1, 0] = np.nan
        data[2, 1] = np.inf
        f["c_pv"][...] = data
    assert_refused(path, "'c_pv'", "NaN/inf", "(1, 0)")


def test_nan_in_pressure_star(tmp_path: Path) -> None:
    path = write_good(tmp_path)
    with h5py.File(path, "r+") as f:
        data = f["pressure_star"][()]
        data[0, 1, 3] = np.inf
        f["pressure_star"][...] = data
    assert_refused(path, "'pressure_star'", "(0, 1, 3)")


def test_unconverged(tmp_path: Path) -> None:
    path = write_good(tmp_path)
    with h5py.File(path, "r+") as f:
        conv = f["converged"][()]
        conv[1, 1] = False
        conv[2, 0] = False
        f["converged"][...] = conv
    assert_refused(path, "2 of 6", "unconverged", "lift=0.0002 m, dp=200000 Pa",
                   "lift=0.0004 m, dp=100000 Pa")
    table = read_table(path, allow_unconverged=True)
    assert int((~table.converged).sum()) == 2


def test_bad_shape(tmp_path: Path) -> None:
    path = write_good(tmp_path)
    with h5py.File(path, "r+") as f:
        del f["force_n"]
        f["force_n"] = np.ones((2, 3))
    assert_refused(path, "shape mismatch", "'force_n'", "found (2, 3)", "expected (3, 2)")


def test_bad_pressure_star_shape(tmp_path: Path) -> None:
    path = write_good(tmp_path)
    with h5py.File(path, "r+") as f:
        del f["pressure_star"]
        f["pressure_star"] = np.ones((3, 2, 5))
    assert_refused(path, "'pressure_star'", "found (3, 2, 5)", "expected (3, 2, 4)")


def test_missing_attribute(tmp_path: Path) -> None:
    path = write_good(tmp_path)
    with h5py.File(path, "r+") as f:
        del f.attrs["provenance"]
    assert_refused(path, "missing required attribute", "provenance")


def test_bad_pressure_axis(tmp_path: Path) -> None:
    path = write_good(tmp_path)
    with h5py.File(path, "r+") as f:
        f.attrs["pressure_axis"] = "theta"
    assert_refused(path, "pressure_axis", "theta")


def test_validate_in_memory() -> None:
    table = small_table()
    with pytest.raises(TableError, match="in-memory table.*missing required attribute"):
        validate_table(table)  # auto attributes are only filled in by write_table
    bad = LookupTable(**{**vars(small_table()), "lift_m": np.array([1e-4, 1e-4, 2e-4])})
    with pytest.raises(TableError, match="never_written.h5.*lift_m.*not strictly increasing"):
        write_table(Path("/nonexistent/never_written.h5"), bad)


def test_write_refuses_invalid(tmp_path: Path) -> None:
    bad = LookupTable(**{**vars(small_table()), "c_pv": np.full((3, 2), np.nan)})
    target = tmp_path / "bad.h5"
    with pytest.raises(TableError, match="c_pv"):
        write_table(target, bad)
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- atomic write


def test_atomic_write_keeps_existing_table(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = write_good(tmp_path, "table.h5")
    before = target.read_bytes()
    original = h5py.Group.create_dataset
    opened: list[str] = []

    def failing(self: h5py.Group, name: str, *args: object, **kwargs: object) -> object:
        opened.append(self.file.filename)
        if name == "c_pv":
            raise RuntimeError("simulated crash mid-write")
        return original(self, name, *args, **kwargs)

    monkeypatch.setattr(h5py.Group, "create_dataset", failing)
    good = small_table()
    # another valid table: force and c_pv twice the first's
    changed = LookupTable(**{**vars(good), "force_n": 2.0 * good.force_n,
                             "c_pv": 2.0 * good.c_pv})
    with pytest.raises(RuntimeError, match="simulated crash"):
        write_table(target, changed)
    monkeypatch.undo()

    assert opened and all(Path(p).parent == tmp_path and p != str(target) for p in opened)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.h5"]
    np.testing.assert_array_equal(read_table(target).force_n, good.force_n)  # the old one


# --------------------------------------------------------------------------- shipped table


def test_reference_table() -> None:
    table = read_table(REFERENCE)
    assert table.attrs["provenance"].startswith("PROVISIONAL")
    assert table.pressure_axis == "radius"
    assert table.gas == "Nitrogen"
    assert REFERENCE.stat().st_size < 1_000_000
    assert bool(table.converged.all())

    d_b = table.bore_diameter_m
    a_bore = math.pi / 4.0 * d_b**2
    r_head = table.geometry["reed_head_diameter_m"] / 2.0
    r = table.s_m
    mask = r <= r_head * (1.0 + 1e-12)
    assert math.isclose(r[mask][-1], r_head, rel_tol=1e-12)  # head radius is a grid node
    integral = np.trapezoid(table.pressure_star[..., mask] * 2.0 * np.pi * r[mask], r[mask],
                            axis=-1)
    dp = table.dp_pa[np.newaxis, :]
    np.testing.assert_allclose(table.force_n, integral * dp, rtol=1e-9)
    np.testing.assert_allclose(table.c_pv, table.force_n / (a_bore * dp), rtol=1e-12)
    # p* <= 1 over the 4.5 mm head disk bounds c_pv by (4.5/3)^2 = 2.25; the model gives 1.3-1.6.
    assert np.all((table.c_pv > 1.3) & (table.c_pv < 1.6))
    assert table.pressure_star.max() <= 1.0 + 1e-12
    assert np.all((table.alpha > 0.3) & (table.alpha < 1.0))


@pytest.mark.parametrize("with_y", [False, True])
def test_plot_table_writes_png(tmp_path: Path, with_y: bool) -> None:
    """``tables show`` PNG for radial tables and for (s, y) tables (a fourth map panel)."""
    from rom.tables.report import plot_table, table_summary

    table = small_table(with_y=with_y)
    if with_y:
        from dataclasses import replace

        table = replace(table, y_m=np.array([0.0, 1e-3]))
    out = plot_table(table, tmp_path / "t.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "converged points: 6 of 6" in table_summary(table)


def test_converged_subgrid_drops_whole_rows_and_columns(tmp_path: Path) -> None:
    from rom.tables.trim import converged_subgrid, trim_table

    ok = np.ones((5, 4), bool)
    ok[0, :] = False          # a lift where nothing converged
    ok[1, 1:] = False         # converged only at the lowest dp
    ok[3, 2] = ok[4, 2] = False  # one dp level failing at two lifts
    rows, cols = converged_subgrid(ok)
    assert rows.tolist() == [2, 3, 4] and cols.tolist() == [0, 1, 3]
    assert ok[np.ix_(rows, cols)].all()
    with pytest.raises(TableError, match="no converged point"):
        converged_subgrid(np.zeros((2, 2), bool))
    table = small_table()
    conv = np.array(table.converged)
    conv[0, 1] = False
    from dataclasses import replace

    trimmed = trim_table(replace(table, converged=conv))
    assert trimmed.converged.all() and trimmed.converged.size == 4
    assert "dropped lifts" in trimmed.attrs["provenance"]
    read_table(write_table(tmp_path / "trim.h5", trimmed))  # a valid, complete table


def test_trim_restates_the_time_averaged_points_in_the_kept_grid(tmp_path: Path) -> None:
    """A trimmed table's ``time_averaged_points`` name the same (lift, dp) points in the
    kept grid's indices; points of dropped rows leave the list (they were shifted onto
    the next row and out of range before)."""
    import json
    from dataclasses import replace

    from rom.tables.report import table_summary
    from rom.tables.trim import trim_table

    table = small_table()  # 3 lifts x 2 dp
    conv = np.array(table.converged)
    conv[1, :] = False  # the middle lift row goes
    averaged = [[0, 1], [1, 0], [2, 0], [2, 1]]
    windows = [[1, 0, 1e-4, 3e-4], [2, 1, 1e-4, 5e-4]]
    attrs = {**table.attrs, "time_averaged_points": json.dumps(averaged),
             "time_average_windows": json.dumps(windows),
             "time_averaging": "time average 0.0001-0.0003 s; windows continued: "
                               "[1, 0] 0.0001-0.0003 s, [2, 1] 0.0001-0.0005 s"}
    trimmed = trim_table(replace(table, converged=conv, attrs=attrs))
    assert trimmed.lift_m.tolist() == [table.lift_m[0], table.lift_m[2]]
    assert json.loads(trimmed.attrs["time_averaged_points"]) == [[0, 1], [1, 0], [1, 1]]
    assert json.loads(trimmed.attrs["time_average_windows"]) == [[1, 1, 1e-4, 5e-4]]
    # the note's text names them by index too: it named the wrong lift after a trim
    assert trimmed.attrs["time_averaging"].endswith(
        "[dropped] 0.0001-0.0003 s, [1, 1] 0.0001-0.0005 s")
    back = read_table(write_table(tmp_path / "trim.h5", trimmed))
    assert "of which time-averaged: 3 " in table_summary(back)


def test_compare_tables_tool(tmp_path: Path) -> None:
    """tools/compare_tables.py: changes only where both tables converged, matched by value."""
    import dataclasses
    import importlib.util

    from rom.resources import tables_dir

    path = Path(__file__).resolve().parents[1] / "tools" / "compare_tables.py"
    spec = importlib.util.spec_from_file_location("compare_tables", path)
    assert spec is not None and spec.loader is not None
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    a = read_table(tables_dir() / "reference_valve_axisymmetric.h5",
                   allow_unconverged=True)
    conv = np.array(a.converged)
    conv[3, 2] = False  # one more point unconverged in B
    # B: alpha 10 % higher, c_pv 5 % lower, the first lift row missing
    b = dataclasses.replace(a, lift_m=a.lift_m[1:], alpha=a.alpha[1:] * 1.1,
                            c_pv=a.c_pv[1:] * 0.95, mdot_kg_s=a.mdot_kg_s[1:] * 1.1,
                            force_n=a.force_n[1:] * 0.95, converged=conv[1:],
                            pressure_star=a.pressure_star[1:], uncertainty=None)
    rows = tool.compare(a, b)
    assert len(rows) == (a.lift_m.size - 1) * a.dp_pa.size
    done = [r for r in rows if "skip" not in r]
    assert len(done) == int(conv[1:].sum()) > 0
    for r in done:
        assert r["d_alpha"] == pytest.approx(0.1, rel=1e-9)
        assert r["d_c_pv"] == pytest.approx(-0.05, rel=1e-9)
    skipped = {(r["lift_m"], r["dp_pa"]): r["skip"] for r in rows if "skip" in r}
    assert skipped[(a.lift_m[3], a.dp_pa[2])] == "B"
    assert tool.main([str(a.path), str(write_table(tmp_path / "b.h5", b)),
                      "--png", str(tmp_path / "c.png")]) == 0
    assert (tmp_path / "c.png").stat().st_size > 10_000
