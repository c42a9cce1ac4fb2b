"""The sweep worker's setup cache: the same arrays as a fresh assembly, under complete keys.

A part reused under a key that misses an input it depends on would silently run a scene
with another scene's setup; these tests build each part from a scene whose sections and
keys outside its key raise on any access, so such a miss fails here.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rom import load_scene
from rom.scene import SECTIONS, Scene
from rom.sweeps.setup_cache import (
    RESOURCE_SECTIONS,
    STRUCTURE_SECTIONS,
    STRUCTURE_UNREAD,
    SetupCache,
)
from rom.transient.assembly import Assembled, assemble


class _Poison:
    """A scene section that may not be read."""

    def __init__(self, name: str) -> None:
        object.__setattr__(self, "_name", name)

    def __getattr__(self, attr: str):
        raise AssertionError(f"read {self._name}.{attr}, which is not in the cache's key")


def _poison_keys(section: object, sec: str, names: set[str]) -> object:
    """The section with the keys ``names`` unreadable (the others as they are)."""
    cls = type(section)

    class Poisoned(cls):  # type: ignore[misc, valid-type]
        def __getattribute__(self, n: str):
            if n in names:
                raise AssertionError(f"read {sec}.{n}, which is not in the cache's key")
            return super().__getattribute__(n)

    return Poisoned(**{f.name: getattr(section, f.name) for f in dataclasses.fields(section)})


def _only(scene: Scene, sections: tuple[str, ...], unread: frozenset[str] = frozenset()
          ) -> Scene:
    changes: dict[str, object] = {s: _Poison(s) for s in SECTIONS if s not in sections}
    for sec in sections:
        names = {k.split(".")[1] for k in unread if k.startswith(f"{sec}.")}
        if names:
            changes[sec] = _poison_keys(getattr(scene, sec), sec, names)
    return dataclasses.replace(scene, **changes)  # type: ignore[arg-type]


def test_the_poison_bites() -> None:
    sc = _only(load_scene("discharge-60bar"), ("reed",), frozenset({"reed.damping_ratio"}))
    assert sc.reed.thickness_m > 0
    with pytest.raises(AssertionError, match="read reed.damping_ratio"):
        _ = sc.reed.damping_ratio
    with pytest.raises(AssertionError, match="read contact.seat"):
        _ = sc.contact.seat


@pytest.mark.parametrize("overrides", [
    {}, {"retainer.present": False}, {"fidelity.retainer": "rigid"},
    {"reed.clamp_effective_length_m": 0.0}, {"fidelity.bore_gas_inertia": True},
])
def test_structure_reads_only_its_key(overrides) -> None:
    from rom.structure.bodies import build_structure

    sc = load_scene("discharge-60bar", overrides)
    build_structure(_only(sc, STRUCTURE_SECTIONS, STRUCTURE_UNREAD))


@pytest.mark.parametrize("scene", ["discharge-60bar", "discharge-surge", "free-oscillation"])
def test_resources_and_gas_tables_read_only_their_key(scene) -> None:
    from rom.transient.inputs import check_scene_resources, scene_gas_tables

    sc = _only(load_scene(scene), RESOURCE_SECTIONS)
    scene_gas_tables(sc, check_scene_resources(sc).table)


def _assert_same(a: Assembled, b: Assembled) -> None:
    for name in ("par", "y0", "atol"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    for name in ("st", "fl", "gs", "src"):
        for i, (x, y) in enumerate(zip(getattr(a, name), getattr(b, name), strict=True)):
            np.testing.assert_array_equal(x, y, err_msg=f"{name}[{i}]")
    assert a.table_mismatches == b.table_mismatches


def test_cached_assembly_is_the_fresh_one_and_reuses_what_it_can() -> None:
    cache = SetupCache()
    base = load_scene("discharge-60bar")
    scenes = [base,
              base.with_changes({"reed.damping_ratio": 0.01}),       # same structure
              base.with_changes({"fidelity.bore_gas_inertia": True}),  # the same, other par
              base.with_changes({"source.test_pressure_bar": 30.0}),  # other gas tables
              base.with_changes({"reed.thickness_m": 0.3e-3})]       # other structure
    for sc in scenes:
        asm, _ = cache.assemble(sc)
        _assert_same(asm, assemble(sc))
    assert (cache.structures.misses, cache.structures.hits) == (2, 3)
    # the projected loads need no gas: the test-pressure scene reuses them
    assert (cache.loads.misses, cache.loads.hits) == (2, 3)
    assert (cache.fluids.misses, cache.fluids.hits) == (3, 2)
