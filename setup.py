"""Build step that puts the shipped data inside the wheel.

The lookup tables (``tables/``) and OpenFOAM case templates (``cfd_cases/``) live
at the top of the project, where the pipeline reads and writes them; a wheel
carries copies as ``rom/_shipped/tables`` and ``rom/_shipped/cfd_cases``, which
``rom.resources`` finds. Everything else is in pyproject.toml.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

SHIPPED = ("tables", "cfd_cases")
# what a case template or table folder may hold besides data: never packaged
IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", ".*", "*.tmp")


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
            shutil.copytree(root / name, dst, ignore=IGNORE)


setup(cmdclass={"build_py": BuildWithShippedData})
