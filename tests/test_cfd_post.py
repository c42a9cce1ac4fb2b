"""Reading the reed-face pressure back (foamlib) and putting it on the table's grids.

The real OpenFOAM path is covered by the end-to-end tests (test_cfd_case,
test_cfd_flapper3d, test_cfd_batch); here the files are written in the exact layout
OpenFOAM's ``foam`` surface writer uses, so the reader and the interpolation are checked
against fields whose p* is known everywhere.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rom.cfd.axisymmetric import AxisymmetricCase
from rom.cfd.flapper3d.case import N_SAMPLE_S, N_SAMPLE_Y, sample_grid
from rom.cfd.post import read_reed_faces, reed_pressure_star
from rom.tables.schema import RADIAL_S_M


def _write_faces(case_dir: Path, time: str, centres: np.ndarray, p: np.ndarray) -> None:
    """OpenFOAM v1912 ``surfaceFormat foam``: headerless count + parenthesised lists."""
    d = case_dir / "postProcessing" / "reedFaces" / time / "reedLower"
    (d / "scalarField").mkdir(parents=True)
    rows = "\n".join(f"({x:.10g} {y:.10g} {z:.10g})" for x, y, z in centres)
    (d / "faceCentres").write_text(f"\n{len(centres)}\n(\n{rows}\n)\n")
    vals = "\n".join(f"{v:.10g}" for v in p)
    (d / "scalarField" / "p").write_text(f"\n{len(p)}\n(\n{vals}\n)\n")


def test_read_reed_faces_round_trip_and_latest_time(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    c_old, c_new = rng.random((5, 3)) * 1e-3, rng.random((7, 3)) * 1e-3
    p_new = 1e5 + rng.random(7) * 1e4
    _write_faces(tmp_path, "120", c_old, np.ones(5))
    _write_faces(tmp_path, "1500", c_new, p_new)  # numeric, not lexical, order
    centres, p = read_reed_faces(tmp_path)
    # written with 10 significant digits
    np.testing.assert_allclose(centres, c_new, rtol=1e-9)
    np.testing.assert_allclose(p, p_new, rtol=1e-9)


def test_read_reed_faces_missing_is_none(tmp_path: Path) -> None:
    assert read_reed_faces(tmp_path) is None
    (tmp_path / "postProcessing" / "reedFaces" / "10" / "reedLower").mkdir(parents=True)
    assert read_reed_faces(tmp_path) is None


def test_axisymmetric_p_star_interpolates_faces_holds_at_axis_and_rim_zero_beyond(
        tmp_path: Path) -> None:
    case = AxisymmetricCase(lift_m=2e-4, dp_pa=3e4)
    r_f = np.linspace(0.05e-3, 4.45e-3, 45)  # centres of 0.1 mm faces up to R_h = 4.5 mm
    p_star = 1.0 - 0.2 * r_f / 1e-3  # linear: interpolation between centres is exact
    centres = np.column_stack([r_f, np.full_like(r_f, case.lift_m), np.zeros_like(r_f)])
    _write_faces(tmp_path, "500", centres[::-1], case.p1_pa + case.dp_pa * p_star[::-1])
    out = reed_pressure_star(tmp_path, case)
    s = RADIAL_S_M
    inner = (s >= r_f[0]) & (s <= r_f[-1])
    np.testing.assert_allclose(out[inner], 1.0 - 0.2 * s[inner] / 1e-3, atol=1e-9)
    assert out[0] == pytest.approx(p_star[0], abs=1e-9)  # axis: first face value
    rim = 0.5 * case.head_diameter_m * (1 + 1e-9)  # the station at 4.5 mm is on the rim
    beyond_faces = (s > r_f[-1]) & (s <= rim)
    assert beyond_faces.any() and np.all(np.abs(out[beyond_faces] - p_star[-1]) < 1e-9)
    assert np.all(out[s > rim] == 0.0)  # off the disk: the plenum, p* = 0


def test_flapper3d_p_star_uses_symmetry_plane(tmp_path: Path) -> None:
    from rom.cfd.batch.factory import case_factory
    from rom.scene import load_scene

    case = case_factory("flapper3d", load_scene("discharge-60bar"))(2e-4, 3e4)
    geom = case.geometry
    s, y = sample_grid(geom)
    # face centres on a staggered grid strictly inside y > 0 (as a half model's are)
    xs = np.linspace(s[0] - 2e-4, s[-1] + 2e-4, 60)
    ys = np.linspace(0.5 * 0.1e-3, y[-1] + 2e-4, 30)
    xx, yy = np.meshgrid(xs, ys, indexing="ij")

    def field(x: np.ndarray, yv: np.ndarray) -> np.ndarray:
        return 0.3 + 20.0 * (x - s[0]) - 3e4 * yv**2  # even in y: valid across y = 0

    centres = np.column_stack([xx.ravel(), yy.ravel(), np.zeros(xx.size)])
    _write_faces(tmp_path, "700", centres,
                 case.p1_pa + case.dp_pa * field(xx.ravel(), yy.ravel()))
    out = reed_pressure_star(tmp_path, case).reshape(N_SAMPLE_S, N_SAMPLE_Y)
    ss, yg = np.meshgrid(s, y, indexing="ij")
    # linear interpolation of a quadratic in y on 0.15 mm spacing: error <= c h^2 / 8
    h_y = ys[1] - ys[0]
    tol = 3e4 * h_y**2 / 4 + 1e-9
    np.testing.assert_allclose(out, field(ss, yg), atol=tol)
    assert np.all(np.isfinite(out))
