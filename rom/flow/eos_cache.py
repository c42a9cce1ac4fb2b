"""The few equation-of-state facts a run asks CoolProp for, kept on disk.

Besides the gas tables, a run reads from CoolProp the fluid's limits (temperature
range, highest pressure, triple and critical temperature, its canonical name) for the
pre-run checks, and a handful of (p, T) states for the rig's initial masses and the
range of its volume table. Importing CoolProp costs far more than these calls, so they
go through :mod:`rom.disk_cache` like the tables: CoolProp is imported only on a miss.
Each value is exactly what CoolProp gave (floats stored exactly).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rom import disk_cache

__all__ = ["EosLimits", "canonical_name", "eos_limits", "eos_points"]

_SOURCES = ("flow/eos_cache.py", "flow/fluid.py", "disk_cache.py")
_LIBRARIES = ("CoolProp",)


@dataclass(frozen=True)
class EosLimits:
    """Limits of a fluid's equation of state (CoolProp HEOS).

    Attributes
    ----------
    t_min_k, t_max_k : float
        Temperature range of the equation of state [K].
    p_max_pa : float
        Its highest pressure [Pa].
    t_triple_k, t_critical_k : float
        Triple-point and critical temperature [K].
    """

    t_min_k: float
    t_max_k: float
    p_max_pa: float
    t_triple_k: float
    t_critical_k: float


def _limits_now(fluid: str) -> dict[str, float]:
    from rom.flow.fluid import make_state

    st = make_state(fluid)
    return {"t_min_k": float(st.Tmin()), "t_max_k": float(st.Tmax()),
            "p_max_pa": float(st.pmax()), "t_triple_k": float(st.Ttriple()),
            "t_critical_k": float(st.T_critical())}


def eos_limits(fluid: str) -> EosLimits:
    """The limits of ``fluid``'s equation of state (from disk, or CoolProp on a miss).

    Raises
    ------
    ValueError
        Unknown fluid (:func:`rom.flow.fluid.make_state`; never cached).
    """
    key = disk_cache.key_of("eos-limits", {"fluid": fluid}, _SOURCES, _LIBRARIES)
    v = disk_cache.cached(key, lambda: _limits_now(fluid))
    return EosLimits(**{f: float(v[f]) for f in
                        ("t_min_k", "t_max_k", "p_max_pa", "t_triple_k", "t_critical_k")})


def canonical_name(fluid: str) -> str:
    """:func:`rom.flow.fluid.canonical_fluid_name`, from disk when it was asked before.

    Raises
    ------
    ValueError
        CoolProp does not know the name (never cached).
    """
    from_disk = disk_cache.cached(
        disk_cache.key_of("fluid-name", {"fluid": fluid}, _SOURCES, _LIBRARIES),
        lambda: {"name": _canonical_now(fluid)})
    return str(from_disk["name"])


def _canonical_now(fluid: str) -> str:
    from rom.flow.fluid import canonical_fluid_name

    return canonical_fluid_name(fluid)


def _points_now(fluid: str, points: Sequence[tuple[float, float]]) -> dict[str, np.ndarray]:
    import CoolProp

    from rom.flow.fluid import make_state

    st = make_state(fluid)
    out = np.empty((len(points), 3))
    for i, (p_pa, t_k) in enumerate(points):
        st.update(CoolProp.PT_INPUTS, p_pa, t_k)
        out[i] = st.rhomass(), st.umass(), st.hmass()
    return {"rho_u_h": out}


def eos_points(fluid: str, points: Sequence[tuple[float, float]]) -> np.ndarray:
    """Density, specific internal energy and enthalpy of ``fluid`` at (p, T) points.

    One CoolProp state is updated to each point in turn (``PT_INPUTS``), as the callers
    did before the cache: the values are CoolProp's, bit for bit.

    Parameters
    ----------
    fluid : str
        CoolProp fluid name.
    points : sequence of (p_pa, t_k)
        Pressures [Pa] and temperatures [K].

    Returns
    -------
    numpy.ndarray, shape (len(points), 3)
        ``rho`` [kg/m^3], ``u`` [J/kg], ``h`` [J/kg] per point (read-only).

    Raises
    ------
    ValueError
        Unknown fluid (never cached); a state CoolProp cannot compute raises CoolProp's
        own error (never cached either).
    """
    pts = [(float(p), float(t)) for p, t in points]
    fields: dict[str, str | int | float | bool] = {"fluid": fluid, "n": len(pts)}
    for i, (p, t) in enumerate(pts):
        fields[f"p{i}_pa"], fields[f"t{i}_k"] = p, t
    key = disk_cache.key_of("eos-points", fields, _SOURCES, _LIBRARIES)
    out = np.ascontiguousarray(disk_cache.cached(key, lambda: _points_now(fluid, pts))["rho_u_h"],
                               dtype=np.float64)
    out.setflags(write=False)
    return out
