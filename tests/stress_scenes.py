"""Random valid scenes for the stability stress suite (tests/test_stress.py).

A drawn scene is a plain dict, so hypothesis can shrink it and a failure can be pinned
as an ``@example``: ``{"base": <shipped scene>, "set": {KEY: VALUE, ...}, "csv": rows}``
with ``rows`` the ``(t_s, p0_pa)`` rows of a prescribed source (None for the others;
the test writes them to a file and sets ``source.csv``).

Every value lies inside its key's range in :mod:`rom.scene.schema`. Keys without an
upper bound (lengths, areas, the retainer stiffness) are drawn over a span around the
reference valve wide enough to leave the model's reach (a 2 mm to 12 mm bore, a reed
of 0.05 to 0.6 mm): that is where a clean refusal must replace a result. Geometry is
drawn relative to the parts it must fit (seat around the bore, head over the seat)
most of the time and freely otherwise, so both the consistency checks and the runs
behind them are reached.
"""

from __future__ import annotations

import math
from typing import Any

from hypothesis import strategies as st

# CoolProp fluids a scene may name: the rig gas, other permanent gases and two
# refrigerants (R134a condenses within the drawn pressures at 293 K: the model
# must refuse or handle it, never crash).
FLUIDS = ("Nitrogen", "Air", "Helium", "Argon", "CarbonDioxide", "R134a", "N2")

BAR = 1e5


def log_uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    """A float spread evenly in log between lo and hi (both > 0)."""
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: float(10.0 ** e))


def _geometry(draw: st.DrawFn, s: dict[str, Any]) -> None:
    if not draw(st.booleans()):
        return  # the reference valve (most of the table's validity)
    bore = draw(log_uniform(2e-3, 12e-3))
    seat = bore * draw(st.floats(1.02, 1.8))
    head = seat * draw(st.floats(1.0, 1.5))
    land = draw(st.floats(0.0, 10e-3))
    free_min = 0.5 * head + 0.5 * seat + land
    s.update({
        "valve.bore_diameter_m": bore,
        "valve.seat_outer_diameter_m": seat,
        "reed.head_diameter_m": head,
        "reed.neck_width_m": head * draw(st.floats(0.2, 1.0)),
        # from too short (refused: the land must end before the seat) to 3x the reference
        "reed.free_length_m": free_min + draw(st.floats(-1e-3, 40e-3)),
        "retainer.land_length_m": land,
        "tables.accept_mismatch": True,
    })


def _materials(draw: st.DrawFn, s: dict[str, Any]) -> None:
    if draw(st.booleans()):
        s["reed.thickness_m"] = draw(log_uniform(0.05e-3, 0.6e-3))
    if draw(st.integers(0, 3)) == 0:
        s["reed.youngs_modulus_pa"] = draw(log_uniform(1e9, 1e12))
        s["reed.density_kg_m3"] = draw(log_uniform(100.0, 30000.0))
    if draw(st.booleans()):
        s["reed.coating_mass_ratio"] = draw(st.floats(0.0, 2.0))
        s["reed.damping_ratio"] = draw(st.one_of(st.just(0.0), st.floats(0.0, 1.0)))
    if draw(st.booleans()):
        s["reed.clamp_effective_length_m"] = draw(st.one_of(st.just(0.0), st.floats(0.0, 5e-3)))
    if draw(st.integers(0, 3)) == 0:
        s["reed.elements"] = draw(st.integers(4, 240))


