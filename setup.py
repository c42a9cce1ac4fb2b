"""Build step that puts the shipped data inside the wheel.

The lookup tables (``tables/``) and OpenFOAM case templates (``cfd_cases/``) live
at the top of the project, where the pipeline reads and writes them; a wheel
carries copies as ``rom/_shipped/tables`` and ``rom/_shipped/cfd_cases``, which
``rom.resources`` finds. Everything else is in pyproject.toml.

Built from a git checkout, only the files git tracks there are shipped
(``git ls-files tables cfd_cases``): tables a user built into ``tables/`` (the
``flapper tables build`` default) stay out of the wheel.  Built from anything else
(an sdist, an exported tree), the folders are copied whole.
"""

import shutil
import subprocess
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

SHIPPED = ("tables", "cfd_cases")
# a CFD batch's saved per-point results (tools/batch_results.py): a table's source, which
# resumes the batch on another machine; users get the table assembled from them
NOT_SHIPPED = ("tables/batches/",)
# what a case template or table folder may hold besides data: never packaged
# (and the saved batch results, NOT_SHIPPED, in a tree without git)
IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", ".*", "*.tmp", "batches")


def tracked_files(root: Path, folder: str) -> list[str] | None:
    """Paths (relative to ``root``) of the files git tracks under ``folder``; None when
    ``root`` is not a git checkout (or git cannot say)."""
    if not (root / ".git").exists():
        return None
    try:
        out = subprocess.run(["git", "-C", str(root), "ls-files", "-z", "--", folder],
                             capture_output=True, check=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    return [name for name in out.decode().split("\0") if name]


class BuildWithShippedData(build_py):
    """``build_py`` that also copies the shipped folders into ``rom/_shipped``."""

    def run(self) -> None:
        super().run()
        if self.editable_mode:
            return  # an editable install reads the source folders themselves
        root = Path(__file__).resolve().parent
        for name in SHIPPED:
            dst = Path(self.build_lib) / "rom" / "_shipped" / name
            if dst.exists():
                shutil.rmtree(dst)
            tracked = tracked_files(root, name)
            if tracked is None:
                shutil.copytree(root / name, dst, ignore=IGNORE)
                continue
            for rel in tracked:
                if rel.startswith(NOT_SHIPPED):
                    continue
                src = root / rel
                if src.is_file():  # a tracked file deleted in the work tree is not shipped
                    target = dst / Path(rel).relative_to(name)
                    target.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copy2(src, target)


setup(cmdclass={"build_py": BuildWithShippedData})
