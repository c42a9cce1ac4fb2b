"""The deterministic set-up of a run that the profile found expensive, kept on disk.

After the gas tables (:mod:`rom.flow.gas_tables`), a warm ``flapper run`` spent its
time outside the kernel projecting the table's pressure distributions onto the modes
(:func:`rom.flow.forcing.build_fluid_grids`, about 0.4 s), importing scipy.optimize to
turn the restitution into the contact's damping factor
(:func:`rom.transient.contact.restitution_chi`); the plots' first modes are in
:mod:`rom.structure.modes_cache`. Each is a pure function of the scene's structural
sections (:func:`rom.structure.modes_cache.structural_key`), the table's content and
the gas tables, so it goes through :mod:`rom.disk_cache` like them, keyed by those
inputs, the code that computes it and the libraries it calls.
"""

from __future__ import annotations

import hashlib
from typing import TYPE_CHECKING

import numpy as np

from rom import disk_cache
from rom.scene import Scene
from rom.structure.modes_cache import STRUCTURE_SOURCES, structural_key

if TYPE_CHECKING:
    from rom.flow.forcing import FluidGrids
    from rom.flow.gas_tables import GasTables
    from rom.structure.bodies import Structure
    from rom.tables.schema import LookupTable

__all__ = ["cached_chi", "cached_fluid_grids"]

_STRUCTURE_SOURCES = (*STRUCTURE_SOURCES, "transient/setup_cache.py")
_FLUID_GRID_FIELDS = ("lift_grid_m", "dp_grid_pa", "modal_load", "force_per_pa", "cd_nozzle",
                      "alpha", "projection_scale")


def _gas_digest(gas: GasTables) -> str:
    """SHA-256 of every array of the gas tables (what the flux the grids use reads)."""
    h = hashlib.sha256()
    for name in ("log_p_grid", "pr_grid", "G_nozzle", "G_published", "rho_grid", "p_of_rho"):
        a = np.ascontiguousarray(getattr(gas, name))
        h.update(f"{name} {a.dtype.str} {a.shape}\n".encode())
        h.update(a.tobytes())
    h.update(f"{gas.fluid} {gas.T0_K.hex()} {gas.mu_pa_s.hex()}".encode())
    return h.hexdigest()


def cached_fluid_grids(scene: Scene, structure: Structure, table: LookupTable,
                       gas: GasTables) -> FluidGrids:
    """:func:`rom.flow.forcing.build_fluid_grids`, from disk when it was built before.

    Keyed by the scene's structural sections (the structure is built from them),
    the table file's SHA-256, a SHA-256 of the gas tables' arrays (their values enter
    through the flux) and the code of the structure and forcing modules. A table without a file
    hash (made in memory) is not cached.
    """
    from rom.flow.forcing import FluidGrids, build_fluid_grids

    if not table.file_sha256:
        return build_fluid_grids(structure, table, gas)
    key = disk_cache.key_of(
        "fluid-grids",
        {"scene": structural_key(scene), "table_sha256": table.file_sha256,
         "gas_sha256": _gas_digest(gas)},
        (*_STRUCTURE_SOURCES, "flow/forcing.py", "flow/gas_tables.py", "flow/flux.py",
         "tables/schema.py", "tables/table_file.py", "tables/validate.py"), ("scipy",))

    def build() -> dict[str, np.ndarray]:
        g = build_fluid_grids(structure, table, gas)
        return {f: getattr(g, f) for f in _FLUID_GRID_FIELDS}

    v = disk_cache.cached(key, build)
    return FluidGrids(*(np.asarray(v[f]) for f in _FLUID_GRID_FIELDS))


def cached_chi(scene: Scene) -> float:
    """:func:`rom.transient.contact.scene_chi`, from disk when it was solved before."""
    e = float(scene.contact.restitution)

    def build() -> dict[str, float]:
        from rom.transient.contact import restitution_chi

        return {"chi": float(restitution_chi(e))}

    key = disk_cache.key_of("restitution-chi", {"restitution": e},
                            ("transient/contact.py", "transient/setup_cache.py",
                             "disk_cache.py"), ("scipy",))
    return float(disk_cache.cached(key, build)["chi"])
