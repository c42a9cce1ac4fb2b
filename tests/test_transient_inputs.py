"""Checks before a run: table/scene consistency, source range, fluid, modes.

Each refusal is a SceneError naming the scene key, the value and what is allowed;
the accepted variants run and record what they accepted.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from rom.api import simulate
from rom.scene import SceneError, load_scene
from rom.transient import layout as ly
from rom.transient.assembly import assemble
from rom.transient.contact import restitution_chi
from rom.transient.inputs import check_scene_resources, table_scene_mismatches


def _prescribed_scene(tmp_path, p0_pa: float, overrides: dict | None = None):
    """The default scene with a constant prescribed p0 from a CSV next to it."""
    (tmp_path / "scene.toml").write_text('extends = "discharge-60bar"\n[source]\n'
                                         'kind = "prescribed"\ncsv = "p0.csv"\n')
    (tmp_path / "p0.csv").write_text(f"t_s,p0_pa\n0.0,{p0_pa}\n1.0,{p0_pa}\n")
    return load_scene(tmp_path / "scene.toml", {"run.duration_s": 0.002, **(overrides or {})})


# ---------------------------------------------------------------------------
# the shipped scenes and tables agree
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["discharge-60bar", "discharge-surge", "free-oscillation"])
def test_shipped_scenes_match_their_tables(name: str) -> None:
    res = check_scene_resources(load_scene(name))
    assert res.table_mismatches == ()


# ---------------------------------------------------------------------------
# table / scene mismatch
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(("key", "value", "table_key"), [
    ("gas.fluid", "Air", "gas"),
    ("gas.temperature_k", 300.0, "T0_K"),
    ("gas.ambient_pressure_pa", 1.0e5, "p1_pa"),
    ("valve.bore_diameter_m", 3.9e-3, "bore_diameter_m"),
    ("valve.seat_outer_diameter_m", 5.2e-3, "seat_outer_diameter_m"),
    ("reed.head_diameter_m", 9.5e-3, "reed_head_diameter_m"),
])
def test_table_mismatch_is_refused(key: str, value, table_key: str) -> None:
    sc = load_scene(None, {key: value})
    with pytest.raises(SceneError) as err:
        check_scene_resources(sc)
    msg = str(err.value)
    assert key in msg and repr(value) in msg and table_key in msg
    assert "tables.accept_mismatch" in msg


def test_tolerance_is_relative_round_off_for_geometry() -> None:
    d = load_scene().valve.bore_diameter_m
    # A relative change of 1e-12 is round-off (a value written and read back);
    # 1e-8 is a different valve (tolerance 1e-9).
    assert table_scene_mismatches(
        load_scene(None, {"valve.bore_diameter_m": d * (1 + 1e-12)}),
        check_scene_resources(load_scene()).table) == []
    assert len(table_scene_mismatches(
        load_scene(None, {"valve.bore_diameter_m": d * (1 + 1e-8)}),
        check_scene_resources(load_scene()).table)) == 1


def test_accepted_mismatch_is_recorded() -> None:
    sc = load_scene(None, {"gas.temperature_k": 300.0, "tables.accept_mismatch": True,
                           "run.duration_s": 0.002})
    res = simulate(sc)
    (note,) = res.stats["table_mismatches"]
    assert "gas.temperature_k = 300.0" in note and "293.15" in note


# ---------------------------------------------------------------------------
# source pressure beyond the table
# ---------------------------------------------------------------------------


def test_prescribed_pressure_beyond_table_is_refused(tmp_path) -> None:
    sc = _prescribed_scene(tmp_path, 1000e5)
    with pytest.raises(SceneError) as err:
        check_scene_resources(sc)
    msg = str(err.value)
    assert "source.csv" in msg and "p0.csv" in msg
    assert "1e+08" in msg  # the largest value
    assert "900000" in msg  # what the table covers: dp up to 9 bar
    assert "tables.extrapolate" in msg
    with pytest.raises(SceneError, match="source.csv"):
        simulate(sc)  # refused before the integration


def test_surge_beyond_table_is_refused() -> None:
    with pytest.raises(SceneError, match=re.escape("source.surge_dp_max_pa = 1000000.0")):
        check_scene_resources(load_scene("discharge-surge", {"source.surge_dp_max_pa": 10e5}))


def test_allowed_extrapolation_is_recorded(tmp_path) -> None:
    p1 = 101325.0
    dp = 10e5  # 1 bar beyond the table's 9 bar
    sc = _prescribed_scene(tmp_path, p1 + dp, {"tables.extrapolate": True})
    res = simulate(sc)
    table_dp_max = float(check_scene_resources(sc).table.dp_pa[-1])
    rec = res.stats["extrapolation"]["dp_high"]
    assert rec["table_limit"] == table_dp_max and rec["unit"] == "Pa"
    # A constant p0: every step is beyond the table by the same dp (2 ulp of p0 =
    # 2.3e-10 Pa from interpolating a constant is 1e-15 of the 2.4e5 Pa excess; 1e-12
    # is round-off with room).
    assert rec["max_excess"] == pytest.approx(dp - table_dp_max, rel=1e-12)
    assert rec["count"] == res.stats["n_steps"]
    assert res.stats["table_out_of_range_steps"] >= rec["count"]
    assert any("dp" in n for n in res.stats["extrapolation_notes"])


def test_default_scene_records_its_one_extrapolated_step() -> None:
    # The default run's single step outside the table: the bore-axis lift dips
    # below the closed-valve row (lift 0) during a seat impact, by picometres.
    res = simulate(load_scene(None, {"run.duration_s": 0.03}))
    ext = res.stats["extrapolation"]
    assert set(ext) <= {"lift_low"}
    n = sum(r["count"] for r in ext.values())
    assert n == res.stats["table_out_of_range_steps"]
    if ext:
        # below the table's lowest lift (0) by less than the seat penetration
        assert ext["lift_low"]["table_limit"] == 0.0
        assert ext["lift_low"]["max_excess"] <= res.stats["max_seat_penetration_m"]


# ---------------------------------------------------------------------------
# fluid, temperature, modes
# ---------------------------------------------------------------------------


def test_unknown_fluid_names_the_key() -> None:
    with pytest.raises(SceneError, match=r"gas.fluid = 'Nitrogenn'.*CoolProp fluid name"):
        check_scene_resources(load_scene(None, {"gas.fluid": "Nitrogenn"}))


def test_temperature_outside_the_fluid_range_names_the_key() -> None:
    # Nitrogen's equation of state starts at the triple point, 63.15 K.
    with pytest.raises(SceneError, match=r"gas.temperature_k = 20.0 .*allowed 63.15"):
        check_scene_resources(load_scene(None, {"gas.temperature_k": 20.0}))


def test_too_many_reed_modes_names_the_key() -> None:
    with pytest.raises(SceneError, match=r"fidelity.reed_modes = 1000: .*allowed 0 \(all\) or 1 "
                                         r"to \d+") as err:
        check_scene_resources(load_scene(None, {"fidelity.reed_modes": 1000}))
    # The limit it names is the mesh's: exactly that many modes assemble.
    n_max = int(re.search(r"1 to (\d+)", str(err.value)).group(1))
    asm = assemble(load_scene(None, {"fidelity.reed_modes": n_max}))
    assert asm.structure.n_reed_modes == n_max


def test_too_many_retainer_modes_names_the_key() -> None:
    """The message named no key ("n_modes=500: allowed 1..48", review finding)."""
    with pytest.raises(SceneError, match=r"fidelity.retainer_modes = 500: .*retainer.elements "
                                         r"= 24.*allowed 0 \(all\) or 1 to \d+") as err:
        check_scene_resources(load_scene(None, {"fidelity.retainer_modes": 500}))
    n_max = int(re.search(r"1 to (\d+)", str(err.value)).group(1))
    asm = assemble(load_scene(None, {"fidelity.retainer_modes": n_max}))
    assert asm.structure.n_retainer_modes == n_max
    # a rigid retainer has no modes to check
    check_scene_resources(load_scene(None, {"fidelity.retainer_modes": 500,
                                            "fidelity.retainer": "rigid"}))


# ---------------------------------------------------------------------------
# the kernel gets the shared parameters
# ---------------------------------------------------------------------------


def test_kernel_parameters_come_from_the_shared_formulas() -> None:
    sc = load_scene()
    asm = assemble(sc)
    assert asm.par[ly.P_CHI] == restitution_chi(sc.contact.restitution)
    assert int(asm.par[ly.P_SRC]) == 2  # SourceCode.RIG
    assert np.isfinite(asm.par).all()
