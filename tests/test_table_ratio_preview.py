"""tools/table_ratio_preview.py: the disk table scaled by a partial table's ratio."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from rom.tables.table_file import read_table
from tests.tool_modules import load_tool

DISK = Path(__file__).resolve().parents[1] / "tables" / "reference_valve_axisymmetric.h5"


def test_ratio_where_the_partial_table_converged_and_one_elsewhere(tmp_path: Path) -> None:
    tool = load_tool("table_ratio_preview")
    disk = read_table(DISK)
    conv = np.zeros_like(disk.converged)
    conv[-1, 1:] = True  # the largest lift, every dp but the lowest
    # the unconverged points hold other values (0.5 x): a ratio must never come from them
    part = replace(disk, c_pv=np.where(conv, disk.c_pv * 0.8, disk.c_pv * 0.5),
                   alpha=np.where(conv, disk.alpha * 1.05, disk.alpha * 0.5), converged=conv)
    k_c = tool.ratio_grid(disk, part, "c_pv")
    k_a = tool.ratio_grid(disk, part, "alpha")
    np.testing.assert_allclose(k_c[-1, 1:], 0.8, rtol=1e-12)
    np.testing.assert_allclose(k_a[-1, 1:], 1.05, rtol=1e-12)
    # the row's unconverged lowest level takes its nearest converged level's ratio: the
    # 3D value there against the disk's at that level
    assert k_c[-1, 0] == disk.c_pv[-1, 1] * 0.8 / disk.c_pv[-1, 1]
    np.testing.assert_array_equal(k_c[:-1], 1.0)
