"""Pressure sources upstream of the reed, as the transient models take them.

* ``prescribed``: p0(t) from a CSV file (:mod:`rom.sources.prescribed`).
* ``surge``: a smooth analytic surge (:mod:`rom.sources.surge`).
* ``test_rig``: the nitrogen test rig (:mod:`rom.sources.rig`); its volumes are
  states of the models, so it needs no p0(t) table.
* ``free``: no flow, dp = 0; the reed starts from ``initial.*``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rom.scene import Scene
from rom.sources.codes import SourceCode, source_code
from rom.sources.prescribed import prescribed_csv_path, read_pressure_csv
from rom.sources.rig import test_pressure_abs_pa
from rom.sources.surge import surge_p0

SURGE_SAMPLE_S = 1e-5
"""Sampling interval of the surge's p0(t) table [s] (the kernel interpolates linearly)."""


@dataclass(frozen=True)
class SourceArrays:
    """What the models need: the source's code and a p0(t) table (unused for the rig).

    Attributes
    ----------
    code : SourceCode
        How p0 is obtained (the kernel receives ``int(code)``).
    t_s : numpy.ndarray
        Times of the p0 table [s], increasing.
    p0_pa : numpy.ndarray
        Upstream pressure at ``t_s`` [Pa].
    """

    code: SourceCode
    t_s: np.ndarray
    p0_pa: np.ndarray


def source_arrays(scene: Scene) -> SourceArrays:
    """The scene's source as a code and a p0(t) table.

    Raises
    ------
    SceneError
        A prescribed source whose ``source.csv`` cannot be used.
    """
    kind = scene.source.kind
    if kind == "prescribed":
        t, p = read_pressure_csv(prescribed_csv_path(scene))
    elif kind == "surge":
        t = np.linspace(0.0, scene.run.duration_s,
                        max(2001, int(scene.run.duration_s / SURGE_SAMPLE_S)))
        p = surge_p0(scene, t)
    else:
        t = np.array([0.0, 1.0])
        p = np.full(2, scene.gas.ambient_pressure_pa)
    return SourceArrays(source_code(scene), t, p)


def max_source_pressure_pa(scene: Scene) -> float:
    """Highest pressure any volume can reach [Pa] (sizes the gas tables)."""
    if scene.source.kind == "test_rig":
        return test_pressure_abs_pa(scene)
    return float(source_arrays(scene).p0_pa.max())
