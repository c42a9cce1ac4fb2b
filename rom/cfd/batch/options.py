"""The checks of a CFD batch's options (``flapper tables build``), before anything runs.

Each names the option, the value and what is allowed (:class:`BatchError`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rom.atomic import can_write_in
from rom.cfd.averaging import TimeAveraging
from rom.cfd.batch.levels import check_levels, parse_levels
from rom.cfd.batch.records import BatchError

__all__ = ["averaging_of", "check_positive_int", "check_table_path", "check_timeout",
           "levels_of"]


def levels_of(values: str | Sequence[float] | np.ndarray, name: str) -> np.ndarray:
    """Levels from the CLI's text syntax or given as numbers."""
    return parse_levels(values, name) if isinstance(values, str) else check_levels(values, name)


def check_positive_int(value: object, option: str, what: str) -> None:
    """Refuse ``--option value`` unless it is an integer >= 1."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise BatchError(f"--{option} {value!r}: allowed an integer >= 1 ({what})")


def check_timeout(timeout_s: object) -> None:
    """Refuse a ``--timeout`` that is not a finite number of seconds > 0."""
    if (isinstance(timeout_s, bool) or not isinstance(timeout_s, (int, float))
            or not math.isfinite(timeout_s) or timeout_s <= 0):
        raise BatchError(f"--timeout {timeout_s!r}: allowed a finite number of seconds > 0 "
                         "(wall-time limit per solver run)")


def check_table_path(out_path: Path) -> None:
    """Refuse a ``--out`` the table cannot be written to: a folder, or a path whose folder
    is neither writable nor creatable (checked before any case runs)."""
    if out_path.is_dir():
        raise BatchError(f"--out {str(out_path)!r}: is a folder; allowed a table file path "
                         f"(e.g. {str(out_path / 'NAME.h5')!r})")
    folder = out_path.parent
    existing = next((d for d in (folder, *folder.parents) if d.exists()), Path("."))
    if not existing.is_dir():
        raise BatchError(f"--out {str(out_path)!r}: {str(existing)!r} is not a folder; allowed "
                         "a table file path in a writable or creatable folder")
    if not can_write_in(existing):
        what = "is not writable" if existing == folder else f"cannot be created in {existing}"
        raise BatchError(f"--out {str(out_path)!r}: folder {str(folder)!r} {what}; allowed a "
                         "table file path in a writable or creatable folder")


def averaging_of(time_average_s: float | None, discard_s: float | None, max_co: float,
                 max_window: float, lts_mean_max_spread: float | None,
                 lts_mean_min_iter: int | None = None) -> TimeAveraging | None:
    """The batch's :class:`rom.cfd.averaging.TimeAveraging` (None without
    ``--time-average-s``; ``--discard-s`` defaults to a third of it).

    Raises
    ------
    BatchError
        A value the settings refuse, or an option that needs ``--time-average-s`` (or,
        ``--lts-mean-min-iter``, ``--lts-mean-max-spread``) without it.
    """
    if time_average_s is None:
        if discard_s is not None:
            raise BatchError(f"--discard-s {discard_s!r}: needs --time-average-s")
        for option, value in (("lts-mean-max-spread", lts_mean_max_spread),
                              ("lts-mean-min-iter", lts_mean_min_iter)):
            if value is not None:
                raise BatchError(f"--{option} {value!r}: needs --time-average-s (the points "
                                 "the LTS-mean rule does not accept are time-averaged)")
        return None
    discard = time_average_s / 3 if discard_s is None else discard_s
    try:
        return TimeAveraging(time_average_s, discard, max_co, max_window, lts_mean_max_spread,
                             lts_mean_min_iter)
    except ValueError as exc:
        raise BatchError(f"--time-average-s {time_average_s!r}, --discard-s {discard!r}, "
                         f"--time-average-max-co {max_co!r}, --time-average-max-window "
                         f"{max_window!r}, --lts-mean-max-spread {lts_mean_max_spread!r}, "
                         f"--lts-mean-min-iter {lts_mean_min_iter!r}: {exc}") from None
