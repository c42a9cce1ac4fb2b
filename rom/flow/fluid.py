"""The fluid's equation of state (CoolProp HEOS): one place that opens it by name.

Imports CoolProp, but not numba: the pre-run checks use it to validate
``gas.fluid`` and ``gas.temperature_k`` without loading the compiled lookups.
"""

from __future__ import annotations

import difflib

import CoolProp
from CoolProp import CoolProp as CPc


def make_state(fluid: str) -> CoolProp.AbstractState:
    """HEOS AbstractState for ``fluid``.

    Parameters
    ----------
    fluid : str
        CoolProp fluid name.

    Returns
    -------
    CoolProp.AbstractState
        A fresh state object (not shared: callers update it).

    Raises
    ------
    ValueError
        Unknown fluid; the message lists close CoolProp names.
    """
    try:
        return CoolProp.AbstractState("HEOS", fluid)
    except Exception as exc:  # CoolProp raises bare ValueError/RuntimeError here
        known = CPc.get_global_param_string("FluidsList").split(",")
        close = difflib.get_close_matches(fluid, known, n=3, cutoff=0.5)
        hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        raise ValueError(
            f"unknown fluid {fluid!r}: fluid must be a CoolProp fluid name "
            f"(e.g. 'Nitrogen', 'Air', 'R134a'; see "
            f"CoolProp.CoolProp.get_global_param_string('FluidsList')).{hint}"
        ) from exc
