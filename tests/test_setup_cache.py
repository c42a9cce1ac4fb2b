"""The cached set-up of a run (rom.transient.setup_cache) is what it replaces, bit for bit,
and any change of what it depends on misses the cache."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rom import disk_cache
from rom.flow.forcing import build_fluid_grids
from rom.results.impacts import first_mode_hz
from rom.scene import load_scene
from rom.structure.bodies import build_structure, modes_summary
from rom.structure.modes_cache import cached_first_mode_hz
from rom.transient.contact import scene_chi
from rom.transient.inputs import load_scene_table, scene_gas_tables
from rom.transient.setup_cache import cached_chi, cached_fluid_grids

FIELDS = ("lift_grid_m", "dp_grid_pa", "modal_load", "force_per_pa", "cd_nozzle", "alpha",
          "projection_scale")


@pytest.fixture()
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv(disk_cache.CACHE_ENV, str(tmp_path / "cache"))
    return tmp_path / "cache"


def _kinds(cache: Path, kind: str) -> int:
    return len(list((cache / "data").glob(f"{kind}-*.npz")))


def test_cached_fluid_grids_equal_a_fresh_build(cache: Path) -> None:
    sc = load_scene("discharge-60bar")
    st = build_structure(sc)
    table = load_scene_table(sc)
    gas = scene_gas_tables(sc, table)
    fresh = build_fluid_grids(st, table, gas)
    first = cached_fluid_grids(sc, st, table, gas)  # a miss: built and written
    again = cached_fluid_grids(sc, st, table, gas)  # from disk
    assert _kinds(cache, "fluid-grids") == 1
    for f in FIELDS:
        for got in (first, again):
            a, b = getattr(fresh, f), getattr(got, f)
            assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), f


@pytest.mark.parametrize("change", [{"reed.thickness_m": 0.3e-3}, {"fidelity.reed_modes": 6},
                                    {"fidelity.contact_points": 20},
                                    {"valve.bore_diameter_m": 4.0e-3}])
def test_fluid_grids_miss_on_a_structural_change(cache: Path, change: dict) -> None:
    sc = load_scene("discharge-60bar")
    other = sc.with_changes({**change, "tables.accept_mismatch": True})
    for s in (sc, other):
        table = load_scene_table(s)
        cached_fluid_grids(s, build_structure(s), table, scene_gas_tables(s, table))
    assert _kinds(cache, "fluid-grids") == 2


def test_fluid_grids_miss_on_other_gas_tables(cache: Path) -> None:
    from rom.flow.gas_tables import build_gas_tables

    sc = load_scene("discharge-60bar")
    st = build_structure(sc)
    table = load_scene_table(sc)
    gas = scene_gas_tables(sc, table)
    cached_fluid_grids(sc, st, table, gas)
    gas2 = build_gas_tables(gas.fluid, gas.T0_K, gas.p_min_pa, 2.0 * gas.p_max_pa)
    cached_fluid_grids(sc, st, table, gas2)
    assert _kinds(cache, "fluid-grids") == 2


def test_fluid_grids_are_not_cached_for_a_table_without_a_file(cache: Path) -> None:
    import dataclasses

    sc = load_scene("discharge-60bar")
    table = dataclasses.replace(load_scene_table(sc), file_sha256=None)
    g = cached_fluid_grids(sc, build_structure(sc), table, scene_gas_tables(sc, table))
    assert g.modal_load.size and _kinds(cache, "fluid-grids") == 0


def test_cached_chi_and_first_modes_are_the_computed_ones(cache: Path) -> None:
    sc = load_scene("discharge-60bar")
    for _ in range(2):  # a miss, then a hit
        assert cached_chi(sc) == scene_chi(sc)
        m = modes_summary(sc, 1)
        assert cached_first_mode_hz(sc) == (m.reed_free_hz[0], m.reed_mounted_hz[0])
        assert first_mode_hz(sc) == cached_first_mode_hz(sc)
    no_ret = sc.with_changes({"retainer.present": False})
    assert cached_first_mode_hz(no_ret) == (modes_summary(no_ret, 1).reed_free_hz[0], None)
    other = sc.with_changes({"contact.restitution": 0.5})
    assert cached_chi(other) == scene_chi(other) != cached_chi(sc)
    assert _kinds(cache, "restitution-chi") == 2


def test_the_default_run_is_the_same_from_the_cache(cache: Path) -> None:
    """Assembled arrays of a run with an empty cache and of one reading it are equal."""
    from rom.transient.assembly import assemble

    sc = load_scene("discharge-60bar")
    a = assemble(sc)
    b = assemble(sc)
    for x, y in zip((*a.st, *a.fl, *a.gs, a.par, a.y0, a.atol),
                    (*b.st, *b.fl, *b.gs, b.par, b.y0, b.atol), strict=True):
        assert np.asarray(x).tobytes() == np.asarray(y).tobytes()
