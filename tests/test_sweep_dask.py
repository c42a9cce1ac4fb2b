"""The same sweep on a Dask distributed cluster: ``--scheduler ADDRESS``, nothing else.

A local cluster of two worker processes stands in for a real one; its rows must be
those of the same sweep run in this process.
"""

from __future__ import annotations

import math
import os
import socket

import pytest

import rom
from rom.cli import main
from rom.sweeps.table import read_table_rows

distributed = pytest.importorskip("distributed", reason="Dask distributed is not installed "
                                  "(pip install 'flapper-rom[cluster]')")

GRID = ["run.duration_s=0.012", "contact.restitution=0.5,0.7,0.9"]
TIMING = {"core_s", "setup_s", "summary_s", "wall_s", "cpu_s", "compile_s", "warm_s",
          "worker"}


@pytest.mark.slow
def test_sweep_through_a_local_dask_cluster_gives_the_local_rows(tmp_path, capsys) -> None:
    out = tmp_path / "dask.h5"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        argv = ["sweep", *(a for g in GRID for a in ("--grid", g)), "--out", str(out),
                "--no-progress"]
        assert main([*argv, "--scheduler", cluster.scheduler_address]) == 0
        assert "on the Dask cluster at tcp://" in capsys.readouterr().out
        # rerun through the cluster: everything finished, nothing is sent
        again = rom.sweep(grid=GRID, out=out, scheduler=cluster.scheduler_address,
                          progress=False)
        assert again.n_ran == 0 and again.n_resumed == 3
    _, rows = read_table_rows(out)
    assert [r["status"] for r in rows] == ["ok"] * 3
    here = f"{socket.gethostname()}:{os.getpid()}"
    assert here not in {r["worker"] for r in rows}  # the cluster's processes ran them
    local = rom.sweep(grid=GRID, out=tmp_path / "local.h5", jobs=1, progress=False)
    for a, b in zip(local.rows, rows, strict=True):
        assert a.keys() == b.keys()
        for k in a.keys() - TIMING:  # NaN where both rows have no such figure
            x, y = a[k], b[k]
            assert (x == y or (isinstance(x, float) and isinstance(y, float)
                               and math.isnan(x) and math.isnan(y))), (k, x, y)


def test_an_address_without_a_scheduler_is_a_clear_error(tmp_path, monkeypatch) -> None:
    from rom.sweeps import runner

    monkeypatch.setattr(runner, "CONNECT_TIMEOUT_S", 2.0)
    with socket.socket() as s:  # a free port: nothing listens there
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(rom.SweepError, match="no Dask scheduler answers there"):
        rom.sweep(grid=GRID[:1], out=tmp_path / "d.h5", scheduler=f"tcp://127.0.0.1:{port}",
                  progress=False)
