"""The result file: round trip, schema version, files of the previous layout, clear errors."""

from __future__ import annotations

import dataclasses
import json

import h5py
import numpy as np
import pytest

from rom.results.result import Result
from rom.results.result_file import (
    MODAL,
    SCHEMA_VERSION,
    SERIES,
    ResultFileError,
    read_result,
    write_result,
)
from rom.scene import Scene, load_scene


def synthetic_result(scene: Scene, n: int = 101, n_reed: int = 8, n_ret: int = 3) -> Result:
    """A Result with random series of the right shapes (no physics)."""
    rng = np.random.default_rng(7)
    series = {name: rng.normal(size=n) for name in SERIES}
    series["t_s"] = np.arange(n) * 1e-5
    return Result(
        scene=scene, model="modal", **series,
        modal_reed=rng.normal(size=(n, n_reed)), modal_reed_velocity=rng.normal(size=(n, n_reed)),
        modal_retainer=rng.normal(size=(n, n_ret)),
        modal_retainer_velocity=rng.normal(size=(n, n_ret)),
        reed_omega_rad_s=rng.uniform(1e3, 1e6, n_reed),
        retainer_omega_rad_s=rng.uniform(1e3, 1e6, n_ret),
        stats={"n_steps": 123, "impacts_seat": 4, "failed": False,
               "extrapolation_notes": ["a note"]},
        table_sha256="ab" * 32, wall_time_s=0.25)


@pytest.fixture(scope="module")
def scene() -> Scene:
    return load_scene("discharge-60bar")


def test_round_trip_gives_equal_arrays_and_scalars(scene, tmp_path) -> None:
    res = synthetic_result(scene)
    back = read_result(write_result(tmp_path / "r.h5", res))
    assert isinstance(back, Result)
    for f in dataclasses.fields(Result):
        a, b = getattr(res, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(b, a, err_msg=f.name)  # exact: HDF5 stores float64
            assert b.dtype == a.dtype, f.name
        elif isinstance(a, Scene):
            assert b.to_dict() == a.to_dict()
        else:
            assert b == a, f.name
    with h5py.File(tmp_path / "r.h5") as fh:
        assert fh.attrs["schema_version"] == SCHEMA_VERSION


def test_without_modal_coordinates_the_modal_arrays_have_no_columns(scene, tmp_path) -> None:
    sc = scene.with_changes({"outputs.modal_coordinates": False})
    back = read_result(write_result(tmp_path / "r.h5", synthetic_result(sc)))
    assert back.modal_reed.shape == (101, 0) and back.reed_omega_rad_s.shape == (0,)
    np.testing.assert_array_equal(back.lift_m, synthetic_result(sc).lift_m)


def test_a_level_without_modes_round_trips(scene, tmp_path) -> None:
    res = synthetic_result(scene, n_reed=0, n_ret=0)  # the 1D model's shapes
    back = read_result(write_result(tmp_path / "r.h5", res))
    assert back.modal_reed.shape == (101, 0) and back.retainer_omega_rad_s.shape == (0,)


def test_file_of_the_previous_layout_reads_as_version_1(scene, tmp_path) -> None:
    # What the code before schema versions wrote: the same groups, no schema_version,
    # scene_base_dir or wall_time_s attribute (the wall time only in summary_json).
    path = write_result(tmp_path / "old.h5", synthetic_result(scene))
    with h5py.File(path, "a") as fh:
        for name in ("schema_version", "scene_base_dir", "wall_time_s"):
            del fh.attrs[name]
        fh.attrs["summary_json"] = json.dumps({"wall_time_s": 0.5})
    back = read_result(path)
    np.testing.assert_array_equal(back.lift_m, synthetic_result(scene).lift_m)
    assert back.wall_time_s == 0.5


@pytest.mark.parametrize(("section", "key", "value", "version"), [
    ("source", "throttle_exponent", 0.394, 2),  # the pre-energy-balance rig
    ("contact", "squeeze_min_gap_m", 5e-5, 3),  # the film before it grew to contact
])
def test_a_removed_scene_key_is_dropped_and_named(scene, tmp_path, section, key, value,
                                                   version) -> None:
    path = write_result(tmp_path / "old.h5", synthetic_result(scene))
    with h5py.File(path, "a") as fh:
        data = json.loads(fh.attrs["scene_json"])
        data[section][key] = value
        fh.attrs["scene_json"] = json.dumps(data)
        fh.attrs["schema_version"] = version
    back = read_result(path)
    assert back.stats["legacy_keys_dropped"] == [f"{section}.{key}"]
    assert back.scene.to_dict() == scene.to_dict()


@pytest.mark.parametrize("version", [SCHEMA_VERSION + 1, 0, "1"])
def test_unknown_schema_version_is_a_clear_error(scene, tmp_path, version) -> None:
    path = write_result(tmp_path / "new.h5", synthetic_result(scene))
    with h5py.File(path, "a") as fh:
        fh.attrs["schema_version"] = version
    with pytest.raises(ResultFileError, match="schema_version") as err:
        read_result(path)
    assert str(path) in str(err.value)


def test_missing_series_or_modal_dataset_is_named(scene, tmp_path) -> None:
    path = write_result(tmp_path / "r.h5", synthetic_result(scene))
    with h5py.File(path, "a") as fh:
        del fh["series/dp_pa"]
        del fh[f"modal/{MODAL[0]}"]
    with pytest.raises(ResultFileError, match="series/dp_pa") as err:
        read_result(path)
    assert str(path) in str(err.value)
    with h5py.File(path, "a") as fh:
        fh["series"].create_dataset("dp_pa", data=np.zeros(101))
    with pytest.raises(ResultFileError, match=f"modal/{MODAL[0]}"):
        read_result(path)


def test_not_a_result_file(tmp_path) -> None:
    with pytest.raises(ResultFileError, match="file not found"):
        read_result(tmp_path / "missing.h5")
    (tmp_path / "text.h5").write_text("not hdf5")
    with pytest.raises(ResultFileError, match="not a readable HDF5 file"):
        read_result(tmp_path / "text.h5")
    with h5py.File(tmp_path / "empty.h5", "w"):
        pass
    with pytest.raises(ResultFileError, match="not a result file") as err:
        read_result(tmp_path / "empty.h5")
    assert "empty.h5" in str(err.value)


def test_write_is_atomic(scene, tmp_path) -> None:
    path = write_result(tmp_path / "r.h5", synthetic_result(scene))
    before = path.read_bytes()
    bad = dataclasses.replace(synthetic_result(scene), stats={"x": object()})  # not JSON
    with pytest.raises(TypeError):
        write_result(path, bad)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["r.h5"]  # no temp file left
