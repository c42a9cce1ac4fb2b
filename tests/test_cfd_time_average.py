"""Time-accurate continuation of a steady case (rom.cfd.time_average).

A converged steady state is a solution of the unsteady equations too: continued in
physical time, inlet mass flow and reed force must stay where they were.  The run is
short (40 us, about 260 steps at Courant 0.5 on the coarse wedge), so only the valve-side
quantities are compared; the plenum's stored mass makes the outlet flow lag for about
a flow-through time (see the mesh study), so the in/out balance is not asserted here.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from rom.cfd.averaging import read_average, window_mean
from rom.cfd.axisymmetric import AxisymmetricCase, render_case
from rom.cfd.foam import latest_time
from rom.cfd.post import post_process, reed_pressure_star
from rom.cfd.run import run_case
from rom.cfd.time_average import MEAN_FIELD, last_time_step, run_time_averaged
from rom.tables.schema import RADIAL_S_M


def test_window_mean_is_time_weighted() -> None:
    # dense steps early, coarse later: a sample-count mean would be far below the time
    # mean of 1 + t over [0, 2], which is 2 (trapezoid is exact for a ramp)
    t = np.concatenate([np.linspace(0.0, 0.2, 201), np.linspace(0.2, 2.0, 37)[1:]])
    v = 1.0 + t
    mean, rel_sd, drift, n = window_mean(np.column_stack([t, v]), 0.0)
    assert np.mean(v) < 1.7
    assert mean == pytest.approx(2.0, rel=1e-12)
    assert n == t.size
    # sd of a ramp of span 2 is 2 / sqrt(12); trapezoid on (v - mean)^2 with 0.05 steps
    # is within (0.05)^2 / 6 of the exact variance
    assert rel_sd == pytest.approx(2.0 / np.sqrt(12.0) / 2.0, rel=2e-3)
    assert drift == pytest.approx(2.5 / 1.5 - 1.0, rel=1e-12)  # halves [0, 1] and [1, 2]


def test_last_time_step_is_read_from_the_log_tail(tmp_path: Path) -> None:
    log = tmp_path / "log.rhoPimpleFoam"
    log.write_text("Courant Number mean: 0.1 max: 1\ndeltaT = 2.5e-07\nTime = 1e-05\n"
                   + "x\n" * 5000 + "deltaT = 1.4e-17\nTime = 4.9e-13\n")
    assert last_time_step(log) == 1.4e-17
    assert last_time_step(tmp_path / "missing") is None


@pytest.mark.parametrize(("kw", "match"), [
    ({"duration_s": 0.0}, "duration_s must be > 0"),
    ({"discard_s": 1e-3}, r"discard_s must be in \[0, duration_s"),
    ({"max_co": 2.0}, r"max_co must be in \(0, 1\]"),
    ({"force_component": 3}, "force_component must be 0, 1 or 2"),
    ({"n_procs": 0}, "n_procs must be an int >= 1, got 0"),
])
def test_bad_arguments_name_the_field(tmp_path: Path, kw: dict, match: str) -> None:
    args = {"duration_s": 1e-4, "discard_s": 0.0, "force_component": 1, **kw}
    with pytest.raises(ValueError, match=match):
        run_time_averaged(tmp_path / "steady", tmp_path / "ta", **args)


def test_run_stopped_before_the_window_is_recorded_not_raised(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A continuation that stops before the window opens (here: the time step of a
    corrupt steady state collapsing to 1e-19 s at once, as at 0.028 mm and 7.6 bar) gives
    a stored record with NaN means and the stop reason, which acceptance turns into a
    verdict, rather than an exception about an empty window."""
    import asyncio

    import rom.cfd.time_average as cta
    from rom.cfd.averaging import acceptance
    from rom.cfd.time_average import run_time_averaged_async

    def prepare(steady_dir, dest, **kw):  # noqa: ANN001, ANN003
        pp = Path(dest) / "postProcessing"
        for name, text in (("mdotIn", "-1e-3"), ("mdotOut", "1e-3")):
            f = pp / name / "0" / "surfaceFieldValue.dat"
            f.parent.mkdir(parents=True)
            f.write_text("# Time value\n" + "".join(
                f"{k * 1e-19:g} {text}\n" for k in range(1, 30)))
        f = pp / "reedForces" / "0" / "force.dat"
        f.parent.mkdir(parents=True)
        f.write_text("# Time total pressure viscous\n" + "".join(
            f"{k * 1e-19:g} ((0 0.8 0) (0 0.8 0) (0 0 0))\n" for k in range(1, 30)))
        return "2000"

    async def solve(dest, duration_s, timeout_s, slurm, n_procs):  # noqa: ANN001
        return False, 1.0, "time step collapsed to 3.1e-19 s"

    monkeypatch.setattr(cta, "prepare_time_accurate", prepare)
    monkeypatch.setattr(cta, "_solve", solve)
    monkeypatch.setattr(cta, "use_openfoam_env", lambda: None)
    avg = asyncio.run(run_time_averaged_async(
        tmp_path / "steady", tmp_path / "ta", duration_s=3e-4, discard_s=1e-4,
        force_component=1))
    assert not avg.completed and avg.n_steps == 0 and np.isnan(avg.mdot_in_kg_s)
    assert read_average(tmp_path / "ta").stop_reason == "time step collapsed to 3.1e-19 s"
    why = acceptance(avg)
    assert why[0] == ("time-accurate run did not reach its end time (time step collapsed "
                      "to 3.1e-19 s)")
    assert "non-finite or zero means" in why