def _retainer(draw: st.DrawFn, s: dict[str, Any]) -> None:
    if draw(st.integers(0, 4)) == 0:
        s["retainer.present"] = False
        return
    if draw(st.booleans()):
        s["retainer.lift_at_bore_m"] = draw(log_uniform(0.05e-3, 2e-3))
        s["retainer.profile_exponent"] = draw(st.floats(1.0, 6.0))
        s["retainer.width_m"] = draw(log_uniform(2e-3, 15e-3))
    if draw(st.booleans()):
        # very soft (a plastic stop) to very stiff (a solid block)
        s["retainer.stiffness_n_m"] = draw(log_uniform(1e3, 1e9))
        s["retainer.damping_ratio"] = draw(st.floats(0.0, 1.0))
    if draw(st.integers(0, 3)) == 0:
        s["retainer.youngs_modulus_pa"] = draw(log_uniform(1e9, 1e12))
        s["retainer.density_kg_m3"] = draw(log_uniform(100.0, 30000.0))
        s["retainer.elements"] = draw(st.integers(4, 96))


def _contact(draw: st.DrawFn, s: dict[str, Any]) -> None:
    if draw(st.booleans()):
        # the whole range: very soft (1e9) to very stiff (1e15) contact
        s["contact.stiffness_n_m25"] = draw(log_uniform(1e9, 1e15))
    if draw(st.booleans()):
        s["contact.restitution"] = draw(st.floats(0.05, 1.0))
        s["contact.penetration_tolerance_m"] = draw(log_uniform(1e-6, 1e-4))
    if draw(st.integers(0, 4)) == 0:
        s["contact.seat"] = False
    if draw(st.integers(0, 4)) == 0:
        s["contact.squeeze_film"] = False


def _gas(draw: st.DrawFn, s: dict[str, Any]) -> None:
    if draw(st.integers(0, 3)) == 0:
        s["gas.fluid"] = draw(st.sampled_from(FLUIDS))
        s["gas.temperature_k"] = draw(st.one_of(st.floats(200.0, 500.0),
                                                st.floats(1.0, 2000.0)))
        s["gas.ambient_pressure_pa"] = draw(log_uniform(0.2 * BAR, 10 * BAR))
        s["tables.accept_mismatch"] = True


def _csv_rows(draw: st.DrawFn, duration_s: float, p1_pa: float) -> list[tuple[float, float]]:
    """A prescribed p0(t): steps (a jump within a microsecond), ramps and reversals
    (p0 below the ambient: backflow), dp from -1 to 20 bar."""
    n = draw(st.integers(1, 6))
    times = sorted(draw(st.lists(st.floats(0.0, duration_s), min_size=n, max_size=n,
                                 unique=True)))
    rows = [(0.0, p1_pa)]
    for t in times:
        t = max(t, rows[-1][0] + 1e-6)
        dp = draw(st.one_of(log_uniform(0.05 * BAR, 20 * BAR), st.floats(-0.9 * p1_pa, 0.0)))
        if draw(st.booleans()):  # a step: the previous level held until just before
            rows.append((t, rows[-1][1]))
            t += 1e-6
        rows.append((t, max(p1_pa + dp, 1.0)))
    rows.append((max(duration_s, rows[-1][0]) + 1e-3, rows[-1][1]))
    return [(float(a), float(b)) for a, b in rows]


def _source(draw: st.DrawFn, s: dict[str, Any], duration_s: float
            ) -> tuple[str, list[tuple[float, float]] | None]:
    kind = draw(st.sampled_from(("surge", "surge", "test_rig", "prescribed", "free")))
    # beyond the table's 7.6 bar a scene runs only with tables.extrapolate = true
    s["tables.extrapolate"] = draw(st.integers(0, 4)) > 0
    if kind == "surge":
        rise = draw(log_uniform(1e-4, max(duration_s, 2e-4)))
        s.update({
            "source.surge_dp_max_pa": draw(st.one_of(log_uniform(0.05 * BAR, 20 * BAR),
                                                     st.just(0.0))),
            "source.surge_start_s": draw(st.floats(0.0, 0.5 * duration_s)),
            "source.surge_rise_s": rise,
            "source.surge_hold_s": draw(st.floats(0.0, duration_s)),
            "source.surge_fall_s": draw(log_uniform(1e-4, max(duration_s, 2e-4))),
        })
        return "discharge-surge", None
    if kind == "test_rig":
        s["source.test_pressure_bar"] = draw(log_uniform(1.0, 300.0))
        s["source.solenoid_open_s"] = draw(st.floats(0.0, 0.5 * duration_s))
        if draw(st.booleans()):
            s["source.chamber_volume_m3"] = draw(log_uniform(1e-6, 1e-4))
            s["source.solenoid_area_m2"] = draw(log_uniform(1e-7, 1e-5))
        return "discharge-60bar", None
    if kind == "prescribed":
        p1 = float(s.get("gas.ambient_pressure_pa", 101325.0))
        s["source.kind"] = "prescribed"
        return "discharge-surge", _csv_rows(draw, duration_s, p1)
    return "free-oscillation", None


