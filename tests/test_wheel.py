"""The wheel installs and works outside the source tree (``pip install .``, not editable).

Builds the wheel, installs it into a fresh virtual environment, and from a folder
that is not the project runs a short scene and renders both CFD case kinds: the
shipped tables and case templates must travel inside the wheel.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Runs inside the venv: renders one case of each kind from the installed package.
RENDER = textwrap.dedent("""
    import json, sys
    from pathlib import Path
    import rom, rom.resources
    from rom.cfd.batch.factory import case_factory
    from rom.scene import load_scene
    out = Path(sys.argv[1])
    scene = load_scene("discharge-60bar")
    files = {}
    for kind in ("axisymmetric", "flapper3d"):
        case = case_factory(kind, scene)(2e-4, 3e4)
        d = case.render(out / kind)
        files[kind] = sorted(str(p.relative_to(d)) for p in d.rglob("*") if p.is_file())
    print(json.dumps({"rom": rom.__file__, "tables": str(rom.resources.tables_dir()),
                      "files": files}))
""")


@pytest.mark.slow
def test_wheel_installs_and_runs_outside_the_source_tree(tmp_path: Path) -> None:
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(ROOT),
                    "-w", str(wheels)], check=True, cwd=tmp_path)
    shutil.rmtree(ROOT / "build", ignore_errors=True)  # setuptools' staging folder
    (wheel,) = wheels.glob("flapper_rom-*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q",
                    "--no-deps", str(wheel)], check=True)
    # The dependencies come from this interpreter's site-packages as plain path entries:
    # a .pth path line adds the folder without running the .pth files inside it, so the
    # editable install of the source tree (an import hook there) cannot shadow the wheel.
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_path("
                                "'purelib'))"], check=True, capture_output=True,
                               text=True).stdout.strip())
    (site / "deps-from-host.pth").write_text(sysconfig.get_path("purelib") + "\n")
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    flapper = venv / "bin" / "flapper"
    version = subprocess.run([str(flapper), "--version"], check=True, cwd=work, env=env,
                             capture_output=True, text=True).stdout
    assert version.startswith("flapper-rom ")
    run = subprocess.run([str(flapper), "run", "--set", "run.duration_s=0.01", "--no-plots",
                          "--out", "o"], cwd=work, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    summary = json.loads((work / "o" / "summary.json").read_text())
    assert summary["max_lift_m"] > 0.0
    rendered = subprocess.run([str(py), "-c", RENDER, str(work / "cases")], cwd=work, env=env,
                              capture_output=True, text=True)
    assert rendered.returncode == 0, rendered.stderr
    info = json.loads(rendered.stdout.splitlines()[-1])
    assert Path(info["rom"]).is_relative_to(venv), info["rom"]  # the wheel, not the tree
    assert Path(info["tables"]).is_relative_to(venv)
    for kind in ("axisymmetric", "flapper3d"):
        assert "constant/thermophysicalProperties" in info["files"][kind], kind
        assert "system/controlDict" in info["files"][kind], kind
        assert "system/fvSolution" in info["files"][kind], kind
