"""Gas property and mass-flux tables (CoolProp, cached) for the transient models.

Everything the time-stepping kernel needs from thermodynamics is precomputed here
once, as plain float64 arrays, because CoolProp calls (~80 us per flash) are far
too slow for a loop of ~1e5 steps and cannot be called from numba anyway. The
kernel then only interpolates, through the ``@numba.njit`` functions of
:mod:`rom.flow.flux` that take the raw arrays as arguments. The flux rows
themselves are computed in :mod:`rom.flow.nozzle_rows`.

numba is imported with this module, CoolProp only when a table is built: the
tables are kept on disk (:mod:`rom.disk_cache`, keyed by fluid, temperature,
pressure range, grid, this builder's code and CoolProp's version), so a run that
finds them there never loads CoolProp. Import it only where tables are built or used
(a run), not on the import path of ``rom`` or the CLI.

Model assumptions
-----------------
* The upstream/downstream volumes are isothermal at ``T0``; the gas state in a
  volume is fully described by its density (or pressure).
* Flow through the valve gap is an isentropic real-gas nozzle from stagnation
  state ``(p_up, T0)`` with choking at the throat ("nozzle" form). A second,
  "published" form ``eps * sqrt(2 dp rho0)`` (ISO 5167 nozzle expansibility) is
  tabulated for comparison with the literature; it does **not** choke.
* Fluxes are per unit *effective* flow area [kg/(m^2 s)]; discharge coefficients
  and gap areas belong to the caller.

All quantities are SI.
"""

from __future__ import annotations

import functools
import math
import numbers
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from rom import disk_cache
from rom.flow.flux import fill_density, fill_flux, fill_pressure

if TYPE_CHECKING:
    import CoolProp

__all__ = ["FluxForm", "GasTables", "build_gas_tables"]

FluxForm = Literal["nozzle", "published"]


