"""Gas properties and mass-flux laws for the transient reed-valve ROM.

Everything the time-stepping kernel needs from thermodynamics is precomputed here
once, as plain float64 arrays, because CoolProp calls (~80 us per flash) are far
too slow for a loop of ~1e5 steps and cannot be called from numba anyway. The
kernel then only interpolates, through the ``@numba.njit`` functions below that
take the raw arrays as arguments.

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

import difflib
import functools
import math
import numbers
from dataclasses import dataclass
from typing import Literal

import CoolProp
import numba
import numpy as np
from CoolProp import CoolProp as CPc
from fluids.flow_meter import nozzle_expansibility
from scipy.optimize import minimize_scalar

__all__ = [
    "GasTables",
    "build_gas_tables",
    "density_from_pressure",
    "flux_in_range",
    "flux_signed",
    "isentropic_ideal_gas_flux",
    "pressure_from_density",
]

FluxForm = Literal["nozzle", "published"]

# Bracket (as p_throat / p0) searched for the choking pressure. Real gases of
# practical interest have critical ratios of ~0.48-0.60; the bracket is kept wide
# so dense or polyatomic fluids are still handled, and the optimum is checked not
# to sit on a bound.
_PR_CRIT_BOUNDS = (0.05, 0.99)
# Brent tolerance on the critical ratio. G is flat at its maximum, so an error
# of 1e-9 in the ratio changes G by O(1e-18) relative; the tolerance only matters
# for reporting the critical ratio itself.
_PR_CRIT_XATOL = 1e-9


# ---------------------------------------------------------------------------
# Table container
# ---------------------------------------------------------------------------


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

        Same algorithm as :func:`flux_signed` (it is called element-wise), so the
        kernel and post-processing agree bit for bit.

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
        _flux_loop(self.log_p_grid, self.pr_grid, G, a.ravel(), b.ravel(), out.reshape(-1))
        return float(out) if out.ndim == 0 else out

    def in_range(self, p_a: float | np.ndarray, p_b: float | np.ndarray) -> bool | np.ndarray:
        """Whether the upstream pressure ``max(p_a, p_b)`` lies inside the p-grid.

        Vectorised counterpart of :func:`flux_in_range`.
        """
        p_up = np.maximum(np.asarray(p_a, dtype=np.float64), np.asarray(p_b, dtype=np.float64))
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.log(np.where(p_up > 0.0, p_up, np.nan))
        ok = (x >= self.log_p_grid[0]) & (x <= self.log_p_grid[-1])
        return bool(ok) if ok.ndim == 0 else ok

    def pressure(self, rho: float | np.ndarray) -> float | np.ndarray:
        """Isothermal pressure ``p(rho, T0)`` [Pa], vectorised (see
        :func:`pressure_from_density`)."""
        r = np.asarray(rho, dtype=np.float64)
        out = np.empty(r.shape, dtype=np.float64)
        _pressure_loop(self.rho_grid, self.p_of_rho, r.ravel(), out.reshape(-1))
        return float(out) if out.ndim == 0 else out

    def density(self, p: float | np.ndarray) -> float | np.ndarray:
        """Isothermal density ``rho(p, T0)`` [kg/m^3], vectorised (see
        :func:`density_from_pressure`)."""
        pp = np.asarray(p, dtype=np.float64)
        out = np.empty(pp.shape, dtype=np.float64)
        _density_loop(self.rho_grid, self.p_of_rho, pp.ravel(), out.reshape(-1))
        return float(out) if out.ndim == 0 else out


# ---------------------------------------------------------------------------
# numba kernels (pure interpolation on the raw arrays)
# ---------------------------------------------------------------------------


@numba.njit(cache=True)
def _interp_G(log_p_grid: np.ndarray, pr_grid: np.ndarray, G: np.ndarray,
              p_up: float, pr: float) -> float:
    """Bilinear interpolation of ``G`` in (ln p_up, pr); ``p_up > 0``, pr in [0, 1]."""
    n_p = log_p_grid.shape[0]
    n_pr = pr_grid.shape[0]
    # Uniform grids: the cell index is computed directly instead of searched, which
    # keeps the lookup O(1) in the kernel's inner loop.
    dx = (log_p_grid[n_p - 1] - log_p_grid[0]) / (n_p - 1)
    t = (math.log(p_up) - log_p_grid[0]) / dx
    scale = 1.0
    if t < 0.0:
        # Below the grid: take the edge row and scale it by p_up / p_edge. For an
        # ideal gas at fixed pr and T0, G is exactly proportional to p0, so this
        # is far better than a flat clamp and still never raises in the kernel.
        i = 0
        w = 0.0
        scale = p_up / math.exp(log_p_grid[0])
    elif t >= n_p - 1:
        i = n_p - 2
        w = 1.0
        scale = p_up / math.exp(log_p_grid[n_p - 1])
    else:
        i = int(t)
        w = t - i
    dpr = (pr_grid[n_pr - 1] - pr_grid[0]) / (n_pr - 1)
    u = (pr - pr_grid[0]) / dpr
    if u <= 0.0:
        j = 0
        v = 0.0
    elif u >= n_pr - 1:
        j = n_pr - 2
        v = 1.0
    else:
        j = int(u)
        v = u - j
    g0 = G[i, j] + v * (G[i, j + 1] - G[i, j])
    g1 = G[i + 1, j] + v * (G[i + 1, j + 1] - G[i + 1, j])
    return scale * (g0 + w * (g1 - g0))


@numba.njit(cache=True)
def flux_signed(log_p_grid: np.ndarray, pr_grid: np.ndarray, G: np.ndarray,
                p_a: float, p_b: float) -> float:
    """Signed mass flux from side a to side b [kg/(m^2 s)].

    The upstream side is whichever has the higher pressure, so reverse flow
    (``p_b > p_a``) returns ``-G(p_b, p_a/p_b)``. ``G`` is interpolated bilinearly
    in (ln p_up, pr). Because ``G(pr=1) = 0`` exactly, the result is continuous
    (and zero) as ``p_b`` crosses ``p_a``.

    Parameters
    ----------
    log_p_grid : numpy.ndarray, shape (np_,)
        ``GasTables.log_p_grid`` (uniform).
    pr_grid : numpy.ndarray, shape (npr,)
        ``GasTables.pr_grid`` (uniform on [0, 1]).
    G : numpy.ndarray, shape (np_, npr)
        ``GasTables.G_nozzle`` or ``GasTables.G_published``.
    p_a, p_b : float
        Pressures [Pa].

    Returns
    -------
    float
        Flux, positive if ``p_a > p_b``, 0.0 if equal.

    Notes
    -----
    Out-of-range upstream pressure never raises (the kernel must not throw): the
    edge row of the table is used, scaled by ``p_up / p_edge`` (exact for an ideal
    gas, since G is proportional to p0 at fixed pr and T0). Check
    :func:`flux_in_range` to record such events. A negative downstream pressure
    is treated as pr = 0 (fully choked); a non-positive upstream pressure gives 0.

    The last pr cell (``1 - pr < 1/(npr-1)``) is linear in dp while the exact flux
    goes like sqrt(dp); inside that cell the table underestimates the flux (by up
    to ~30 % at mid-cell, 100 % relative as dp -> 0, but the absolute error is
    bounded by G at ``pr = 1 - 1/(npr-1)``). This acts as a regularisation of the
    infinite slope dG/d(dp) at dp = 0, which an explicit integrator benefits from.
    """
    if p_a == p_b:
        return 0.0
    if p_a > p_b:
        p_up = p_a
        p_dn = p_b
        sign = 1.0
    else:
        p_up = p_b
        p_dn = p_a
        sign = -1.0
    if p_up <= 0.0:
        return 0.0
    pr = p_dn / p_up
    if pr < 0.0:
        pr = 0.0
    return sign * _interp_G(log_p_grid, pr_grid, G, p_up, pr)


@numba.njit(cache=True)
def flux_in_range(log_p_grid: np.ndarray, p_a: float, p_b: float) -> bool:
    """Whether ``max(p_a, p_b)`` lies inside the tabulated upstream-pressure range.

    Parameters
    ----------
    log_p_grid : numpy.ndarray, shape (np_,)
        ``GasTables.log_p_grid``.
    p_a, p_b : float
        Pressures [Pa].

    Returns
    -------
    bool
        True iff ``exp(log_p_grid[0]) <= max(p_a, p_b) <= exp(log_p_grid[-1])``.
        False for a non-positive upstream pressure.
    """
    p_up = max(p_a, p_b)
    if p_up <= 0.0:
        return False
    x = math.log(p_up)
    return log_p_grid[0] <= x <= log_p_grid[log_p_grid.shape[0] - 1]


@numba.njit(cache=True)
def pressure_from_density(rho_grid: np.ndarray, p_of_rho: np.ndarray, rho: float) -> float:
    """Isothermal pressure ``p(rho, T0)`` [Pa] by linear interpolation.

    Parameters
    ----------
    rho_grid : numpy.ndarray, shape (nrho,)
        ``GasTables.rho_grid`` (uniform).
    p_of_rho : numpy.ndarray, shape (nrho,)
        ``GasTables.p_of_rho``.
    rho : float
        Density [kg/m^3].

    Returns
    -------
    float
        Pressure [Pa]. Beyond the grid ends the end segments are extrapolated
        linearly (never raises; the grid spans 0.5 p_min .. 1.2 p_max so this only
        happens for states far outside the design range).
    """
    n = rho_grid.shape[0]
    dr = (rho_grid[n - 1] - rho_grid[0]) / (n - 1)
    t = (rho - rho_grid[0]) / dr
    if t < 0.0:
        i = 0
    elif t >= n - 1:
        i = n - 2
    else:
        i = int(t)
    w = t - i  # outside [0, 1] on the end segments -> linear extrapolation
    return p_of_rho[i] + w * (p_of_rho[i + 1] - p_of_rho[i])


@numba.njit(cache=True)
def density_from_pressure(rho_grid: np.ndarray, p_of_rho: np.ndarray, p: float) -> float:
    """Isothermal density ``rho(p, T0)`` [kg/m^3], inverse of
    :func:`pressure_from_density`.

    Uses the same piecewise-linear segments (found by binary search, since
    ``p_of_rho`` is monotonic but not uniform), so the two functions are exact
    inverses of each other up to rounding. Linear extrapolation beyond the ends.

    Parameters
    ----------
    rho_grid : numpy.ndarray, shape (nrho,)
        ``GasTables.rho_grid``.
    p_of_rho : numpy.ndarray, shape (nrho,)
        ``GasTables.p_of_rho`` (strictly increasing).
    p : float
        Pressure [Pa].

    Returns
    -------
    float
        Density [kg/m^3].
    """
    n = p_of_rho.shape[0]
    i = np.searchsorted(p_of_rho, p) - 1
    if i < 0:
        i = 0
    elif i > n - 2:
        i = n - 2
    w = (p - p_of_rho[i]) / (p_of_rho[i + 1] - p_of_rho[i])
    return rho_grid[i] + w * (rho_grid[i + 1] - rho_grid[i])


@numba.njit(cache=True)
def _flux_loop(log_p_grid: np.ndarray, pr_grid: np.ndarray, G: np.ndarray,
               pa: np.ndarray, pb: np.ndarray, out: np.ndarray) -> None:
    for k in range(out.shape[0]):
        out[k] = flux_signed(log_p_grid, pr_grid, G, pa[k], pb[k])


@numba.njit(cache=True)
def _pressure_loop(rho_grid: np.ndarray, p_of_rho: np.ndarray,
                   rho: np.ndarray, out: np.ndarray) -> None:
    for k in range(out.shape[0]):
        out[k] = pressure_from_density(rho_grid, p_of_rho, rho[k])


@numba.njit(cache=True)
def _density_loop(rho_grid: np.ndarray, p_of_rho: np.ndarray,
                  p: np.ndarray, out: np.ndarray) -> None:
    for k in range(out.shape[0]):
        out[k] = density_from_pressure(rho_grid, p_of_rho, p[k])


# ---------------------------------------------------------------------------
# Reference formula
# ---------------------------------------------------------------------------


def isentropic_ideal_gas_flux(p0: float, p1: float, T0: float, R_specific: float,
                              kappa: float) -> float:
    """Textbook isentropic ideal-gas nozzle mass flux with choking [kg/(m^2 s)].

    ``G = p0 / sqrt(R T0) * sqrt(2 k/(k-1) * (r^(2/k) - r^((k+1)/k)))`` with
    ``r = max(p1/p0, (2/(k+1))^(k/(k-1)))``.

    Parameters
    ----------
    p0 : float
        Upstream stagnation pressure [Pa], > 0.
    p1 : float
        Downstream (back) pressure [Pa], 0 <= p1 <= p0.
    T0 : float
        Stagnation temperature [K], > 0.
    R_specific : float
        Specific gas constant [J/(kg K)], > 0.
    kappa : float
        Ratio of specific heats, > 1.

    Returns
    -------
    float
        Mass flux through the throat; 0.0 for ``p1 == p0``.

    Raises
    ------
    ValueError
        For non-physical inputs, including ``p1 > p0`` (this reference formula is
        one-directional; use :func:`flux_signed` for reverse flow).
    """
    for name, val in (("p0", p0), ("T0", T0), ("R_specific", R_specific)):
        if not (math.isfinite(val) and val > 0.0):
            raise ValueError(f"{name} must be a finite positive number, got {val!r}")
    if not (math.isfinite(kappa) and kappa > 1.0):
        raise ValueError(f"kappa must be a finite number > 1, got {kappa!r}")
    if not (math.isfinite(p1) and 0.0 <= p1 <= p0):
        raise ValueError(f"p1 must satisfy 0 <= p1 <= p0 = {p0!r}, got {p1!r}")
    r_crit = (2.0 / (kappa + 1.0)) ** (kappa / (kappa - 1.0))
    r = max(p1 / p0, r_crit)
    psi = 2.0 * kappa / (kappa - 1.0) * (r ** (2.0 / kappa) - r ** ((kappa + 1.0) / kappa))
    return p0 / math.sqrt(R_specific * T0) * math.sqrt(max(psi, 0.0))


# ---------------------------------------------------------------------------
# Table construction
# ---------------------------------------------------------------------------


def _make_state(fluid: str) -> CoolProp.AbstractState:
    """HEOS AbstractState for ``fluid`` or a ValueError that says what is wrong."""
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


def _validate(state: CoolProp.AbstractState, fluid: str, T0_K: float, p_min_pa: float,
              p_max_pa: float, n_p: int, n_pr: int, n_rho: int) -> None:
    for name, val in (("T0_K", T0_K), ("p_min_pa", p_min_pa), ("p_max_pa", p_max_pa)):
        if not (isinstance(val, numbers.Real) and math.isfinite(val) and val > 0.0):
            raise ValueError(f"{name} must be a finite positive number, got {val!r}")
    if p_min_pa >= p_max_pa:
        raise ValueError(
            f"p_min_pa must be < p_max_pa, got p_min_pa={p_min_pa!r}, p_max_pa={p_max_pa!r}"
        )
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
    for name, val, lo in (("n_p", n_p, 2), ("n_pr", n_pr, 3), ("n_rho", n_rho, 2)):
        if not (isinstance(val, numbers.Integral) and val >= lo):
            raise ValueError(f"{name} must be an integer >= {lo}, got {val!r}")


def _nozzle_row(state: CoolProp.AbstractState, p0: float, T0: float,
                pr_grid: np.ndarray) -> tuple[np.ndarray, float]:
    """Real-gas isentropic nozzle flux over ``pr_grid`` for stagnation ``(p0, T0)``.

    Returns the flux row and the critical pressure ratio.
    """
    state.update(CoolProp.PT_INPUTS, p0, T0)
    s0 = state.smass()
    h0 = state.hmass()

    def g_of_pt(pt: float) -> float:
        # PS flash along the stagnation isentrope; PSmass on an AbstractState avoids
        # the PropsSI string parsing, which would dominate the build time.
        state.update(CoolProp.PSmass_INPUTS, pt, s0)
        dh = h0 - state.hmass()
        # dh can be ~-1e-10 h0 close to pr = 1 from flash tolerance; clip so the
        # sqrt stays real (the node at pr = 1 is set to 0 exactly below anyway).
        return state.rhomass() * math.sqrt(2.0 * max(dh, 0.0))

    res = minimize_scalar(lambda r: -g_of_pt(r * p0), bounds=_PR_CRIT_BOUNDS,
                          method="bounded", options={"xatol": _PR_CRIT_XATOL})
    pr_crit = float(res.x)
    if not (_PR_CRIT_BOUNDS[0] + 1e-6 < pr_crit < _PR_CRIT_BOUNDS[1] - 1e-6):
        raise RuntimeError(
            f"choking pressure ratio search hit its bound ({pr_crit:.6g}) at p0={p0:.6g} Pa"
        )
    g_crit = g_of_pt(pr_crit * p0)

    row = np.empty(pr_grid.shape[0])
    for j, pr in enumerate(pr_grid):
        if pr <= pr_crit:
            # Choked: the throat stays at p_crit whatever the back pressure, so the
            # flux is constant (identical value, not just close) below pr_crit.
            row[j] = g_crit
        elif pr >= 1.0:
            row[j] = 0.0
        else:
            row[j] = g_of_pt(pr * p0)
    return row, pr_crit


def _published_row(p0: float, rho0: float, kappa0: float, pr_crit: float,
                   pr_grid: np.ndarray) -> np.ndarray:
    """``eps * sqrt(2 dp rho0)`` with ISO 5167 nozzle expansibility, beta = 0."""
    row = np.empty(pr_grid.shape[0])
    for j, pr in enumerate(pr_grid):
        # beta = 0: the valve port discharges from a large plenum (no approach
        # velocity). D/Do are then unused by fluids but must be given.
        eps = nozzle_expansibility(D=1.0, Do=0.0, P1=p0, P2=max(pr, pr_crit) * p0,
                                   k=kappa0, beta=0.0)
        row[j] = eps * math.sqrt(2.0 * p0 * (1.0 - pr) * rho0)
    return row


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a


@functools.lru_cache(maxsize=16)
def _build_cached(fluid: str, T0_K: float, p_min_pa: float, p_max_pa: float,
                  n_p: int, n_pr: int, n_rho: int) -> GasTables:
    state = _make_state(fluid)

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
        G_nozzle[i], pr_crit[i] = _nozzle_row(state, p0, T0_K, pr_grid)
        G_published[i] = _published_row(p0, rho_up[i], kappa_up[i], pr_crit[i], pr_grid)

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

    return GasTables(
        fluid=fluid,
        T0_K=T0_K,
        log_p_grid=_readonly(log_p_grid),
        pr_grid=_readonly(pr_grid),
        G_nozzle=_readonly(G_nozzle),
        G_published=_readonly(G_published),
        rho_grid=_readonly(rho_grid),
        p_of_rho=_readonly(p_of_rho),
        rho_up=_readonly(rho_up),
        kappa=float(kappa),
        mu_pa_s=float(mu),
        pr_crit=_readonly(pr_crit),
        kappa_up=_readonly(kappa_up),
    )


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
    dominated by the nozzle rows; later calls hit the cache.
    """
    state = _make_state(fluid)
    _validate(state, fluid, T0_K, p_min_pa, p_max_pa, n_p, n_pr, n_rho)
    return _build_cached(fluid, float(T0_K), float(p_min_pa), float(p_max_pa),
                         int(n_p), int(n_pr), int(n_rho))
