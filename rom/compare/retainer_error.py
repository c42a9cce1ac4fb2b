"""The published error estimate of neglecting the retainer's deflection.

For each test pressure and model level the same scene runs twice, with the flexible
and with a rigid retainer (``fidelity.retainer``), and three figures compare them, as
the paper does with its 1D model:

* ``x_ret_max_m``: the largest retainer deflection at the bore axis (flexible run);
* ``dmdot_max_rel``: the largest difference of the mass flow, over the largest mass
  flow with deflection;
* ``dmass_0p1s_rel``: the difference of the mass through the valve in the 0.1 s from
  the solenoid's opening, over that mass with deflection.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from rom.results.result import Result
from rom.scene import Scene, SceneError, load_scene

#: the published test pressures (bar, gauge) and their shipped scenes
TEST_PRESSURES_BAR = (10, 30, 60, 120)
#: the window of the published cumulative-mass difference
MASS_WINDOW_S = 0.1

ModelLevel = Literal["1d", "modal"]


@dataclass(frozen=True)
class RetainerErrorRow:
    """One row of the table (JSON keys are the field names)."""

    test_pressure_bar: float
    model: ModelLevel
    x_ret_max_m: float
    dmdot_max_rel: float
    dmass_0p1s_rel: float


def _mass_in_window(res: Result, t_start_s: float) -> float:
    t_end = t_start_s + MASS_WINDOW_S
    if res.t_s[-1] < t_end:
        raise SceneError(f"run.duration_s = {res.scene.run.duration_s!r}: the retainer error "
                         f"needs the {MASS_WINDOW_S:g} s from the solenoid's opening "
                         f"({t_start_s:g} s); allowed >= {t_end:g}")
    m = np.interp([t_start_s, t_end], res.t_s, res.mass_kg)
    return float(m[1] - m[0])


def compare_retainers(flexible: Result, rigid: Result, t_start_s: float) -> tuple[
        float, float, float]:
    """``(x_ret_max_m, dmdot_max_rel, dmass_0p1s_rel)`` of a flexible against a rigid run.

    Parameters
    ----------
    flexible, rigid : Result
        The same scene with ``fidelity.retainer`` flexible and rigid.
    t_start_s : float
        Start of the cumulative-mass window (the solenoid's opening).
    """
    mdot_rigid = np.interp(flexible.t_s, rigid.t_s, rigid.mdot_kg_s)
    peak = float(np.max(np.abs(flexible.mdot_kg_s)))
    dmdot = float(np.max(np.abs(flexible.mdot_kg_s - mdot_rigid))) / peak if peak > 0 else 0.0
    m_flex = _mass_in_window(flexible, t_start_s)
    m_rigid = _mass_in_window(rigid, t_start_s)
    dmass = abs(m_flex - m_rigid) / m_flex if m_flex > 0 else 0.0
    return float(np.max(flexible.retainer_deflection_m)), dmdot, dmass


def retainer_error_table(
        pressures_bar: Sequence[float] = TEST_PRESSURES_BAR,
        models: Sequence[ModelLevel] = ("1d", "modal"),
        scene: Callable[[float], Scene] | None = None,
        simulate: Callable[[Scene], Result] | None = None) -> list[RetainerErrorRow]:
    """The table of :mod:`rom.compare.retainer_error` (``flapper retainer-error``).

    Parameters
    ----------
    pressures_bar : sequence of float
        Test pressures; by default the published four.
    models : sequence of {"1d", "modal"}
    scene : callable, optional
        Test pressure (bar) -> scene; default the shipped ``discharge-{p}bar`` scene (any
        other pressure: ``discharge-60bar`` with ``source.test_pressure_bar`` set).
    simulate : callable, optional
        Scene -> Result; default :func:`rom.api.simulate`.

    Returns
    -------
    list of RetainerErrorRow
    """
    if simulate is None:
        from rom.api import simulate as simulate_scene

        simulate = simulate_scene

    def shipped(p: float) -> Scene:
        name = f"discharge-{p:g}bar"
        try:
            return load_scene(name)
        except SceneError:
            return load_scene("discharge-60bar", {"source.test_pressure_bar": float(p)})

    make = scene or shipped
    rows = []
    for p in pressures_bar:
        base = make(p)
        for model in models:
            flex = base.with_changes({"fidelity.model": model, "fidelity.retainer": "flexible"})
            rigid = flex.with_changes({"fidelity.retainer": "rigid"})
            x_ret, dmdot, dmass = compare_retainers(simulate(flex), simulate(rigid),
                                                    base.source.solenoid_open_s)
            rows.append(RetainerErrorRow(float(p), model, x_ret, dmdot, dmass))
    return rows


def rows_as_dicts(rows: Sequence[RetainerErrorRow]) -> list[dict[str, float | str]]:
    """The rows as the JSON list of ``flapper retainer-error --json``."""
    return [dataclasses.asdict(r) for r in rows]
