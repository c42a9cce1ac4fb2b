"""Table and scene fluids are compared by their canonical CoolProp names."""

from __future__ import annotations

import pytest

from rom import load_scene
from rom.flow.fluid import canonical_fluid_name
from rom.transient.inputs import load_scene_table, same_fluid, table_scene_mismatches


@pytest.mark.parametrize("name", ["N2", "nitrogen", "Nitrogen", "NITROGEN"])
def test_nitrogen_aliases_are_one_fluid(name: str) -> None:
    assert canonical_fluid_name(name) == "Nitrogen"
    assert same_fluid(name, "Nitrogen")


def test_different_and_unknown_fluids_differ() -> None:
    assert not same_fluid("Nitrogen", "Air")
    assert not same_fluid("Nitrogen", "no-such-fluid")
    with pytest.raises(ValueError, match="no-such-fluid"):
        canonical_fluid_name("no-such-fluid")


@pytest.mark.parametrize("name", ["N2", "nitrogen"])
def test_an_alias_of_the_tables_fluid_is_no_mismatch(name: str) -> None:
    base = load_scene("discharge-60bar")
    table = load_scene_table(base)
    assert canonical_fluid_name(table.gas) == "Nitrogen"
    scene = base.with_changes({"gas.fluid": name})
    assert table_scene_mismatches(scene, table) == []
    load_scene_table(scene)  # accepted without tables.accept_mismatch
    other = base.with_changes({"gas.fluid": "Air"})
    assert any("gas.fluid = 'Air'" in m for m in table_scene_mismatches(other, table))
