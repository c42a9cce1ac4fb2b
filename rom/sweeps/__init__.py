"""Sweeps: many scenes, on all cores or a Dask cluster, into one resumable table.

:mod:`rom.sweeps.plan` (rows from a grid and/or a list file, validated),
:mod:`rom.sweeps.setup_cache` (a worker's setup reused across scenes),
:mod:`rom.sweeps.worker` (one row), :mod:`rom.sweeps.table` (the HDF5 or Parquet table
and its journal), :mod:`rom.sweeps.runner` (:func:`sweep`: the local pool, Dask).
"""

from rom.sweeps.plan import SweepError
from rom.sweeps.runner import SweepOutput, sweep

__all__ = ["SweepError", "SweepOutput", "sweep"]
