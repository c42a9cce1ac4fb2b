"""The disk cache of set-up tables (rom.disk_cache): a hit is the fresh build bit for bit,
any change of a key component misses, and a damaged or foreign file is rebuilt, never
trusted and never a crash."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from rom import disk_cache
from rom.flow import eos_cache, gas_tables, volume_gas

SMALL = {"fluid": "Nitrogen", "T0_K": 300.0, "p_min_pa": 5e4, "p_max_pa": 1e6,
         "n_p": 6, "n_pr": 11, "n_rho": 9}
ARRAYS = ("log_p_grid", "pr_grid", "G_nozzle", "G_published", "rho_grid", "p_of_rho",
          "rho_up", "pr_crit", "kappa_up")


@pytest.fixture()
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A fresh, empty cache folder, and no in-memory cache in the way."""
    monkeypatch.setenv(disk_cache.CACHE_ENV, str(tmp_path / "cache"))
    gas_tables._build_cached.cache_clear()
    volume_gas.build_volume_gas.cache_clear()
    return tmp_path / "cache"


def _entries(cache: Path, kind: str) -> list[Path]:
    return sorted((cache / "data").glob(f"{kind}-*.npz"))


def _same_tables(a: gas_tables.GasTables, b: gas_tables.GasTables) -> None:
    for name in ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), name  # bit for bit, nan and -0.0 included
        assert not y.flags.writeable, name
    assert a.kappa.hex() == b.kappa.hex() and a.mu_pa_s.hex() == b.mu_pa_s.hex()


def test_cached_gas_tables_equal_a_fresh_build_bit_for_bit(cache: Path) -> None:
    fresh = gas_tables.GasTables("Nitrogen", 300.0,
                                 **{n: gas_tables.readonly_array(v) if isinstance(v, np.ndarray)
                                    else v for n, v in gas_tables._build_arrays(
                                        *SMALL.values()).items()})
    first = gas_tables.build_gas_tables(**SMALL)  # a miss: builds and writes
    assert len(_entries(cache, "gas-tables")) == 1
    gas_tables._build_cached.cache_clear()
    again = gas_tables.build_gas_tables(**SMALL)  # from disk
    assert again is not first
    _same_tables(fresh, first)
    _same_tables(fresh, again)


def test_the_default_run_reads_every_table_from_disk_the_second_time(cache: Path) -> None:
    """After one assembly, a second process-like assembly (memory caches cleared) builds
    nothing: a builder called means a miss."""
    from rom.scene import load_scene
    from rom.transient.assembly import assemble

    sc = load_scene("discharge-60bar")
    first = assemble(sc)
    kinds = {p.name.rsplit("-", 1)[0] for p in (cache / "data").glob("*.npz")}
    assert {"gas-tables", "volume-gas", "eos-limits", "eos-points"} <= kinds
    gas_tables._build_cached.cache_clear()
    volume_gas.build_volume_gas.cache_clear()
    calls = []
    orig = disk_cache.store
    try:
        disk_cache.store = lambda key, values: calls.append(key)  # type: ignore[assignment]
        second = assemble(sc)
    finally:
        disk_cache.store = orig  # type: ignore[assignment]
    assert calls == []
    for a, b in zip(first.gs, second.gs, strict=True):
        assert a.tobytes() == b.tobytes()
    assert first.par.tobytes() == second.par.tobytes()
    assert first.y0.tobytes() == second.y0.tobytes()


@pytest.mark.parametrize("change", [
    {"fluid": "Argon"}, {"T0_K": 300.0000000001}, {"p_min_pa": 5.1e4}, {"p_max_pa": 1.1e6},
    {"n_p": 7}, {"n_pr": 12}, {"n_rho": 10}])
def test_any_changed_argument_misses(cache: Path, change: dict) -> None:
    gas_tables.build_gas_tables(**SMALL)
    gas_tables.build_gas_tables(**{**SMALL, **change})
    assert len(_entries(cache, "gas-tables")) == 2


