"""Stand-ins shared by the CFD batch tests that run without OpenFOAM: a time-averaged
window and a case description, with the figures of a statistically steady, balanced
average (1.02e-3 kg/s in, 1.00e-3 out, 2e-5 stored)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from rom.cfd.averaging import TimeAverage


def time_average(**kw: object) -> TimeAverage:
    """A statistically steady, balanced window; ``kw`` overrides its fields."""
    base = dict(case_dir="ta", steady_from="s/2000", duration_s=3e-4, discard_s=1e-4,
                n_steps=1500, mean_dt_s=1.3e-7, mdot_in_kg_s=1.02e-3, mdot_out_kg_s=1.0e-3,
                force_n=0.9, mdot_in_rel_sd=4e-3, force_rel_sd=2e-3,
                mdot_in_rel_drift=1e-3, force_rel_drift=-5e-4, wall_time_s=50.0,
                completed=True, storage_kg_s=2e-5)
    base.update(kw)
    return TimeAverage(**base)  # type: ignore[arg-type]


def fake_case(lift: float, dp: float) -> SimpleNamespace:
    """What the batch reads of a case: its point, pressure sampling and force scale."""
    return SimpleNamespace(lift_m=lift, dp_pa=dp, n_pressure_samples=51, force_component=1,
                           force_scale=72.0, render=lambda d: d.mkdir(parents=True))


class FakeSteadyRuns:
    """The steady part of a batch without OpenFOAM: every run ends, unconverged for the
    case names in ``steady_bad`` (its starts recorded in ``steady_calls``)."""

    def __init__(self, steady_bad: set[str], *, solver_log: bool = False):
        self.steady_bad = steady_bad
        self.steady_calls: list[tuple[str, str]] = []
        self.solver_log = solver_log

    def install_steady(self, monkeypatch: pytest.MonkeyPatch) -> None:
        """Patch the steady run and its post-processing."""
        import rom.cfd.post as cp
        import rom.cfd.run as cr

        async def run_case(d, *, initial_from, timeout_s, n_procs, slurm, **kw):  # noqa: ANN001
            start = "" if initial_from is None else "/".join(Path(initial_from).parts[-2:])
            self.steady_calls.append((d.name, start))
            if self.solver_log:
                (d / "log.rhoPimpleFoam").write_text("Time = 1\nEnd\n")
            (d / "100").mkdir(exist_ok=True)  # a solution time: fields to start from
            return SimpleNamespace(ok=True, timed_out=False, solver_returncode=0,
                                   wall_time_s=10.0, n_cells=4592)

        def post(d, case):  # noqa: ANN001
            bad = d.name in self.steady_bad
            return SimpleNamespace(converged=not bad,
                                   reason="residual h 8.5e-03 >= 1e-04" if bad else "converged",
                                   mdot_in_kg_s=1.1e-3, mdot_out_kg_s=1.4e-3, force_n=0.8,
                                   pressure_star=np.linspace(1, 0, 51))

        monkeypatch.setattr(cr, "run_case_async", run_case)
        monkeypatch.setattr(cp, "post_process", post)


def fake_runner_steps(monkeypatch: pytest.MonkeyPatch, solver: object) -> None:
    """Patch :func:`rom.cfd.run.run_case_async`'s OpenFOAM steps: meshing, checkMesh and
    the reed-face sampling do nothing, ``solver`` (``async (foam, cmd, **kw) -> int``)
    stands for the solver, and the watch loop polls every millisecond."""
    import rom.cfd.run as cfd_run

    async def no_steps(foam, case_dir, steps, *, slurm):  # noqa: ANN001
        return {}

    async def no_sampling(*args, **kw):  # noqa: ANN002, ANN003
        return 0

    monkeypatch.setattr(cfd_run, "_POLL_S", 0.001)
    monkeypatch.setattr(cfd_run, "run_steps", no_steps)
    monkeypatch.setattr(cfd_run, "run_step", solver)
    monkeypatch.setattr(cfd_run, "_sample_reed_faces", no_sampling)
    monkeypatch.setattr(cfd_run, "read_check_mesh", lambda d: SimpleNamespace(n_cells=1))
    monkeypatch.setattr(cfd_run, "use_openfoam_env", lambda: None)