# eq=False: the fields are numpy arrays, for which the generated __eq__ would raise
# ("truth value of an array is ambiguous"); identity comparison is what a cached,
# immutable table needs.
@dataclass(frozen=True, eq=False)
class GasTables:
    """Precomputed gas properties and mass-flux tables for one fluid and ``T0``.

    All arrays are C-contiguous float64 and read-only (instances are shared through
    a cache, so in-place edits would silently corrupt other users).

    Attributes
    ----------
    fluid : str
        CoolProp fluid name, e.g. ``"Nitrogen"``.
    T0_K : float
        Gas temperature of the isothermal volumes and stagnation temperature of the
        nozzle flow [K].
    log_p_grid : numpy.ndarray, shape (np_,)
        Natural log of upstream (stagnation) pressure [ln Pa], uniform spacing.
    pr_grid : numpy.ndarray, shape (npr,)
        Downstream/upstream pressure ratio, uniform on [0, 1].
    G_nozzle : numpy.ndarray, shape (np_, npr)
        Isentropic real-gas nozzle mass flux with choking [kg/(m^2 s)], upstream
        stagnation state ``(p, T0)``. ``G_nozzle[:, -1] == 0`` exactly (pr = 1).
    G_published : numpy.ndarray, shape (np_, npr)
        ``eps * sqrt(2 dp rho0)`` [kg/(m^2 s)] with ``eps`` from
        :func:`fluids.flow_meter.nozzle_expansibility` (beta = 0, isentropic
        exponent ``kappa_up``). Below the critical ratio ``eps`` is frozen at its
        value at ``pr_crit`` while ``dp = p0 (1 - pr)`` keeps growing, i.e. this
        form does **not** choke: it is kept only to compare with published
        valve models, which use it.
    rho_grid : numpy.ndarray, shape (nrho,)
        Uniform density grid [kg/m^3], from ``rho(0.5 p_min, T0)`` to
        ``rho(1.2 p_max, T0)``.
    p_of_rho : numpy.ndarray, shape (nrho,)
        Isothermal pressure ``p(rho, T0)`` [Pa] from CoolProp; strictly increasing.
    rho_up : numpy.ndarray, shape (np_,)
        Density at ``(exp(log_p_grid), T0)`` [kg/m^3].
    kappa : float
        ``cp/cv`` at (1e5 Pa, T0), for reference / ideal-gas comparisons [-].
    mu_pa_s : float
        Dynamic viscosity at (101325 Pa, T0) [Pa s] (squeeze-film damping).
    pr_crit : numpy.ndarray, shape (np_,)
        Real-gas critical (choking) pressure ratio ``p_throat/p0`` per grid
        pressure [-]; ~0.528 for nitrogen near ambient conditions.
    kappa_up : numpy.ndarray, shape (np_,)
        ``cp/cv`` at the upstream state ``(p, T0)`` [-], used for ``G_published``
        (ISO 5167 evaluates the isentropic exponent at upstream conditions).
    """

    fluid: str
    T0_K: float
    log_p_grid: np.ndarray
    pr_grid: np.ndarray
    G_nozzle: np.ndarray
    G_published: np.ndarray
    rho_grid: np.ndarray
    p_of_rho: np.ndarray
    rho_up: np.ndarray
    kappa: float
    mu_pa_s: float
    pr_crit: np.ndarray
    kappa_up: np.ndarray

    @property
    def p_min_pa(self) -> float:
        """Lowest tabulated upstream pressure [Pa]."""
        return float(math.exp(self.log_p_grid[0]))

    @property
    def p_max_pa(self) -> float:
        """Highest tabulated upstream pressure [Pa]."""
        return float(math.exp(self.log_p_grid[-1]))

    def flux(
        self,
        p_a: float | np.ndarray,
        p_b: float | np.ndarray,
        form: FluxForm = "nozzle",
    ) -> float | np.ndarray:
        """Signed mass flux from side a to side b [kg/(m^2 s)], vectorised.

        Same algorithm as :func:`rom.flow.flux.flux_signed` (it is called
        element-wise), so the kernel and post-processing agree bit for bit.

        Parameters
        ----------
        p_a, p_b : float or array_like
            Pressures on the two sides [Pa]; broadcast against each other.
        form : {"nozzle", "published"}
            Which table to interpolate.

        Returns
        -------
        float or numpy.ndarray
            Positive when ``p_a > p_b``. A float for scalar inputs.
        """
        if form == "nozzle":
            G = self.G_nozzle
        elif form == "published":
            G = self.G_published
        else:
            raise ValueError(f"form must be 'nozzle' or 'published', got {form!r}")
        a, b = np.broadcast_arrays(np.asarray(p_a, dtype=np.float64),
                                   np.asarray(p_b, dtype=np.float64))
        out = np.empty(a.shape, dtype=np.float64)
        fill_flux(self.log_p_grid, self.pr_grid, G, a.ravel(), b.ravel(), out.reshape(-1))
        return float(out) if out.ndim == 0 else out

    def in_range(self, p_a: float | np.ndarray, p_b: float | np.ndarray) -> bool | np.ndarray:
        """Whether the upstream pressure ``max(p_a, p_b)`` lies inside the p-grid.

        Vectorised counterpart of :func:`rom.flow.flux.flux_in_range`.
        """
        p_up = np.maximum(np.asarray(p_a, dtype=np.float64), np.asarray(p_b, dtype=np.float64))
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.log(np.where(p_up > 0.0, p_up, np.nan))
        ok = (x >= self.log_p_grid[0]) & (x <= self.log_p_grid[-1])
        return bool(ok) if ok.ndim == 0 else ok

    def pressure(self, rho: float | np.ndarray) -> float | np.ndarray:
        """Isothermal pressure ``p(rho, T0)`` [Pa], vectorised (see
        :func:`rom.flow.flux.pressure_from_density`)."""
        r = np.asarray(rho, dtype=np.float64)
        out = np.empty(r.shape, dtype=np.float64)
        fill_pressure(self.rho_grid, self.p_of_rho, r.ravel(), out.reshape(-1))
        return float(out) if out.ndim == 0 else out

    def density(self, p: float | np.ndarray) -> float | np.ndarray:
        """Isothermal density ``rho(p, T0)`` [kg/m^3], vectorised (see
        :func:`rom.flow.flux.density_from_pressure`)."""
        pp = np.asarray(p, dtype=np.float64)
        out = np.empty(pp.shape, dtype=np.float64)
        fill_density(self.rho_grid, self.p_of_rho, pp.ravel(), out.reshape(-1))
        return float(out) if out.ndim == 0 else out


