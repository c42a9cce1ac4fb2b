"""One ``flapper run`` in this interpreter, timed phase by phase (driven by startup_bench.py).

    python -X importtime tools/run_phases.py SCENE OUT [--no-plots] 2> importtime.txt

Runs what ``flapper run`` runs (``rom.cli.cmd_run``: the pre-run checks, then
``rom.api.run``), with timers wrapped around the functions each phase is made of, looked
up by name where they are called, so the run itself is not changed. Writes one JSON
object to stdout: ``phases`` (name to ``wall_s`` and ``cpu_s``, the process's CPU time,
which a loaded machine disturbs less) and ``total_cpu_s``. A marker line ``PHASE
<name>`` goes to stderr where each phase starts: with ``-X importtime`` the caller
attributes each import to the phase that triggered it.

Phases: ``imports`` (the module-level imports of the CLI and of every module whose
functions the run calls; what those functions import when called counts in their
phase), ``checks`` (scene file, table, fluid and output checks before "running ..."),
``structure`` (beam meshes, modes, mounting), ``gas tables`` (flux and p(rho) tables),
``volume gas`` (the rig's equation-of-state table and initial states), ``fluid grids``
(table distributions projected on the modes), ``assembly`` (the rest of putting the
kernel's arrays together), ``transient core`` (the kernel call: loading or compiling
it, then integrating), ``result`` (the kernel's output checked and packed),
``summary``, ``HDF5`` (result.h5), ``JSON`` (summary.json, scene.json) and ``plots``
(PNGs). A function a revision does not have is not timed (its time stays in the phase
around it).
"""

from __future__ import annotations

import importlib
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

_T0 = time.perf_counter()
_PHASES: dict[str, tuple[float, float]] = {}  # name -> (wall, CPU) seconds
_STACK: list[list[Any]] = []  # [name, (wall, CPU) at start, (wall, CPU) of nested phases]


def _now() -> tuple[float, float]:
    return time.perf_counter(), time.process_time()


def _enter(name: str) -> None:
    print(f"PHASE {name}", file=sys.stderr, flush=True)
    _STACK.append([name, _now(), (0.0, 0.0)])


def _leave() -> None:
    name, (w0, c0), (nw, nc) = _STACK.pop()
    w1, c1 = _now()
    dw, dc = w1 - w0, c1 - c0
    old = _PHASES.get(name, (0.0, 0.0))
    _PHASES[name] = (old[0] + dw - nw, old[1] + dc - nc)
    if _STACK:
        pw, pc = _STACK[-1][2]
        _STACK[-1][2] = (pw + dw, pc + dc)
        print(f"PHASE {_STACK[-1][0]}", file=sys.stderr, flush=True)


class _Timed:
    """``fn`` timed as phase ``name``; other attributes (numba's ``signatures``) pass through."""

    def __init__(self, name: str, fn: Callable[..., Any]) -> None:
        self._name, self._fn = name, fn

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        _enter(self._name)
        try:
            return self._fn(*args, **kwargs)
        finally:
            _leave()

    def __getattr__(self, attr: str) -> Any:
        return getattr(self._fn, attr)


def _timed(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    return _Timed(name, fn)


def _wrap(module: str, attr: str, phase: str) -> None:
    """Time ``module.attr`` (the name the caller looks up) as ``phase``, if it exists."""
    try:
        mod = importlib.import_module(module)
    except ImportError:
        return
    fn = getattr(mod, attr, None)
    if callable(fn):
        setattr(mod, attr, _timed(phase, fn))


def main(argv: list[str]) -> int:
    scene_name, out = argv[0], Path(argv[1])
    plots = "--no-plots" not in argv
    _enter("imports")
    from rom import (
        api,
        cli,  # noqa: F401  (what `flapper` imports before it parses)
    )
    # where each phase's functions are called (the name the caller looks up)
    for module, attr, phase in (
            ("rom.api", "check_scene", "checks"),
            ("rom.transient.assembly", "build_structure", "structure"),
            ("rom.transient.assembly", "scene_gas_tables", "gas tables"),
            ("rom.transient.assembly", "scene_volume_gas", "volume gas"),
            ("rom.transient.assembly", "initial_rig_state", "volume gas"),
            ("rom.transient.assembly", "build_fluid_grids", "fluid grids"),
            ("rom.transient.assembly", "cached_fluid_grids", "fluid grids"),
            ("rom.transient.simulate", "assemble", "assembly"),
            ("rom.transient.simulate", "run_assembled", "result"),
            ("rom.results.summary", "summary", "summary"),
            ("rom.results.result_file", "write_result", "HDF5"),
            ("rom.atomic", "write_json", "JSON"),
            ("rom.results.plots", "plot_result", "plots")):
        if not (module == "rom.results.plots" and not plots):
            _wrap(module, attr, phase)
    from rom.transient import expint
    expint.integrate = _timed("transient core", expint.integrate)
    _leave()  # module-level imports of everything the run calls, numba's with the kernel
    from rom.output_paths import check_out_dir
    from rom.scene import load_scene

    _enter("checks")
    scene = load_scene(scene_name)
    check_out_dir(out, scene, overwrite=True)
    api.check_scene(scene)
    _leave()
    api.run(scene, out=out, plots=False if not plots else None, overwrite=True)
    print(json.dumps({"phases": {k: {"wall_s": w, "cpu_s": c} for k, (w, c) in _PHASES.items()},
                      "total_s": time.perf_counter() - _T0,
                      "total_cpu_s": time.process_time()}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