def test_a_changed_builder_or_library_version_misses(cache: Path, monkeypatch: pytest.MonkeyPatch
                                                     ) -> None:
    key = gas_tables.gas_tables_key(*SMALL.values())
    gas_tables.build_gas_tables(**SMALL)
    assert disk_cache.load(key) is not None
    # another CoolProp version: another key, so the entry is not found
    real = disk_cache._library_version
    monkeypatch.setattr(disk_cache, "_library_version",
                        lambda n: "0.0-other" if n == "CoolProp" else real(n))
    other_lib = gas_tables.gas_tables_key(*SMALL.values())
    assert other_lib != key and disk_cache.load(other_lib) is None
    monkeypatch.setattr(disk_cache, "_library_version", real)
    # a changed builder source: another code digest
    monkeypatch.setattr(gas_tables, "BUILDER_SOURCES", (*gas_tables.BUILDER_SOURCES,
                                                        "flow/flux.py"))
    other_code = gas_tables.gas_tables_key(*SMALL.values())
    assert other_code != key and disk_cache.load(other_code) is None
    digest = disk_cache.source_digest(["flow/gas_tables.py"])
    assert json.loads(key)["code"] != digest  # the key hashes every builder file
    assert json.loads(key)["libraries"]["CoolProp"] == real("CoolProp")


def test_key_changes_with_the_source_text(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "a.py").write_text("x = 1\n")
    monkeypatch.setattr(disk_cache, "_PACKAGE_DIR", pkg)
    before = disk_cache.source_digest(["a.py"])
    (pkg / "a.py").write_text("x = 2\n")
    assert disk_cache.source_digest(["a.py"]) != before


def _damage_and_rebuild(cache: Path, damage) -> None:
    first = gas_tables.build_gas_tables(**SMALL)
    (path,) = _entries(cache, "gas-tables")
    damage(path)
    gas_tables._build_cached.cache_clear()
    key = gas_tables.gas_tables_key(*SMALL.values())
    assert disk_cache.load(key) is None  # not trusted
    rebuilt = gas_tables.build_gas_tables(**SMALL)  # no crash: rebuilt and rewritten
    _same_tables(first, rebuilt)
    assert disk_cache.load(key) is not None