def _check_arguments(T0_K: float, p_min_pa: float, p_max_pa: float, n_p: int, n_pr: int,
                     n_rho: int) -> None:
    """The checks that need no equation of state (made before the cache is asked)."""
    for name, val in (("T0_K", T0_K), ("p_min_pa", p_min_pa), ("p_max_pa", p_max_pa)):
        if not (isinstance(val, numbers.Real) and math.isfinite(val) and val > 0.0):
            raise ValueError(f"{name} must be a finite positive number, got {val!r}")
    if p_min_pa >= p_max_pa:
        raise ValueError(
            f"p_min_pa must be < p_max_pa, got p_min_pa={p_min_pa!r}, p_max_pa={p_max_pa!r}"
        )
    for name, val, lo in (("n_p", n_p, 2), ("n_pr", n_pr, 3), ("n_rho", n_rho, 2)):
        if not (isinstance(val, numbers.Integral) and val >= lo):
            raise ValueError(f"{name} must be an integer >= {lo}, got {val!r}")


def _validate_eos(state: CoolProp.AbstractState, fluid: str, T0_K: float,
                  p_max_pa: float) -> None:
    """The checks against the equation of state (made before a table is built; a table
    on disk was built, so it passed them with the same arguments)."""
    import CoolProp

    t_lo, t_hi = state.Tmin(), state.Tmax()
    if not (t_lo <= T0_K <= t_hi):
        raise ValueError(
            f"T0_K={T0_K!r} is outside the valid range of the {fluid} equation of state "
            f"[{t_lo:.6g}, {t_hi:.6g}] K"
        )
    # The volumes are modelled as gas: for a subcritical T0 the highest tabulated
    # pressure (1.2 p_max, the top of the density grid) must stay below saturation,
    # otherwise p(rho, T0) is not single-valued gas behaviour.
    t_crit = state.T_critical()
    if T0_K < t_crit:
        state.update(CoolProp.QT_INPUTS, 1.0, T0_K)
        p_sat = state.p()
        if 1.2 * p_max_pa >= p_sat:
            raise ValueError(
                f"p_max_pa={p_max_pa!r}: {fluid} at T0_K={T0_K!r} condenses at "
                f"{p_sat:.6g} Pa; p_max_pa must be < p_sat/1.2 = {p_sat / 1.2:.6g} Pa "
                f"(the table extends to 1.2 p_max)"
            )


def readonly_array(a: np.ndarray) -> np.ndarray:
    """A C-contiguous float64, read-only copy (or view) of ``a``: tables shared through a
    cache must not be edited in place."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a


BUILDER_SOURCES = ("flow/gas_tables.py", "flow/nozzle_rows.py", "flow/fluid.py",
                   "disk_cache.py")
"""The files whose code makes the tables: part of the disk cache's key."""
BUILDER_LIBRARIES = ("CoolProp", "fluids", "scipy")
"""Libraries the tables' values come from (their versions are part of the key)."""
_ARRAYS = ("log_p_grid", "pr_grid", "G_nozzle", "G_published", "rho_grid", "p_of_rho",
           "rho_up", "pr_crit", "kappa_up")


def _build_arrays(fluid: str, T0_K: float, p_min_pa: float, p_max_pa: float,
                  n_p: int, n_pr: int, n_rho: int) -> dict[str, Any]:
    """The tables from CoolProp (the expensive part: ~1.4e4 flashes with the defaults)."""
    import CoolProp

    from rom.flow.fluid import make_state
    from rom.flow.nozzle_rows import nozzle_flux_row, published_flux_row

    state = make_state(fluid)
    _validate_eos(state, fluid, T0_K, p_max_pa)

    log_p_grid = np.linspace(math.log(p_min_pa), math.log(p_max_pa), n_p)
    pr_grid = np.linspace(0.0, 1.0, n_pr)

    G_nozzle = np.empty((n_p, n_pr))
    G_published = np.empty((n_p, n_pr))
    rho_up = np.empty(n_p)
    kappa_up = np.empty(n_p)
    pr_crit = np.empty(n_p)
    for i, lp in enumerate(log_p_grid):
        p0 = math.exp(lp)
        state.update(CoolProp.PT_INPUTS, p0, T0_K)
        rho_up[i] = state.rhomass()
        kappa_up[i] = state.cpmass() / state.cvmass()
        G_nozzle[i], pr_crit[i] = nozzle_flux_row(state, p0, T0_K, pr_grid)
        G_published[i] = published_flux_row(p0, rho_up[i], kappa_up[i], pr_crit[i], pr_grid)

    state.update(CoolProp.PT_INPUTS, 0.5 * p_min_pa, T0_K)
    rho_lo = state.rhomass()
    state.update(CoolProp.PT_INPUTS, 1.2 * p_max_pa, T0_K)
    rho_hi = state.rhomass()
    rho_grid = np.linspace(rho_lo, rho_hi, n_rho)
    p_of_rho = np.empty(n_rho)
    for k, rho in enumerate(rho_grid):
        state.update(CoolProp.DmassT_INPUTS, rho, T0_K)
        p_of_rho[k] = state.p()
    if not np.all(np.diff(p_of_rho) > 0.0):
        raise RuntimeError("isothermal p(rho) is not strictly increasing on the grid")

    state.update(CoolProp.PT_INPUTS, 1.0e5, T0_K)
    kappa = state.cpmass() / state.cvmass()
    state.update(CoolProp.PT_INPUTS, 101325.0, T0_K)
    mu = state.viscosity()
    return {"log_p_grid": log_p_grid, "pr_grid": pr_grid, "G_nozzle": G_nozzle,
            "G_published": G_published, "rho_grid": rho_grid, "p_of_rho": p_of_rho,
            "rho_up": rho_up, "pr_crit": pr_crit, "kappa_up": kappa_up,
            "kappa": float(kappa), "mu_pa_s": float(mu)}


