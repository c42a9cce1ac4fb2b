"""Real-gas state of a closed volume from its mass and internal energy (the rig's line and chamber).

The test rig's volumes are integrated as mass ``m`` and internal energy ``U`` (an
energy balance, :mod:`rom.sources.rig`); their pressure, temperature and enthalpy
follow from the density ``rho = m / V`` and the specific internal energy
``u = U / m`` through the fluid's equation of state. CoolProp cannot be called from
the compiled kernel and a (rho, u) flash is slow, so the equation of state is
tabulated once on a grid uniform in ``ln rho`` and ``T`` (CoolProp ``DmassT``
updates, explicit in the Helmholtz energy) and inverted in the kernel:
:func:`volume_state` blends the two bracketing density rows of ``u(T)`` linearly
in ``ln rho``, finds ``T`` on that row (``u`` rises with ``T`` at fixed density) and
interpolates ``ln p`` with the same weights (the enthalpy is ``u + p / rho``). On
the grid nodes it is CoolProp's state; between them the error is second order in
the spacings (measured in the tests).

Imports numba (the kernel compiles :func:`volume_state`); CoolProp only when a table
is built: tables are kept on disk (:mod:`rom.disk_cache`, keyed by fluid, ranges,
grid, this builder's code and CoolProp's version). Import it where a run is
assembled, not at start-up.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from rom import disk_cache
from rom.flow.gas_tables import readonly_array
from rom.jit import njit

__all__ = ["VolumeGas", "build_volume_gas", "volume_state"]


@dataclass(frozen=True, eq=False)
class VolumeGas:
    """Tabulated equation of state ``p(rho, T)``, ``u(rho, T)`` of one fluid.

    Attributes
    ----------
    fluid : str
        CoolProp fluid name.
    log_rho_grid : numpy.ndarray, shape (n_rho,)
        ``ln rho`` nodes [ln(kg/m^3)], uniform.
    t_grid_k : numpy.ndarray, shape (n_t,)
        Temperature nodes [K], uniform.
    log_p : numpy.ndarray, shape (n_rho, n_t)
        ``ln p`` [ln Pa]: interpolated rather than ``p``, because ``ln p`` is linear in
        ``ln rho`` for an ideal gas and nearly so for a real one.
    u_j_kg : numpy.ndarray, shape (n_rho, n_t)
        Specific internal energy [J/kg] (CoolProp's reference state).
    """

    fluid: str
    log_rho_grid: np.ndarray
    t_grid_k: np.ndarray
    log_p: np.ndarray
    u_j_kg: np.ndarray

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The four arrays in the order :func:`volume_state` takes them."""
        return self.log_rho_grid, self.t_grid_k, self.u_j_kg, self.log_p

    def u_of(self, p_pa: float, temperature_k: float) -> float:
        """Specific internal energy at (p, T) from CoolProp [J/kg] (initial states)."""
        import CoolProp

        from rom.flow.fluid import make_state

        st = make_state(self.fluid)
        st.update(CoolProp.PT_INPUTS, p_pa, temperature_k)
        return float(st.umass())

    def h_of(self, p_pa: float, temperature_k: float) -> float:
        """Specific enthalpy at (p, T) from CoolProp [J/kg] (the supply's enthalpy)."""
        import CoolProp

        from rom.flow.fluid import make_state

        st = make_state(self.fluid)
        st.update(CoolProp.PT_INPUTS, p_pa, temperature_k)
        return float(st.hmass())


BUILDER_SOURCES = ("flow/volume_gas.py", "flow/fluid.py", "disk_cache.py")
"""The files whose code makes the table: part of the disk cache's key."""


def _tabulate(fluid: str, rho_min: float, rho_max: float, t_min_k: float, t_max_k: float,
              n_rho: int, n_t: int) -> dict[str, np.ndarray]:
    import CoolProp

    from rom.flow.fluid import make_state

    st = make_state(fluid)
    if not (st.Tmin() <= t_min_k < t_max_k <= st.Tmax()):
        raise ValueError(f"temperature range [{t_min_k!r}, {t_max_k!r}] K must lie inside "
                         f"the {fluid} equation of state's [{st.Tmin():.6g}, {st.Tmax():.6g}] K")
    lr = np.linspace(math.log(rho_min), math.log(rho_max), n_rho)
    tg = np.linspace(t_min_k, t_max_k, n_t)
    p = np.empty((n_rho, n_t))
    u = np.empty((n_rho, n_t))
    for i, x in enumerate(lr):
        rho = math.exp(x)
        for j, t in enumerate(tg):
            st.update(CoolProp.DmassT_INPUTS, rho, t)
            p[i, j] = math.log(st.p())
            u[i, j] = st.umass()
    if not np.all(np.diff(u, axis=1) > 0.0):
        raise RuntimeError(f"{fluid}: u(T) is not increasing at fixed density on the grid")
    return {"log_rho_grid": lr, "t_grid_k": tg, "log_p": p, "u_j_kg": u}


def volume_gas_key(fluid: str, rho_min: float, rho_max: float, t_min_k: float,
                   t_max_k: float, n_rho: int = 160, n_t: int = 161) -> str:
    """The disk cache's key of one table (:func:`rom.disk_cache.key_of`)."""
    return disk_cache.key_of(
        "volume-gas", {"fluid": fluid, "rho_min": float(rho_min), "rho_max": float(rho_max),
                       "t_min_k": float(t_min_k), "t_max_k": float(t_max_k),
                       "n_rho": int(n_rho), "n_t": int(n_t)},
        BUILDER_SOURCES, ("CoolProp",))


@functools.lru_cache(maxsize=8)
def build_volume_gas(fluid: str, rho_min: float, rho_max: float, t_min_k: float,
                     t_max_k: float, n_rho: int = 160, n_t: int = 161) -> VolumeGas:
    """Tabulate ``p`` and ``u`` of ``fluid`` over a density and temperature range.

    Parameters
    ----------
    fluid : str
        CoolProp fluid name.
    rho_min, rho_max : float
        Density range [kg/m^3], ``0 < rho_min < rho_max``.
    t_min_k, t_max_k : float
        Temperature range [K], inside the equation of state's range.
    n_rho, n_t : int
        Grid nodes (log-uniform in density, uniform in temperature).

    Raises
    ------
    ValueError
        A range that is empty or outside the equation of state, naming it.

    Notes
    -----
    Identical arguments give the same object in a process and the same arrays, bit
    for bit, from the disk cache in later processes (the equation-of-state range is
    checked when the table is built: an entry on disk passed that check).
    """
    if not (0.0 < rho_min < rho_max and math.isfinite(rho_max)):
        raise ValueError(f"density range must satisfy 0 < rho_min < rho_max, got "
                         f"[{rho_min!r}, {rho_max!r}] kg/m^3")
    args = (fluid, rho_min, rho_max, t_min_k, t_max_k, n_rho, n_t)
    v = disk_cache.cached(volume_gas_key(*args), lambda: _tabulate(*args))
    return VolumeGas(fluid, *(readonly_array(v[n])  # type: ignore[arg-type]
                              for n in ("log_rho_grid", "t_grid_k", "log_p", "u_j_kg")))


@njit(cache=True)
def volume_state(log_rho_grid: np.ndarray, t_grid_k: np.ndarray, u_tab: np.ndarray,
                 lp_tab: np.ndarray, rho: float, u: float) -> tuple[float, float, float]:
    """Pressure and temperature of a volume's gas from (rho, u).

    Parameters
    ----------
    log_rho_grid, t_grid_k, u_tab, lp_tab : numpy.ndarray
        :meth:`VolumeGas.arrays`.
    rho : float
        Density [kg/m^3].
    u : float
        Specific internal energy [J/kg].

    Returns
    -------
    p_pa, t_k, outside : float
        ``outside`` is 0 inside the table and otherwise how far outside it the state
        lies (in grid cells, density and temperature together): the caller records it
        as a failure rather than trusting the edge values, which are held.
    """
    nr = log_rho_grid.shape[0]
    nt = t_grid_k.shape[0]
    outside = 0.0
    x = math.log(rho) if rho > 0.0 else log_rho_grid[0] - 1.0
    dx = log_rho_grid[1] - log_rho_grid[0]
    fx = (x - log_rho_grid[0]) / dx
    if fx < 0.0:
        outside += -fx
        fx = 0.0
    elif fx > nr - 1:
        outside += fx - (nr - 1)
        fx = float(nr - 1)
    i = min(int(fx), nr - 2)
    w = fx - i
    lo = 0
    hi = nt - 1
    u_lo = (1.0 - w) * u_tab[i, lo] + w * u_tab[i + 1, lo]
    u_hi = (1.0 - w) * u_tab[i, hi] + w * u_tab[i + 1, hi]
    if u <= u_lo:
        j = 0
        v = 0.0
        if u < u_lo:
            outside += (u_lo - u) / (u_tab[i, 1] - u_tab[i, 0])
    elif u >= u_hi:
        j = nt - 2
        v = 1.0
        if u > u_hi:
            outside += (u - u_hi) / (u_tab[i, nt - 1] - u_tab[i, nt - 2])
    else:
        while hi - lo > 1:
            mid = (lo + hi) // 2
            um = (1.0 - w) * u_tab[i, mid] + w * u_tab[i + 1, mid]
            if um <= u:
                lo = mid
            else:
                hi = mid
        j = lo
        ua = (1.0 - w) * u_tab[i, j] + w * u_tab[i + 1, j]
        ub = (1.0 - w) * u_tab[i, j + 1] + w * u_tab[i + 1, j + 1]
        v = (u - ua) / (ub - ua)
    t_k = t_grid_k[j] + v * (t_grid_k[j + 1] - t_grid_k[j])
    lp = ((1.0 - w) * ((1.0 - v) * lp_tab[i, j] + v * lp_tab[i, j + 1])
          + w * ((1.0 - v) * lp_tab[i + 1, j] + v * lp_tab[i + 1, j + 1]))
    return math.exp(lp), t_k, outside
