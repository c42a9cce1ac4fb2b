"""Tests of rom.scene: shipped scenes, validation messages, overrides, and a
property test of the beam scaling laws through the whole scene -> modes path."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rom.scene import (
    SceneError,
    list_scenes,
    load_scene,
    parse_override,
    resolve_scene_path,
)
from rom.structure.bodies import modes_summary


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.mark.parametrize("name", list_scenes())
def test_every_shipped_scene_loads(name: str) -> None:
    sc = load_scene(name)
    assert sc.name == name
    assert resolve_scene_path(name).stem == name
    assert sc.tables_path().exists()
    # Round trip: the filled-in dict rebuilds an equal scene.
    assert sc.with_changes({}) == sc


def test_shipped_scene_list_not_empty() -> None:
    assert "discharge-60bar" in list_scenes()


# Each bad input: (override key, value, strings the message must contain).
BAD = [
    pytest.param("reed.thickness_m", "abc", ["reed.thickness_m", "'abc'", "number"],
                 id="string-for-float"),
    pytest.param("reed.elements", 40.5, ["reed.elements", "40.5", "integer"],
                 id="float-for-int"),
    pytest.param("retainer.present", 1, ["retainer.present", "1", "true or false"],
                 id="int-for-bool"),
    pytest.param("reed.thickness_m", True, ["reed.thickness_m", "True", "number"],
                 id="bool-for-float"),
    pytest.param("reed.thickness_m", -1e-3, ["reed.thickness_m", repr(-1e-3), "out of range"],
                 id="negative-thickness"),
    pytest.param("reed.damping_ratio", 1.5, ["reed.damping_ratio", "1.5", "out of range"],
                 id="above-range"),
    pytest.param("run.rtol", math.nan, ["run.rtol", "nan", "finite"], id="nan"),
    pytest.param("fidelity.model", "3d", ["fidelity.model", "'3d'", "modal", "1d"],
                 id="bad-choice"),
    pytest.param("valve.seat_outer_diameter_m", 3e-3,
                 ["valve.seat_outer_diameter_m", "0.003", "valve.bore_diameter_m"],
                 id="seat-inside-bore"),
    pytest.param("valve.seat_outer_diameter_m", 3.8e-3,
                 ["valve.seat_outer_diameter_m", "0.0038", "must exceed"], id="seat-equals-bore"),
    pytest.param("retainer.land_length_m", 15e-3,
                 ["retainer.land_length_m", "0.015", "before the seat"], id="land-beyond-seat"),
]


@pytest.mark.parametrize(("key", "value", "needles"), BAD)
def test_bad_value_is_named(scene, key: str, value, needles: list[str]) -> None:
    for build in (lambda: scene.with_changes({key: value}),
                  lambda: load_scene(None, {key: value})):
        with pytest.raises(SceneError) as exc:
            build()
        msg = str(exc.value)
        for needle in needles:
            assert needle in msg, (needle, msg)


@pytest.mark.parametrize(("key", "needle"), [
    ("reed.thicknes_m", "reed.thicknes_m"),      # unknown key in a known section
    ("valves.bore_diameter_m", "valves"),        # unknown section
    ("thickness_m", "thickness_m"),              # no section at all
])
def test_unknown_key_is_named(scene, key: str, needle: str) -> None:
    with pytest.raises(SceneError, match="unknown") as exc:
        scene.with_changes({key: 1.0})
    assert needle in str(exc.value)
    with pytest.raises(SceneError, match="unknown"):
        load_scene(None, {key: 1.0})


def test_unknown_section_in_file_is_named(tmp_path) -> None:
    p = tmp_path / "bad.toml"
    p.write_text('name = "bad"\n[valvee]\nbore_diameter_m = 6e-3\n')
    with pytest.raises(SceneError, match="valvee"):
        load_scene(p)
    p.write_text('name = "bad"\n[reed]\nthickness_m = "thin"\n')
    with pytest.raises(SceneError, match=r"reed\.thickness_m = 'thin'"):
        load_scene(p)
    p.write_text('name = "bad"\n[reed\n')
    with pytest.raises(SceneError, match="not valid TOML"):
        load_scene(p)


def test_missing_scene_lists_shipped() -> None:
    with pytest.raises(SceneError) as exc:
        load_scene("no-such-scene")
    msg = str(exc.value)
    assert "no-such-scene" in msg
    for name in list_scenes():
        assert name in msg
    with pytest.raises(SceneError, match="does not exist"):
        load_scene("missing.toml")


def test_prescribed_source_needs_csv(scene) -> None:
    with pytest.raises(SceneError, match="source.csv"):
        scene.with_changes({"source.kind": "prescribed"})


@pytest.mark.parametrize(("text", "key", "value", "typ"), [
    ("reed.thickness_m=0.3e-3", "reed.thickness_m", 0.3e-3, float),
    ("fidelity.model=1d", "fidelity.model", "1d", str),
    ("retainer.present=false", "retainer.present", False, bool),
    ("reed.elements = 60", "reed.elements", 60, int),
    ('tables.file="x=y.h5"', "tables.file", "x=y.h5", str),  # only the first '=' splits
])
def test_parse_override(text: str, key: str, value, typ: type) -> None:
    k, v = parse_override(text)
    assert k == key and v == value and type(v) is typ


def test_parse_override_needs_equals() -> None:
    with pytest.raises(SceneError, match="KEY=VALUE"):
        parse_override("reed.thickness_m")


def test_override_list_applies(scene) -> None:
    sc = load_scene(None, ["reed.thickness_m=0.3e-3", "fidelity.model=1d",
                           "retainer.present=false"])
    assert sc.reed.thickness_m == 0.3e-3
    assert sc.fidelity.model == "1d"
    assert sc.retainer.present is False


def test_with_changes_returns_new_scene(scene) -> None:
    before = scene.to_dict()
    new = scene.with_changes({"reed.thickness_m": 0.3e-3, "run.duration_s": 0.01})
    assert new is not scene
    assert new.reed.thickness_m == 0.3e-3 and new.run.duration_s == 0.01
    assert scene.reed.thickness_m == 0.25e-3 and scene.run.duration_s == 0.22
    assert scene.to_dict() == before
    # Untouched keys carry over, and integers given for floats become floats.
    assert new.retainer == scene.retainer
    assert type(scene.with_changes({"source.test_pressure_bar": 30}).source.test_pressure_bar) \
        is float


# ---------------------------------------------------------------------------
# property test: beam scaling laws through scene -> structure -> modes
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def base_modes(scene):
    return modes_summary(scene)


@settings(max_examples=15, deadline=None, database=None)
@given(thickness=st.floats(0.1e-3, 0.5e-3), coating=st.floats(0.0, 2.0))
def test_frequency_scaling_with_thickness_and_coating(scene, base_modes, thickness: float,
                                                      coating: float) -> None:
    sc = scene.with_changes({"reed.thickness_m": thickness, "reed.coating_mass_ratio": coating})
    ms = modes_summary(sc)
    for arr in (ms.reed_free_hz, ms.reed_mounted_hz, ms.retainer_hz):
        assert np.all(np.isfinite(arr)) and np.all(np.array(arr) > 0)
    # Euler-Bernoulli: EI ~ t^3 and mass per length ~ t (1 + coating), so every
    # frequency scales as t / sqrt(1 + c) exactly in the FE model too (both
    # matrices scale by constants). Derived tolerance: the eigensolver errs by
    # ~eps * lambda_max in omega^2, i.e. ~1e-8 relative on the first mode of the
    # 40-element reed (measured 6e-9 between two solves); 1e-6 is 100x that.
    t0 = scene.reed.thickness_m
    scale = (thickness / t0) / math.sqrt(1.0 + coating)
    np.testing.assert_allclose(ms.reed_free_hz, scale * np.array(base_modes.reed_free_hz),
                               rtol=1e-6)
    np.testing.assert_allclose(ms.reed_mounted_hz,
                               scale * np.array(base_modes.reed_mounted_hz), rtol=1e-6)
    # The retainer does not know about the reed.
    np.testing.assert_allclose(ms.retainer_hz, base_modes.retainer_hz, rtol=1e-12)
    assert ms.reed_mass_kg == pytest.approx(
        base_modes.reed_mass_kg * thickness / t0 * (1 + coating), rel=1e-12)
