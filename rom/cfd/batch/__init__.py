"""CFD batch: one steady case per (lift, dp), run concurrently, resumable, into a table.

The pipeline of ``flapper tables build`` (:func:`rom.cfd.batch.build.build_table`):
:mod:`~rom.cfd.batch.levels` (lift and dp levels), :mod:`~rom.cfd.batch.factory` (the
cases, from a scene), :mod:`~rom.cfd.batch.scheduler` (running them,
:mod:`~rom.cfd.batch.case_run` for one case), :mod:`~rom.cfd.batch.records` (what each
case leaves), :mod:`~rom.cfd.batch.coefficients`, :mod:`~rom.cfd.batch.table` and
:mod:`~rom.cfd.batch.metadata` (the lookup table).
"""
