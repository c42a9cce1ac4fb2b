"""Lookup tables: CFD results on a (lift, dp) grid that drive the ROM.

* :mod:`rom.tables.schema` -- the :class:`~rom.tables.schema.LookupTable` record, field
  names, units, schema version, the radial pressure grid; no HDF5.
* :mod:`rom.tables.validate` -- schema and physical checks of a table.
* :mod:`rom.tables.table_file` -- ``read_table`` / ``write_table`` (the only h5py user).
* :mod:`rom.tables.provenance` -- the attributes a writer fills in.
* :mod:`rom.tables.trim` -- the converged sub-grid of a table.
* :mod:`rom.tables.report` -- text summary and PNG.
* :mod:`rom.tables.uncertainty_schema` -- the per-point mesh-uncertainty record
  (part of the schema); :mod:`rom.tables.uncertainty` computes it from a mesh study;
  :mod:`rom.tables.perturb` shifts a table by it (``flapper run --uncertainty``).

Nothing is imported here, so ``import rom.tables.schema`` stays free of h5py.
"""
