"""VTK output for ParaView: reed and retainer deflection over time, and mode shapes.

Format: a ParaView data collection (``.pvd``) of one ``.vtu`` file per frame,
written with meshio. Why not meshio's XDMF ``TimeSeriesWriter``: ``.pvd``/``.vtu`` is
VTK's own format, which ParaView opens with its built-in reader and no choice of
reader, each frame is a self-contained file any VTK tool (and meshio) reads back,
and the XDMF time-series writer has open bugs with exactly this kind of mesh
(line cells written corrupt, meshio issues #1251, #1398/#1462; the HDF5 file put
beside the wrong path, #1351).

Geometry: x along the reed from the valve-plate clamp, y across its width, z up
from the valve plate (all m). The reed is a quad strip over its finite-element
nodes and its planform width (neck, then the round head); the retainer a strip of
its width over its own nodes, at its rest gap above the plate. Points move with
the deflection (z = rest + ``deflection_m``), so a frame shows the deformed shape
without a warp filter. Cell data ``body``: 0 reed, 1 retainer.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rom.atomic import atomic_path
from rom.results.result import Result
from rom.scene import Scene
from rom.structure.bodies import Structure, build_structure

#: most frames :func:`write_vtk_series` writes unless a stride is given (one file each)
MAX_VTK_FRAMES = 2000
#: points across the reed width per station (edges and centre line)
_ACROSS = 3
_FRAME_DIR = "deflection"


@dataclass(frozen=True)
class _Geometry:
    """Rest geometry of reed and retainer and the rows mapping modal coordinates to z."""

    points: np.ndarray  # (n_pts, 3) at rest
    quads: np.ndarray  # (n_cells, 4)
    body: np.ndarray  # (n_cells,) 0 reed, 1 retainer
    reed_rows: np.ndarray  # (n_pts, n_reed_modes), zero on retainer points
    retainer_rows: np.ndarray  # (n_pts, n_retainer_modes), zero on reed points


def _strip(s: np.ndarray, width: np.ndarray, z: np.ndarray, first: int
           ) -> tuple[np.ndarray, np.ndarray]:
    """Points (len(s) * _ACROSS, 3) of a strip and its quads, numbered from ``first``."""
    frac = np.linspace(-0.5, 0.5, _ACROSS)
    pts = np.zeros((len(s), _ACROSS, 3))
    pts[:, :, 0] = s[:, None]
    pts[:, :, 1] = width[:, None] * frac[None, :]
    pts[:, :, 2] = z[:, None]
    idx = first + np.arange(len(s) * _ACROSS).reshape(len(s), _ACROSS)
    quads = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], axis=-1)
    return pts.reshape(-1, 3), quads.reshape(-1, 4)


def _geometry(scene: Scene, st: Structure) -> _Geometry:
    s_reed = st.reed.mesh.nodes_s_m
    reed_pts, reed_quads = _strip(s_reed, st.planform.width_m(s_reed), np.zeros(len(s_reed)),
                                  0)
    reed_rows = np.repeat(st.reed.rows(s_reed) @ st.reed.modes.phi, _ACROSS, axis=0)
    n_ret_modes = st.n_retainer_modes
    pts, quads, body = [reed_pts], [reed_quads], [np.zeros(len(reed_quads), dtype=np.int32)]
    ret_rows = np.zeros((0, n_ret_modes))
    if scene.retainer.present and st.retainer_profile is not None:
        if st.retainer is not None:
            s_ret = st.retainer.mesh.nodes_s_m
            ret_rows = np.repeat(st.retainer.rows(s_ret) @ st.retainer.modes.phi, _ACROSS,
                                 axis=0)
        else:  # rigid retainer: no modes, drawn over the reed's free length
            s_ret = s_reed[s_reed >= scene.retainer.land_length_m]
            ret_rows = np.zeros((len(s_ret) * _ACROSS, 0))
        r_pts, r_quads = _strip(s_ret, np.full(len(s_ret), scene.retainer.width_m),
                                st.retainer_profile.gap_m(s_ret), len(reed_pts))
        pts.append(r_pts)
        quads.append(r_quads)
        body.append(np.ones(len(r_quads), dtype=np.int32))
    n_reed_pts = len(reed_pts)
    n_pts = n_reed_pts + len(ret_rows)
    reed_full = np.zeros((n_pts, reed_rows.shape[1]))
    reed_full[:n_reed_pts] = reed_rows
    ret_full = np.zeros((n_pts, n_ret_modes))
    ret_full[n_reed_pts:] = ret_rows
    return _Geometry(np.concatenate(pts), np.concatenate(quads), np.concatenate(body),
                     reed_full, ret_full)


def _write_vtu(path: Path, geo: _Geometry, points: np.ndarray,
               point_data: dict[str, np.ndarray]) -> None:
    import meshio

    mesh = meshio.Mesh(points, [("quad", geo.quads)], point_data=point_data,
                       cell_data={"body": [geo.body]})
    meshio.write(path, mesh, file_format="vtu")


def _check_modal(result: Result, geo: _Geometry) -> None:
    n_r, n_t = result.modal_reed.shape[1], result.modal_retainer.shape[1]
    if n_r == 0:
        why = ("the 1d model has no modes" if result.model == "1d" else
               "the result holds no modal coordinates (written with "
               "outputs.modal_coordinates = false)")
        raise ValueError(f"outputs.modal_coordinates: the deflection is rebuilt from the "
                         f"modal coordinates, and {why}; run the modal model with "
                         "outputs.modal_coordinates = true")
    if (n_r, n_t) != (geo.reed_rows.shape[1], geo.retainer_rows.shape[1]):
        raise ValueError(
            f"the result has {n_r} reed and {n_t} retainer modal coordinates, the scene's "
            f"structure {geo.reed_rows.shape[1]} and {geo.retainer_rows.shape[1]} modes "
            "(fidelity.reed_modes, fidelity.retainer_modes): pass the scene of this result")


def write_vtk_series(result: Result, scene: Scene, out_dir: str | os.PathLike[str], *,
                     stride: int | None = None) -> Path:
    """Write the deflection of reed and retainer over time as a ParaView collection.

    Parameters
    ----------
    result : Result
        A modal-model result with modal coordinates (``outputs.modal_coordinates``).
    scene : Scene
        The scene of the result (its structure gives the mode shapes).
    out_dir : str or os.PathLike
        Folder for ``deflection.pvd`` and the frames ``deflection/deflection_NNNNNN.vtu``.
    stride : int, optional
        Write every ``stride``-th sample; default: the smallest stride that keeps the
        number of frames at or below :data:`MAX_VTK_FRAMES`.

    Returns
    -------
    Path
        The ``.pvd`` file (open it in ParaView). Point data ``deflection_m``
        (reconstructed as mode shapes times modal coordinates), cell data ``body``.

    Raises
    ------
    ValueError
        No modal coordinates in the result (naming ``outputs.modal_coordinates``), mode
        counts that do not match the scene, or ``stride`` < 1.
    """
    st = build_structure(scene)
    geo = _geometry(scene, st)
    _check_modal(result, geo)
    n_t = result.t_s.size
    if stride is None:
        stride = max(1, math.ceil(n_t / MAX_VTK_FRAMES))
    if isinstance(stride, bool) or not isinstance(stride, int | np.integer) or stride < 1:
        raise ValueError(f"stride = {stride!r}: must be an integer >= 1")
    stride = int(stride)
    out = Path(out_dir)
    frames = out / _FRAME_DIR
    frames.mkdir(parents=True, exist_ok=True)
    for old in frames.glob(f"{_FRAME_DIR}_*.vtu"):  # frames of an earlier, longer series
        old.unlink()
    coll = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    sets = ET.SubElement(coll, "Collection")
    for k, i in enumerate(range(0, n_t, stride)):
        defl = geo.reed_rows @ result.modal_reed[i] + geo.retainer_rows @ result.modal_retainer[i]
        pts = geo.points.copy()
        pts[:, 2] += defl
        name = f"{_FRAME_DIR}_{k:06d}.vtu"
        _write_vtu(frames / name, geo, pts, {"deflection_m": defl})
        ET.SubElement(sets, "DataSet", timestep=repr(float(result.t_s[i])), group="", part="0",
                      file=f"{_FRAME_DIR}/{name}")
    pvd = out / f"{_FRAME_DIR}.pvd"
    # the collection last and atomically: it never points at frames not yet written
    with atomic_path(pvd) as tmp:
        ET.ElementTree(coll).write(tmp, xml_declaration=True, encoding="utf-8")
    return pvd


def write_modes_vtk(scene: Scene, out_dir: str | os.PathLike[str]) -> Path:
    """Write the mode shapes of reed and retainer as one ``modes.vtu``.

    One point-data array per mode, ``reed_mode_<k>_<f>_Hz`` and
    ``retainer_mode_<k>_<f>_Hz`` (k from 1, f the natural frequency rounded to 1 Hz),
    each normalised to a largest deflection of 1 and zero on the other body; the
    geometry is at rest (colour by an array, or Warp By Scalar to see the shape).
    The modes are those the transient model keeps (``fidelity.reed_modes``,
    ``fidelity.retainer_modes``).

    Parameters
    ----------
    scene : Scene
    out_dir : str or os.PathLike

    Returns
    -------
    Path
    """
    st = build_structure(scene)
    geo = _geometry(scene, st)
    data: dict[str, np.ndarray] = {}
    for body_name, rows, freq in (
            ("reed", geo.reed_rows, st.reed.modes.freq_hz),
            ("retainer", geo.retainer_rows,
             st.retainer.modes.freq_hz if st.retainer is not None else np.zeros(0))):
        for j in range(rows.shape[1]):
            shape = rows[:, j]
            peak = shape[int(np.argmax(np.abs(shape)))]
            data[f"{body_name}_mode_{j + 1}_{freq[j]:.0f}_Hz"] = shape / peak if peak else shape
    path = Path(out_dir) / "modes.vtu"
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        _write_vtu(tmp, geo, geo.points, data)
    return path
