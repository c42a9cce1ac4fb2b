"""A validated scene: the :class:`Scene` object, built from a nested dict.

Value checks read the section dataclasses of :mod:`rom.scene.schema`; cross-section
checks (geometry that must fit together, output that must fit in memory) follow.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args, get_origin, get_type_hints

from rom.resources import tables_dir
from rom.scene.intervals import whole_intervals
from rom.scene.schema import (
    SECTIONS,
    ContactSection,
    FidelitySection,
    GasSection,
    InitialSection,
    OutputsSection,
    ReedSection,
    RetainerSection,
    RigidDiskSection,
    RunSection,
    SceneError,
    SourceSection,
    TablesSection,
    ValveSection,
)

#: a table file name starting with this names a shipped table (rom.resources.tables_dir)
SHIPPED_TABLES_PREFIX = "@tables/"


def _path_keys() -> list[tuple[str, str]]:
    return [(sec, f.name) for sec, cls in SECTIONS.items() for f in dataclasses.fields(cls)
            if f.metadata.get("path")]


def absolute_paths(data: dict[str, Any], base: Path) -> None:
    """Make the relative file names in ``data`` absolute against ``base`` (in place)."""
    for sec, key in _path_keys():
        value = data.get(sec, {}).get(key) if isinstance(data.get(sec), dict) else None
        if isinstance(value, str) and value and not value.startswith(SHIPPED_TABLES_PREFIX):
            p = Path(value).expanduser()
            data[sec][key] = str(p if p.is_absolute() else (base / p).resolve())



@dataclass(frozen=True)
class Scene:
    """A complete, validated simulation description.

    Use :func:`load_scene` to build one and :meth:`with_changes` for a copy with
    some keys changed (``scene.with_changes({"reed.thickness_m": 0.3e-3})``).

    Attributes
    ----------
    name, description : str
    base_dir : Path
        Folder of the scene file (relative file names in it are relative to this).
    valve, reed, retainer, contact, tables, gas, source, initial, run, fidelity, outputs,
    rigid_disk
        One frozen section each (:mod:`rom.scene.schema` documents every key, its
        unit, default and allowed range).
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
    rigid_disk: RigidDiskSection

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (the TOML content with every default filled in)."""
        out: dict[str, Any] = {"name": self.name, "description": self.description}
        for sec in SECTIONS:
            out[sec] = dataclasses.asdict(getattr(self, sec))
        return out

    def with_changes(self, changes: dict[str, Any]) -> Scene:
        """Copy with dotted keys changed; validated like a file.

        Relative file names among ``changes`` are relative to the working directory,
        as with ``--set``.
        """
        data = self.to_dict()
        new: dict[str, Any] = {}
        for key, value in changes.items():
            assign_key(new, key, value)
        absolute_paths(new, Path.cwd())
        for key, value in new.items():
            if isinstance(value, dict):
                data[key].update(value)
            else:
                data[key] = value
        return scene_from_dict(data, base_dir=self.base_dir)

    def tables_path(self) -> Path:
        """The lookup table file of this scene."""
        f = self.tables.file
        if f.startswith(SHIPPED_TABLES_PREFIX):
            return tables_dir() / f[len(SHIPPED_TABLES_PREFIX):]
        p = Path(f)
        return p if p.is_absolute() else self.base_dir / p


def assign_key(data: dict[str, Any], key: str, value: Any) -> None:
    """Set the dotted ``key`` (``SECTION.NAME``, or ``name``/``description``) in ``data``."""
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


def _check_value(key: str, typ: Any, meta: Any, value: Any) -> Any:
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
    elif get_origin(typ) is Literal:
        choices = get_args(typ)
        if value not in choices:
            raise SceneError(f"{key} = {value!r}: allowed {' | '.join(map(str, choices))}")
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and (value < lo or (meta.get("lo_open") and value == lo)):
        op = ">" if meta.get("lo_open") else ">="
        rng = f"{op} {lo:g}" + (f" and <= {hi:g}" if hi is not None else "")
        raise SceneError(f"{key} = {value!r} is out of range: allowed {rng} ({meta['doc']})")
    if hi is not None and value > hi:
        raise SceneError(f"{key} = {value!r} is out of range: allowed <= {hi:g} ({meta['doc']})")
    return value


def field_choices(section: str, key: str) -> tuple[Any, ...]:
    """The allowed values of a ``Literal``-typed scene key (empty for other keys)."""
    typ = get_type_hints(SECTIONS[section])[key]
    return get_args(typ) if get_origin(typ) is Literal else ()


def scene_from_dict(data: dict[str, Any], *, base_dir: Path | str = ".") -> Scene:
    """Validate a nested dict (as read from TOML) and build a :class:`Scene`.

    Parameters
    ----------
    data : dict
        ``{"name": ..., "description": ..., SECTION: {KEY: VALUE}}``; missing keys take
        their defaults.
    base_dir : Path or str
        Folder that relative file names in ``data`` are relative to.

    Raises
    ------
    SceneError
        A key is unknown, a value has the wrong type or range, or sections disagree.
    """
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
        hints = get_type_hints(cls)
        for k in raw:
            if k not in fields:
                raise SceneError(
                    f"unknown key '{sec}.{k}': allowed keys in [{sec}] are "
                    f"{', '.join(fields)}"
                )
        vals = {k: _check_value(f"{sec}.{k}", hints[k], fields[k].metadata, v)
                for k, v in raw.items()}
        built[sec] = cls(**vals)
    name = data.get("name", "scene")
    desc = data.get("description", "")
    for key, v in (("name", name), ("description", desc)):
        if not isinstance(v, str):
            raise SceneError(f"{key} = {v!r}: expected a string")
    scene = Scene(name=name, description=desc, base_dir=Path(base_dir), **built)
    _check_consistency(scene)
    return scene


#: output series held in memory per sample besides the modal coordinates (lift, tip, retainer,
#: p0, dp, mdot, force, states of the rig ...): an upper estimate for the memory check
_SERIES_PER_SAMPLE = 24
#: share of the machine's memory a run's output may take before the scene is refused
_MEMORY_SHARE = 0.5


def _physical_memory_bytes() -> int | None:
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


def output_bytes_estimate(sc: Scene) -> float:
    """Upper estimate of the memory a run's sampled output takes (bytes)."""
    n_samples = sc.run.duration_s / sc.run.output_interval_s + 1.0
    reed = sc.fidelity.reed_modes or 2 * (sc.reed.elements + 1)
    ret = sc.fidelity.retainer_modes or 2 * (sc.retainer.elements + 1)
    # the kernel holds the whole state at every sample, whether or not it is written out
    per_sample = _SERIES_PER_SAMPLE + 2 * (reed + ret)
    return 8.0 * per_sample * n_samples