@pytest.mark.openfoam
@pytest.mark.slow
def test_converged_case_stays_put_in_physical_time(tmp_path: Path) -> None:
    if shutil.which("rhoPimpleFoam") is None:
        pytest.fail("OpenFOAM v1912 is not installed (rhoPimpleFoam not on PATH): install "
                    "the Debian package 'openfoam' (.ci/run does)")
    case = AxisymmetricCase(lift_m=0.2e-3, dp_pa=0.3e5, max_iter=1000)
    run = run_case(render_case(case, tmp_path / "steady"), timeout_s=600)
    steady = post_process(run.case_dir, case)
    assert steady.converged, steady.reason
    ta = run_time_averaged(run.case_dir, tmp_path / "ta", duration_s=4e-5, discard_s=1e-5,
                           force_component=case.force_component,
                           force_scale=case.force_scale, timeout_s=600)
    assert ta.completed and ta.n_steps > 50
    # a steady solution continued in time: valve-side means within 0.5 % (the start from
    # the LTS field is not an exact time-accurate state; measured -0.35 % in mdot and
    # -0.20 % in force)
    assert ta.mdot_in_kg_s == pytest.approx(steady.mdot_in_kg_s, rel=5e-3)
    assert ta.force_n == pytest.approx(steady.force_n, rel=5e-3)
    # mass conservation over the window: inlet - outlet = d(stored mass)/dt.  The raw
    # means differ while the plenum adjusts; with the measured storage term the rest is
    # the trapezoid means against the end-point mass difference (measured 0.02 %)
    assert np.isfinite(ta.storage_kg_s)
    assert ta.storage_balance < 2e-3
    # the time-mean pressure on the reed: sampled on every station, close to the steady
    # one (0.02 of dp: at 3.1 mm, just past the bore edge, p* falls by 0.9 within
    # 0.2 mm, and 0.01 there is a shift of the profile by 2 um; elsewhere < 0.002), and
    # integrated over the head disk it gives the window's mean force within 1 % (the
    # table's force-consistency tolerance, test_cfd_batch.py)
    p_mean = reed_pressure_star(tmp_path / "ta", case, field=MEAN_FIELD)
    assert np.all(np.isfinite(p_mean))
    np.testing.assert_allclose(p_mean, steady.pressure_star, atol=2e-2)
    s = RADIAL_S_M
    r_head = 0.5 * case.head_diameter_m
    inside = s <= r_head
    r = np.append(s[inside], r_head)
    p_r = np.append(p_mean[inside], np.interp(r_head, s, p_mean))
    a_bore = np.pi / 4 * case.bore_diameter_m**2
    c_from_p = np.trapezoid(p_r * 2 * np.pi * r, r) / a_bore
    assert c_from_p == pytest.approx(ta.force_n / (a_bore * case.dp_pa), rel=1e-2)
    # the result is stored: a rerun returns it without solving
    assert read_average(tmp_path / "ta") == ta
    (tmp_path / "ta" / "log.rhoPimpleFoam").unlink()
    again = run_time_averaged(run.case_dir, tmp_path / "ta", duration_s=4e-5, discard_s=1e-5,
                              force_component=case.force_component,
                              force_scale=case.force_scale)
    assert again == ta and not (tmp_path / "ta" / "log.rhoPimpleFoam").exists()
    # on two MPI ranks: the same means (the ranks' linear solves differ at their solver
    # tolerance only; 1e-3 is far below any table difference and far above that), pMean
    # sampled, and the last time reconstructed into one case for the next dp level
    par = run_time_averaged(run.case_dir, tmp_path / "ta2", duration_s=4e-5, discard_s=1e-5,
                            force_component=case.force_component,
                            force_scale=case.force_scale, timeout_s=600, n_procs=2)
    assert par.completed
    assert par.mdot_in_kg_s == pytest.approx(ta.mdot_in_kg_s, rel=1e-3)
    assert par.force_n == pytest.approx(ta.force_n, rel=1e-3)
    np.testing.assert_allclose(reed_pressure_star(tmp_path / "ta2", case, field=MEAN_FIELD),
                               p_mean, atol=2e-3)
    assert not list((tmp_path / "ta2").glob("processor*"))
    assert (tmp_path / "ta2" / latest_time(tmp_path / "ta2") / "U").is_file()
