"""The LTS-mean rule's early stop (``--lts-mean-min-iter``): a stalled steady run that
is flat stops before ``max_iter`` and keeps its means.

Evidence for it: ``tools/lts_mean_early_stop.py`` (docs/cfd_tables.md).  The solver is
faked here (monitor files written as a real run writes them); the runner's own watch
loop, its stop request and the settings' checks are real.
"""

from __future__ import annotations

import asyncio
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from cfd_fakes import fake_runner_steps

import rom.cfd.run as cfd_run
from rom.cfd.averaging import TimeAveraging
from rom.cfd.axisymmetric import AxisymmetricCase
from rom.cfd.batch.case_run import flat_stop
from rom.cfd.batch.options import averaging_of
from rom.cfd.batch.records import BatchError
from rom.cfd.convergence import BALANCE_TOL, LIVE_MARGIN, live_flat
from rom.cfd.lts_mean import MIN_ITER_ALLOWED


def _monitors(case_dir: Path, mdot: np.ndarray, force: np.ndarray,
              outlet_over_inlet: float = 1.0) -> None:
    """Inlet and outlet flux and force histories in the files and columns OpenFOAM
    writes (the inlet's flux negative: it enters)."""
    for name, sign, k in (("mdotIn", -1.0, 1.0), ("mdotOut", 1.0, outlet_over_inlet)):
        mon = case_dir / "postProcessing" / name / "0"
        mon.mkdir(parents=True, exist_ok=True)
        (mon / "surfaceFieldValue.dat").write_text("# Time\tsum(phi)\n" + "".join(
            f"{i + 1}\t{sign * k * m:.9e}\n" for i, m in enumerate(mdot)))
    frc = case_dir / "postProcessing" / "reedForces" / "0"
    frc.mkdir(parents=True, exist_ok=True)
    (frc / "force.dat").write_text(
        "# Time\ttotal_x total_y total_z\tpressure\tviscous\n"
        + "".join(f"{i + 1}\t({0.0} {f:.9e} 0)\t({0.0} {f:.9e} 0)\t(0 0 0)\n"
                  for i, f in enumerate(force)))


def _history(n: int, wiggle: float) -> tuple[np.ndarray, np.ndarray]:
    """A stalled run: a start-up transient, then flat to ``wiggle`` (relative)."""
    i = np.arange(n)
    ring = wiggle / 2 * np.sin(0.7 * i)
    return 1e-3 * (1 + np.exp(-i / 50) + ring), 0.5 * (1 - 0.5 * np.exp(-i / 50) + ring)


def test_live_flat_needs_the_iterations_and_the_flatness(tmp_path: Path) -> None:
    flat, ringing = tmp_path / "flat", tmp_path / "ringing"
    s = 0.01
    _monitors(flat, *_history(MIN_ITER_ALLOWED, 0.5 * LIVE_MARGIN * s))
    # flat to the rule's spread but not to the live margin's: the stop waits for it
    _monitors(ringing, *_history(MIN_ITER_ALLOWED, 0.5 * (1 + LIVE_MARGIN) * s))
    assert live_flat(flat, min_iterations=MIN_ITER_ALLOWED, max_spread=s)
    assert not live_flat(flat, min_iterations=MIN_ITER_ALLOWED + 1, max_spread=s)
    assert not live_flat(ringing, min_iterations=MIN_ITER_ALLOWED, max_spread=s)
    assert not live_flat(tmp_path / "no_monitors", min_iterations=1, max_spread=s)
    # flat, but the outlet does not carry the inlet's flow: no stop (lts_mean.accepts)
    unbalanced = tmp_path / "unbalanced"
    _monitors(unbalanced, *_history(MIN_ITER_ALLOWED, 0.5 * LIVE_MARGIN * s),
              outlet_over_inlet=1 + 0.5 * (1 + LIVE_MARGIN) * BALANCE_TOL)  # in the margin
    assert not live_flat(unbalanced, min_iterations=MIN_ITER_ALLOWED, max_spread=s)


def test_the_setting_is_checked_and_needs_the_rule() -> None:
    assert TimeAveraging(3e-4, 1e-4, lts_mean_max_spread=0.01,
                         lts_mean_min_iter=1000).lts_mean_min_iter == 1000
    for bad in (MIN_ITER_ALLOWED - 1, 1000.0, True):
        with pytest.raises(ValueError, match=f"lts_mean_min_iter {bad!r}: allowed"):
            TimeAveraging(3e-4, 1e-4, lts_mean_max_spread=0.01, lts_mean_min_iter=bad)
    with pytest.raises(ValueError, match="needs lts_mean_max_spread"):
        TimeAveraging(3e-4, 1e-4, lts_mean_min_iter=1000)
    with pytest.raises(BatchError, match="--lts-mean-min-iter 1000: needs --time-average-s"):
        averaging_of(None, None, 1.0, 4.0, None, 1000)
    with pytest.raises(BatchError, match="--lts-mean-min-iter 10: .*allowed an integer"):
        averaging_of(3e-4, None, 1.0, 4.0, 0.01, 10)
    assert flat_stop(averaging_of(3e-4, None, 1.0, 4.0, 0.01, 1000)) == (1000, 0.01)
    assert flat_stop(averaging_of(3e-4, None, 1.0, 4.0, 0.01)) is None
    assert flat_stop(None) is None


def _run_until(case_dir: Path, wiggle: float, n_written: int,
               stop: tuple[int, float] | None, monkeypatch: pytest.MonkeyPatch) -> bool:
    """Whether the runner asked the (fake) solver to stop after it wrote ``n_written``
    iterations of a stalled history."""
    asked: list[bool] = []

    async def solver(foam, cmd, **kw):  # noqa: ANN001, ANN003
        _monitors(Path(foam.path), *_history(n_written, wiggle))
        for _ in range(100):  # a few of the runner's polls
            await asyncio.sleep(0.005)
            if asked:
                break
        return 0

    fake_runner_steps(monkeypatch, solver)
    monkeypatch.setattr(cfd_run, "set_stop_now", lambda foam: asked.append(True))
    run = asyncio.run(cfd_run.run_case_async(case_dir, timeout_s=60, stop_when_converged=False,
                                             flat_stop=stop))
    assert run.solver_returncode == 0
    return bool(asked)


def test_runner_stops_a_flat_run_after_the_fewest_iterations_only(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    case = AxisymmetricCase(lift_m=2e-4, dp_pa=3e4, max_iter=2000)
    s, n = 0.01, 600
    quiet = 0.5 * LIVE_MARGIN * s
    assert _run_until(case.render(tmp_path / "a"), quiet, n, (n, s), monkeypatch)
    assert not _run_until(case.render(tmp_path / "b"), quiet, n - 1, (n, s), monkeypatch)
    assert not _run_until(case.render(tmp_path / "c"), 3 * s, n, (n, s), monkeypatch)
    assert not _run_until(case.render(tmp_path / "d"), quiet, n, None, monkeypatch)


def test_the_points_reason_says_how_many_iterations_its_run_had() -> None:
    from rom.cfd.lts_mean import reason

    post = SimpleNamespace(spreads={"mdot_in": 6.6e-4, "force": 3.1e-3}, iterations=1000,
                           mdot_in_tail_kg_s=8.26e-4, mdot_out_tail_kg_s=8.2598e-4)
    assert reason(post, 0.01, "residual p 3.1e-04 >= 1e-04") == (
        "LTS mean: inlet flow and force over the last 10 % of its 1000 iterations, spreads "
        "6.6e-04 / 3.1e-03 <= 0.01, in/out 2.4e-05 (steady run: residual p 3.1e-04 >= "
        "1e-04)")