def _check_interval_divides(duration_s: float, interval_s: float) -> None:
    """The samples must end at the run's end: an interval that does not divide the
    duration would end the series up to an interval early, silently (the rule:
    :func:`rom.scene.intervals.whole_intervals`)."""
    if whole_intervals(duration_s, interval_s) is not None:
        return
    ratio = duration_s / interval_s
    options = [duration_s / k for k in sorted({max(math.floor(ratio), 1), math.ceil(ratio)})]
    raise SceneError(
        f"run.output_interval_s = {interval_s!r} does not divide run.duration_s = "
        f"{duration_s!r} ({ratio:.10g} intervals): the last sample would not be the run's "
        f"end; allowed run.duration_s / n for a whole n, e.g. "
        + " or ".join(repr(x) for x in options))


def _check_memory(sc: Scene) -> None:
    total = _physical_memory_bytes()
    need = output_bytes_estimate(sc)
    if total is not None and need > _MEMORY_SHARE * total:
        smallest = sc.run.output_interval_s * need / (_MEMORY_SHARE * total)
        raise SceneError(
            f"run.output_interval_s = {sc.run.output_interval_s!r}: "
            f"{sc.run.duration_s / sc.run.output_interval_s:.3g} samples need about "
            f"{need / 2**30:.1f} GiB, more than half of this machine's "
            f"{total / 2**30:.1f} GiB; allowed >= {smallest:.3g} s for run.duration_s = "
            f"{sc.run.duration_s!r}"
        )


