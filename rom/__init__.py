"""flapper-rom: multi-mode reduced-order FSI model of compressor reed valves.

Public API::

    from rom import load_scene, simulate, summary, modes_summary
    scene = load_scene("discharge-60bar", {"reed.thickness_m": 0.30e-3})
    result = simulate(scene)
    print(summary(result)["max_lift_m"])
"""

__version__ = "0.1.0"

from rom.results.result_file import Result, summary, write_result  # noqa: E402
from rom.scene import Scene, SceneError, list_scenes, load_scene  # noqa: E402
from rom.structure.bodies import modes_summary  # noqa: E402
from rom.transient.simulate import simulate  # noqa: E402

__all__ = ["Result", "Scene", "SceneError", "list_scenes", "load_scene", "modes_summary",
           "simulate", "summary", "write_result", "__version__"]
