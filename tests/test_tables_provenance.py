"""rom.tables.provenance: the code revision a written table records.

git is asked only in this project's own checkout; an installed copy (a wheel in a venv
that may sit inside some other git repository) records ``flapper-rom <version>``.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from rom import __version__
from rom.tables import provenance
from rom.tables.provenance import is_project_checkout, project_revision

INSTALLED = f"flapper-rom {__version__}"


def _git_repo(root: Path, project_name: str | None) -> Path:
    """A git repository at ``root`` with one commit; a pyproject.toml naming
    ``project_name`` (none if None)."""
    root.mkdir(parents=True, exist_ok=True)
    if project_name is not None:
        (root / "pyproject.toml").write_text(f'[project]\nname = "{project_name}"\n')
    (root / "README").write_text("x\n")
    git = ["git", "-C", str(root), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "-A"], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "one"], check=True)
    return root


needs_git = pytest.mark.skipif(shutil.which("git") is None, reason="needs git")


@needs_git
def test_revision_of_this_projects_checkout(tmp_path: Path) -> None:
    root = _git_repo(tmp_path / "checkout", "flapper-rom")
    head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
                          check=True, capture_output=True, text=True).stdout.strip()
    assert is_project_checkout(root)
    assert project_revision(root) == head
    (root / "README").write_text("changed\n")
    assert project_revision(root) == f"{head}-dirty"


@needs_git
@pytest.mark.parametrize("project_name", ["other-project", None])
def test_an_install_inside_another_repository_records_the_version(
        tmp_path: Path, project_name: str | None) -> None:
    """A venv inside some git repository: that repository's revision is not recorded."""
    root = _git_repo(tmp_path / "repo", project_name)
    venv_root = root / "venv" / "lib" / "python3.11"  # site-packages' parent in a wheel
    venv_root.mkdir(parents=True)
    assert not is_project_checkout(root)
    assert not is_project_checkout(venv_root)
    assert project_revision(root) == INSTALLED
    assert project_revision(venv_root) == INSTALLED


def test_a_folder_without_git_records_the_version(tmp_path: Path) -> None:
    (tmp_path / "pyproject.toml").write_text('[project]\nname = "flapper-rom"\n')
    assert not is_project_checkout(tmp_path)
    assert project_revision(tmp_path) == INSTALLED


def test_the_default_root_is_the_packages_folder(monkeypatch: pytest.MonkeyPatch,
                                                  tmp_path: Path) -> None:
    """Without an argument the folder above the package is asked (patched here)."""
    monkeypatch.setattr(provenance, "_REPO", tmp_path)
    assert project_revision() == INSTALLED
