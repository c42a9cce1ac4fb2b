"""rom.grid_convergence: observed order, Richardson extrapolation and GCI."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rom.grid_convergence import grid_convergence


def test_reproduces_the_worked_example_of_celik_2008() -> None:
    """Celik et al. (2008), Table 1, reattachment length: N = 18000, 8000, 4500 cells
    (r21 = 1.5, r32 = 1.333), phi = 6.063, 5.972, 5.863 -> p = 1.53, phi_ext = 6.1685,
    GCI_fine = 2.2 %. The table gives p and GCI to 2-3 digits, hence the tolerances."""
    res = grid_convergence((6.063, 5.972, 5.863), (1.0, 1.5, 2.0))
    assert res.kind == "monotone"
    assert res.order == pytest.approx(1.53, abs=0.005)
    assert res.extrapolated == pytest.approx(6.1685, abs=5e-5)
    assert res.gci_fine == pytest.approx(0.022, abs=5e-4)
    assert res.rel_change_fine == pytest.approx(0.015, abs=5e-4)


@given(p=st.floats(0.5, 3.0), f0=st.floats(0.1, 10.0), c=st.floats(-5.0, 5.0).filter(
    lambda c: abs(c) > 1e-3), r21=st.floats(1.2, 3.0), r32=st.floats(1.2, 3.0))
def test_exact_power_law_is_recovered(p: float, f0: float, c: float, r21: float,
                                      r32: float) -> None:
    """f = f0 + c h^p on any three meshes: the order and the limit come back to round-off.

    The differences e21, e32 carry a rounding error of about eps |f| each, so their ratio
    is known to eps |f| / min|e| relative and the order (the ratio's logarithm over
    ln r21) to that over ln r21; 100x that, or 1e-7 (far above the root search's 1e-12),
    whichever is larger. Hypothesis finds c h^p down to 1e-9 of f0, where the first term
    is ~1e-6."""
    h = (0.01, 0.01 * r21, 0.01 * r21 * r32)
    values = tuple(f0 + c * x**p for x in h)
    res = grid_convergence(values, h)
    assert res.kind == "monotone"
    e_min = min(abs(values[1] - values[0]), abs(values[2] - values[1]))
    rounding = np.finfo(float).eps * max(abs(v) for v in values) / e_min
    tol = max(1e-7, 100.0 * rounding / math.log(r21))
    assert res.order == pytest.approx(p, abs=tol * p)
    assert res.extrapolated == pytest.approx(f0, rel=max(1e-7, tol), abs=1e-9)
    # the GCI band holds the true error of the fine value, with the 1.25 safety factor
    assert abs(values[0] - f0) / abs(values[0]) == pytest.approx(res.gci_fine / 1.25,
                                                                  rel=max(1e-6, 10 * tol))


def test_steps_that_do_not_shrink_give_no_estimate() -> None:
    # the corner series of docs/cfd_tables.md (alpha, 0.192 mm): +1.7 then +1.8 %
    res = grid_convergence((0.6796, 0.6678, 0.6568), (0.0625, 0.125, 0.25))
    assert res.kind == "diverging"
    assert math.isnan(res.order) and math.isnan(res.extrapolated) and math.isnan(res.gci_fine)
    assert res.rel_change_fine == pytest.approx(0.0118 / 0.6796)


def test_steps_that_shrink_too_fast_are_out_of_range() -> None:
    res = grid_convergence((1.0, 1.0 + 1e-9, 1.1), (1.0, 2.0, 4.0))
    assert res.kind == "out_of_range" and math.isnan(res.order)


def test_a_step_from_nothing_is_diverging_not_oscillatory() -> None:
    # coarse and medium agree, the fine mesh moves: no sign change, no positive order
    assert grid_convergence((1.0, 1.1, 1.1), (1.0, 2.0, 4.0)).kind == "diverging"


def test_divergence_threshold_of_a_varying_ratio() -> None:
    """With r21 < r32 the steps must shrink by more than ln r32 / ln r21 for any positive
    order: at h = 1, 1.1, 2.2 (limit 7.9) a five-fold shrink is still divergence."""
    assert grid_convergence((1.0, 1.01, 1.06), (1.0, 1.1, 2.2)).kind == "diverging"
    assert grid_convergence((1.0, 1.01, 1.10), (1.0, 1.1, 2.2)).kind == "monotone"


def test_sign_change_is_oscillatory() -> None:
    res = grid_convergence((1.00, 1.01, 0.98), (1.0, 2.0, 4.0))
    assert res.kind == "oscillatory" and math.isnan(res.gci_fine)


def test_identical_fine_values_are_exact() -> None:
    res = grid_convergence((2.0, 2.0, 2.1), (1.0, 2.0, 4.0))
    assert (res.kind, res.extrapolated, res.gci_fine) == ("exact", 2.0, 0.0)


@pytest.mark.parametrize(("values", "sizes", "match"), [
    ((1.0, math.nan, 1.0), (1.0, 2.0, 4.0), "f2 = nan"),
    ((1.0, 1.1, 1.2), (2.0, 1.0, 4.0), "cell_sizes"),
    ((1.0, 1.1, 1.2), (0.0, 1.0, 4.0), "cell_sizes"),
    ((0.0, 1.1, 1.2), (1.0, 2.0, 4.0), "f1 = 0"),
])
def test_bad_input_names_the_problem(values, sizes, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        grid_convergence(values, sizes)


def test_mesh_independence_tool_prints_the_estimate(capsys: pytest.CaptureFixture) -> None:
    """tools/mesh_independence.py reports order and GCI of its three finest resolutions."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "tools" / "mesh_independence.py"
    spec = importlib.util.spec_from_file_location("mesh_independence", path)
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    # alpha = 0.7 - 0.1 h, c_pv with steps that do not shrink; resolutions out of order
    res = [2, 1, 4, 3]
    tool.print_grid_convergence(res, {"alpha": [0.7 - 0.1 / r for r in res],
                                      "c_pv": [1.0, 1.1, 0.8, 0.9]})
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("grid convergence of alpha (resolutions 4, 3, 2")
    assert "monotone" in out[0] and "observed order 1.00, extrapolated 0.7000" in out[0]
    assert "c_pv" in out[1] and "diverging" in out[1]
    tool.print_grid_convergence([1, 2], {"alpha": [0.6, 0.65]})
    assert capsys.readouterr().out == ""
    # a NaN mean (a failed average) is reported, not a traceback after the tables
    tool.print_grid_convergence([1, 2, 3], {"alpha": [0.6, float("nan"), 0.7]})
    assert "alpha: not estimable (grid_convergence: f2 = nan" in capsys.readouterr().out
