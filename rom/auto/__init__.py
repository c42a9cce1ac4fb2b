"""``fidelity.auto``: skip what the scene does not need.

:mod:`rom.auto.estimates` (the a priori error estimates, pure functions),
:mod:`rom.auto.inputs` (their inputs from a scene), :mod:`rom.auto.choose` (the
cheapest fidelity they allow, and the next finer one), :mod:`rom.auto.run` (the run,
checked a posteriori against the next finer model over a short window).
"""