def _initial(draw: st.DrawFn, s: dict[str, Any]) -> None:
    choice = draw(st.integers(0, 4))
    if choice == 1:  # released from a lift (inside a contact it must be refused)
        s["initial.bore_lift_m"] = draw(st.floats(-1.2e-3, 1.2e-3))
    elif choice == 2:  # thrown from the seat (an impact at up to 50 m/s)
        s["initial.bore_velocity_m_s"] = draw(st.floats(-50.0, 50.0))
    # else: at rest on the seat at zero lift (the default)


def _run(draw: st.DrawFn, s: dict[str, Any], duration_s: float, max_samples: int) -> None:
    s["run.duration_s"] = duration_s
    lo = max(1e-8, duration_s / max_samples)
    # tiny (down to the 1e-8 s floor where the run is short enough) to large (the whole run)
    # the interval must divide the duration (rom.scene.model): the nearest whole number
    # of intervals at or above the drawn one's, unless that falls below the key's floor
    n = math.ceil(duration_s / draw(log_uniform(lo, duration_s)))
    if duration_s / n < 1e-8:
        n -= 1
    s["run.output_interval_s"] = duration_s / n
    # rtol and rtol / 10 both run: rtol / 10 stays within the key's 1e-12 floor
    s["run.rtol"] = draw(log_uniform(1e-9, 1e-2))
    if draw(st.booleans()):
        s["run.atol_lift_m"] = draw(log_uniform(1e-13, 1e-7))
    if draw(st.booleans()):
        s["run.max_step_s"] = draw(log_uniform(max(1e-7, duration_s / 2e5), 1e-3))


def _fidelity(draw: st.DrawFn, s: dict[str, Any]) -> None:
    if draw(st.integers(0, 6)) == 0:
        s["fidelity.model"] = "1d"
        return
    if draw(st.booleans()):
        s["fidelity.reed_modes"] = draw(st.integers(1, 12))
        s["fidelity.retainer_modes"] = draw(st.integers(1, 4))
    if draw(st.booleans()):
        s["fidelity.contact_points"] = draw(st.integers(2, 96))
    if draw(st.integers(0, 3)) == 0:
        s["fidelity.retainer"] = "rigid"
    if draw(st.integers(0, 3)) == 0:
        s["fidelity.mass_flow"] = "published"


@st.composite
def stress_scenes(draw: st.DrawFn, max_duration_s: float, max_samples: int
                  ) -> dict[str, Any]:
    """A random scene (module docstring) of at most ``max_duration_s`` simulated and
    ``max_samples`` output samples."""
    s: dict[str, Any] = {"outputs.plots": False}
    # mostly 5 ms and longer; sometimes a 0.1-1 ms run, where tiny output intervals
    # (down to the key's 1e-8 s floor) fit the sample budget
    duration = draw(st.one_of(log_uniform(min(5e-3, max_duration_s), max_duration_s),
                              log_uniform(1e-4, 1e-3)))
    _geometry(draw, s)
    _materials(draw, s)
    _retainer(draw, s)
    _contact(draw, s)
    _gas(draw, s)
    base, csv = _source(draw, s, duration)
    _initial(draw, s)
    _run(draw, s, duration, max_samples)
    _fidelity(draw, s)
    return {"base": base, "set": s, "csv": csv}
