"""Scenes: one simulation fully described by a TOML file.

Each section of the file is a frozen dataclass below; the dataclass fields *are*
the schema (type, default, allowed range or choices, documentation), so the
loader, the validator and ``--set KEY=VALUE`` overrides all read one source.
Shipped scenes live in ``rom/scenes/``; any user file works too.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rom.resources import tables_dir

SCENES_DIR = Path(__file__).parent / "scenes"
DEFAULT_SCENE = "discharge-60bar"


class SceneError(ValueError):
    """A scene key has a wrong, missing or inconsistent value."""


def _f(default: Any, doc: str, *, lo: float | None = None, hi: float | None = None,
       lo_open: bool = False, choices: tuple[Any, ...] | None = None) -> Any:
    meta = {"doc": doc, "lo": lo, "hi": hi, "lo_open": lo_open, "choices": choices}
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class ValveSection:
    bore_diameter_m: float = _f(6.0e-3, "bore (port) diameter d_v", lo=0.0, lo_open=True)
    seat_outer_diameter_m: float = _f(8.0e-3, "outer diameter of the seat land",
                                      lo=0.0, lo_open=True)


@dataclass(frozen=True)
class ReedSection:
    free_length_m: float = _f(20.0e-3, "clamp edge to reed tip", lo=0.0, lo_open=True)
    neck_width_m: float = _f(5.0e-3, "width of the reed neck", lo=0.0, lo_open=True)
    head_diameter_m: float = _f(9.0e-3, "diameter of the round head centred on the bore",
                                lo=0.0, lo_open=True)
    thickness_m: float = _f(0.25e-3, "reed thickness", lo=0.0, lo_open=True)
    youngs_modulus_pa: float = _f(206e9, "Young's modulus", lo=1e9, hi=1e12)
    density_kg_m3: float = _f(7800.0, "density", lo=100.0, hi=30000.0)
    coating_mass_ratio: float = _f(0.0, "coating mass over bare reed mass (adds mass only)",
                                   lo=0.0, hi=2.0)
    damping_ratio: float = _f(0.02, "modal damping ratio of every reed mode", lo=0.0, hi=1.0)
    elements: int = _f(40, "beam elements along the reed", lo=4, hi=2000)


@dataclass(frozen=True)
class RetainerSection:
    present: bool = _f(True, "false: no retainer (reed free, as in the manual excitation test)")
    land_length_m: float = _f(6.0e-3, "length over which the retainer clamps the reed flat",
                              lo=0.0)
    lift_at_bore_m: float = _f(0.642e-3, "maximum mechanical lift at the bore axis",
                               lo=0.0, lo_open=True)
    profile_exponent: float = _f(2.0, "exponent of the retainer gap profile", lo=1.0, hi=6.0)
    width_m: float = _f(8.0e-3, "retainer width (contact and squeeze-film width)",
                        lo=0.0, lo_open=True)
    stiffness_n_m: float = _f(3.2e5, "static stiffness at the bore axis (calibrates thickness)",
                              lo=0.0, lo_open=True)
    youngs_modulus_pa: float = _f(206e9, "Young's modulus", lo=1e9, hi=1e12)
    density_kg_m3: float = _f(7800.0, "density", lo=100.0, hi=30000.0)
    damping_ratio: float = _f(0.02, "modal damping ratio of every retainer mode", lo=0.0, hi=1.0)
    elements: int = _f(24, "beam elements along the retainer", lo=4, hi=2000)


@dataclass(frozen=True)
class ContactSection:
    stiffness_n_m25: float = _f(2.4e12, "Hunt-Crossley stiffness per reed length, "
                                "force/length = k * delta^1.5", lo=0.0, lo_open=True)
    restitution: float = _f(0.7, "coefficient of restitution at the reference speed",
                            lo=0.0, hi=1.0, lo_open=True)
    reference_velocity_m_s: float = _f(1.0, "impact speed at which the restitution holds",
                                       lo=0.0, lo_open=True)
    penetration_tolerance_m: float = _f(10e-6, "largest penetration accepted; "
                                        "a run exceeding it is flagged", lo=0.0, lo_open=True)
    seat: bool = _f(True, "false: no valve plate under the reed (free swing through the seat "
                    "plane, as in a manual excitation test of the bare reed)")
    squeeze_film: bool = _f(True, "viscous squeeze-film damping near seat and retainer")
    squeeze_min_gap_m: float = _f(50e-6, "gap below which the squeeze film stops growing",
                                  lo=0.0, lo_open=True)


@dataclass(frozen=True)
class TablesSection:
    file: str = _f("@tables/reference_discharge_axisymmetric.h5",
                   "lookup table (HDF5); '@tables/' = the project's tables/ folder, "
                   "other relative paths are relative to the scene file")


@dataclass(frozen=True)
class GasSection:
    fluid: str = _f("Nitrogen", "CoolProp fluid name")
    temperature_k: float = _f(293.15, "gas temperature (isothermal volumes)", lo=1.0, hi=2000.0)
    ambient_pressure_pa: float = _f(101325.0, "downstream (ambient) pressure p1",
                                    lo=0.0, lo_open=True)


@dataclass(frozen=True)
class SourceSection:
    kind: str = _f("test_rig", "pressure source",
                   choices=("test_rig", "prescribed", "surge", "free"))
    test_pressure_bar: float = _f(60.0, "test-rig: pressure set by the decompression valve "
                                  "(gauge, bar)", lo=0.0, lo_open=True, hi=300.0)
    line_volume_m3: float = _f(20e-6, "test-rig: volume between decompression and solenoid valve",
                               lo=0.0, lo_open=True)
    chamber_volume_m3: float = _f(20e-6, "test-rig: valve chamber volume", lo=0.0, lo_open=True)
    decompression_area_m2: float = _f(1.0e-6, "test-rig: effective flow area of the "
                                      "decompression valve", lo=0.0, lo_open=True)
    solenoid_area_m2: float = _f(4.0e-6, "test-rig: effective flow area of the open solenoid",
                                 lo=0.0, lo_open=True)
    throttle_exponent: float = _f(0.0, "test-rig: solenoid effective area scales as "
                                  "(test_pressure / 60 bar)^exponent (empirical throttling of "
                                  "the hand-set decompression valve)", lo=-3.0, hi=3.0)
    solenoid_open_s: float = _f(0.006, "test-rig: time the solenoid opens", lo=0.0)
    solenoid_duration_s: float = _f(0.1, "test-rig: time the solenoid stays open",
                                    lo=0.0, lo_open=True)
    solenoid_ramp_s: float = _f(1.0e-3, "test-rig: opening/closing time of the solenoid",
                                lo=0.0, lo_open=True)
    csv: str = _f("", "prescribed: CSV file with columns t_s,p0_pa (relative to the scene file)")
    surge_dp_max_pa: float = _f(3.4e5, "surge: peak dp", lo=0.0)
    surge_start_s: float = _f(0.006, "surge: start time", lo=0.0)
    surge_rise_s: float = _f(0.02, "surge: rise time (sin^2 ramp)", lo=0.0, lo_open=True)
    surge_hold_s: float = _f(0.02, "surge: time at peak", lo=0.0)
    surge_fall_s: float = _f(0.06, "surge: fall time (sin^2 ramp)", lo=0.0, lo_open=True)


@dataclass(frozen=True)
class InitialSection:
    bore_lift_m: float = _f(0.0, "initial lift at the bore axis (static deflection shape)")
    bore_velocity_m_s: float = _f(0.0, "initial velocity at the bore axis (same shape)")


@dataclass(frozen=True)
class RunSection:
    duration_s: float = _f(0.16, "simulated time", lo=0.0, lo_open=True, hi=10.0)
    output_interval_s: float = _f(1.0e-5, "sampling interval of the time series",
                                  lo=0.0, lo_open=True)
    rtol: float = _f(1e-5, "integrator relative tolerance", lo=1e-12, hi=1e-1)
    atol_lift_m: float = _f(1e-9, "integrator absolute tolerance on deflections",
                            lo=1e-15, hi=1e-4)
    max_step_s: float = _f(2e-5, "largest integrator step", lo=0.0, lo_open=True)


@dataclass(frozen=True)
class FidelitySection:
    model: str = _f("modal", "structural model", choices=("modal", "1d"))
    retainer: str = _f("flexible", "retainer body", choices=("flexible", "rigid"))
    reed_modes: int = _f(8, "reed modes kept; 0 = all (unreduced finite-element model)", lo=0)
    retainer_modes: int = _f(3, "retainer modes kept; 0 = all", lo=0)
    contact_points: int = _f(24, "contact points along the reed", lo=2, hi=2000)
    mass_flow: str = _f("nozzle", "mass-flow law: real-gas nozzle with choking, or the "
                        "published alpha*eps*sqrt(2 dp rho0)", choices=("nozzle", "published"))
    retainer_superposition: bool = _f(True, "1d model: add retainer deflection F/k_ret to lift")


@dataclass(frozen=True)
class OutputsSection:
    plots: bool = _f(True, "write PNG plots")
    modal_coordinates: bool = _f(True, "store modal coordinates in the result file")


SECTIONS: dict[str, type] = {
    "valve": ValveSection, "reed": ReedSection, "retainer": RetainerSection,
    "contact": ContactSection, "tables": TablesSection, "gas": GasSection,
    "source": SourceSection, "initial": InitialSection, "run": RunSection,
    "fidelity": FidelitySection, "outputs": OutputsSection,
}


@dataclass(frozen=True)
class Scene:
    """A complete, validated simulation description.

    Use :func:`load_scene` to build one and :meth:`with_changes` for a copy with
    some keys changed (``scene.with_changes({"reed.thickness_m": 0.3e-3})``).
    """

    name: str
    description: str
    base_dir: Path
    valve: ValveSection
    reed: ReedSection
    retainer: RetainerSection
    contact: ContactSection
    tables: TablesSection
    gas: GasSection
    source: SourceSection
    initial: InitialSection
    run: RunSection
    fidelity: FidelitySection
    outputs: OutputsSection

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (the TOML content with every default filled in)."""
        out: dict[str, Any] = {"name": self.name, "description": self.description}
        for sec in SECTIONS:
            out[sec] = dataclasses.asdict(getattr(self, sec))
        return out

    def with_changes(self, changes: dict[str, Any]) -> Scene:
        """Copy with dotted keys changed; validated like a file."""
        data = self.to_dict()
        for key, value in changes.items():
            _assign(data, key, value)
        return scene_from_dict(data, base_dir=self.base_dir)

    def tables_path(self) -> Path:
        f = self.tables.file
        if f.startswith("@tables/"):
            return tables_dir() / f[len("@tables/"):]
        p = Path(f)
        return p if p.is_absolute() else self.base_dir / p