#: smallest non-zero reed.clamp_effective_length_m over reed.free_length_m: at 1e-3 the
#: first mode is 0.2 % below the rigid clamp's (399.22 against 400.01 Hz, reference reed)
#: and the same at 40 and 240 elements to 5e-5; at 5e-5 (1 um) round-off at 240 elements
#: (400.055 Hz) exceeds the clamp's own effect (399.971 at 40)
CLAMP_MIN_REL = 1e-3


def _check_consistency(sc: Scene) -> None:
    _check_memory(sc)
    v, r, ret, run = sc.valve, sc.reed, sc.retainer, sc.run
    if sc.fidelity.model == "rigid_disk" and sc.source.kind != "prescribed":
        raise SceneError(
            f"fidelity.model = 'rigid_disk' needs source.kind = 'prescribed' (p0(t) from "
            f"source.csv), got source.kind = {sc.source.kind!r}"
        )
    if sc.fidelity.auto and sc.fidelity.model != "modal":
        raise SceneError(
            f"fidelity.auto = true needs fidelity.model = 'modal' (the model auto reduces), "
            f"got fidelity.model = {sc.fidelity.model!r}"
        )
    if sc.fidelity.bore_gas_inertia and (sc.fidelity.model != "modal"
                                         or sc.source.kind != "test_rig"):
        raise SceneError(
            f"fidelity.bore_gas_inertia = true needs fidelity.model = 'modal' and source.kind "
            f"= 'test_rig' (the term sits between the rig's chamber and the modal reed), got "
            f"fidelity.model = {sc.fidelity.model!r}, source.kind = {sc.source.kind!r}"
        )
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
    if 0.0 < r.clamp_effective_length_m < CLAMP_MIN_REL * r.free_length_m:
        # found by the stress suite: l_c = 1.8e-36 m gave all-zero modes (a division by
        # zero in the assembly), 1e-12 m a free first mode of 762 Hz against 400
        raise SceneError(
            f"reed.clamp_effective_length_m = {r.clamp_effective_length_m!r}: allowed 0 "
            f"(rigid) or >= {CLAMP_MIN_REL:g} x reed.free_length_m = "
            f"{CLAMP_MIN_REL * r.free_length_m:g}; below, the clamp spring E I / l_c is so "
            "much stiffer than the beam that round-off outweighs its effect on the modes "
            "(less than 0.3 % of the first mode's frequency): set 0 for a rigid clamp")
    if r.clamp_effective_length_m > r.free_length_m:
        raise SceneError(
            f"reed.clamp_effective_length_m = {r.clamp_effective_length_m!r}: allowed 0 (rigid) "
            f"to reed.free_length_m = {r.free_length_m!r}; beyond, the clamp would be softer "
            "than the reed itself (k_theta < E I / L): a hinge, not a clamp"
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
    _check_interval_divides(run.duration_s, run.output_interval_s)
    if run.max_steps > 0 and run.duration_s / run.max_step_s > run.max_steps:
        raise SceneError(
            f"run.max_steps = {run.max_steps}: run.duration_s / run.max_step_s = "
            f"{run.duration_s / run.max_step_s:.6g} steps are needed in free flight alone; "
            f"allowed 0 (automatic) or >= {math.ceil(run.duration_s / run.max_step_s)}"
        )
    if sc.source.kind == "prescribed" and not sc.source.csv:
        raise SceneError("source.csv = '': source.kind = 'prescribed' needs a CSV file "
                         "with columns t_s,p0_pa")
    if abs(sc.initial.bore_lift_m) > 2 * ret.lift_at_bore_m:
        raise SceneError(
            f"initial.bore_lift_m = {sc.initial.bore_lift_m!r}: allowed within +-2 x "
            f"retainer.lift_at_bore_m = {2 * ret.lift_at_bore_m:g}"
        )


