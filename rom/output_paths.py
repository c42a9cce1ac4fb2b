"""Where a run's files go: output folders and file names, checked before any work.

A run writes into one folder (``out/SCENE`` by default, ``out/SCENE+KEY=VALUE...`` with
overrides), and records the resolved scene there (``scene.json``), so a later run of
another scene is refused instead of mixing its files in.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rom.atomic import can_write_in, nearest_existing
from rom.scene import Scene, parse_override

#: the folder runs write to when no output folder is given
DEFAULT_OUT_ROOT = Path("out")
#: the resolved scene a run folder was written for (guards against overwriting another's)
SCENE_RECORD = "scene.json"
#: the folder written by commands that have no scene (``tables show``), beside the runs'
TABLE_PLOTS_DIR = DEFAULT_OUT_ROOT / "tables"
_SLUG_MAX = 60


class OutputError(ValueError):
    """An output path cannot be used: not a folder, not writable, or another scene's."""


def default_out_dir(scene_name: str,
                    overrides: Mapping[str, Any] | Sequence[str] | None = None) -> Path:
    """``out/SCENE``, or ``out/SCENE+KEY=VALUE+...`` for a run with overrides.

    A run with overrides is another scene: its results get their own folder, so
    they never overwrite the plain scene's. A long override list is shortened to a
    hash of it.

    Parameters
    ----------
    scene_name : str
    overrides : mapping or list of "KEY=VALUE", optional

    Returns
    -------
    Path
    """
    if not overrides:
        return DEFAULT_OUT_ROOT / scene_name
    # from the parsed values, so "0.3e-3" on the command line and 3e-4 in Python agree
    values = (dict(overrides) if isinstance(overrides, Mapping)
              else dict(parse_override(o) for o in overrides))
    items = sorted(f"{k}={v}" for k, v in values.items())
    slug = re.sub(r"[^A-Za-z0-9._=-]", "_", "+".join(items))
    if len(slug) > _SLUG_MAX:
        slug = "set-" + hashlib.sha256("+".join(items).encode()).hexdigest()[:12]
    return DEFAULT_OUT_ROOT / f"{scene_name}+{slug}"


RUN_OUTPUTS = ("result.h5", "summary.json", SCENE_RECORD, "uncertainty.json",
               "uncertainty/table_*.h5", "lift_pressure.png", "mass_flow.png", "frequency.png",
               "deflection.pvd", "deflection/deflection_*.vtu")
"""What a run writes into its folder (``rom.api.run``, ``rom.results.plots.plot_result``,
``rom.results.vtk.write_vtk_series``, ``rom.api.run_uncertainty``), as glob patterns."""


def clear_run_outputs(out_dir: Path, keep: Sequence[Path] = ()) -> list[Path]:
    """Remove the files of :data:`RUN_OUTPUTS` from ``out_dir`` (and their emptied
    sub-folders) where an earlier run wrote there (its ``scene.json``); returns them.
    Called once a run has succeeded, before it writes: the folder then holds this run's
    files only, never another scene's plots or uncertainty band beside them
    (``--overwrite``), nor a band of an earlier run whose shifted runs this one did not
    finish. Other files, and the ``keep`` files (the scene's own inputs, such as a table
    in ``uncertainty/``), are left alone."""
    if not (out_dir / SCENE_RECORD).is_file():
        return []
    kept = {Path(k).resolve() for k in keep}
    gone = []
    for pattern in RUN_OUTPUTS:
        for f in sorted(out_dir.glob(pattern)):
            if f.is_file() and f.resolve() not in kept:
                f.unlink()
                gone.append(f)
    for sub in ("uncertainty", "deflection"):
        d = out_dir / sub
        if d.is_dir() and not any(d.iterdir()):
            d.rmdir()
    return gone


def scene_record(scene: Scene) -> dict[str, Any]:
    """The resolved scene as plain JSON data (what ``scene.json`` holds)."""
    return json.loads(json.dumps(scene.to_dict(), default=str))


def check_out_dir(out_dir: str | Path, scene: Scene, *, overwrite: bool = False) -> Path:
    """Refuse an output folder that cannot take this scene's results, before any work.

    Parameters
    ----------
    out_dir : str or Path
        The folder (need not exist yet).
    scene : Scene
        The scene whose results will be written there.
    overwrite : bool
        Allow a folder that holds another scene's results.

    Returns
    -------
    Path
        ``out_dir``.

    Raises
    ------
    OutputError
        ``out_dir`` is a file, is not writable (nor creatable), or holds the results
        of a different scene (unless ``overwrite``).
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {str(out)!r}: is a file; allowed a folder (new or existing)")
    probe = nearest_existing(out)
    if not can_write_in(probe):
        raise OutputError(f"--out {str(out)!r}: {str(probe)!r} is not writable; allowed a "
                          "folder you can write to")
    record = out / SCENE_RECORD
    if record.is_file() and not overwrite:
        try:
            old = json.loads(record.read_text())
        except (OSError, ValueError):
            old = None
        if old != scene_record(scene):
            name = old.get("name", "?") if isinstance(old, dict) else "?"
            raise OutputError(
                f"--out {str(out)!r} holds the results of another scene ({name!r} with other "
                "keys); allowed: a new folder, the folder of this same scene, or overwrite "
                "(--overwrite)")
    return out


def check_file_target(path: str | Path, option: str) -> Path:
    """Refuse an output file name that cannot be written, before any work.

    Parameters
    ----------
    path : str or Path
        The file to be written.
    option : str
        The option or argument that named it (for the message, e.g. ``--summary-json``).

    Raises
    ------
    OutputError
        ``path`` is a folder, or its folder is not writable nor creatable.
    """
    p = Path(path)
    if p.is_dir():
        raise OutputError(f"{option} {str(p)!r}: is a folder; allowed a file name")
    probe = nearest_existing(p.parent)
    if not can_write_in(probe):
        raise OutputError(f"{option} {str(p)!r}: {str(probe)!r} is not writable; allowed a "
                          "file in a folder you can write to")
    return p


def check_vtk(scene: Scene) -> None:
    """Refuse VTK output for a scene whose result will have no mode shapes to draw.

    Raises
    ------
    OutputError
        ``fidelity.model`` is ``"1d"``, or ``outputs.modal_coordinates`` is false.
    """
    if scene.fidelity.model != "modal":
        raise OutputError(f"--vtk: fidelity.model = {scene.fidelity.model!r} has no mode "
                          "shapes to draw the reed with; allowed with fidelity.model = 'modal'")
    if not scene.outputs.modal_coordinates:
        raise OutputError("--vtk: outputs.modal_coordinates = false keeps no modal "
                          "coordinates; allowed with outputs.modal_coordinates = true")
