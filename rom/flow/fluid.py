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


def state_at(fluid: str, temperature_k: float, pressure_pa: float) -> CoolProp.AbstractState:
    """HEOS state of ``fluid`` at (``temperature_k``, ``pressure_pa``).

    The values it gives (``rhomass()``, ``cpmass()``, ``viscosity()``, ...) are those of
    ``PropsSI(..., "T", temperature_k, "P", pressure_pa, fluid)``, bit for bit.

    Parameters
    ----------
    fluid : str
        CoolProp fluid name.
    temperature_k : float
        Temperature [K].
    pressure_pa : float
        Pressure [Pa].

    Returns
    -------
    CoolProp.AbstractState
        A fresh state (:func:`make_state`) updated to that (p, T).

    Raises
    ------
    ValueError
        Unknown fluid (see :func:`make_state`).
    """
    state = make_state(fluid)
    state.update(CoolProp.PT_INPUTS, pressure_pa, temperature_k)
    return state


def canonical_fluid_name(fluid: str) -> str:
    """CoolProp's own name of a fluid given by any name CoolProp knows for it.

    ``"N2"``, ``"nitrogen"`` and ``"Nitrogen"`` all give ``"Nitrogen"``.

    Parameters
    ----------
    fluid : str
        A CoolProp fluid name or alias.

    Returns
    -------
    str

    Raises
    ------
    ValueError
        CoolProp does not know the name (the message lists close names).
    """
    try:
        return str(CPc.get_fluid_param_string(fluid, "name"))
    except Exception as exc:  # CoolProp raises bare ValueError/RuntimeError here
        make_state(fluid)  # an unknown fluid: raises the ValueError naming close names
        raise ValueError(f"fluid {fluid!r}: CoolProp gives no fluid name for it ({exc})"
                         ) from exc
