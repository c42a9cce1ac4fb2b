"""flapper-rom: multi-mode reduced-order FSI model of compressor reed valves.

Public API (each name is imported on first use, so ``import rom`` is instant)::

    import rom
    out = rom.run("discharge-60bar", overrides={"reed.thickness_m": 0.30e-3})
    print(out.summary["max_lift_m"], out.out_dir)
    res = rom.read_result(out.out_dir / "result.h5")      # the same Result type
    scene = rom.load_scene("discharge-60bar").with_changes({"fidelity.model": "1d"})
    print(rom.modes(scene).reed_mounted_hz[0])
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

# public name -> module that defines it
_EXPORTS = {
    "run": "rom.api", "RunOutput": "rom.api", "run_uncertainty": "rom.api",
    "UncertaintyOutput": "rom.api", "read_result": "rom.api", "modes": "rom.api",
    "write_modes": "rom.api", "show_table": "rom.api", "trim_table": "rom.api",
    "merge_tables": "rom.api",
    "build_table": "rom.api", "check_scene": "rom.api", "OutputError": "rom.output_paths",
    "Scene": "rom.scene", "SceneError": "rom.scene", "load_scene": "rom.scene",
    "list_scenes": "rom.scene",
    "Result": "rom.results.result_file", "summary": "rom.results.summary",
    "write_result": "rom.results.result_file",
    "simulate": "rom.api", "retainer_error_table": "rom.compare.retainer_error",
    "compare_with_reference": "rom.compare.against", "read_reference": "rom.compare.reference",
    "modes_summary": "rom.structure.bodies",
    "LookupTable": "rom.tables.schema", "TableError": "rom.tables.schema",
    "read_table": "rom.tables.table_file", "write_table": "rom.tables.table_file",
    "SolveFailed": "rom.errors", "ToolMissing": "rom.errors",
    "sweep": "rom.api", "SweepOutput": "rom.api", "SweepError": "rom.sweeps",
}

__all__ = [*sorted(_EXPORTS), "__version__"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'rom' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
