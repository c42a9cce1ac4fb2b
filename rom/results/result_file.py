"""The result file (HDF5) of a run: atomic writer and validating reader, plus JSON output.

Layout (``schema_version`` = 2)
-------------------------------
Group ``series``: one dataset per name in :data:`SERIES`, all of the length of ``t_s``.
Group ``energy`` (when the run has an energy balance, :mod:`rom.results.energy`): one
dataset per name in :data:`rom.results.energy.ENERGY_SERIES` [J], of the length of
``t_s``, and those of :data:`~rom.results.energy.OPTIONAL_ENERGY_SERIES` the run has (the
1D model's ``work_mass_variation_j``), and the attribute ``resolution_j``
(:attr:`EnergyBalance.resolution_j`; 0 when absent); a file without the group is read
with ``Result.energy`` None.
Group ``modal`` (only with ``outputs.modal_coordinates``): ``modal_reed``,
``modal_reed_velocity`` (n, n_reed_modes), ``modal_retainer``,
``modal_retainer_velocity`` (n, n_retainer_modes), ``reed_omega_rad_s``,
``retainer_omega_rad_s``.
Attributes: ``schema_version`` (int), ``scene_json`` (the scene, every key),
``scene_base_dir``, ``summary_json``, ``stats_json``, ``model``, ``table_file``,
``table_sha256``, ``wall_time_s``, ``project_version``.

Version 2 lacks the rig temperatures ``line_temperature_k`` and ``chamber_temperature_k``
(its rig was isothermal: they are read as ``gas.temperature_k``; its scene's
``source.throttle_exponent``, a key since removed, is dropped and named in the stats'
``legacy_keys_dropped``). Version 3 files written before the compressible squeeze film
carry ``contact.squeeze_min_gap_m``, dropped the same way (the film then ended at that
gap; the file's series are what that code computed). Version 1 lacks the series
``seat_contact_points`` and ``retainer_contact_points`` (read from the contact forces at
the samples instead). Files written before the version attribute existed have the
version 1 layout without ``schema_version``, ``scene_base_dir`` and ``wall_time_s``; they
are read as version 1.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from rom import __version__
from rom.atomic import atomic_path
from rom.results.energy import ENERGY_SERIES, OPTIONAL_ENERGY_SERIES, EnergyBalance
from rom.results.result import Result
from rom.results.summary import summary
from rom.scene import SceneError, scene_from_dict

__all__ = ["MODAL", "SCHEMA_VERSION", "SERIES", "ResultFileError", "read_result",
           "write_result"]

#: layout version written by :func:`write_result`; :func:`read_result` reads 1..this
#: (2: the per-sample contact-point counts; version 1 files get them from the forces;
#: 3: the rig's line and chamber temperatures)
SCHEMA_VERSION: int = 3

SERIES_V1 = ("t_s", "lift_m", "tip_lift_m", "retainer_deflection_m", "p0_pa", "dp_pa",
             "mdot_kg_s", "mass_kg", "seat_force_n", "retainer_force_n", "fluid_force_n",
             "line_pressure_pa")
SERIES_V2 = (*SERIES_V1, "seat_contact_points", "retainer_contact_points")
SERIES = (*SERIES_V2, "line_temperature_k", "chamber_temperature_k")
MODAL = ("modal_reed", "modal_reed_velocity", "modal_retainer", "modal_retainer_velocity",
         "reed_omega_rad_s", "retainer_omega_rad_s")
_REQUIRED_ATTRS = ("scene_json", "model")
#: scene keys of version 2 files that no longer exist (the empirical solenoid throttling)
#: scene keys since removed: (section, key). A file that has one was written by the code
#: before the removal; the key is dropped on reading and named in ``legacy_keys_dropped``.
_LEGACY_KEYS = (("source", "throttle_exponent"), ("contact", "squeeze_min_gap_m"))


class ResultFileError(ValueError):
    """A result file is missing, unreadable, of an unknown schema version or incomplete."""


def _dataset(g: h5py.Group, name: str, data: np.ndarray) -> None:
    # gzip needs chunks, and HDF5 cannot chunk an empty array (a level without modes).
    # Byte shuffling first groups the floats' exponent bytes, so level 1 compresses the
    # series smaller than level 4 did without it (3.7 against 4.4 MB for the default
    # scene) in 0.08 instead of 0.12 s; both are HDF5's built-in filters.
    if data.size:
        g.create_dataset(name, data=data, compression="gzip", compression_opts=1, shuffle=True)
    else:
        g.create_dataset(name, data=data)


def write_result(path: str | os.PathLike[str], res: Result,
                 summary_data: dict[str, Any] | None = None) -> Path:
    """Write the result file atomically: series, modal coordinates, scene, provenance.

    Parameters
    ----------
    path : str or os.PathLike
    res : Result
    summary_data : dict, optional
        ``summary(res)`` if the caller has it already (it is stored as an attribute).

    Returns
    -------
    Path
        ``path``. The modal group is written only when the scene's
        ``outputs.modal_coordinates`` is true.
    """
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        g = f.create_group("series")
        for name in SERIES:
            _dataset(g, name, np.asarray(getattr(res, name)))
        if res.energy is not None:
            e = f.create_group("energy")
            for name, data in res.energy.series().items():
                _dataset(e, name, np.asarray(data))
            e.attrs["resolution_j"] = float(res.energy.resolution_j)
            e.attrs["stored_peak_j"] = float(res.energy.stored_peak_j)
        if res.scene.outputs.modal_coordinates:
            m = f.create_group("modal")
            for name in MODAL:
                _dataset(m, name, np.asarray(getattr(res, name)))
        f.attrs["schema_version"] = SCHEMA_VERSION
        f.attrs["scene_json"] = json.dumps(res.scene.to_dict())
        f.attrs["scene_base_dir"] = str(res.scene.base_dir)
        f.attrs["summary_json"] = json.dumps(summary(res) if summary_data is None
                                             else summary_data)
        f.attrs["stats_json"] = json.dumps(res.stats)
        f.attrs["model"] = res.model
        f.attrs["table_file"] = str(res.scene.tables_path())
        f.attrs["table_sha256"] = res.table_sha256
        f.attrs["wall_time_s"] = float(res.wall_time_s)
        f.attrs["project_version"] = __version__
    return Path(path)


def _attr(f: h5py.File, name: str) -> Any:
    value = f.attrs[name]
    return value.decode() if isinstance(value, bytes) else value


def _schema_version(f: h5py.File, where: str) -> int:
    if "schema_version" not in f.attrs:
        if "series" in f:
            return 1  # written before the version attribute existed
        raise ResultFileError(f"{where}: not a result file (no schema_version attribute and "
                              "no 'series' group)")
    version = f.attrs["schema_version"]
    if isinstance(version, np.integer):
        version = int(version)
    if isinstance(version, bool) or not isinstance(version, int):
        raise ResultFileError(f"{where}: schema_version = {version!r}: expected an integer")
    if not 1 <= version <= SCHEMA_VERSION:
        raise ResultFileError(
            f"{where}: schema_version = {version}: this flapper-rom {__version__} reads result "
            f"files of version 1..{SCHEMA_VERSION} (a newer flapper-rom wrote this file?)")
    return version


def _json_attr(f: h5py.File, name: str, where: str) -> Any:
    try:
        return json.loads(_attr(f, name))
    except (TypeError, json.JSONDecodeError) as exc:
        raise ResultFileError(f"{where}: attribute {name!r} is not valid JSON: {exc}") from None


def read_result(path: str | os.PathLike[str]) -> Result:
    """Read a result file written by :func:`write_result` as a :class:`Result`.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    Result
        Modal arrays have zero columns (and the angular frequencies zero length)
        when the file holds no modal coordinates (``outputs.modal_coordinates`` false).

    Raises
    ------
    ResultFileError
        The file is missing or not HDF5, its ``schema_version`` is unknown, a series,
        modal dataset or attribute is missing or inconsistent, or its scene no longer
        validates; the message names the file and the field.
    """
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise ResultFileError(f"{where}: file not found")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise ResultFileError(f"{where}: not a readable HDF5 file ({exc})") from None
    with f:
        version = _schema_version(f, where)
        names = SERIES if version >= 3 else SERIES_V2 if version == 2 else SERIES_V1
        missing = [f"series/{n}" for n in names if "series" not in f or n not in f["series"]]
        missing += [f"attribute {n}" for n in _REQUIRED_ATTRS if n not in f.attrs]
        if missing:
            raise ResultFileError(f"{where}: missing {', '.join(missing)}")
        series = {n: np.asarray(f["series"][n][()]) for n in names}
        if version < 2:  # sampled contact only: a force at the sample means a point touching
            series["seat_contact_points"] = (series["seat_force_n"] > 0.0).astype(np.int32)
            series["retainer_contact_points"] = (
                series["retainer_force_n"] > 0.0).astype(np.int32)
        n_t = series["t_s"].shape[0]
        bad = [n for n, a in series.items() if a.ndim != 1 or a.shape[0] != n_t]
        if bad:
            raise ResultFileError(f"{where}: series {', '.join(bad)} not of the length of "
                                  f"series/t_s ({n_t})")
        if "modal" in f:
            absent = [f"modal/{n}" for n in MODAL if n not in f["modal"]]
            if absent:
                raise ResultFileError(f"{where}: missing {', '.join(absent)}")
            modal = {n: np.asarray(f["modal"][n][()]) for n in MODAL}
        else:
            modal = {n: np.zeros((n_t, 0)) for n in MODAL[:4]}
            modal.update(reed_omega_rad_s=np.zeros(0), retainer_omega_rad_s=np.zeros(0))
        energy = _read_energy(f, where, n_t)
        scene_data = _json_attr(f, "scene_json", where)
        stats = _json_attr(f, "stats_json", where) if "stats_json" in f.attrs else {}
        base_dir = _attr(f, "scene_base_dir") if "scene_base_dir" in f.attrs else path.parent
        if "wall_time_s" in f.attrs:
            wall = float(f.attrs["wall_time_s"])
        elif "summary_json" in f.attrs:  # version 1 files before the attribute existed
            wall = float(_json_attr(f, "summary_json", where).get("wall_time_s", 0.0))
        else:
            wall = 0.0
        model = str(_attr(f, "model"))
        sha = str(_attr(f, "table_sha256")) if "table_sha256" in f.attrs else ""
    for n, shape in (("modal_reed", (n_t, modal["reed_omega_rad_s"].size)),
                     ("modal_reed_velocity", (n_t, modal["reed_omega_rad_s"].size)),
                     ("modal_retainer", (n_t, modal["retainer_omega_rad_s"].size)),
                     ("modal_retainer_velocity", (n_t, modal["retainer_omega_rad_s"].size))):
        if modal[n].shape != shape:
            raise ResultFileError(f"{where}: modal/{n} has shape {modal[n].shape}: expected "
                                  f"{shape} (samples x modes)")
    dropped = [f"{sec}.{k}" for sec, k in _LEGACY_KEYS if k in scene_data.get(sec, {})]
    for key in dropped:
        sec, k = key.split(".", 1)
        del scene_data[sec][k]
    if dropped:
        stats = {**stats, "legacy_keys_dropped": dropped}
    try:
        scene = scene_from_dict(scene_data, base_dir=base_dir)
    except SceneError as exc:
        raise ResultFileError(f"{where}: the scene stored in the file does not validate: "
                              f"{exc}") from None
    if version < 3:  # an isothermal rig: the gas temperature throughout
        for n in ("line_temperature_k", "chamber_temperature_k"):
            series[n] = np.full(n_t, scene.gas.temperature_k)
    return Result(scene=scene, model=model, **series, **modal,
                  stats=stats, table_sha256=sha, wall_time_s=wall, energy=energy)


def _read_energy(f: h5py.File, where: str, n_t: int) -> EnergyBalance | None:
    """The ``energy`` group as an EnergyBalance (None without the group)."""
    if "energy" not in f:
        return None
    g = f["energy"]
    absent = [f"energy/{n}" for n in ENERGY_SERIES if n not in g]
    if absent:
        raise ResultFileError(f"{where}: missing {', '.join(absent)}")
    data = {n: np.asarray(g[n][()]) for n in (*ENERGY_SERIES, *OPTIONAL_ENERGY_SERIES)
            if n in g}
    bad = [n for n, a in data.items() if a.ndim != 1 or a.shape[0] != n_t]
    if bad:
        raise ResultFileError(f"{where}: energy/{', energy/'.join(bad)} not of the length of "
                              f"series/t_s ({n_t})")
    return EnergyBalance(**data, resolution_j=float(g.attrs.get("resolution_j", 0.0)),
                         stored_peak_j=float(g.attrs.get("stored_peak_j", 0.0)))