def test_a_truncated_file_is_rebuilt(cache: Path) -> None:
    _damage_and_rebuild(cache, lambda p: p.write_bytes(p.read_bytes()[: p.stat().st_size // 2]))


def test_an_empty_or_garbage_file_is_rebuilt(cache: Path) -> None:
    _damage_and_rebuild(cache, lambda p: p.write_bytes(b""))
    _damage_and_rebuild(cache, lambda p: p.write_bytes(os.urandom(5000)))


def test_a_flipped_value_is_rebuilt(cache: Path) -> None:
    """A file that opens but whose values differ from what its checksum says."""
    def flip(p: Path) -> None:
        with np.load(p) as npz:
            d = {n: npz[n] for n in npz.files}
        d["G_nozzle"] = d["G_nozzle"].copy()
        d["G_nozzle"][1, 1] *= 1.0 + 1e-15
        np.savez(p, **d)
    _damage_and_rebuild(cache, flip)


def test_a_foreign_file_under_the_name_is_ignored(cache: Path) -> None:
    """Another key's entry (or any npz) copied to this key's name is not this entry."""
    other = {**SMALL, "T0_K": 310.0}
    gas_tables.build_gas_tables(**other)
    (other_path,) = _entries(cache, "gas-tables")
    target = disk_cache.entry_path(gas_tables.gas_tables_key(*SMALL.values()))

    def replace(p: Path) -> None:
        p.write_bytes(other_path.read_bytes())
    target.parent.mkdir(parents=True, exist_ok=True)
    replace(target)
    assert disk_cache.load(gas_tables.gas_tables_key(*SMALL.values())) is None
    tables = gas_tables.build_gas_tables(**SMALL)
    assert tables.T0_K == 300.0
    assert disk_cache.load(gas_tables.gas_tables_key(*SMALL.values())) is not None


def test_a_pickle_is_never_loaded(cache: Path) -> None:
    key = disk_cache.key_of("test", {"a": 1}, ["disk_cache.py"])
    path = disk_cache.entry_path(key)
    path.parent.mkdir(parents=True)
    np.savez(path, obj=np.array([{"x": 1}], dtype=object))
    assert disk_cache.load(key) is None


def test_values_round_trip_exactly(cache: Path) -> None:
    key = disk_cache.key_of("test", {"x": 0.1, "n": 3, "s": "N2", "b": True}, ["disk_cache.py"])
    values = {"a": np.arange(6, dtype=np.int32).reshape(2, 3), "f": 0.1 + 0.2, "i": -7,
              "s": "Nitrogen", "z": np.array([-0.0, np.nan, np.inf, 5e-324])}
    assert disk_cache.store(key, values) is not None
    got = disk_cache.load(key)
    assert got is not None
    assert got["f"] == 0.1 + 0.2 and got["i"] == -7 and got["s"] == "Nitrogen"
    for n in ("a", "z"):
        assert got[n].dtype == values[n].dtype and got[n].tobytes() == values[n].tobytes()


def test_an_unwritable_cache_still_gives_the_value(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(disk_cache.CACHE_ENV, str(blocker / "cache"))
    key = disk_cache.key_of("test", {"a": 1}, ["disk_cache.py"])
    assert disk_cache.cached(key, lambda: {"v": np.ones(3)})["v"].sum() == 3.0
    assert disk_cache.load(key) is None


def test_a_failed_build_is_not_cached(cache: Path) -> None:
    with pytest.raises(ValueError, match="unknown fluid"):
        eos_cache.eos_limits("NoSuchGas")
    assert not (cache / "data").exists() or not list((cache / "data").iterdir())
    with pytest.raises(ValueError, match="outside the valid range"):
        gas_tables.build_gas_tables(**{**SMALL, "T0_K": 1e5})
    assert _entries(cache, "gas-tables") == []


def test_cache_folder_order(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(disk_cache.CACHE_ENV, str(tmp_path / "mine"))
    assert disk_cache.cache_root() == tmp_path / "mine"
    monkeypatch.delenv(disk_cache.CACHE_ENV)
    monkeypatch.setitem(__import__("sys").modules, "platformdirs", None)  # not installed
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert disk_cache.cache_root() == tmp_path / "xdg" / "flapper-rom"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert disk_cache.cache_root() == Path.home() / ".cache" / "flapper-rom"


def test_eos_values_are_coolprops(cache: Path) -> None:
    import CoolProp

    from rom.flow.fluid import make_state

    pts = ((60e5, 293.15), (1.01325e5, 293.15))
    for _ in range(2):  # a miss, then a hit
        got = eos_cache.eos_points("Nitrogen", pts)
        st = make_state("Nitrogen")
        for row, (p, t) in zip(got, pts, strict=True):
            st.update(CoolProp.PT_INPUTS, p, t)
            assert (row[0], row[1], row[2]) == (st.rhomass(), st.umass(), st.hmass())
    lim = eos_cache.eos_limits("Nitrogen")
    assert (lim.t_min_k, lim.t_max_k, lim.p_max_pa) == (st.Tmin(), st.Tmax(), st.pmax())
    assert eos_cache.canonical_name("N2") == "Nitrogen"


def test_flapper_cache_lists_and_clears(cache: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from rom.cli import main

    gas_tables.build_gas_tables(**SMALL)
    assert main(["cache"]) == 0
    out = capsys.readouterr().out
    assert str(cache / "data") in out and "1 entries" in out and "gas-tables" in out
    assert main(["cache", "--clear"]) == 0
    assert "removed 1 entries" in capsys.readouterr().out
    assert disk_cache.entries() == []


@pytest.mark.parametrize("name", ["CoolProp", "fluids", "scipy", "numpy", "numba"])
def test_library_versions_are_the_installed_ones(name: str) -> None:
    from importlib.metadata import version

    assert disk_cache._library_version(name) == version(name)
    assert disk_cache._library_version("no-such-distribution-xyz") == "not installed"
