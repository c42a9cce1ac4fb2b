"""The Python API: what each ``flapper`` command does, as functions.

``flapper run`` is :func:`run`, ``flapper modes`` is :func:`modes`, ``flapper
tables build`` is :func:`build_table`, ``flapper sweep`` is :func:`sweep`;
:func:`read_result` reads back what :func:`run` wrote. The command line in
:mod:`rom.cli` only parses arguments, calls these and prints what they return.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

# flapper modes: natural frequencies and mode-shape files (rom.api_modes)
from rom.api_modes import modes, modes_dict, write_modes  # noqa: F401 - re-exported

# the tables commands' functions are part of this API (rom.api.build_table, ...)
from rom.api_tables import (  # noqa: F401 - re-exported
    build_table,
    merge_tables,
    resolve_table_path,
    show_table,
    trim_table,
)
from rom.output_paths import (
    SCENE_RECORD,
    OutputError,
    check_out_dir,
    check_vtk,
    clear_run_outputs,
    default_out_dir,
    scene_record,
)
from rom.scene import Scene, SceneError, as_scene

# flapper sweep: many scenes on all cores or a Dask cluster (rom.sweeps)
from rom.sweeps import SweepOutput, sweep  # noqa: F401 - re-exported

if TYPE_CHECKING:
    from rom.results.result import Result
    from rom.tables.schema import LookupTable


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
    """Every check that can fail without running: table, gas, modes, source, start.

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
    # a start inside a contact (rom.transient.initial_contact; the modal check: 20 ms)
    if scene.fidelity.model == "modal":
        from rom.structure.bodies import build_structure
        from rom.transient.assembly import check_initial_state

        check_initial_state(scene, build_structure(scene))
    elif scene.fidelity.model == "1d":
        from rom.transient.initial_contact import check_initial_lift_1d

        check_initial_lift_1d(scene)


def run(scene: Scene | str | Path | None = None, *,
        overrides: Mapping[str, Any] | Sequence[str] | None = None,
        out: str | Path | None = None, write: bool = True, plots: bool | None = None,
        vtk: bool = False, overwrite: bool = False, global_error: bool = False) -> RunOutput:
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
    global_error : bool
        Also propagate the integrator's global error estimate along the run (modal ROM
        only; :func:`simulate`); the summary's ``integrator_global_error_m``.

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
    draw = out_dir is not None and (sc.outputs.plots if plots is None else plots)
    # checks the scene's table, gas and modes before it integrates; matplotlib is
    # imported while the modal core runs (0.3 s of CPU on a core it leaves free)
    res = _simulate(sc, _import_plotting if draw else None, global_error=global_error)
    s = summary(res)
    if out_dir is None:
        return RunOutput(sc, res, s, None, ())
    out_dir.mkdir(parents=True, exist_ok=True)
    clear_run_outputs(out_dir, keep=[sc.tables_path()])
    files = [write_result(out_dir / "result.h5", res, s),
             write_json(out_dir / "summary.json", s)]
    files.append(write_json(out_dir / SCENE_RECORD, scene_record(sc)))
    if draw:
        from rom.results.plots import plot_result

        files.extend(plot_result(res, out_dir))
    if vtk:
        from rom.results.vtk import write_vtk_series

        files.append(write_vtk_series(res, sc, out_dir))
    return RunOutput(sc, res, s, out_dir, tuple(files))


@dataclass(frozen=True)
class UncertaintyOutput:
    """What :func:`run_uncertainty` produced.

    Attributes
    ----------
    nominal : RunOutput
        The run on the table as it is (its files as :func:`run` writes them).
    band : dict
        ``uncertainty.json``: the bands of max lift, peak mass flow, max dp and the
        interval frequencies (:func:`rom.results.uncertainty_band.uncertainty_band`),
        the runs' figures and the table's uncertainty digest.
    files : tuple of Path
        Every file written: the nominal run's, the shifted tables, ``uncertainty.json``.
    """

    nominal: RunOutput
    band: dict[str, Any]
    files: tuple[Path, ...]


def check_uncertainty(scene: Scene) -> LookupTable:
    """The scene's table, refused unless every converged point has a mesh uncertainty.

    Raises
    ------
    TableError
        Naming the table and what to run to add the uncertainty.
    """
    from rom.tables.perturb import check_uncertainty_usable, mesh_study_hint
    from rom.transient.inputs import load_scene_table

    table = load_scene_table(scene)
    check_uncertainty_usable(table, mesh_study_hint(table))
    return table


