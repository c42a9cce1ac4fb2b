"""A short OpenFOAM FSI run through the reference's own code path (render, run, read the
histories, write and read back the reference file), on a coarse mesh."""

from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rom.cfd.fsi.case import render_case
from rom.cfd.fsi.history import read_history, write_reference
from rom.cfd.fsi.levels import LEVELS, fsi_case
from rom.cfd.fsi.run import run_fsi_case
from rom.compare.reference import read_reference
from rom.scene import load_scene


@pytest.mark.openfoam
@pytest.mark.slow
def test_short_fsi_run(tmp_path: Path) -> None:
    """40 us after the pressure step on the resolution-0.5 mesh: the pressure wave reaches
    the disk (about 20 us down the 6 mm bore), the disk moves up, as its net force says,
    and its momentum is the impulse of that force."""
    if shutil.which("rhoPimpleFoam") is None:
        pytest.fail("OpenFOAM v1912 is not installed (rhoPimpleFoam not on PATH): install the "
                    "Debian package 'openfoam' (.ci/run does)")
    scene = load_scene("fsi-disk").with_changes({"run.duration_s": 4.0e-5})
    # the reference's settings (linearUpwind, two outer correctors moving the mesh) on a
    # coarser mesh
    case = fsi_case(scene, replace(LEVELS["base"], resolution=0.5))
    assert case.n_outer_correctors == 2 and case.base.scheme == "linearUpwind"
    run = run_fsi_case(render_case(case, tmp_path / "c"), timeout_s=900)
    assert run.end_time_s == pytest.approx(4.0e-5)
    hist = read_history(run.case_dir)
    rd = scene.rigid_disk
    net = hist.force_n - rd.stiffness_n_m * (hist.lift_m - rd.rest_lift_m)
    impulse = float(np.trapezoid(net, hist.t_s))
    assert impulse > 0.0  # the gas pushes the disk open
    assert hist.velocity_m_s[-1] > 0.0 and hist.lift_m[-1] > rd.rest_lift_m
    # Newton: m v(T) = integral of the net force.  The body is advanced with the force
    # of the time step's first outer corrector, the forces function object samples the
    # end of each step: at most a step apart, so the two differ by at most
    # max|F| dt_max, over the impulse
    dt_max = float(np.nanmax(hist.dt_s))
    tol = float(np.max(np.abs(net))) * dt_max / impulse
    assert rd.mass_kg * hist.velocity_m_s[-1] == pytest.approx(impulse, rel=max(tol, 1e-3))
    assert hist.mdot_in_kg_s[-1] > 0.0
    # the reference file reads back, with its units and cost
    ref = read_reference(write_reference(hist, tmp_path / "openfoam-fsi-short.h5"))
    np.testing.assert_array_equal(ref.t_s, hist.t_s)
    np.testing.assert_array_equal(ref.lift_m, hist.lift_m)
    np.testing.assert_array_equal(ref.force_n, hist.force_n)
    np.testing.assert_array_equal(ref.mdot_kg_s, hist.mdot_in_kg_s)
    np.testing.assert_array_equal(ref.velocity_m_s, hist.velocity_m_s)
    assert ref.wall_time_s == pytest.approx(run.clock_time_s)
    assert ref.dp_pa is not None and ref.dp_pa[0] == pytest.approx(case.base.dp_pa)
