"""CFD lookup tables with OpenFOAM v1912, in pipeline order.

Case set-up: :mod:`~rom.cfd.settings` (solver settings and choices), :mod:`~rom.cfd.gas`
(the scene's gas as a perfect gas), :mod:`~rom.cfd.kind` (what every case kind provides),
:mod:`~rom.cfd.template` (template rendering), :mod:`~rom.cfd.axisymmetric` with
:mod:`~rom.cfd.axisymmetric_mesh`, and :mod:`rom.cfd.flapper3d`.  Running:
:mod:`~rom.cfd.foam` (installation, time directories),
:mod:`~rom.cfd.commands` (foamlib steps), :mod:`~rom.cfd.checkmesh` (checkMesh),
:mod:`~rom.cfd.run` (the steady run),
:mod:`~rom.cfd.time_average` with :mod:`~rom.cfd.averaging` (time-accurate
continuation).  Evaluation: :mod:`~rom.cfd.monitors`, :mod:`~rom.cfd.convergence`,
:mod:`~rom.cfd.post` (three-mesh convergence: :mod:`rom.grid_convergence`).  Batches
and tables: :mod:`rom.cfd.batch`.
"""
