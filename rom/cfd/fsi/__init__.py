"""The two-way coupled OpenFOAM FSI reference: a rigid disk on a spring in the
axisymmetric wedge (``case``: render; ``run``: mesh and solve, resumable; ``history``:
the motion and flow histories and the reference file)."""
