"""Propagating a table's mesh uncertainty: the shifted tables, the bands over the 3 x 3
grid of shifts, and ``flapper run --uncertainty`` end to end."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rom.resources import tables_dir
from rom.results.uncertainty_band import GRID, interval_band, run_name, scalar_band
from rom.tables.perturb import check_uncertainty_usable, perturbed_table
from rom.tables.schema import LookupTable, TableError
from rom.tables.table_file import read_table, write_table
from rom.tables.uncertainty import mesh_uncertainty

SHIPPED = tables_dir() / "reference_valve_axisymmetric.h5"


def with_uncertainty(table: LookupTable, rel_alpha: float, rel_c_pv: float) -> LookupTable:
    """``table`` with a known uncertainty: a two-mesh study at r = 2 whose coarse values
    are f (1 - rel / 3), so that U = 3 |f1 - f2| / (2 - 1) = rel x f exactly."""
    n, m = table.alpha.shape
    vals = {q: np.stack([getattr(table, q), getattr(table, q) * (1 - r / 3)], axis=-1)
            for q, r in (("alpha", rel_alpha), ("c_pv", rel_c_pv))}
    cells = np.broadcast_to([4000, 1000], (n, m, 2))
    return replace(table, uncertainty=mesh_uncertainty(vals, cells, (1, 0.5), dim=2))


# --------------------------------------------------------------------------- shifted tables


def test_shifted_table_moves_alpha_with_mdot_and_c_pv_with_force() -> None:
    t = with_uncertainty(read_table(SHIPPED), 0.03, 0.04)
    up = perturbed_table(t, +1, -1)
    np.testing.assert_allclose(up.alpha, t.alpha * 1.03, rtol=1e-12)
    np.testing.assert_allclose(up.mdot_kg_s, t.mdot_kg_s * 1.03, rtol=1e-12)
    np.testing.assert_allclose(up.c_pv, t.c_pv * 0.96, rtol=1e-12)
    np.testing.assert_allclose(up.force_n, t.force_n * 0.96, rtol=1e-12)
    # the distribution keeps its shape (the ROM scales its resultant to the force)
    np.testing.assert_array_equal(up.pressure_star, t.pressure_star)
    assert up.uncertainty is None and "alpha +1 U, c_pv -1 U" in up.attrs["provenance"]
    same = perturbed_table(t, 0, 0)
    for name in ("alpha", "mdot_kg_s", "c_pv", "force_n"):
        np.testing.assert_array_equal(getattr(same, name), getattr(t, name))


def test_shifts_that_cannot_be_made_are_refused() -> None:
    t = read_table(SHIPPED)
    with pytest.raises(TableError, match="no mesh uncertainty"):
        perturbed_table(replace(t, uncertainty=None), 1, 0)
    t = with_uncertainty(t, 0.03, 0.04)
    with pytest.raises(TableError, match="s_alpha = 2"):
        perturbed_table(t, 2, 0)
    with pytest.raises(TableError, match="not > 0"):
        perturbed_table(with_uncertainty(read_table(SHIPPED), 0.03, 1.5), 0, -1)


# --------------------------------------------------------------------------- bands


def test_scalar_band_of_a_monotone_and_a_non_monotone_output() -> None:
    lin = {s: 1.0 + 0.1 * s[0] - 0.02 * s[1] for s in GRID}
    b = scalar_band(lin)
    assert (b["low"], b["high"]) == pytest.approx((0.88, 1.12))
    assert (b["low_run"], b["high_run"]) == ("alpha-U_c_pv+U", "alpha+U_c_pv-U")
    assert b["monotone_in_alpha"] and b["monotone_in_c_pv"] and b["extremes_at_corners"]
    assert b["high_rel"] == pytest.approx(0.12)
    # a peak at the nominal run (a threshold the shifts cross): not bounded by the corners
    peak = {s: 1.0 - 0.1 * (s[0] ** 2 + s[1] ** 2) for s in GRID}
    b = scalar_band(peak)
    assert b["high_run"] == "nominal" and not b["extremes_at_corners"]
    assert not b["monotone_in_alpha"] and not b["monotone_in_c_pv"]


def test_interval_band_matches_intervals_within_one_period() -> None:
    def summ(t, f, t_max=1.0):
        return {"interval_times_s": t, "interval_frequencies_hz": f,
                "time_of_max_lift_s": t_max}

    base = summ([0.010, 0.011], [1000.0, 1100.0])
    runs = {s: summ([0.0102, 0.0111], [990.0, 1120.0]) for s in GRID}
    runs[(0, 0)] = base
    runs[(1, 1)] = summ([0.0111], [1130.0])  # lost its first interval
    rows = interval_band(runs, "opening")
    assert [r["nominal_hz"] for r in rows] == [1000.0, 1100.0]
    assert (rows[0]["low_hz"], rows[0]["high_hz"], rows[0]["n_runs"]) == (990.0, 1000.0, 8)
    # 11.1 ms is 1.1 ms, more than the first nominal interval's 1 ms period, away
    assert rows[0]["missing_runs"] == ["alpha+U_c_pv+U"]
    assert (rows[1]["low_hz"], rows[1]["high_hz"], rows[1]["n_runs"]) == (1100.0, 1130.0, 9)
    assert interval_band(runs, "closing") == []
    assert run_name((0, 0)) == "nominal" and run_name((-1, 0)) == "alpha-U_c_pv0"


# --------------------------------------------------------------------------- end to end


def test_the_shipped_table_carries_an_uncertainty_at_every_converged_point() -> None:
    table = read_table(SHIPPED)
    check_uncertainty_usable(table, "a mesh study")  # raises where a point has none
    u = table.uncertainty
    assert u is not None and u.resolutions[0] == 1.0 and len(u.resolutions) >= 2


def test_a_table_without_uncertainty_is_refused_before_any_run(tmp_path, capsys) -> None:
    from rom import api
    from rom.cli import main

    bare = write_table(tmp_path / "bare.h5", replace(read_table(SHIPPED), uncertainty=None))
    with pytest.raises(TableError) as info:
        api.run_uncertainty(overrides={"tables.file": str(bare)}, out=tmp_path / "o")
    msg = str(info.value)
    assert str(bare) in msg and "--mesh-study 0.707,0.5" in msg and "--work" in msg
    assert not (tmp_path / "o").exists()
    assert main(["run", "--uncertainty", "--set", f"tables.file={bare}",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr()
    assert "no mesh uncertainty" in err.err and "running" not in err.out


@pytest.mark.slow
def test_band_contains_the_nominal_and_widens_with_the_uncertainty(tmp_path) -> None:
    """Default scene, first 30 ms (opening and the maximum lift at 26.9 ms), on the
    shipped table with U = 0, then 3 / 4 % (the mid-lift mesh uncertainty the docs
    estimate for alpha and c_pv), then twice that."""
    from rom import api

    bands = {}
    for k, (ra, rc) in enumerate(((0.0, 0.0), (0.03, 0.04), (0.06, 0.08))):
        f = write_table(tmp_path / f"t{k}.h5", with_uncertainty(read_table(SHIPPED), ra, rc))
        done = api.run_uncertainty(overrides={"tables.file": str(f), "run.duration_s": 0.03},
                                   out=tmp_path / f"run{k}", plots=False)
        on_disk = json.loads((tmp_path / f"run{k}" / "uncertainty.json").read_text())
        assert on_disk["outputs"] == done.band["outputs"]
        assert len(on_disk["runs"]) == 9
        bands[k] = done.band["outputs"]
    for key in ("max_lift_m", "peak_mdot_kg_s", "max_dp_pa"):
        zero, one, two = (bands[k][key] for k in range(3))
        # no uncertainty: the shifted tables are the table, so every run is the nominal
        assert zero["low"] == zero["nominal"] == zero["high"]
        assert one["nominal"] == zero["nominal"] == two["nominal"]
        assert one["low"] < one["nominal"] < one["high"], key
        assert two["low"] < one["low"] and two["high"] > one["high"], key
        assert one["extremes_at_corners"], key
    # the physics of the corners: more force opens the valve further against the retainer
    # (its deflection), more flow drains the rig's chamber and lowers dp
    assert bands[1]["max_lift_m"]["high_run"].endswith("c_pv+U")
    assert bands[1]["peak_mdot_kg_s"]["high_run"].startswith("alpha+U")
    assert bands[1]["max_dp_pa"]["high_run"].startswith("alpha-U")
    assert math.isfinite(bands[1]["max_dp_pa"]["low_rel"])


def test_uncertainty_json_keys(tmp_path: Path) -> None:
    """The documented keys of uncertainty.json, from band_record on stand-in summaries."""
    from rom.results.uncertainty_band import RUN_KEYS, band_record

    s = {k: 1.0 for k in RUN_KEYS}
    s.update(interval_times_s=[0.01], opening_interval_frequencies_hz=[1000.0],
             closing_interval_frequencies_hz=[], interval_frequencies_hz=[1000.0],
             time_of_max_lift_s=0.02)
    rec = band_record({g: s for g in GRID}, scene="x", table="t.h5", table_sha256="0",
                      digest={}, table_files={run_name(g): "f" for g in GRID})
    assert list(rec) == ["schema_version", "scene", "table", "table_sha256", "shifts",
                         "table_uncertainty", "runs", "outputs", "opening_intervals",
                         "closing_intervals", "interval_counts"]
    assert set(rec["outputs"]) == {"max_lift_m", "peak_mdot_kg_s", "max_dp_pa"}
    assert rec["opening_intervals"][0]["n_runs"] == 9
    json.dumps(rec, allow_nan=False)


def test_a_run_leaves_no_earlier_runs_files_beside_its_own(tmp_path) -> None:
    """Every file a run with plots, VTK and --uncertainty writes is one of RUN_OUTPUTS,
    and the next run into the folder (another scene, --overwrite, no plots) removes
    them: the band of 60 bar stayed beside a 10 bar result before (review finding).
    A file a run does not write is left alone."""
    from rom import api
    from rom.output_paths import RUN_OUTPUTS

    out = tmp_path / "o"
    (out / "notes.txt").parent.mkdir(parents=True)
    (out / "notes.txt").write_text("mine")
    done = api.run_uncertainty("discharge-60bar", overrides={"run.duration_s": 0.002},
                               out=out, plots=True, vtk=True)
    written = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert {"uncertainty.json", "lift_pressure.png", "deflection.pvd"} <= written
    assert all(any(Path(w).match(pat) for pat in RUN_OUTPUTS) for w in written - {"notes.txt"})
    assert all(f.is_file() for f in done.files)
    api.run("discharge-10bar", overrides={"run.duration_s": 0.002}, out=out, plots=False,
            overwrite=True)
    left = sorted(p.relative_to(out).as_posix() for p in out.rglob("*"))
    assert left == ["notes.txt", "result.h5", "scene.json", "summary.json"]


def test_run_uncertainty_with_overrides_writes_to_their_folder(tmp_path, monkeypatch) -> None:
    """Without ``out``, the overrides' own folder (``out/SCENE+KEY=VALUE``), as ``run``
    chooses: it wrote into the plain scene's ``out/SCENE`` (review finding)."""
    from rom import api

    monkeypatch.chdir(tmp_path)
    done = api.run_uncertainty("discharge-60bar", overrides={"run.duration_s": 0.002},
                               plots=False)
    assert done.nominal.out_dir == Path("out") / "discharge-60bar+run.duration_s=0.002"
    assert not (tmp_path / "out" / "discharge-60bar").exists()


