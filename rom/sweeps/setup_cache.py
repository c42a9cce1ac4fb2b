"""A sweep worker's setup, built once for every scene that shares its inputs.

A modal run's setup is the resource checks with the lookup table read
(:func:`rom.transient.inputs.check_scene_resources`), the structure (FE mesh, modes,
contact points: :func:`rom.structure.bodies.build_structure`), the gas tables
(:func:`rom.transient.inputs.scene_gas_tables`, cached by its own arguments) and the
fluid grids: the table's pressure distributions projected on the modes
(:func:`rom.flow.forcing.projected_loads`, the costly part, independent of the gas) and
the flow coefficients on the gas tables (:func:`rom.flow.forcing.fluid_grids_from`).
Each is kept here under a key made of the scene keys its builder reads
(:data:`STRUCTURE_SECTIONS` less :data:`STRUCTURE_UNREAD`, :data:`RESOURCE_SECTIONS`),
plus the table file's path, size and modification time.  tests/test_sweep_cache.py
builds each from a scene whose other sections and keys raise on any access, so a
builder that starts reading another key fails the test instead of silently reusing a
stale part.  Only the arithmetic of
:func:`rom.transient.assembly.assemble_from` runs for every scene.
"""

from __future__ import annotations

import dataclasses
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from rom.scene import Scene

if TYPE_CHECKING:
    from rom.flow.forcing import FluidGrids
    from rom.flow.gas_tables import GasTables
    from rom.structure.bodies import Structure
    from rom.transient.assembly import Assembled
    from rom.transient.inputs import SceneResources

#: the scene sections :func:`rom.structure.bodies.build_structure` reads ...
STRUCTURE_SECTIONS = ("valve", "reed", "retainer", "fidelity")
#: ... but for these keys (the modal damping and the bore's gas column are applied in
#: the assembly)
STRUCTURE_UNREAD = frozenset({"reed.damping_ratio", "retainer.damping_ratio",
                              "valve.bore_length_m", "fidelity.bore_gas_inertia"})
#: the sections :func:`rom.transient.inputs.check_scene_resources` and
#: :func:`rom.transient.inputs.scene_gas_tables` may read (a source other than the test
#: rig is sampled over the run: its highest pressure may depend on ``run``)
RESOURCE_SECTIONS = ("valve", "reed", "retainer", "tables", "gas", "source", "fidelity",
                     "run")
#: entries kept per part: a sweep over a few structures or tables reuses them all, and a
#: long sweep over many does not grow without bound
MAX_ENTRIES = 32


def _section_key(scene: Scene, sections: tuple[str, ...],
                 unread: frozenset[str] = frozenset()) -> tuple[Any, ...]:
    """The values of the sections' keys, but for ``unread``, with the scene's folder."""
    out: list[Any] = [str(scene.base_dir)]
    for sec in sections:
        value = getattr(scene, sec)
        out.append(tuple((f.name, getattr(value, f.name)) for f in dataclasses.fields(value)
                         if f"{sec}.{f.name}" not in unread))
    return tuple(out)


def _table_stamp(scene: Scene) -> tuple[str, int, int]:
    """The table file as it is on disk: a file rewritten mid-sweep is read again."""
    p = scene.tables_path().resolve()
    try:
        st = p.stat()
    except OSError:
        return (str(p), -1, -1)  # check_scene_resources raises the clear error
    return (str(p), st.st_size, st.st_mtime_ns)


def _gas_key(gas: GasTables) -> tuple[Any, ...]:
    # what build_gas_tables was called with: fluid, temperature, range and grid sizes
    return (gas.fluid, gas.T0_K, float(gas.log_p_grid[0]), float(gas.log_p_grid[-1]),
            gas.log_p_grid.size, gas.pr_grid.size, gas.rho_grid.size)


class _Lru:
    def __init__(self) -> None:
        self.items: OrderedDict[Any, Any] = OrderedDict()
        self.hits = 0
        self.misses = 0

    def get(self, key: Any, build: Any) -> Any:
        if key in self.items:
            self.items.move_to_end(key)
            self.hits += 1
            return self.items[key]
        self.misses += 1
        value = build()
        self.items[key] = value
        if len(self.items) > MAX_ENTRIES:
            self.items.popitem(last=False)
        return value


@dataclass(frozen=True)
class SetupTiming:
    """Where one scene's setup went [s] (each 0 when its part came from the cache)."""

    resources_s: float
    structure_s: float
    gas_s: float
    fluid_s: float
    assemble_s: float

    @property
    def total_s(self) -> float:
        return self.resources_s + self.structure_s + self.gas_s + self.fluid_s + self.assemble_s


class SetupCache:
    """The parts of :func:`rom.transient.assembly.assemble`, kept across scenes.

    ``cache.assemble(scene)`` returns what ``assemble(scene)`` returns, building only the
    parts whose inputs it has not seen.
    """

    def __init__(self) -> None:
        self.resources = _Lru()
        self.structures = _Lru()
        self.loads = _Lru()
        self.fluids = _Lru()

    def check(self, scene: Scene) -> SceneResources:
        """:func:`rom.transient.inputs.check_scene_resources`, cached."""
        from rom.transient.inputs import check_scene_resources

        key = (*_section_key(scene, RESOURCE_SECTIONS), _table_stamp(scene))
        res: SceneResources = self.resources.get(key, lambda: check_scene_resources(scene))
        return res

    @staticmethod
    def structure_key(scene: Scene) -> tuple[Any, ...]:
        """What the structure (and so the fluid grids) of ``scene`` is built from."""
        return _section_key(scene, STRUCTURE_SECTIONS, STRUCTURE_UNREAD)

    def structure(self, scene: Scene) -> Structure:
        """:func:`rom.structure.bodies.build_structure`, cached."""
        from rom.structure.bodies import build_structure

        st: Structure = self.structures.get(self.structure_key(scene),
                                            lambda: build_structure(scene))
        return st

    def assemble(self, scene: Scene) -> tuple[Assembled, SetupTiming]:
        """The scene assembled from cached parts, and where the time went."""
        from rom.flow.forcing import fluid_grids_from, projected_loads
        from rom.transient.assembly import assemble_from
        from rom.transient.inputs import scene_gas_tables

        t0 = time.perf_counter()
        res = self.check(scene)
        t1 = time.perf_counter()
        st = self.structure(scene)
        t2 = time.perf_counter()
        gas = scene_gas_tables(scene, res.table)  # lru-cached by its arguments
        t3 = time.perf_counter()
        lkey = (self.structure_key(scene), _table_stamp(scene))
        loads = self.loads.get(lkey, lambda: projected_loads(st, res.table))
        fluid: FluidGrids = self.fluids.get((*lkey, _gas_key(gas)),
                                            lambda: fluid_grids_from(st, res.table, gas, loads))
        t4 = time.perf_counter()
        asm = assemble_from(scene, res, st, gas, fluid)
        t5 = time.perf_counter()
        return asm, SetupTiming(t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4)
