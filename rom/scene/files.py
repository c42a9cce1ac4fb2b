"""Scene files: shipped scenes by name, TOML files, ``extends`` chains and overrides.

A scene file may start with ``extends = "NAME_OR_FILE"``: it then holds only what
differs from that scene (a shipped scene name, or a file relative to this one); the
sections are merged key by key, the extending file winning. File names inside a
scene file are relative to that file; file names given as overrides (``--set``, or
:func:`load_scene`'s ``overrides``) are relative to the working directory.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rom.scene.model import Scene, absolute_paths, assign_key, scene_from_dict
from rom.scene.schema import SceneError

SCENES_DIR = Path(__file__).resolve().parent.parent / "scenes"
DEFAULT_SCENE = "discharge-60bar"
#: shipped files whose name starts with this are bases for ``extends``, not scenes to run
BASE_PREFIX = "_"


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
    """Names of the shipped scenes (bases for ``extends`` are left out).

    Returns
    -------
    list of str
        Sorted; each is accepted by :func:`load_scene`.
    """
    return sorted(p.stem for p in SCENES_DIR.glob("*.toml")
                  if not p.stem.startswith(BASE_PREFIX))


def resolve_scene_path(scene: str | Path | None) -> Path:
    """A shipped scene name or a path to a TOML file.

    Raises
    ------
    SceneError
        Neither a file nor a shipped scene, or a folder.
    """
    if scene is None:
        scene = DEFAULT_SCENE
    p = Path(scene)
    if p.is_file():
        return p
    if p.suffix == ".toml":
        raise SceneError(f"scene file {str(p)!r} "
                         + ("is a folder: expected a TOML file" if p.is_dir() else
                            "does not exist"))
    # a bare name is a shipped scene, even where a folder of that name (e.g. its output
    # folder) lies in the working directory
    cand = SCENES_DIR / f"{scene}.toml"
    if cand.is_file():
        return cand
    if p.is_dir():
        raise SceneError(f"scene file {str(p)!r} is a folder: expected a TOML file or a "
                         f"shipped scene ({', '.join(list_scenes())})")
    raise SceneError(
        f"scene {str(scene)!r} is neither a file nor a shipped scene; shipped: "
        f"{', '.join(list_scenes())}"
    )


def _merge(base: dict[str, Any], child: dict[str, Any]) -> dict[str, Any]:
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in base.items()}
    for k, v in child.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k].update(v)
        else:
            out[k] = v
    return out


def read_scene_data(path: Path, _chain: tuple[Path, ...] = ()) -> dict[str, Any]:
    """The nested dict of a scene file with its ``extends`` chain merged in.

    File names are made absolute against the file that sets them.
    """
    path = path.resolve()
    if path in _chain:
        names = " -> ".join(p.name for p in (*_chain, path))
        raise SceneError(f"{path.name}: extends forms a cycle: {names}")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise SceneError(f"scene file {str(path)!r}: cannot be read ({exc.strerror})") from None
    absolute_paths(data, path.parent)
    parent = data.pop("extends", None)
    if parent is None:
        return data
    if not isinstance(parent, str) or not parent:
        raise SceneError(f"{path.name}: extends = {parent!r}: expected a scene name or file")
    ref = Path(parent)
    parent_path = (path.parent / ref if ref.suffix == ".toml" and not ref.is_absolute()
                   else resolve_scene_path(parent))
    base = read_scene_data(resolve_scene_path(parent_path), (*_chain, path))
    base.pop("name", None)  # a scene's name is its own, never inherited
    return _merge(base, data)


def load_scene(scene: str | Path | None = None,
               overrides: dict[str, Any] | list[str] | None = None) -> Scene:
    """Load a shipped scene by name or a TOML file, apply overrides, validate.

    Parameters
    ----------
    scene : str or Path, optional
        Shipped scene name (see :func:`list_scenes`) or path; default
        ``discharge-60bar``.
    overrides : dict or list of "KEY=VALUE", optional
        Dotted keys to change, e.g. ``{"reed.thickness_m": 0.3e-3}``; relative file
        names among them are relative to the working directory.

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        The file is missing or not TOML, or a key or value is not allowed (the message
        names the file, the key, the value and what is allowed).
    """
    path = resolve_scene_path(scene)
    data = read_scene_data(path)
    data.setdefault("name", path.stem)
    if isinstance(overrides, list):
        overrides = dict(parse_override(o) for o in overrides)
    changes: dict[str, Any] = {}
    for key, value in (overrides or {}).items():
        assign_key(changes, key, value)
    absolute_paths(changes, Path.cwd())
    for sec, values in changes.items():
        if isinstance(values, dict) and isinstance(data.get(sec), dict):
            data[sec].update(values)
        else:
            data[sec] = values
    try:
        return scene_from_dict(data, base_dir=path.parent)
    except SceneError as exc:
        # say where the bad value came from: an override, or the file
        keys = [f"{sec}.{k}" for sec, v in changes.items() if isinstance(v, dict) for k in v]
        source = next((f"--set {k}" for k in keys if str(exc).startswith(f"{k} ")),
                      path.name)
        raise SceneError(f"{source}: {exc}") from None


def as_scene(scene: Scene | str | Path | None,
             overrides: Mapping[str, Any] | Sequence[str] | None) -> Scene:
    """A scene from a Scene, a shipped name or a file, with overrides applied."""
    if isinstance(scene, Scene):
        if overrides:
            changes = (dict(overrides) if isinstance(overrides, Mapping)
                       else dict(parse_override(o) for o in overrides))
            return scene.with_changes(changes)
        return scene
    ov: dict[str, Any] | list[str] | None
    ov = dict(overrides) if isinstance(overrides, Mapping) else (
        list(overrides) if overrides else None)
    return load_scene(scene, ov)
