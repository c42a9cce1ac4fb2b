"""Scene files: extends chains, where relative file names point, choices, memory."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

from rom.scene import SCENES_DIR, SceneError, field_choices, list_scenes, load_scene


def test_shipped_scenes_extend_one_base_and_load() -> None:
    names = list_scenes()
    assert "discharge-60bar" in names
    assert not any(n.startswith("_") for n in names)  # bases are not scenes to run
    for name in names:
        text = (SCENES_DIR / f"{name}.toml").read_text()
        assert text.startswith('extends = "_reference-discharge"'), name
        assert load_scene(name).name == name


def test_extends_merges_key_by_key_and_child_wins(tmp_path: Path) -> None:
    (tmp_path / "base.toml").write_text(
        'name = "base"\ndescription = "d"\n[reed]\nthickness_m = 0.3e-3\ndamping_ratio = 0.05\n')
    (tmp_path / "child.toml").write_text('extends = "base.toml"\n[reed]\nthickness_m = 0.2e-3\n')
    sc = load_scene(tmp_path / "child.toml")
    assert sc.reed.thickness_m == 0.2e-3
    assert sc.reed.damping_ratio == 0.05
    assert sc.name == "child"  # the name is the file's own, never the base's
    assert sc.description == "d"


def test_extends_a_shipped_scene_from_a_user_file(tmp_path: Path) -> None:
    (tmp_path / "mine.toml").write_text(
        'extends = "discharge-60bar"\nname = "mine"\n[reed]\nthickness_m = 0.3e-3\n')
    sc = load_scene(tmp_path / "mine.toml")
    ref = load_scene("discharge-60bar")
    assert sc.reed.thickness_m == 0.3e-3
    assert sc.tables_path() == ref.tables_path()
    assert sc.source == ref.source


def test_extends_cycle_is_an_error(tmp_path: Path) -> None:
    (tmp_path / "a.toml").write_text('extends = "b.toml"\n')
    (tmp_path / "b.toml").write_text('extends = "a.toml"\n')
    with pytest.raises(SceneError, match="cycle"):
        load_scene(tmp_path / "a.toml")


def test_relative_file_in_scene_file_is_relative_to_that_file(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "s.toml").write_text(
        'extends = "discharge-60bar"\n[source]\nkind = "prescribed"\ncsv = "p.csv"\n')
    sc = load_scene(tmp_path / "sub" / "s.toml")
    assert Path(sc.source.csv) == (tmp_path / "sub" / "p.csv").resolve()


def test_relative_file_given_with_set_is_relative_to_the_working_directory(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    sc = load_scene("discharge-60bar", ["source.kind=prescribed", "source.csv=p0.csv",
                                        "tables.file=my.h5"])
    assert Path(sc.source.csv) == tmp_path.resolve() / "p0.csv"
    assert sc.tables_path() == tmp_path.resolve() / "my.h5"
    again = load_scene("discharge-60bar").with_changes({"tables.file": "other.h5"})
    assert again.tables_path() == tmp_path.resolve() / "other.h5"


def test_literal_choices_are_the_allowed_values() -> None:
    assert field_choices("fidelity", "model") == ("modal", "1d", "rigid_disk")
    with pytest.raises(SceneError,
                       match=r"fidelity.model = 'fem': allowed modal \| 1d \| rigid_disk"):
        load_scene(None, {"fidelity.model": "fem"})


def test_output_that_cannot_fit_in_memory_is_refused_naming_the_key() -> None:
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    # 24+ doubles per sample: this many samples need more than the whole memory
    n = math.ceil(total / 8 / 24)
    with pytest.raises(SceneError, match=r"run.output_interval_s = .*allowed >= "):
        load_scene(None, {"run.duration_s": 10.0, "run.output_interval_s": 10.0 / n})


def test_output_interval_that_does_not_divide_the_duration_is_refused() -> None:
    """0.18 s in steps of 7 us is 25,714.29 intervals: the series would end 2 us before
    the run's end, which the summary's figures would not say. The error names the key,
    the value and the two nearest allowed intervals, which are accepted."""
    with pytest.raises(SceneError, match=r"run.output_interval_s = 7e-06 does not divide "
                       r"run.duration_s = 0.18 \(25714.28571 intervals\).*allowed "
                       r"run.duration_s / n .* 7.000077778641985e-06 or "
                       r"6.99980556095664e-06"):
        load_scene(None, {"run.duration_s": 0.18, "run.output_interval_s": 7e-6})
    for ok in (7.000077778641985e-06, 6.99980556095664e-06, 0.18 / 3):  # the suggestions
        assert load_scene(None, {"run.duration_s": 0.18,
                                 "run.output_interval_s": ok}).run.output_interval_s == ok


def test_scene_folder_instead_of_file_is_a_clear_error(tmp_path: Path) -> None:
    d = tmp_path / "x.toml"
    d.mkdir()
    with pytest.raises(SceneError, match="is a folder"):
        load_scene(d)


def test_prescribed_csv_folder_is_a_clear_error_naming_the_key(tmp_path: Path) -> None:
    from rom.sources.prescribed import read_pressure_csv

    with pytest.raises(SceneError, match=r"source.csv = .*is a folder"):
        read_pressure_csv(tmp_path)
    binary = tmp_path / "p.csv"
    binary.write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(SceneError, match=r"source.csv = .*(cannot be read|header)"):
        read_pressure_csv(binary)


def test_a_shipped_name_wins_over_a_folder_of_that_name(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "discharge-60bar").mkdir()  # e.g. a run's output folder
    assert load_scene("discharge-60bar").name == "discharge-60bar"
    assert load_scene(None).name == "discharge-60bar"
    (tmp_path / "other").mkdir()
    with pytest.raises(SceneError, match="is a folder"):
        load_scene("other")

