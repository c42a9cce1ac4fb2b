"""The mode commands' part of :mod:`rom.api`: natural frequencies of reed and retainer
and their mode-shape files (``flapper modes``); re-exported there as ``rom.api.modes``,
``rom.api.modes_dict`` and ``rom.api.write_modes``."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rom.output_paths import check_out_dir, default_out_dir
from rom.scene import Scene, SceneError, as_scene

if TYPE_CHECKING:
    from rom.structure.bodies import ModesSummary

__all__ = ["modes", "modes_dict", "write_modes"]


def modes(scene: Scene | str | Path | None = None, *,
          overrides: Mapping[str, Any] | Sequence[str] | None = None,
          n: int = 5) -> ModesSummary:
    """Natural frequencies of reed and retainer (``flapper modes``).

    Parameters
    ----------
    scene, overrides
        As for :func:`run`.
    n : int
        Modes per body, >= 1.

    Returns
    -------
    ModesSummary
        Free and mounted reed frequencies, retainer frequencies, retainer stiffness
        and thickness (None without a retainer), reed mass.
    """
    from rom.structure.bodies import modes_summary

    if n < 1:
        raise SceneError(f"-n {n}: allowed an integer >= 1 (modes per body)")
    return modes_summary(as_scene(scene, overrides), n)


def modes_dict(summary: ModesSummary) -> dict[str, Any]:
    """A :class:`ModesSummary` as a plain dict (for JSON)."""
    return dataclasses.asdict(summary)


def write_modes(scene: Scene | str | Path | None = None, *,
                overrides: Mapping[str, Any] | Sequence[str] | None = None,
                out: str | Path | None = None, plot: bool = True, vtk: bool = False,
                n: int = 5, json_file: str | Path | None = None) -> tuple[Path, ...]:
    """Mode-shape files of reed and retainer (``flapper modes --plot --vtk --json``).

    Parameters
    ----------
    scene, overrides
        As for :func:`run`.
    out : str or Path, optional
        Folder for the PNGs and the VTK file; default ``out/SCENE-modes`` (with the
        overrides in the name, as for :func:`run`).
    plot, vtk : bool
        Write ``reed_modes.png`` / ``retainer_modes.png``, and ``modes.vtu``.
    n : int
        Modes per body in ``json_file``.
    json_file : str or Path, optional
        Also write :func:`modes` as JSON here.

    Returns
    -------
    tuple of Path
        Every file written.

    Raises
    ------
    OutputError
        A folder or file that cannot be written (before anything is computed).
    """
    from rom.output_paths import check_file_target

    sc = as_scene(scene, overrides)
    folder = Path(out) if out is not None else default_out_dir(f"{sc.name}-modes", overrides)
    if plot or vtk:
        check_out_dir(folder, sc, overwrite=True)
    if json_file is not None:
        check_file_target(json_file, "--json")
    files: list[Path] = []
    if plot:
        from rom.results.plots import plot_modes

        files.extend(plot_modes(sc, folder))
    if vtk:
        from rom.results.vtk import write_modes_vtk

        files.append(write_modes_vtk(sc, folder))
    if json_file is not None:
        from rom.atomic import write_json

        files.append(write_json(json_file, modes_dict(modes(sc, n=n))))
    return tuple(files)
