"""Source codes: the pressure source as the transient kernel sees it.

The kernel is compiled by numba and receives the source as a number in its
parameter vector; :class:`SourceCode` is the one list of those numbers, and the
scene's ``source.kind`` names map onto it here.
"""

from __future__ import annotations

import enum

from rom.scene import Scene


class SourceCode(enum.IntEnum):
    """How the upstream pressure p0(t) is obtained (value = code the kernel gets)."""

    FREE = 0
    """No source: p0 = p1, dp = 0 (the reed moves from its initial state)."""
    TABLE = 1
    """p0(t) interpolated in a time table (prescribed CSV, sampled surge)."""
    RIG = 2
    """Test rig: line and chamber masses are kernel states, p0 = p(chamber)."""


SOURCE_CODES: dict[str, SourceCode] = {
    "free": SourceCode.FREE, "prescribed": SourceCode.TABLE, "surge": SourceCode.TABLE,
    "test_rig": SourceCode.RIG,
}
"""``source.kind`` of a scene -> the kernel's code."""


def source_code(scene: Scene) -> SourceCode:
    """The kernel's source code for the scene's ``source.kind``."""
    return SOURCE_CODES[scene.source.kind]