def gas_tables_key(fluid: str, T0_K: float, p_min_pa: float, p_max_pa: float,
                   n_p: int, n_pr: int, n_rho: int) -> str:
    """The disk cache's key of one set of tables (:func:`rom.disk_cache.key_of`)."""
    return disk_cache.key_of(
        "gas-tables", {"fluid": fluid, "T0_K": T0_K, "p_min_pa": p_min_pa,
                       "p_max_pa": p_max_pa, "n_p": n_p, "n_pr": n_pr, "n_rho": n_rho},
        BUILDER_SOURCES, BUILDER_LIBRARIES)


@functools.lru_cache(maxsize=16)
def _build_cached(fluid: str, T0_K: float, p_min_pa: float, p_max_pa: float,
                  n_p: int, n_pr: int, n_rho: int) -> GasTables:
    args = (fluid, T0_K, p_min_pa, p_max_pa, n_p, n_pr, n_rho)
    v = disk_cache.cached(gas_tables_key(*args), lambda: _build_arrays(*args))
    return GasTables(fluid=fluid, T0_K=T0_K,
                     **{n: readonly_array(v[n]) for n in _ARRAYS},  # type: ignore[arg-type]
                     kappa=float(v["kappa"]), mu_pa_s=float(v["mu_pa_s"]))


def build_gas_tables(fluid: str, T0_K: float, p_min_pa: float, p_max_pa: float, *,
                     n_p: int = 120, n_pr: int = 201, n_rho: int = 400) -> GasTables:
    """Build (or fetch from cache) the gas tables for one fluid and temperature.

    Parameters
    ----------
    fluid : str
        CoolProp fluid name (HEOS backend), e.g. ``"Nitrogen"``.
    T0_K : float
        Isothermal gas temperature [K], inside the equation of state's range.
    p_min_pa, p_max_pa : float
        Range of upstream pressure covered by the flux tables [Pa],
        ``0 < p_min_pa < p_max_pa``. The density table extends to
        ``[0.5 p_min, 1.2 p_max]``.
    n_p : int, optional
        Number of log-uniform upstream-pressure nodes (>= 2).
    n_pr : int, optional
        Number of uniform pressure-ratio nodes on [0, 1] (>= 3).
    n_rho : int, optional
        Number of uniform density nodes (>= 2).

    Returns
    -------
    GasTables
        Read-only tables; identical arguments return the same cached object.

    Raises
    ------
    ValueError
        Unknown fluid, T0 outside the EOS range, non-positive or inverted
        pressures, p_max too close to saturation at T0, bad grid sizes.

    Notes
    -----
    Build time with the defaults is ~1-2 s (about 1.5e4 CoolProp PS flashes),
    dominated by the nozzle rows; later calls in the process hit the memory cache, later
    processes the disk cache (:mod:`rom.disk_cache`; the equation-of-state checks above
    are made when a table is built, so an entry on disk has passed them).
    """
    _check_arguments(T0_K, p_min_pa, p_max_pa, n_p, n_pr, n_rho)
    return _build_cached(fluid, float(T0_K), float(p_min_pa), float(p_max_pa),
                         int(n_p), int(n_pr), int(n_rho))
