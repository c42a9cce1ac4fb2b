"""The published retainer superposition of the 1D model, and the retainer-error table."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rom import load_scene, simulate
from rom.compare.retainer_error import compare_retainers, retainer_error_table, rows_as_dicts


@pytest.mark.slow
def test_1d_retainer_deflects_whenever_pressure_acts_and_not_when_rigid() -> None:
    """As published: x_ret = F_p / k_ret with any pressure force, even where the reed
    never reaches the retainer (10 bar); fidelity.retainer = rigid switches it off."""
    sc = load_scene("discharge-10bar", {"fidelity.model": "1d", "run.duration_s": 0.03})
    res = simulate(sc)
    pushing = res.fluid_force_n > 0
    assert pushing.any() and np.max(res.lift_m) < sc.retainer.lift_at_bore_m
    np.testing.assert_allclose(res.retainer_deflection_m[pushing],
                               res.fluid_force_n[pushing] / sc.retainer.stiffness_n_m,
                               rtol=1e-12)  # the same division, round-off only
    assert np.all(res.retainer_deflection_m[~pushing] == 0.0)
    rigid = simulate(sc.with_changes({"fidelity.retainer": "rigid"}))
    assert np.all(rigid.retainer_deflection_m == 0.0)


def _result(t, mdot, x_ret):
    """The fields compare_retainers reads, on a stand-in object."""
    mass = np.concatenate([[0.0], np.cumsum(0.5 * (mdot[1:] + mdot[:-1]) * np.diff(t))])
    return type("R", (), {"t_s": t, "mdot_kg_s": mdot, "mass_kg": mass,
                          "retainer_deflection_m": x_ret,
                          "scene": load_scene("discharge-60bar")})()


def test_compare_retainers_on_known_curves() -> None:
    t = np.linspace(0.0, 0.2, 20001)
    window = (t >= 0.01) & (t <= 0.11)
    flex = _result(t, np.where(window, 2.0e-3, 0.0), 1e-5 * np.sin(np.pi * t / 0.2))
    rigid = _result(t, np.where(window, 1.9e-3, 0.0), np.zeros_like(t))
    x_ret, dmdot, dmass = compare_retainers(flex, rigid, t_start_s=0.01)
    assert x_ret == pytest.approx(1e-5, rel=1e-9)  # sin peak at t = 0.1 s, a sample
    assert dmdot == pytest.approx(0.05, rel=1e-12)  # 0.1 of 2.0 g/s
    # 0.1 s at 2.0 against 1.9 g/s: 5 %, to the trapezoid's error at the window's edges
    assert dmass == pytest.approx(0.05, abs=2 * 1e-5 / 0.1)


def test_retainer_error_rows_have_the_published_keys() -> None:
    calls = []

    def fake(sc):
        calls.append((sc.fidelity.model, sc.fidelity.retainer))
        t = np.linspace(0.0, 0.16, 161)
        mdot = np.full_like(t, 1e-3 if sc.fidelity.retainer == "flexible" else 0.9e-3)
        return _result(t, mdot, np.full_like(t, 2e-5 if sc.fidelity.retainer == "flexible"
                                             else 0.0))

    rows = retainer_error_table(pressures_bar=(10, 60), simulate=fake)
    assert [(r.test_pressure_bar, r.model) for r in rows] == [
        (10, "1d"), (10, "modal"), (60, "1d"), (60, "modal")]
    assert calls[:2] == [("1d", "flexible"), ("1d", "rigid")]
    assert set(rows_as_dicts(rows)[0]) == {f.name for f in dataclasses.fields(rows[0])} == {
        "test_pressure_bar", "model", "x_ret_max_m", "dmdot_max_rel", "dmass_0p1s_rel"}
    assert rows[0].dmdot_max_rel == pytest.approx(0.1) and rows[0].x_ret_max_m == 2e-5
