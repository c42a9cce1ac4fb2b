"""Full-order structural reference: the scene without modal truncation.

What it is: every finite-element DOF of reed and retainer, carried as all the modes
of the finite-element model (``fidelity.reed_modes = retainer_modes = 0``), which is
an exact change of basis of the FE equations ``M u'' + C u' + K u = f``; the same
contact, squeeze-film, fluid and rig laws as the ROM (the same kernel right-hand
side); a converged number of contact points; tight tolerances.

How damping is carried: the ROM damps every mode with the scene's ratio ``zeta``.
With all modes that is the FE damping matrix ``C = M Phi diag(2 zeta omega_j) Phi^T M``
(modal, not Rayleigh, damping; ``Phi^T M Phi = I``), so the full-order and the
reduced model have the same damping law on the modes they share and nothing is
lost or added by the change of basis. ``tests/test_full_order.py`` checks that the
full-order run's static deflection and first frequencies are the FE model's.

How it is integrated: the highest FE modes (tens of MHz) would hold the explicit
kernel to ~1e-8 s steps; the ROM's exponential integrator
(:mod:`rom.transient.expint`) integrates every oscillator exactly, so the step
follows the loads, at all modes as at a few. The convergence of these settings (tolerance, element
count, contact points, contact stiffness) is in ``docs/full_order_reference.md``.

Results are written as reference files (:func:`write_reference`) that
:func:`rom.compare.reference.read_reference` reads, with their provenance in
attributes; :func:`provenance_matches` says whether a file still stands for a scene
with the current code.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rom.results.result import Result
from rom.scene import Scene

#: what a reference file's attribute ``kind`` says
KIND = "flapper-rom full-order structural reference"
#: files (relative to the ``rom`` package) whose text decides the full-order solution:
#: the compiled kernel and laws, the structure, the fluid projection, the assembly
#: the packages that decide the full-order solution: every module of them, listed from the
#: package rather than by hand (a hand list missed expint_basis, expint_loads,
#: contact_basis and energy_kernel, so a change there left stale references matching)
MODEL_PACKAGES = ("structure", "flow", "sources", "transient")
MODEL_SOURCES = tuple(sorted(
    f"{pkg}/{f.name}" for pkg in MODEL_PACKAGES
    for f in (Path(__file__).resolve().parent.parent / pkg).glob("*.py")))
_SERIES = (("t", "s", "t_s"), ("lift", "m", "lift_m"),
           ("retainer_lift", "m", "retainer_deflection_m"), ("p0", "Pa", "p0_pa"),
           ("dp", "Pa", "dp_pa"), ("mdot", "kg/s", "mdot_kg_s"))


@dataclass(frozen=True)
class FullOrderSettings:
    """The fidelity of the full-order reference (its convergence: the module docstring).

    Attributes
    ----------
    contact_points : int
        Contact points along the reed.
    rtol : float
        Relative tolerance of the exponential integrator.
    atol_lift_m : float
        Absolute tolerance on deflections [m].
    max_step_s : float
        Largest step [s].
    """

    contact_points: int = 96
    rtol: float = 1e-7
    atol_lift_m: float = 1e-11
    max_step_s: float = 1e-5


#: the reference's fidelity: converged (docs/full_order_reference.md)
DEFAULT_SETTINGS = FullOrderSettings()


@dataclass(frozen=True)
class FullOrderRun:
    """A full-order run and what it stands for.

    Attributes
    ----------
    scene : Scene
        The scene as run (all modes, the settings' contact points and tolerances).
    settings : FullOrderSettings
    result : Result
        ``wall_time_s`` is the integration's wall time.
    provenance : dict
        What :func:`write_reference` stores (scene, commit, fidelity, hashes).
    """

    scene: Scene
    settings: FullOrderSettings
    result: Result
    provenance: dict[str, Any]


def full_order_scene(scene: Scene, settings: FullOrderSettings = DEFAULT_SETTINGS) -> Scene:
    """The scene with every FE mode, the settings' contact points and tolerances, modal model.

    Everything else (the physics, the run's duration and output interval) stays.
    """
    return scene.with_changes({
        "fidelity.model": "modal", "fidelity.auto": False,
        "fidelity.reed_modes": 0, "fidelity.retainer_modes": 0,
        "fidelity.contact_points": settings.contact_points, "run.rtol": settings.rtol,
        "run.atol_lift_m": settings.atol_lift_m, "run.max_step_s": settings.max_step_s})


def model_sources_sha256() -> str:
    """Hash of the text of :data:`MODEL_SOURCES`: changes when the solution's code does."""
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for name in MODEL_SOURCES:
        data = (root / name).read_bytes()
        h.update(f"{name} {len(data)}\n".encode())
        h.update(data)
    return h.hexdigest()


#: scene keys that choose a model level instead of defining the solution: the full-order
#: scene sets its fidelity itself, so they are left out of its hash (a file made before
#: they existed still stands for its scene)
UNHASHED_KEYS = (("fidelity", "auto"), ("fidelity", "auto_tol"))


def scene_sha256(scene: Scene) -> str:
    """Hash of the resolved scene (every key as ``scene.json`` holds it, but the
    :data:`UNHASHED_KEYS`)."""
    from rom.output_paths import scene_record

    record = scene_record(scene)
    for sec, key in UNHASHED_KEYS:
        record.get(sec, {}).pop(key, None)
    return hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()


def git_commit() -> str:
    """The commit of the source tree this module is in ('+dirty' with uncommitted changes;
    'unknown' outside a git checkout)."""
    root = Path(__file__).resolve().parent.parent.parent
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"],
                              capture_output=True, text=True, check=True, timeout=30).stdout
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--", "rom"],
                               capture_output=True, text=True, check=True, timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head.strip() + ("+dirty" if dirty.strip() else "")


def expected_provenance(scene: Scene, settings: FullOrderSettings = DEFAULT_SETTINGS
                        ) -> dict[str, Any]:
    """The provenance a full-order file of ``scene`` made now with ``settings`` carries
    (without the wall time and commit, which do not decide the solution)."""
    from rom.transient.inputs import check_scene_resources

    fo = full_order_scene(scene, settings)
    table = check_scene_resources(fo).table
    return {"kind": KIND, "scene": scene.name, "scene_sha256": scene_sha256(fo),
            "table_sha256": table.sha256(), "model_sources_sha256": model_sources_sha256(),
            "integrator": "exponential", "fidelity_json": json.dumps(asdict(settings))}


#: the provenance keys that must agree for a file to stand for a scene
MATCH_KEYS = ("kind", "scene_sha256", "table_sha256", "model_sources_sha256", "integrator")


def run_full_order(scene: Scene, settings: FullOrderSettings = DEFAULT_SETTINGS
                   ) -> FullOrderRun:
    """Solve ``scene`` at full order (all FE modes, exponential integrator).

    Raises
    ------
    SceneError
        Before the run, from the scene's resource checks.
    rom.errors.SolveFailed
        The integration failed.
    """
    from rom.transient.assembly import assemble
    from rom.transient.simulate import run_assembled

    fo = full_order_scene(scene, settings)
    prov = expected_provenance(scene, settings)
    commit = git_commit()  # of the code that runs, before the tree can change under it
    t0 = time.perf_counter()
    asm = assemble(fo)
    setup_s = time.perf_counter() - t0
    cpu0 = time.process_time()
    res = run_assembled(asm)
    # on a shared machine the wall time depends on the load; the CPU time much less
    cpu_s = time.process_time() - cpu0
    prov.update({
        "commit": commit, "wall_time_s": res.wall_time_s, "cpu_time_s": cpu_s,
        "compile_s": res.stats["compile_s"], "setup_s": setup_s,
        "n_steps": res.stats["n_steps"], "reed_dofs": int(asm.structure.n_reed_modes),
        "retainer_dofs": int(asm.structure.n_retainer_modes),
        "reed_elements": scene.reed.elements, "retainer_elements": scene.retainer.elements,
        "scene_json": json.dumps(_record(fo), sort_keys=True)})
    return FullOrderRun(fo, settings, res, prov)


def _record(scene: Scene) -> dict[str, Any]:
    from rom.output_paths import scene_record

    return scene_record(scene)


#: float32 storage: a relative rounding of 6e-8 (0.04 nm of a 0.66 mm lift, 6e-8 of a mass),
#: far below every figure compared; time stays float64 (strictly increasing)
STORE_DTYPE = np.float32


def write_reference(path: str | Path, run: FullOrderRun) -> Path:
    """Write a full-order run as a reference file, atomically (:mod:`rom.atomic`).

    One dataset per series (``t``, ``lift``, ``retainer_lift``, ``p0``, ``dp``, ``mdot``,
    each with its ``units``), the provenance as file attributes (``wall_time_s``
    among them, which :class:`~rom.compare.reference.Reference` carries).
    """
    import h5py

    from rom.atomic import atomic_path

    res = run.result
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            for name, unit, attr in _SERIES:
                data = np.asarray(getattr(res, attr), dtype=float)
                ds = f.create_dataset(name, data=data if name == "t" else
                                      data.astype(STORE_DTYPE), compression="gzip",
                                      shuffle=True)
                ds.attrs["units"] = unit
            for k, v in run.provenance.items():
                f.attrs[k] = v
    return Path(path)


def read_provenance(path: str | Path) -> dict[str, Any]:
    """The attributes of a reference file (empty when it has none)."""
    import h5py

    with h5py.File(path, "r") as f:
        return {k: (v.item() if hasattr(v, "item") else v) for k, v in f.attrs.items()}


def provenance_matches(path: str | Path, scene: Scene,
                       settings: FullOrderSettings = DEFAULT_SETTINGS) -> tuple[bool, str]:
    """Whether the file at ``path`` is the full-order solution of ``scene`` with this code.

    Returns
    -------
    (bool, str)
        The verdict and why (the first key that differs, or "matches").
    """
    if not Path(path).is_file():
        return False, f"{path}: no such file"
    have = read_provenance(path)
    want = expected_provenance(scene, settings)
    for key in MATCH_KEYS + ("fidelity_json",):
        if str(have.get(key)) != str(want[key]):
            return False, (f"{path}: {key} differs (file {str(have.get(key))[:16]}, "
                           f"now {str(want[key])[:16]})")
    return True, "matches"


def reference_file_name(scene_name: str) -> str:
    """``discharge-60bar`` -> ``full-order-60bar.h5`` (the shipped name)."""
    return "full-order-" + scene_name.removeprefix("discharge-") + ".h5"
