"""Lift and dp levels of a batch: parsed from the CLI's syntax, or checked as given."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rom.cfd.batch.records import BatchError

__all__ = ["check_levels", "parse_levels"]


def parse_levels(text: str, name: str) -> np.ndarray:
    """Parse ``a,b,c`` or ``geom:START:STOP:N`` / ``lin:START:STOP:N`` (SI units).

    Parameters
    ----------
    text : str
        The option's value.
    name : str
        The option (``lifts``, ``dp``), for messages.

    Returns
    -------
    np.ndarray
        Finite, positive, strictly increasing levels.

    Raises
    ------
    BatchError
        Naming ``--<name>``, the text and what is allowed.
    """
    try:
        if text.startswith(("geom:", "lin:")):
            kind, a, b, n = text.split(":")
            fn = np.geomspace if kind == "geom" else np.linspace
            vals = fn(float(a), float(b), int(n))
        else:
            vals = np.array([float(v) for v in text.split(",") if v.strip()])
    except ValueError:
        raise BatchError(f"--{name} {text!r}: expected comma-separated numbers in SI units "
                         f"or geom:START:STOP:N") from None
    return check_levels(vals, name, text)


def check_levels(values: Sequence[float] | np.ndarray, name: str, text: str | None = None
                 ) -> np.ndarray:
    """``values`` as a float array, checked: non-empty, finite, > 0, strictly increasing.

    Raises
    ------
    BatchError
        Naming ``--<name>``, the value (``text`` if given) and what is allowed.
    """
    vals = np.asarray(values, dtype=float).ravel()
    shown = repr(text) if text is not None else repr([float(v) for v in vals])
    if vals.size == 0:
        raise BatchError(f"--{name} {shown}: no values")
    if not np.all(np.isfinite(vals)) or np.any(vals <= 0):
        raise BatchError(f"--{name} {shown}: every value must be finite and > 0")
    if np.any(np.diff(vals) <= 0):
        i = int(np.flatnonzero(np.diff(vals) <= 0)[0])
        raise BatchError(f"--{name} {shown}: values must increase strictly "
                         f"({vals[i]:g} is followed by {vals[i + 1]:g})")
    return vals