def test_a_shift_the_table_cannot_take_fails_before_the_nominal_run_writes(tmp_path) -> None:
    """An uncertainty above alpha at one point makes alpha - U non-physical: the shifted
    tables were made after the nominal run had written result.h5 and summary.json, so
    the run exited with an error beside a half-done folder (review finding)."""
    import dataclasses

    from rom import api

    t = read_table(SHIPPED)
    u = t.uncertainty
    ua = np.array(u.u["alpha"])
    ua[12, 7] = 1.5 * t.alpha[12, 7]
    big = write_table(tmp_path / "big.h5", dataclasses.replace(
        t, uncertainty=dataclasses.replace(u, u={"alpha": ua, "c_pv": u.u["c_pv"]}),
        path=None, file_sha256=None))
    with pytest.raises(TableError, match="not > 0"):
        api.run_uncertainty(overrides={"tables.file": str(big), "run.duration_s": 0.002},
                            out=tmp_path / "o", plots=False)
    assert not (tmp_path / "o").exists()


def test_a_shifted_table_is_stamped_as_a_new_file(tmp_path) -> None:
    """The shifted tables carried their source's creation time and code revision as
    their own (review finding); they keep them as source_*, as a trimmed table does."""
    src = read_table(SHIPPED)
    path = write_table(tmp_path / "s.h5", perturbed_table(src, 1, -1))
    shifted = read_table(path)
    assert shifted.attrs["source_created_utc"] == src.attrs["created_utc"]
    assert shifted.attrs["created_utc"] != src.attrs["created_utc"]


def test_clearing_leaves_a_folder_without_a_run_and_the_scenes_own_table(tmp_path) -> None:
    """Only a folder an earlier run wrote (its scene.json) is cleared, and never a file
    the scene reads: a table kept in uncertainty/ and used by the scene was deleted (a
    final-read finding)."""
    import shutil

    from rom import api

    out = tmp_path / "o"
    (out / "uncertainty").mkdir(parents=True)
    (out / "frequency.png").write_bytes(b"a user's own file")
    api.run("discharge-60bar", overrides={"run.duration_s": 0.002}, out=out, plots=False)
    assert (out / "frequency.png").read_bytes() == b"a user's own file"  # no run before
    table = out / "uncertainty" / "table_alpha+U_c_pv+U.h5"
    shutil.copy(SHIPPED, table)
    api.run("discharge-10bar", overrides={"run.duration_s": 0.002,
                                          "tables.file": str(table)},
            out=out, plots=False, overwrite=True)
    assert table.is_file() and not (out / "frequency.png").exists()
