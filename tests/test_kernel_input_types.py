"""The kernel's inputs have the same numba types whether the set-up caches hit or miss.

numba compiles and caches one specialisation of the kernel per argument type, and an
array's type includes its layout and whether it is read-only.  A table grid that was
read-only on a cache miss and writable on a hit made the second run of a fresh install
compile the kernel again (34 s; `rom.transient.assembly.kernel_arrays`).
"""

from __future__ import annotations

from pathlib import Path

import numba
import pytest

from rom import disk_cache
from rom.scene import load_scene
from rom.transient.assembly import assemble


def _types(asm) -> list[str]:  # noqa: ANN001
    out = [str(numba.typeof(asm.y0)), str(numba.typeof(asm.atol)), str(numba.typeof(asm.par))]
    for group in (asm.st, asm.fl, asm.gs, asm.src):
        out.extend(str(numba.typeof(a)) for a in group)
    return out


def test_the_same_types_on_a_cache_miss_and_a_hit(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(disk_cache.CACHE_ENV, str(tmp_path / "cache"))
    scene = load_scene("discharge-60bar")
    miss = _types(assemble(scene))
    assert any((tmp_path / "cache").rglob("*")), "the first assembly filled the cache"
    hit = _types(assemble(scene))
    assert miss == hit
    assert not any("readonly" in t for t in miss)
    assert all(", C)" in t for t in miss if t.startswith("array"))
