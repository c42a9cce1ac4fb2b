"""Run results, one module per job.

:mod:`~rom.results.result` the :class:`Result` type every model level returns;
:mod:`~rom.results.result_file` its HDF5 file (``write_result``, ``read_result``) and
JSON output; :mod:`~rom.results.summary` the summary figures; :mod:`~rom.results.oscillation`
oscillation intervals and their frequencies; :mod:`~rom.results.impacts` impacts on
seat and retainer; :mod:`~rom.results.phases` the six phases of a surge (with the
signal tools of :mod:`~rom.results.trends`); :mod:`~rom.results.plots` PNG plots;
:mod:`~rom.results.vtk` ParaView output. Nothing heavy (matplotlib, meshio) is imported
until it is used.
"""
