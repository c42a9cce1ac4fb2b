"""The wheel installs and works outside the source tree (``pip install .``, not editable).

Builds the wheel, installs it into a fresh virtual environment, and from a folder
that is not the project runs a short scene and renders both CFD case kinds: the
shipped tables and case templates must travel inside the wheel, a table a user built
into ``tables/`` must not.

The wheel is built from a copy of the source tree in a temporary folder (the files git
lists, as they are in the working tree), made a git checkout of its own: nothing is
written into the source tree, which other work may be using at the same time.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import zipfile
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


SHIPPED = ("tables/", "cfd_cases/")
NOT_SHIPPED = ("tables/batches/",)  # saved CFD batch results (tools/batch_results.py)


def _git_files(*args: str) -> list[str]:
    out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z", *args], check=True,
                         capture_output=True).stdout
    return [name for name in out.decode().split("\0") if name]


def _source_copy(dest: Path) -> list[str]:
    """Copy the source tree to ``dest`` as a git checkout of its own; return the files
    of the shipped folders git tracks.

    Tracked files, and untracked ones that are not ignored (new modules not committed
    yet), are copied as they are in the working tree, except untracked files of the
    shipped folders; the copy's index holds the source tree's tracked files, so
    ``setup.py`` sees the same ``git ls-files``.
    """
    tracked = [f for f in _git_files("--cached") if (ROOT / f).is_file()]
    new = [f for f in _git_files("--others", "--exclude-standard")
           if not f.startswith(SHIPPED) and (ROOT / f).is_file()]
    for rel in (*tracked, *new):
        (dest / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, dest / rel)
    git = ["git", "-C", str(dest), "-c", "user.name=test", "-c", "user.email=test@test"]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "-f", "--pathspec-from-file=-", "--pathspec-file-nul"],
                   input="\0".join(tracked).encode(), check=True)
    return [f for f in tracked if f.startswith(SHIPPED) and not f.startswith(NOT_SHIPPED)]


@pytest.mark.slow
def test_wheel_installs_and_runs_outside_the_source_tree(tmp_path: Path) -> None:
    src = tmp_path / "src"
    shipped = _source_copy(src)
    assert "tables/reference_valve_axisymmetric.h5" in shipped
    for p in ("10bar", "30bar", "60bar", "120bar"):  # the full-order references (issue 14)
        assert f"tables/reference/full-order-{p}.h5" in shipped, p
    # a table built into tables/ (the `tables build` default), not tracked: not shipped
    shutil.copy2(src / "tables" / "reference_valve_axisymmetric.h5",
                 src / "tables" / "user-built.h5")
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(src),
                    "-w", str(wheels)], check=True, cwd=tmp_path)
    (wheel,) = wheels.glob("flapper_rom-*.whl")
    with zipfile.ZipFile(wheel) as zf:
        packaged = {n.removeprefix("rom/_shipped/") for n in zf.namelist()
                    if n.startswith("rom/_shipped/")}
    assert packaged == set(shipped), packaged ^ set(shipped)
    assert not any(n.startswith(NOT_SHIPPED) for n in packaged)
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