def run_uncertainty(scene: Scene | str | Path | None = None, *,
                    overrides: Mapping[str, Any] | Sequence[str] | None = None,
                    out: str | Path | None = None, plots: bool | None = None,
                    vtk: bool = False, overwrite: bool = False) -> UncertaintyOutput:
    """Run a scene and the band its table's mesh uncertainty gives (``flapper run
    --uncertainty``).

    The nominal run writes what :func:`run` writes.  Then the scene runs on the table
    shifted by ``(s_alpha, s_c_pv)`` in {-1, 0, 1}^2 times its per-point uncertainty
    (alpha with the mass flow and so cd; c_pv with the force and so the pressure
    distribution's resultant: :mod:`rom.tables.perturb`), eight runs; their tables go
    to ``OUT/uncertainty/``, the bands (:mod:`rom.results.uncertainty_band`) to
    ``OUT/uncertainty.json``.

    Parameters
    ----------
    scene, overrides, out, plots, vtk, overwrite
        As for :func:`run` (plots and VTK of the nominal run).

    Returns
    -------
    UncertaintyOutput

    Raises
    ------
    TableError
        The scene's table has no mesh uncertainty (or lacks it at some converged point):
        the message names the table and what to run to add it.  Raised before any run.
    SceneError, OutputError, rom.errors.SolveFailed
        As for :func:`run`.
    """
    from rom.atomic import write_json
    from rom.results.summary import summary
    from rom.results.uncertainty_band import GRID, band_record, run_name
    from rom.tables.perturb import perturbed_table, uncertainty_digest
    from rom.tables.provenance import completed
    from rom.tables.table_file import write_table
    from rom.tables.validate import validate_table

    sc = as_scene(scene, overrides)
    table = check_uncertainty(sc)
    # every shifted table is made and checked before any run writes (a shift beyond what
    # the table allows raised after the nominal run had written its files)
    shifted = {shift: perturbed_table(table, *shift) for shift in GRID if shift != (0, 0)}
    for shift, t in shifted.items():  # what write_table checks
        validate_table(completed(t, Path(f"table_{run_name(shift)}.h5")), allow_unconverged=True)
    # the folder run() would choose for the scene with its overrides (sc has them applied)
    out = out if out is not None else default_out_dir(sc.name, overrides)
    nominal = run(sc, out=out, plots=plots, vtk=vtk, overwrite=overwrite)
    assert nominal.out_dir is not None
    files = list(nominal.files)
    summaries = {(0, 0): nominal.summary}
    tables = {"nominal": str(sc.tables_path())}
    for shift, shifted_table in shifted.items():
        path = write_table(nominal.out_dir / "uncertainty" / f"table_{run_name(shift)}.h5",
                           shifted_table)
        files.append(path)
        tables[run_name(shift)] = str(path)
        summaries[shift] = summary(simulate(sc.with_changes({"tables.file": str(path.resolve())})))
    band = band_record(summaries, scene=sc.name, table=str(sc.tables_path()),
                       table_sha256=table.sha256(), digest=uncertainty_digest(table),
                       table_files=tables)
    files.append(write_json(nominal.out_dir / "uncertainty.json", band))
    return UncertaintyOutput(nominal, band, tuple(files))


def simulate(scene: Scene, *, global_error: bool = False) -> Result:
    """Integrate a scene with the model level it asks for (``fidelity.model``).

    The one place that picks the model: ``"modal"`` is the modal ROM
    (:mod:`rom.transient`), ``"1d"`` the published 1-DOF model (:mod:`rom.baseline`),
    ``"rigid_disk"`` the quasi-steady disk on a spring of the FSI reference
    (:mod:`rom.baseline.rigid_disk`). With ``fidelity.auto = true`` the modal ROM runs
    at the cheapest fidelity meeting ``fidelity.auto_tol`` (:func:`rom.auto.run.run_auto`;
    the choice is in ``Result.stats["fidelity_auto"]``).
    Writes nothing; :func:`run` also writes the result, summary and plots.

    Parameters
    ----------
    scene : Scene
    global_error : bool
        Also propagate the modal integrator's global error estimate along the run
        (:func:`rom.transient.simulate.run_assembled`; ``Result.stats
        ["integrator_global_error_m"]``, about 1.5 x the CPU time). The summed local
        estimates are no bound where the physics amplifies an error, as at a lift-off
        through the squeeze film. Only the modal ROM without ``fidelity.auto`` has it.

    Returns
    -------
    Result

    Raises
    ------
    SceneError, TableError
        From :func:`check_scene`, before the integration starts; ``global_error`` with
        another model level or ``fidelity.auto``.
    rom.errors.SolveFailed
        The integration failed.
    """
    return _simulate(scene, None, global_error=global_error)


def _import_plotting() -> None:
    from rom.results.plots import import_matplotlib

    import_matplotlib()


def check_global_error(scene: Scene) -> None:
    """Refuse ``global_error`` for a scene whose model level has no such estimate.

    Raises
    ------
    SceneError
        ``fidelity.auto = true`` or ``fidelity.model`` other than ``"modal"``.
    """
    if scene.fidelity.auto or scene.fidelity.model != "modal":
        what = "fidelity.auto = true" if scene.fidelity.auto else (
            f"fidelity.model = {scene.fidelity.model!r}")
        raise SceneError(f"global error estimate: only the modal ROM propagates it "
                         f"(fidelity.model = 'modal', fidelity.auto = false); this scene has "
                         f"{what}")


def _simulate(scene: Scene, alongside: Callable[[], object] | None, *,
              global_error: bool = False) -> Result:
    """:func:`simulate`, with ``alongside`` run in a thread while the modal core
    integrates (:func:`rom.transient.simulate.run_assembled`); the other model levels
    ignore it."""
    if global_error:
        check_global_error(scene)
    if scene.fidelity.auto:
        from rom.auto.run import run_auto

        return run_auto(scene)
    if scene.fidelity.model == "1d":
        from rom.baseline.model1d import simulate_1d

        return simulate_1d(scene)
    if scene.fidelity.model == "rigid_disk":
        from rom.baseline.rigid_disk import simulate_rigid_disk

        return simulate_rigid_disk(scene)
    from rom.transient.simulate import simulate_modal

    return simulate_modal(scene, alongside=alongside, global_error=global_error)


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