def _assign(data: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    if len(parts) == 1 and parts[0] in ("name", "description"):
        data[parts[0]] = value
        return
    if len(parts) != 2 or parts[0] not in SECTIONS:
        raise SceneError(
            f"unknown key '{key}': keys are SECTION.NAME with SECTION one of "
            f"{', '.join(SECTIONS)}"
        )
    data.setdefault(parts[0], {})[parts[1]] = value


def _check_value(key: str, f: dataclasses.Field, value: Any) -> Any:
    typ = f.type if not isinstance(f.type, str) else eval(f.type, {}, {})  # noqa: S307
    meta = f.metadata
    if typ is bool:
        if not isinstance(value, bool):
            raise SceneError(f"{key} = {value!r}: expected true or false")
    elif typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(f"{key} = {value!r}: expected an integer")
    elif typ is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise SceneError(f"{key} = {value!r}: expected a number")
        value = float(value)
        if value != value or value in (float("inf"), float("-inf")):
            raise SceneError(f"{key} = {value!r}: expected a finite number")
    elif typ is str:
        if not isinstance(value, str):
            raise SceneError(f"{key} = {value!r}: expected a string")
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and (value < lo or (meta.get("lo_open") and value == lo)):
        op = ">" if meta.get("lo_open") else ">="
        rng = f"{op} {lo:g}" + (f" and <= {hi:g}" if hi is not None else "")
        raise SceneError(f"{key} = {value!r} is out of range: allowed {rng} ({meta['doc']})")
    if hi is not None and value > hi:
        raise SceneError(f"{key} = {value!r} is out of range: allowed <= {hi:g} ({meta['doc']})")
    choices = meta.get("choices")
    if choices is not None and value not in choices:
        raise SceneError(f"{key} = {value!r}: allowed {' | '.join(map(str, choices))}")
    return value


def scene_from_dict(data: dict[str, Any], *, base_dir: Path | str = ".") -> Scene:
    """Validate a nested dict (as read from TOML) and build a :class:`Scene`."""
    data = dict(data)
    unknown = set(data) - set(SECTIONS) - {"name", "description"}
    if unknown:
        raise SceneError(
            f"unknown section or key '{sorted(unknown)[0]}': allowed top-level entries are "
            f"name, description, {', '.join(SECTIONS)}"
        )
    built: dict[str, Any] = {}
    for sec, cls in SECTIONS.items():
        raw = data.get(sec, {})
        if not isinstance(raw, dict):
            raise SceneError(f"[{sec}] must be a table of keys, got {raw!r}")
        fields = {f.name: f for f in dataclasses.fields(cls)}
        for k in raw:
            if k not in fields:
                raise SceneError(
                    f"unknown key '{sec}.{k}': allowed keys in [{sec}] are "
                    f"{', '.join(fields)}"
                )
        vals = {k: _check_value(f"{sec}.{k}", fields[k], v) for k, v in raw.items()}
        built[sec] = cls(**vals)
    name = data.get("name", "scene")
    desc = data.get("description", "")
    for key, v in (("name", name), ("description", desc)):
        if not isinstance(v, str):
            raise SceneError(f"{key} = {v!r}: expected a string")
    scene = Scene(name=name, description=desc, base_dir=Path(base_dir), **built)
    _check_consistency(scene)
    return scene


def _check_consistency(sc: Scene) -> None:
    v, r, ret, run = sc.valve, sc.reed, sc.retainer, sc.run
    if v.seat_outer_diameter_m <= v.bore_diameter_m:
        raise SceneError(
            f"valve.seat_outer_diameter_m = {v.seat_outer_diameter_m!r} must exceed "
            f"valve.bore_diameter_m = {v.bore_diameter_m!r}"
        )
    if r.head_diameter_m < v.seat_outer_diameter_m:
        raise SceneError(
            f"reed.head_diameter_m = {r.head_diameter_m!r} must cover the seat: allowed >= "
            f"valve.seat_outer_diameter_m = {v.seat_outer_diameter_m!r}"
        )
    if r.neck_width_m > r.head_diameter_m:
        raise SceneError(
            f"reed.neck_width_m = {r.neck_width_m!r}: allowed <= reed.head_diameter_m = "
            f"{r.head_diameter_m!r}"
        )
    bore_s = r.free_length_m - 0.5 * r.head_diameter_m
    if bore_s <= 0.5 * v.seat_outer_diameter_m:
        raise SceneError(
            f"reed.free_length_m = {r.free_length_m!r} is too short: the seat must lie "
            f"beyond the clamp, allowed > {0.5 * (r.head_diameter_m + v.seat_outer_diameter_m):g}"
        )
    if ret.present and ret.land_length_m >= bore_s - 0.5 * v.seat_outer_diameter_m:
        raise SceneError(
            f"retainer.land_length_m = {ret.land_length_m!r}: the land must end before the "
            f"seat, allowed < {bore_s - 0.5 * v.seat_outer_diameter_m:g}"
        )
    if run.output_interval_s > run.duration_s:
        raise SceneError(
            f"run.output_interval_s = {run.output_interval_s!r}: allowed <= run.duration_s = "
            f"{run.duration_s!r}"
        )
    if sc.source.kind == "prescribed" and not sc.source.csv:
        raise SceneError("source.csv = '': source.kind = 'prescribed' needs a CSV file "
                         "with columns t_s,p0_pa")
    if abs(sc.initial.bore_lift_m) > 2 * ret.lift_at_bore_m:
        raise SceneError(
            f"initial.bore_lift_m = {sc.initial.bore_lift_m!r}: allowed within +-2 x "
            f"retainer.lift_at_bore_m = {2 * ret.lift_at_bore_m:g}"
        )


def parse_override(text: str) -> tuple[str, Any]:
    """Parse ``KEY=VALUE`` with the value in TOML syntax (bare words become strings)."""
    if "=" not in text:
        raise SceneError(f"--set {text!r}: expected KEY=VALUE, e.g. reed.thickness_m=0.3e-3")
    key, raw = text.split("=", 1)
    key, raw = key.strip(), raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def list_scenes() -> list[str]:
    """Names of the shipped scenes."""
    return sorted(p.stem for p in SCENES_DIR.glob("*.toml"))


def resolve_scene_path(scene: str | Path | None) -> Path:
    """A shipped scene name or a path to a TOML file."""
    if scene is None:
        scene = DEFAULT_SCENE
    p = Path(scene)
    if p.suffix == ".toml" or p.exists():
        if not p.exists():
            raise SceneError(f"scene file {str(p)!r} does not exist")
        return p
    cand = SCENES_DIR / f"{scene}.toml"
    if not cand.exists():
        raise SceneError(
            f"scene {str(scene)!r} is neither a file nor a shipped scene; shipped: "
            f"{', '.join(list_scenes())}"
        )
    return cand


def load_scene(scene: str | Path | None = None,
               overrides: dict[str, Any] | list[str] | None = None) -> Scene:
    """Load a shipped scene by name or a TOML file, apply overrides, validate.

    Parameters
    ----------
    scene : str or Path, optional
        Shipped scene name (see :func:`list_scenes`) or path; default
        ``discharge-60bar``.
    overrides : dict or list of "KEY=VALUE", optional
        Dotted keys to change, e.g. ``{"reed.thickness_m": 0.3e-3}``.
    """
    path = resolve_scene_path(scene)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from None
    if isinstance(overrides, list):
        overrides = dict(parse_override(o) for o in overrides)
    for key, value in (overrides or {}).items():
        _assign(data, key, value)
    try:
        return scene_from_dict(data, base_dir=path.parent)
    except SceneError as exc:
        raise SceneError(f"{path.name}: {exc}") from None

