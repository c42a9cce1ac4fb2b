"""Scenes: one simulation fully described by a TOML file.

:mod:`rom.scene.schema` holds one frozen dataclass per section (the schema),
:mod:`rom.scene.model` the validated :class:`Scene`, :mod:`rom.scene.files` the
shipped scenes, ``extends`` chains and overrides. Shipped scenes live in
``rom/scenes/``; any user file works too.
"""

from rom.scene.files import (
           DEFAULT_SCENE,
           SCENES_DIR,
           as_scene,
           list_scenes,
           load_scene,
           parse_override,
           resolve_scene_path,
)
from rom.scene.model import Scene, field_choices, scene_from_dict
from rom.scene.schema import SECTIONS, SceneError

__all__ = ["DEFAULT_SCENE", "SCENES_DIR", "SECTIONS", "Scene", "SceneError", "as_scene",
           "field_choices",
           "list_scenes", "load_scene", "parse_override", "resolve_scene_path", "scene_from_dict"]
