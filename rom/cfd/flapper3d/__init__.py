"""The 3D half-model case of the real flapper: :mod:`~rom.cfd.flapper3d.geometry`,
:mod:`~rom.cfd.flapper3d.plan_mesh`, :mod:`~rom.cfd.flapper3d.grading`,
:mod:`~rom.cfd.flapper3d.corner` (corner refinement), :mod:`~rom.cfd.flapper3d.extrude`,
:mod:`~rom.cfd.flapper3d.polymesh` (the mesh, pure numpy) and
:mod:`~rom.cfd.flapper3d.case` (the case)."""
