"""The reed's first free and mounted mode, kept on disk (the plots' reference lines).

:func:`rom.results.impacts.first_mode_hz` solved two eigenproblems (and imported
scipy.optimize for the clamp's calibration) on every ``flapper run`` with plots; the
frequencies are a pure function of the scene's structural sections and the structure
code, so they go through :mod:`rom.disk_cache`.

:func:`structural_key` is the structural part of the keys of this and of
:mod:`rom.transient.setup_cache`: every key of the sections the structure can depend on
(:data:`STRUCTURAL_SECTIONS`), more than the computation reads, so a change anywhere
in them misses; ``run``, ``outputs``, ``initial``, ``source``, ``gas`` and ``tables``
are left out (they do not reach the beams or their modes).
"""

from __future__ import annotations

import dataclasses
import json

from rom import disk_cache
from rom.scene import Scene

__all__ = ["STRUCTURAL_SECTIONS", "STRUCTURE_SOURCES", "cached_first_mode_hz", "structural_key"]

STRUCTURAL_SECTIONS = ("valve", "reed", "retainer", "contact", "fidelity")
"""Scene sections whose every key is part of the structural key."""
STRUCTURE_SOURCES = ("structure/area.py", "structure/beam.py", "structure/bodies.py",
                     "structure/geometry.py", "structure/mounting.py",
                     "structure/modes_cache.py", "scene/schema.py", "scene/model.py",
                     "disk_cache.py")
"""The code the structure is built by (part of every key that depends on it)."""


def structural_key(scene: Scene) -> str:
    """Every key of the scene's :data:`STRUCTURAL_SECTIONS`, as canonical JSON."""
    return json.dumps({s: dataclasses.asdict(getattr(scene, s)) for s in STRUCTURAL_SECTIONS},
                      sort_keys=True, default=str)


def cached_first_mode_hz(scene: Scene) -> tuple[float, float | None]:
    """Free and mounted first reed mode [Hz] of
    :func:`rom.structure.bodies.modes_summary` (mounted None without a retainer), from
    disk when it was solved before."""
    def build() -> dict[str, float | str]:
        from rom.structure.bodies import modes_summary

        m = modes_summary(scene, 1)
        mounted = m.reed_mounted_hz[0] if scene.retainer.present else None
        return {"free_hz": float(m.reed_free_hz[0]),
                "mounted_hz": "none" if mounted is None else float(mounted)}

    key = disk_cache.key_of("first-mode", {"scene": structural_key(scene)},
                            STRUCTURE_SOURCES, ("scipy",))
    v = disk_cache.cached(key, build)
    mounted = v["mounted_hz"]
    return float(v["free_hz"]), None if mounted == "none" else float(mounted)
