"""Slot numbers of the transient kernel's flat arrays.

The numba kernel (:mod:`rom.transient.kernel`) takes its scalar parameters, its
per-sample outputs and its run counters as plain float arrays; these constants
name the slots, and the functions at the end place the state vector's blocks (the
kernel compiles them, so that every side counts the slots here). They live apart
from the kernel so that assembling the inputs and reading the outputs does not
import numba.

numba freezes these numbers into the compiled kernel; its on-disk cache
(:mod:`rom.jit`) is keyed to this file's text too, so a change here recompiles.
"""

from __future__ import annotations

# Scalar parameters, ``par``.
P_NR, P_NT, P_NC, P_SRC, P_P1, P_PTEST, P_VLINE, P_VCH = 0, 1, 2, 3, 4, 5, 6, 7
# P_CHI: the impact law's damping factor chi (rom.transient.contact.restitution_chi).
P_ADEC, P_ASOL, P_TOPEN, P_TDUR, P_TRAMP, P_CHI, P_HSQ, P_MFORM = 8, 9, 10, 11, 12, 13, 14, 15
# P_HSQ: the gap down to which the squeeze film grows; P_TAUMIN: its least relaxation time.
P_ABORE, P_DBORE, P_TREF, P_HSUP, P_HAMB, P_UALINE, P_UACH = 16, 17, 18, 19, 20, 21, 22
# P_NOENERGY: 1 while the integrator evaluates a stage whose powers no weight uses (the
# energy terms are skipped there; rom.transient.expint), 0 from the assembly.
# P_LINERT: L_eff / A_bore [1/m] of the bore's gas column (rom.flow.bore_inertia), 0: off.
# P_GLOBERR: 1 to propagate the global error estimate (rom.transient.expint_global), 0: off.
P_TAUMIN, P_NOENERGY, P_LINERT, P_GLOBERR, P_NPAR = 23, 24, 25, 26, 27

# The state ``y``, with nr reed modes, nt retainer modes and nc contact points:
#   [0, rig_start)                 q (nr), qdot (nr), r (nt), rdot (nt): the structure;
#   rig_start + Y_*                the rig's gas: masses [kg] and internal energies [J]
#                                  (m_out: the mass through the reed valve);
#   film_start + i, + nc + i       the squeeze-film force [N] of contact strip i at the
#                                  seat, at the retainer;
#   energy_start + E_*             the energy balance's time integrals [J] (below).
Y_MLINE, Y_MCH, Y_MOUT, Y_ULINE, Y_UCH, N_RIG = 0, 1, 2, 3, 4, 5
# The energy balance (issue 15 item 3) as quadrature states: their rates are the powers
# (rom.transient.kernel.rhs), with no linear part, so the integrator integrates them by
# its own stages and order (rom.transient.expint excludes them from the error norm:
# they feed back into nothing). E_GAS: work of the gas on the reed; E_DAMP: dissipated
# by modal damping; E_FILM: by the film dashpots; E_CONT: by the contact laws' damping
# part; E_FSTIFF: work that the film springs' gap-dependent stiffness brings in (a term
# of the linearised Maxwell film, rom.transient.contact.film_rate_energy).
E_GAS, E_DAMP, E_FILM, E_CONT, E_FSTIFF, N_ENERGY = 0, 1, 2, 3, 4, 5

# Auxiliary outputs (one row per sample). A_*_BELOW/ABOVE: how far the lift or |dp|
# lies outside the fluid table's grid (0 inside), i.e. by how much the
# coefficients held at the table edge are extrapolated.
A_LIFT, A_TIP, A_RETB, A_P0, A_DP, A_MDOT, A_FSEAT, A_FRET = 0, 1, 2, 3, 4, 5, 6, 7
A_PENSEAT, A_PENRET, A_NRET, A_PLINE, A_FFLUID, A_NSEAT = 8, 9, 10, 11, 12, 13
A_LIFT_BELOW, A_LIFT_ABOVE, A_DP_ABOVE = 14, 15, 16
# The most contact points touching seat / retainer at any accepted step since the previous
# sample (and at the sample): a contact shorter than the output interval still shows.
A_NSEAT_MAX, A_NRET_MAX = 17, 18
# The rig's line and chamber temperatures, and how far outside its equation-of-state
# table a rig volume's state lies (0 inside; rom.flow.volume_gas).
A_TLINE, A_TCH, A_RIGOUT = 19, 20, 21
# The stored energies [J]: modal (kinetic + strain of reed and retainer), the contact
# laws' elastic part (2/5 k d^2.5 per touching point), the film springs (F^2 C / 2).
A_EMODAL, A_ECONT, A_EFILM = 22, 23, 24
# A_DPLOAD: the dp that loads the reed, p_bore - p1 (A_DP, the chamber's, minus the bore
# column's inertial pressure; equal to A_DP without fidelity.bore_gas_inertia).
A_DPLOAD, N_AUX = 25, 26

# Run counters, ``stats``. S_OOR counts accepted steps outside the table in any
# direction; per bound, S_*_STEPS counts them and S_*_MAX keeps the largest excess.
# S_TEND: the time the integration reached; S_FAIL: 1 when it gave up, S_HFAIL the
# rejected step size (below the kernel's floor) at which it did.
S_NACC, S_NREJ, S_NRHS, S_ERRLIFT, S_MAXPEN_SEAT, S_MAXPEN_RET, S_IMP_SEAT, S_IMP_RET = (
    0, 1, 2, 3, 4, 5, 6, 7)
S_OOR, S_HMIN, S_FAIL = 8, 9, 10
S_LIFT_BELOW_STEPS, S_LIFT_BELOW_MAX, S_LIFT_ABOVE_STEPS, S_LIFT_ABOVE_MAX = 11, 12, 13, 14
S_DP_ABOVE_STEPS, S_DP_ABOVE_MAX, S_TEND, S_HFAIL = 15, 16, 17, 18
# S_RIGOUT: the largest A_RIGOUT of any accepted step (> 0: the run failed). S_NBASIS: accepted
# steps in the contact basis (rom.transient.contact_basis), S_NRELIN: its builds,
# S_NBASIS_FAIL: builds refused (the run went on with the modes alone). S_ERRGLOB: the
# largest |bore lift| of the propagated global error estimate (with P_GLOBERR; else 0).
# S_ESTORED_MAX: the largest stored energy (A_EMODAL + A_ECONT + A_EFILM) at the start and
# at any accepted step (the samples may miss it; rom.results.energy.EnergyBalance).
S_RIGOUT, S_NBASIS, S_NRELIN, S_NBASIS_FAIL, S_ERRGLOB, S_ESTORED_MAX, N_STATS = (
    19, 20, 21, 22, 23, 24, 25)


def rig_start(nr: int, nt: int) -> int:
    """Index of the rig's first state (``m_line``)."""
    return 2 * nr + 2 * nt


def film_start(nr: int, nt: int) -> int:
    """Index of the first film force (seat strip 0); the retainer's follow after nc."""
    return 2 * nr + 2 * nt + N_RIG


def energy_start(nr: int, nt: int, nc: int) -> int:
    """Index of the first energy quadrature (``E_GAS``), after the film forces."""
    return 2 * nr + 2 * nt + N_RIG + 2 * nc


def state_size(nr: int, nt: int, nc: int) -> int:
    """Number of states of a run with nr reed modes, nt retainer modes, nc points."""
    return 2 * nr + 2 * nt + N_RIG + 2 * nc + N_ENERGY
