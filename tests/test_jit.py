"""numba's cache folder is keyed to every source it compiles (rom.jit)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

from rom import jit


def _texts() -> dict[str, bytes]:
    root = Path(jit.__file__).parent
    return {name: (root / name).read_bytes() for name in jit.NUMBA_SOURCES}


def test_key_is_a_pure_function_of_the_source_texts_and_numba_version() -> None:
    texts = _texts()
    key = jit.sources_key(texts, "0.60.0")
    assert key == jit.sources_key(dict(reversed(list(texts.items()))), "0.60.0")
    assert jit.sources_key(texts, "0.61.0") != key
    for name in jit.NUMBA_SOURCES:
        changed = dict(texts)
        changed[name] = texts[name] + b"\n# edited\n"
        assert jit.sources_key(changed, "0.60.0") != key, name


def test_the_sources_numba_compiles_are_listed() -> None:
    root = Path(jit.__file__).parent
    for path in root.rglob("*.py"):
        text = path.read_text()
        rel = path.relative_to(root).as_posix()
        if re.search(r"@(kernel_)?njit|njit\(", text) and rel != "jit.py":
            assert rel in jit.NUMBA_SOURCES, rel
            assert re.search(r"from rom\.jit import (kernel_njit, )?njit|"
                             r"from rom\.jit import kernel_njit", text), rel
            assert "from numba import" not in text, rel


def test_importing_the_kernel_sets_the_cache_folder(tmp_path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    code = ("import os, rom.transient.kernel, rom.jit, numba.core.config as c; "
            "print(os.environ['NUMBA_CACHE_DIR']); print(c.CACHE_DIR); "
            "print(rom.jit.numba_cache_dir())")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True).stdout.split()
    assert out[0] == out[1] == out[2]
    folder = Path(out[0])
    assert folder.parent == tmp_path / "flapper-rom" / "numba"
    assert len(folder.name) == 16


def test_a_users_cache_folder_is_kept(tmp_path) -> None:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "mine"))
    code = "import os, rom.transient.kernel; print(os.environ['NUMBA_CACHE_DIR'])"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True).stdout.strip()
    assert out == str(tmp_path / "mine")


def test_the_compiled_cache_survives_a_new_install_path(tmp_path) -> None:
    """The same sources installed at another path load the cache instead of compiling."""
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    src = Path(__file__).resolve().parents[1] / "rom"
    code = ("import rom.jit, rom.transient.kernel as k; "
            "assert rom.jit.PATH_FREE_CACHE; "
            "k.flow_area_m2_jit(1e-4, 6e-3, 2.8e-5); "
            "s = k.flow_area_m2_jit.stats; print(sum(s.cache_hits.values()), "
            "sum(s.cache_misses.values()))")
    env = {**__import__("os").environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    counts = []
    for name in ("first", "second"):
        dest = tmp_path / name
        shutil.copytree(src, dest / "rom", ignore=shutil.ignore_patterns("__pycache__"))
        out = subprocess.run([sys.executable, "-c", code], cwd=dest, check=True,
                             capture_output=True, text=True, env={**env, "PYTHONPATH": str(dest)})
        counts.append(tuple(int(v) for v in out.stdout.split()))
    assert counts[0] == (0, 1)  # compiled (a miss) in the first place
    assert counts[1] == (1, 0)  # loaded from the cache in the second
