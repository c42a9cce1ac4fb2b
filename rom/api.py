"""The Python API: what each ``flapper`` command does, as functions.

``flapper run`` is :func:`run`, ``flapper modes`` is :func:`modes`, ``flapper
tables build`` is :func:`build_table`; :func:`read_result` reads back what
:func:`run` wrote. The command line in :mod:`rom.cli` only parses arguments,
calls these and prints what they return.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

# the tables commands' functions are part of this API (rom.api.build_table, ...)
from rom.api_tables import (  # noqa: F401 - re-exported
    build_table,
    resolve_table_path,
    show_table,
    trim_table,
)
from rom.output_paths import (
    SCENE_RECORD,
    OutputError,
    check_out_dir,
    check_vtk,
    default_out_dir,
    scene_record,
)
from rom.scene import Scene, SceneError, as_scene

if TYPE_CHECKING:
    from rom.results.result import Result
    from rom.structure.bodies import ModesSummary


@dataclass(frozen=True)
class RunOutput:
    """What :func:`run` produced.

    Attributes
    ----------
    scene : Scene
        The scene that ran, with every override applied.
    result : Result
        The time series (the same type :func:`read_result` returns).
    summary : dict
        The summary figures (also written as ``summary.json``).
    out_dir : Path or None
        The folder written, or None when nothing was written.
    files : tuple of Path
        Every file written, result first.
    """

    scene: Scene
    result: Result
    summary: dict[str, Any]
    out_dir: Path | None
    files: tuple[Path, ...]


def check_scene(scene: Scene) -> None:
    """Every check that can fail without running: table, gas, modes, source range.

    Parameters
    ----------
    scene : Scene

    Raises
    ------
    SceneError, TableError
        Naming the key or file, the value and what is allowed.
    """
    from rom.transient.inputs import check_scene_resources

    check_scene_resources(scene)


def run(scene: Scene | str | Path | None = None, *,
        overrides: Mapping[str, Any] | Sequence[str] | None = None,
        out: str | Path | None = None, write: bool = True, plots: bool | None = None,
        vtk: bool = False, overwrite: bool = False) -> RunOutput:
    """Run a transient scene and write its result, summary and plots (``flapper run``).

    Parameters
    ----------
    scene : Scene, str or Path, optional
        A scene, a shipped scene name or a TOML file; default ``discharge-60bar``.
    overrides : mapping or list of "KEY=VALUE", optional
        Scene keys to change (``{"reed.thickness_m": 0.3e-3}``).
    out : str or Path, optional
        Output folder; default :func:`default_out_dir` (``out/SCENE``, with the
        overrides in the name when there are any).
    write : bool
        False: return the result and summary only, write nothing.
    plots : bool, optional
        Write the PNG plots; default the scene's ``outputs.plots``.
    vtk : bool
        Also write the reed and retainer deflection over time as a VTK time series.
    overwrite : bool
        Allow ``out`` to hold another scene's results (they are replaced).

    Returns
    -------
    RunOutput

    Raises
    ------
    SceneError, TableError, OutputError
        Before any work starts, for a bad key, table or output folder.
    rom.errors.SolveFailed
        The integration failed (nothing is written).
    """
    from rom.atomic import write_json
    from rom.results.result_file import write_result
    from rom.results.summary import summary

    sc = as_scene(scene, overrides)
    out_dir: Path | None = None
    if write:
        out_dir = check_out_dir(Path(out) if out is not None
                                else default_out_dir(sc.name, overrides), sc, overwrite=overwrite)
    elif plots or vtk:
        raise OutputError("plots and vtk need files: allowed only with write=True")
    if vtk:
        check_vtk(sc)
    res = simulate(sc)  # checks the scene's table, gas and modes before it integrates
    s = summary(res)
    if out_dir is None:
        return RunOutput(sc, res, s, None, ())
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [write_result(out_dir / "result.h5", res, s),
             write_json(out_dir / "summary.json", s)]
    files.append(write_json(out_dir / SCENE_RECORD, scene_record(sc)))
    if sc.outputs.plots if plots is None else plots:
        from rom.results.plots import plot_result

        files.extend(plot_result(res, out_dir))
    if vtk:
        from rom.results.vtk import write_vtk_series

        files.append(write_vtk_series(res, sc, out_dir))
    return RunOutput(sc, res, s, out_dir, tuple(files))


def simulate(scene: Scene) -> Result:
    """Integrate a scene with the model level it asks for (``fidelity.model``).

    The one place that picks the model: ``"modal"`` is the modal ROM
    (:mod:`rom.transient`), ``"1d"`` the published 1-DOF model (:mod:`rom.baseline`).
    Writes nothing; :func:`run` also writes the result, summary and plots.

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    Result

    Raises
    ------
    SceneError, TableError
        From :func:`check_scene`, before the integration starts.
    rom.errors.SolveFailed
        The integration failed.
    """
    if scene.fidelity.model == "1d":
        from rom.baseline.model1d import simulate_1d

        return simulate_1d(scene)
    from rom.transient.simulate import simulate_modal

    return simulate_modal(scene)


def read_result(path: str | Path) -> Result:
    """Read a result file written by :func:`run` (``result.h5``) as a :class:`Result`.

    Parameters
    ----------
    path : str or Path
        The result file.

    Returns
    -------
    Result
        The same type :func:`run` and :func:`simulate` return.

    Raises
    ------
    rom.results.result_file.ResultFileError
        The file is missing, not a result file, or of an unknown schema version.
    """
    from rom.results.result_file import read_result as _read

    return _read(path)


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
