"""The Python API of ``flapper tables``: build, show, trim a lookup table.

Part of :mod:`rom.api`, which re-exports every name here (``rom.api.build_table`` ...);
kept apart so that each module does one job.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rom.scene import Scene, as_scene

if TYPE_CHECKING:
    from rom.cfd.batch.build import BuiltTable
    from rom.tables.schema import LookupTable

__all__ = ["build_table", "merge_tables", "resolve_table_path", "show_table", "trim_table"]


def show_table(path: str | Path, png: str | Path | None = None) -> tuple[str, Path]:
    """Summary text and PNG of a lookup table (``flapper tables show``).

    Parameters
    ----------
    path : str or Path
        The table; ``@tables/NAME.h5`` names a shipped table.
    png : str or Path, optional
        Plot file; default ``out/tables/NAME.png``.

    Returns
    -------
    (str, Path)
        The summary text and the PNG written.
    """
    from rom.output_paths import TABLE_PLOTS_DIR, check_file_target
    from rom.tables.report import plot_table, table_summary
    from rom.tables.table_file import read_table

    src = resolve_table_path(path)
    target = Path(png) if png is not None else TABLE_PLOTS_DIR / src.with_suffix(".png").name
    check_file_target(target, "--png")
    table = read_table(src, allow_unconverged=True)
    return table_summary(table), plot_table(table, target)


def trim_table(path: str | Path, out: str | Path) -> tuple[LookupTable, Path]:
    """Keep the largest fully converged sub-grid of a table (``flapper tables trim``).

    Parameters
    ----------
    path : str or Path
        The source table (kept); ``@tables/NAME.h5`` names a shipped table.
    out : str or Path
        The trimmed table file; must differ from the source.

    Returns
    -------
    (LookupTable, Path)
        The trimmed table and where it was written.
    """
    from rom.tables.trim import trim_table as _trim

    return _derived_table([path], out, _trim)


def merge_tables(first: str | Path, second: str | Path, out: str | Path
                 ) -> tuple[LookupTable, Path]:
    """Join two tables of the same case and lifts along dp (``flapper tables merge``).

    Parameters
    ----------
    first, second : str or Path
        The source tables (kept; ``@tables/NAME.h5`` names a shipped one); disjoint dp
        levels (:func:`rom.tables.merge.merge_dp_levels` says what else must agree).
    out : str or Path
        The merged table file; must differ from both sources.

    Returns
    -------
    (LookupTable, Path)
        The merged table and where it was written.

    Raises
    ------
    rom.tables.schema.TableError
        The tables cannot be joined (the message names what differs), or ``out`` is a
        source.
    """
    from rom.tables.merge import merge_dp_levels

    return _derived_table([first, second], out, merge_dp_levels)


def _derived_table(sources: Sequence[str | Path], out: str | Path,
                   make: Callable[..., LookupTable]) -> tuple[LookupTable, Path]:
    """``make`` of the source tables (read as they are, unconverged points too), written to
    ``out``, which must be none of the sources (they are kept)."""
    from rom.output_paths import check_file_target
    from rom.tables.schema import TableError
    from rom.tables.table_file import read_table, write_table

    paths = [resolve_table_path(s) for s in sources]
    target = check_file_target(out, "--out")
    if any(target.resolve() == p.resolve() for p in paths):
        which = "the source table (it is" if len(paths) == 1 else "both source tables (they are"
        raise TableError(f"--out {target}: must differ from {which} kept)")
    table = make(*(read_table(p, allow_unconverged=True) for p in paths))
    return table, write_table(target, table)


def resolve_table_path(path: str | Path) -> Path:
    """A table file name, with ``@tables/NAME`` meaning the shipped table NAME."""
    from rom.resources import tables_dir
    from rom.scene.model import SHIPPED_TABLES_PREFIX

    text = str(path)
    if text.startswith(SHIPPED_TABLES_PREFIX):
        return tables_dir() / text[len(SHIPPED_TABLES_PREFIX):]
    return Path(path)


def build_table(scene: Scene | str | Path | None = None, *,
                overrides: Mapping[str, Any] | Sequence[str] | None = None,
                **options: Any) -> BuiltTable:
    """Run a steady CFD batch and write its lookup table (``flapper tables build``).

    Parameters
    ----------
    scene, overrides
        As for :func:`run`: the valve, gas and boundary pressures of the cases.
    **options
        The batch options of :func:`rom.cfd.batch.build.build_table` (``lifts``, ``dp``,
        ``case``, ``jobs``, ``n_procs``, mesh and solver settings, ``time_average_s``,
        ``retry_failed``, ``out``, ``work``, ...).

    Returns
    -------
    BuiltTable
        The table file, and how many of its points converged.

    Raises
    ------
    BatchError, SceneError
        A bad option or key, before any case runs.
    rom.errors.ToolMissing
        OpenFOAM (or Slurm, with ``slurm=True``) is not installed.
    """
    from rom.cfd.batch.build import build_table as _build

    return _build(as_scene(scene, overrides), **options)
