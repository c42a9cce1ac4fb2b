"""Plots, VTK output, the table plot title and the bench's argument check."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from rom.results.oscillation import MIN_OSCILLATION_AMPLITUDE_M
from rom.results.result import Result
from rom.results.result_file import SERIES
from rom.scene import Scene, load_scene
from rom.structure.bodies import build_structure

DT = 1e-5


def lift_result(scene: Scene, *, oscillate: bool, tip: bool = True) -> Result:
    """A Result whose lift rises to 0.6 mm with (or without) a 2 kHz opening oscillation."""
    t = np.arange(0.0, 0.03, DT)
    rise = 0.6e-3 * np.clip((t - 0.002) / 0.008, 0.0, 1.0) ** 0.5
    osc = (20e-6 * np.exp(-(t - 0.01) / 2e-3) * np.sin(2 * np.pi * 2000 * (t - 0.01))
           * (t > 0.01)) if oscillate else 0.0
    slow = 80e-6 * t / 0.03  # still rising after the oscillation: maximum lift at the end
    n = t.size
    series = {name: np.zeros(n) for name in SERIES}
    series.update(t_s=t, lift_m=rise + osc + slow, dp_pa=np.full(n, 1e5),
                  tip_lift_m=1.5 * (rise + osc) if tip else np.full(n, np.nan))
    st = build_structure(scene)
    nr, nt = st.n_reed_modes, st.n_retainer_modes
    rng = np.random.default_rng(3)
    q = rng.normal(scale=1e-6, size=(n, nr))
    r = rng.normal(scale=1e-7, size=(n, nt))
    return Result(scene=scene, model="modal", **series, modal_reed=q,
                  modal_reed_velocity=np.zeros((n, nr)), modal_retainer=r,
                  modal_retainer_velocity=np.zeros((n, nt)),
                  reed_omega_rad_s=st.reed.modes.omega_rad_s,
                  retainer_omega_rad_s=(st.retainer.modes.omega_rad_s
                                        if st.retainer is not None else np.zeros(0)))


@pytest.fixture(scope="module")
def scene() -> Scene:
    return load_scene("discharge-60bar")


@pytest.fixture(scope="module")
def no_retainer() -> Scene:
    sc = load_scene("free-oscillation")
    assert not sc.retainer.present
    return sc


def _labels(ax) -> list[str]:
    return [line.get_label() for line in ax.get_lines()]


def test_rom_results_imports_neither_matplotlib_nor_meshio() -> None:
    code = ("import sys, rom.results.result_file, rom.results.summary, rom.results.plots, "
            "rom.results.vtk, rom.tables.report; "
            "print(sorted(m for m in ('matplotlib', 'meshio') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


def test_plot_result_writes_three_pngs(scene, tmp_path) -> None:
    from rom.results.plots import plot_result

    paths = plot_result(lift_result(scene, oscillate=True), tmp_path, first_mode_hz=(400, 829))
    assert [p.name for p in paths] == ["lift_pressure.png", "mass_flow.png", "frequency.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_lift_plot_has_a_zoomed_opening_panel(scene) -> None:
    from rom.results.plots import _lift_figure, _split

    res = lift_result(scene, oscillate=True)
    opening = _split(res)[0]
    assert opening.t_s.size >= 3
    fig = _lift_figure(res, None, opening)
    full, zoom = fig.axes[0], fig.axes[1]
    assert "opening, zoomed" in zoom.get_title()
    z0, z1 = zoom.get_xlim()
    assert z1 - z0 < full.get_xlim()[1] - full.get_xlim()[0]
    # the zoom spans the oscillation (its intervals' mid-times, in ms) and ends one
    # period and the 1 ms margin after its last interval (to the sample); matplotlib
    # pads the data range by 5 % either side
    assert z0 < opening.t_s[0] * 1e3 and z1 > opening.t_s[-1] * 1e3
    end_s = opening.t_s[-1] + 1.0 / opening.freq_hz[-1] + 1e-3 + DT
    assert z1 <= end_s * 1e3 + 0.05 * (z1 - z0) / 1.1


def test_no_retainer_and_no_tip_draw_no_such_curves(no_retainer) -> None:
    from rom.results.plots import _lift_figure, _split

    res = lift_result(no_retainer, oscillate=True, tip=False)
    labels = _labels(_lift_figure(res, None, _split(res)[0]).axes[0])
    assert labels == ["reed lift at bore axis"]
    with_all = _labels(_lift_figure(lift_result(load_scene("discharge-60bar"), oscillate=True),
                                    None, _split(res)[0]).axes[0])
    assert {"reed tip lift", "retainer deflection at bore", "max mechanical lift"} <= set(
        with_all)


def test_frequency_plot_opening_closing_and_first_modes(scene) -> None:
    from rom.results.plots import _frequency_figure

    fig = _frequency_figure(lift_result(scene, oscillate=True), None, (400.0, 829.0))
    opening, closing = fig.axes
    assert any("free first mode 400 Hz" == lab for lab in _labels(opening))
    assert any("mounted first mode 829 Hz" == lab for lab in _labels(opening))
    # no closing oscillation: no empty axes, a sentence instead
    assert not closing.axison and not closing.get_lines()
    texts = [t.get_text() for t in closing.texts]
    assert texts == [f"closing: no oscillation intervals above "
                     f"{MIN_OSCILLATION_AMPLITUDE_M * 1e6:g} um"]


def test_frequency_plot_without_intervals_or_retainer(no_retainer) -> None:
    from rom.results.plots import _frequency_figure

    fig = _frequency_figure(lift_result(no_retainer, oscillate=False), None, (400.0, None))
    assert all(not ax.axison and not ax.get_lines() for ax in fig.axes)


def test_plot_modes(scene, no_retainer, tmp_path) -> None:
    from rom.results.plots import plot_modes

    assert [p.name for p in plot_modes(scene, tmp_path)] == ["reed_modes.png",
                                                            "retainer_modes.png"]
    assert [p.name for p in plot_modes(no_retainer, tmp_path / "x")] == ["reed_modes.png"]


def _frame_files(pvd) -> list[tuple[float, str]]:
    root = ET.parse(pvd).getroot()
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def test_vtk_series_reads_back_the_modal_deflection(scene, tmp_path) -> None:
    import meshio

    from rom.results.vtk import write_vtk_series

    res = lift_result(scene, oscillate=True)
    pvd = write_vtk_series(res, scene, tmp_path, stride=500)
    frames = _frame_files(pvd)
    idx = list(range(0, res.t_s.size, 500))
    assert [t for t, _ in frames] == [float(res.t_s[i]) for i in idx]
    st = build_structure(scene)
    for (_, name), i in zip(frames, idx, strict=True):
        mesh = meshio.read(pvd.parent / name)
        w = mesh.point_data["deflection_m"]
        body = mesh.cell_data["body"][0]
        reed_pts = np.unique(mesh.cells_dict["quad"][body == 0])
        ret_pts = np.unique(mesh.cells_dict["quad"][body == 1])
        x = mesh.points[:, 0]
        # Independent rows of the structure: the reed tip and bore axis, the retainer at
        # the bore axis. Both are mesh stations; the same arithmetic in another order
        # agrees to rounding (1e-12 of the deflection scale).
        for pts, s, row, q in (
                (reed_pts, scene.reed.free_length_m, st.phi_tip, res.modal_reed[i]),
                (reed_pts, st.planform.bore_axis_s_m, st.phi_bore, res.modal_reed[i]),
                (ret_pts, st.planform.bore_axis_s_m, st.psi_bore, res.modal_retainer[i])):
            at = pts[np.isclose(x[pts], s, rtol=0, atol=1e-12)]
            assert at.size == 3  # edges and centre line across the width
            np.testing.assert_allclose(w[at], row @ q, rtol=1e-9, atol=1e-18)
        # points move with the deflection: z = rest + deflection (reed rest at z = 0)
        np.testing.assert_allclose(mesh.points[reed_pts, 2], w[reed_pts], atol=1e-18)


def test_vtk_default_stride_keeps_the_frame_limit(scene, tmp_path) -> None:
    from rom.results import vtk

    res = lift_result(scene, oscillate=False)
    frames = _frame_files(vtk.write_vtk_series(res, scene, tmp_path))
    assert len(frames) <= vtk.MAX_VTK_FRAMES
    assert len(frames) == -(-res.t_s.size // -(-res.t_s.size // vtk.MAX_VTK_FRAMES))


def test_vtk_without_modal_coordinates_is_a_clear_error(scene, tmp_path) -> None:
    import dataclasses

    from rom.results.vtk import write_vtk_series

    res = lift_result(scene, oscillate=False)
    n = res.t_s.size
    bare = dataclasses.replace(res, modal_reed=np.zeros((n, 0)), modal_retainer=np.zeros((n, 0)))
    with pytest.raises(ValueError, match="outputs.modal_coordinates"):
        write_vtk_series(bare, scene, tmp_path)
    with pytest.raises(ValueError, match="stride"):
        write_vtk_series(res, scene, tmp_path, stride=0)


def test_modes_vtk_reads_back_normalised_shapes(scene, tmp_path) -> None:
    import meshio

    from rom.results.vtk import write_modes_vtk

    mesh = meshio.read(write_modes_vtk(scene, tmp_path))
    st = build_structure(scene)
    reed = [k for k in mesh.point_data if k.startswith("reed_mode_")]
    ret = [k for k in mesh.point_data if k.startswith("retainer_mode_")]
    assert len(reed) == st.n_reed_modes and len(ret) == st.n_retainer_modes
    assert reed[0] == f"reed_mode_1_{st.reed.modes.freq_hz[0]:.0f}_Hz"
    for k in reed + ret:
        assert np.max(np.abs(mesh.point_data[k])) == pytest.approx(1.0, abs=1e-12)
    # the first reed mode at the tip over the bore-axis value: the ratio of the rows
    tip = np.isclose(mesh.points[:, 0], scene.reed.free_length_m, atol=1e-12)
    bore = np.isclose(mesh.points[:, 0], st.planform.bore_axis_s_m, atol=1e-12) & (
        mesh.points[:, 2] == 0.0)
    m1 = mesh.point_data[reed[0]]
    assert m1[tip][0] / m1[bore][0] == pytest.approx(st.phi_tip[0] / st.phi_bore[0], rel=1e-9)


def test_table_plot_title_has_the_name_and_no_paths(tmp_path) -> None:
    from rom.resources import tables_dir
    from rom.tables.report import plot_title
    from rom.tables.table_file import read_table

    table = read_table(tables_dir() / "reference_valve_axisymmetric.h5",
                       allow_unconverged=True)
    title = plot_title(table, 15.0)
    assert title.startswith("reference_valve_axisymmetric.h5: ")
    assert "/work" not in title and "runs/" not in title
    assert len(title.splitlines()) <= 2
    assert max(len(line) for line in title.splitlines()) <= 0.9 * 15.0 * 72 / (9 * 0.6)
    # a ratio is no path: on a figure wide enough for the whole provenance (the trim note
    # in front of it pushes the ratio past two lines at 15 in)
    assert "p0/p1" in plot_title(table, 25.0)


def test_bench_repeat_zero_is_a_clear_error(scene) -> None:
    from rom.compare.bench import run_bench

    with pytest.raises(ValueError, match="repeat = 0"):
        run_bench(scene, repeat=0)
