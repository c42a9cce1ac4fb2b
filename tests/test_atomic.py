"""Tests for rom.atomic.atomic_path: permissions like open(), nothing half-written."""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator
from pathlib import Path

import pytest

from rom.atomic import atomic_path


@pytest.fixture
def umask() -> Iterator[None]:
    """Restore the process umask after a test that sets it (it is process-wide)."""
    old = os.umask(0o022)
    try:
        yield
    finally:
        os.umask(old)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.mark.parametrize("mask, expected", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_new_file_gets_open_permissions(tmp_path: Path, umask: None, mask: int,
                                        expected: int) -> None:
    os.umask(mask)
    target = tmp_path / "out.txt"
    with atomic_path(target) as tmp:
        assert _mode(tmp) == expected  # already while it is being written
        tmp.write_text("done")
    assert target.read_text() == "done"
    assert _mode(target) == expected
    reference = tmp_path / "by_open.txt"
    reference.write_text("x")
    assert _mode(target) == _mode(reference)


def test_success_replaces_and_leaves_no_temp(tmp_path: Path) -> None:
    target = tmp_path / "deep" / "er" / "out.txt"
    target.parent.mkdir(parents=True)
    target.write_text("old")
    with atomic_path(target) as tmp:
        assert tmp.parent == target.parent and tmp != target
        assert target.read_text() == "old"  # untouched until the block ends
        tmp.write_text("new")
    assert target.read_text() == "new"
    assert sorted(p.name for p in target.parent.iterdir()) == ["out.txt"]


def test_creates_parent_directories(tmp_path: Path) -> None:
    target = tmp_path / "a" / "b" / "out.txt"
    with atomic_path(target) as tmp:
        tmp.write_text("x")
    assert target.read_text() == "x"


def test_failing_write_keeps_old_file_and_no_temp(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError, match="simulated crash"), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("simulated crash")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_failing_first_write_leaves_nothing(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    with pytest.raises(KeyboardInterrupt), atomic_path(target):
        raise KeyboardInterrupt  # also on interrupts, not only on errors
    assert list(tmp_path.iterdir()) == []


def test_temp_names_are_distinct(tmp_path: Path) -> None:
    """Two writers of the same target at once get their own temp files."""
    target = tmp_path / "out.txt"
    with atomic_path(target) as a, atomic_path(target) as b:
        assert a != b
        a.write_text("a")
        b.write_text("b")
    assert target.read_text() == "a"  # the outer block finishes last
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_a_folder_as_target_is_refused_before_anything_is_written(tmp_path) -> None:
    from rom.atomic import atomic_path

    (tmp_path / "d").mkdir()
    with pytest.raises(IsADirectoryError, match="is a folder"):
        with atomic_path(tmp_path / "d"):
            raise AssertionError("the body must not run")
    assert [p.name for p in tmp_path.iterdir()] == ["d"]


def test_can_write_in_tries_for_real(tmp_path) -> None:
    from rom.atomic import can_write_in, nearest_existing

    assert can_write_in(tmp_path) and list(tmp_path.iterdir()) == []  # probe removed
    assert not can_write_in(tmp_path / "missing")
    assert nearest_existing(tmp_path / "a" / "b") == tmp_path
    # /proc refuses new files even to root, whose permission bits always say yes
    assert not can_write_in("/proc")
