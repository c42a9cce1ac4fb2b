"""``flapper compare``: a ROM run (or a result file) against a reference time series."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rom.compare.metrics import Comparison, compare
from rom.compare.reference import Reference, ReferenceError, read_reference, reference_from
from rom.results.oscillation import open_threshold_m
from rom.scene import Scene


@dataclass(frozen=True)
class ComparisonOutput:
    """What :func:`compare_with_reference` produced.

    Attributes
    ----------
    comparison : Comparison
        The figures.
    reference : Reference
    files : tuple of Path
        The PNGs (and the JSON) written.
    """

    comparison: Comparison
    reference: Reference
    files: tuple[Path, ...]


def resolve_reference(name_or_file: str | Path) -> Path:
    """A reference file, or the name of a shipped one in ``tables/reference/``."""
    p = Path(name_or_file)
    if p.exists() or p.suffix:
        return p
    from rom.resources import tables_dir

    folder = tables_dir() / "reference"
    found = sorted(folder.glob(f"{name_or_file}.*")) if folder.is_dir() else []
    if not found:
        shipped = sorted(q.stem for q in folder.glob("*")) if folder.is_dir() else []
        raise ReferenceError(f"--reference {str(name_or_file)!r}: neither a file nor a "
                             f"shipped reference; shipped: {', '.join(shipped) or 'none yet'}")
    return found[0]


def compare_with_reference(
        scene: Scene | str | Path | None, reference: str | Path, *,
        overrides: Mapping[str, Any] | Sequence[str] | None = None,
        result: str | Path | None = None, out: str | Path | None = None,
        json_file: str | Path | None = None, lift_scale: float = 1.0,
        units: Mapping[str, str] | None = None, plots: bool = True,
        t_from_s: float | None = None) -> ComparisonOutput:
    """Run the ROM on a scene (or read a result file) and compare it with a reference.

    Parameters
    ----------
    scene : Scene, str or Path, optional
        As for :func:`rom.api.run`; ignored with ``result``.
    reference : str or Path
        A reference file (CSV or HDF5, :func:`rom.compare.reference.read_reference`) or
        the name of a shipped one.
    overrides : mapping or list of "KEY=VALUE", optional
    result : str or Path, optional
        A ``result.h5`` to compare instead of running.
    out : str or Path, optional
        Folder of the PNGs; default ``out/compare-SCENE-REFERENCE``.
    json_file : str or Path, optional
        Also write the figures as JSON.
    lift_scale, units
        As for :func:`rom.compare.reference.read_reference`.
    plots : bool
        Write the overlay PNGs and spectrograms.
    t_from_s : float, optional
        Compare from this time on (the reference's samples before it are left out).

    Returns
    -------
    ComparisonOutput

    Raises
    ------
    ReferenceError, SceneError, OutputError
        Before any run starts.
    """
    from rom import api
    from rom.output_paths import DEFAULT_OUT_ROOT, check_file_target, check_out_dir

    ref = read_reference(resolve_reference(reference), units=units, lift_scale=lift_scale)
    if t_from_s is not None:
        ref = reference_from(ref, t_from_s)
    res = api.read_result(result) if result is not None else None
    sc = res.scene if res is not None else api.as_scene(scene, overrides)
    folder = Path(out) if out is not None else DEFAULT_OUT_ROOT / f"compare-{sc.name}-{ref.name}"
    if plots:
        check_out_dir(folder, sc, overwrite=True)
    if json_file is not None:
        check_file_target(json_file, "--json")
    if res is None:
        res = api.simulate(sc)
    thr = open_threshold_m(sc)
    cmp = compare(res.t_s, res.lift_m, res.mdot_kg_s, ref, open_threshold_m=thr,
                  rom_wall_s=res.wall_time_s, force_n=res.fluid_force_n)
    files: list[Path] = []
    if plots:
        from rom.compare.plots import plot_comparison

        files += plot_comparison(res.t_s, res.lift_m, ref, folder, open_threshold_m=thr,
                                 title=f"{sc.name} against {ref.name}")
    if json_file is not None:
        from rom.atomic import write_json

        files.append(write_json(json_file, dataclasses.asdict(cmp)))
    return ComparisonOutput(cmp, ref, tuple(files))
