"""The steady (LTS) convergence criteria of both case kinds (rom.cfd.convergence).

Synthetic run histories: monitors flat and balanced, one residual set per case, so that
each test isolates the residual rule it is about.  The 3D targets are those the 3D runs
stall at with flat monitors (the evidence is in RESIDUAL_TARGETS_3D's docstring)."""

from __future__ import annotations

import numpy as np
import pytest

from rom.cfd.convergence import (
    LIVE_MARGIN,
    RESIDUAL_TARGETS,
    RESIDUAL_TARGETS_3D,
    evaluate_criteria,
)

N_ITER = 1000


def _series(value: float) -> np.ndarray:
    """(iteration, value) series, flat: a converged monitor."""
    it = np.arange(1, N_ITER + 1, dtype=float)
    return np.column_stack([it, np.full(N_ITER, value)])


def _history(**overrides: float) -> dict[str, list[float]]:
    """Residual histories at a tenth of the wedge targets, some set to a stall value."""
    names = ("p", "Ux", "Uy", "Uz", "h", "k", "omega")
    return {n: [overrides.get(n, 1e-5)] * N_ITER for n in names}


def _reasons(history: dict[str, list[float]], *, three_d: bool, margin: float = 1.0
             ) -> list[str]:
    # inlet flux is negative (into the domain), the outlet's positive, balanced exactly
    return evaluate_criteria(_series(-7.6e-4), _series(7.6e-4), _series(1.37), history,
                             min_tail=100, three_d=three_d, margin=margin).reasons


def test_k_stall_of_the_corner_refined_3d_mesh_passes_in_3d_only() -> None:
    """A k residual at the top of the stall band seen on the corner-refined 3D mesh
    (1.6e-4) is converged for the 3D case, also at the early stop's tighter gate, and
    not for the wedge, whose k target stays 1e-4."""
    stall = _history(k=1.6e-4)
    assert _reasons(stall, three_d=True) == []
    assert _reasons(stall, three_d=True, margin=LIVE_MARGIN) == []
    assert _reasons(stall, three_d=False) == ["residual k 1.60e-04 >= 1e-04"]
    assert RESIDUAL_TARGETS["k"] == 1e-4


def test_3d_k_target_still_fails_a_k_residual_above_it() -> None:
    """The 3D k target is a bound, not a switch-off: 3.5e-4 fails, and a residual between
    the early-stop gate (0.8 x 3e-4) and the target passes after the run but does not
    stop it early."""
    assert RESIDUAL_TARGETS_3D["k"] == pytest.approx(3e-4)
    assert _reasons(_history(k=3.5e-4), three_d=True) == ["residual k 3.50e-04 >= 3e-04"]
    between = _history(k=2.6e-4)
    assert _reasons(between, three_d=True) == []
    assert _reasons(between, three_d=True, margin=LIVE_MARGIN) != []


def test_3d_targets_keep_omega_and_p_at_the_wedge_targets() -> None:
    """Only the residuals seen to stall with flat monitors are relaxed in 3D."""
    for name in ("p", "omega"):
        assert RESIDUAL_TARGETS_3D[name] == RESIDUAL_TARGETS[name]
        assert _reasons(_history(**{name: 1.5e-4}), three_d=True) == [
            f"residual {name} 1.50e-04 >= 1e-04"]
