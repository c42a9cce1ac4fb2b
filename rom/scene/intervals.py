"""How a run's duration divides into output intervals: one rule for the scene's check
(:mod:`rom.scene.model`), the modal kernel (``rom.transient.expint.integrate``, which
repeats it in compiled code) and the scipy-integrated models' sample times
(:func:`rom.baseline.sampling.output_times`)."""

from __future__ import annotations

#: how far ``duration / interval`` may lie from a whole number, relative to it (at least
#: 1e-9 of one interval): round-off of the division, up to about 1e-16 of the ratio, is
#: far inside it at any ratio the memory check lets through (at most about 1e8)
INTERVALS_RTOL = 1e-9


def whole_intervals(duration_s: float, interval_s: float) -> int | None:
    """The number of whole intervals in the duration, or None where it is not whole.

    ``round(r)`` for ``r = duration / interval`` when ``|r - round(r)| <= INTERVALS_RTOL
    max(1, r)``. The scene refuses an interval that gives None
    (:mod:`rom.scene.model`); the modal kernel (``rom.transient.expint.integrate``) and
    :func:`rom.baseline.sampling.output_times` count their samples by the same rule.
    """
    ratio = duration_s / interval_s
    n = round(ratio)
    if n >= 1 and abs(ratio - n) <= INTERVALS_RTOL * max(1.0, ratio):
        return int(n)
    return None
