"""The CFD cases' gas (rom.cfd.gas): rendered from the scene's, refused if not a perfect gas."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from rom.cfd.axisymmetric import AxisymmetricCase
from rom.cfd.batch.factory import case_factory
from rom.cfd.batch.records import BatchError
from rom.cfd.flapper3d.case import Flapper3DCase
from rom.cfd.gas import NITROGEN_293K, perfect_gas
from rom.cfd.template import solver_values
from rom.scene import load_scene


def _entry(text: str, key: str) -> str:
    m = re.search(rf"^\s*{key}\s+([^;]+);", text, flags=re.M)
    assert m is not None, key
    return m.group(1).strip()


def _flapper3d(**kw: object) -> Flapper3DCase:
    s = np.array([0.0, 6.359, 8.6, 10.0, 12.1, 14.0, 16.593, 19.0, 21.093]) * 1e-3
    w = np.array([0.0, 0.0, 0.067, 0.169, 0.388, 0.635, 1.0, 1.343, 1.642]) * 2e-4
    return Flapper3DCase(lift_m=2e-4, dp_pa=3e4, shape_s_m=tuple(s), shape_w_m=tuple(w),
                         **kw)  # type: ignore[arg-type]


def test_nitrogen_renders_the_template_values(tmp_path: Path) -> None:
    """The constants every shipped table was computed with (the template's values before
    the gas came from the scene): molWeight 28.0134, Cp 1041, mu 1.76e-5, Pr 0.72."""
    AxisymmetricCase(lift_m=2e-4, dp_pa=3e4).render(tmp_path / "c")
    text = (tmp_path / "c" / "constant" / "thermophysicalProperties").read_text()
    assert [_entry(text, k) for k in ("molWeight", "Cp", "mu", "Pr")] == [
        "28.0134", "1041.0", "1.76e-05", "0.72"]
    gamma = _entry((tmp_path / "c" / "0" / "T").read_text(), "gamma")
    assert gamma == f"{1041.0 / (1041.0 - 8314.462618 / 28.0134):.6f}" == "1.398823"
    values = solver_values(_flapper3d())
    assert (values["mol_weight"], values["cp"], values["mu"], values["pr"]) == (
        "28.0134", "1041.0", "1.76e-05", "0.72")


def test_argon_renders_argons_molar_mass_and_gamma(tmp_path: Path) -> None:
    case = AxisymmetricCase(lift_m=2e-4, dp_pa=3e4, fluid="Argon")
    case.render(tmp_path / "c")
    text = (tmp_path / "c" / "constant" / "thermophysicalProperties").read_text()
    assert float(_entry(text, "molWeight")) == pytest.approx(39.948, abs=1e-3)
    gamma = float(_entry((tmp_path / "c" / "0" / "T").read_text(), "gamma"))
    # monatomic: 5/3 (CoolProp's cp at 1 atm, 293 K is 0.2 % above the ideal 5/2 R)
    assert gamma == pytest.approx(5.0 / 3.0, abs=5e-3)
    assert float(_entry(text, "mu")) == pytest.approx(2.23e-5, rel=0.02)
    assert "fluid=Argon" in case.provenance()
    assert "fluid" not in AxisymmetricCase(lift_m=2e-4, dp_pa=3e4).provenance()
    flapper = solver_values(_flapper3d(fluid="Argon"))
    assert float(flapper["gamma"]) == pytest.approx(5.0 / 3.0, abs=5e-3)


def test_scene_gas_reaches_the_cases() -> None:
    scene = load_scene("discharge-60bar").with_changes({"gas.fluid": "Argon"})
    assert case_factory("axisymmetric", scene)(2e-4, 3e4).fluid == "Argon"
    assert case_factory("flapper3d", scene)(2e-4, 3e4).fluid == "Argon"


@pytest.mark.parametrize("fluid", ["R134a", "Water", "NoSuchFluid"])
def test_unsupported_fluid_is_refused_naming_the_key(fluid: str) -> None:
    with pytest.raises(ValueError, match=r"gas\.fluid") as info:
        AxisymmetricCase(lift_m=2e-4, dp_pa=3e4, fluid=fluid)
    assert repr(fluid) in str(info.value) and "Nitrogen" in str(info.value)
    with pytest.raises(ValueError, match=r"gas\.fluid"):
        _flapper3d(fluid=fluid)
    scene = load_scene("discharge-60bar").with_changes({"gas.fluid": fluid})
    with pytest.raises(BatchError, match=rf"gas\.fluid '{fluid}'.*allowed"):
        case_factory("axisymmetric", scene)


def test_gas_far_from_ideal_is_refused() -> None:
    # 2.6 K above nitrogen's boiling point at 1 atm: compressibility 0.96
    with pytest.raises(ValueError, match=r"gas\.fluid 'Nitrogen' at 80 K.*compressibility"):
        perfect_gas("Nitrogen", 80.0, 101325.0)
    assert perfect_gas("Nitrogen", 293.15, 101325.0) == NITROGEN_293K
