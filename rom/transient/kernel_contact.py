"""Compiled contact and squeeze-film loads of the transient kernel, and the contact memory.

The film force of each strip at seat and retainer is a state (after the rig's states:
``y[f0 + i]`` seat, ``y[f0 + nc + i]`` retainer, ``f0 = layout.film_start(nr, nt)``) whose
rate :func:`rom.transient.contact.film_force_rate` gives.

Every contact point carries, for the seat and for the retainer, the approach speed
v_in at the onset of its current contact (``vin[0, i]``, ``vin[1, i]``), which the
impact law :func:`rom.transient.contact.contact_force` divides by. The memory is
written only at accepted steps (:func:`update_contact_memory`), never in a stage: out
of contact it follows the approach speed; at an accepted step that ends in a contact
begun within it, it takes the approach speed at the crossing (second-order Taylor
from the step's start, where the point was still free); while the contact lasts it is
frozen. A rejected step leaves it untouched.
"""

from __future__ import annotations

import math

from rom.jit import kernel_njit
from rom.transient import layout as ly
from rom.transient.contact import contact_force, film_force_rate, film_rate_energy

# Inlined (numba IR) into the kernel's loops: as calls, the contact loads (which take
# the whole tuple of structure arrays) doubled the cost of a step.
contact_force_jit = kernel_njit(inline="always")(contact_force)
film_force_rate_jit = kernel_njit(inline="always")(film_force_rate)
film_rate_energy_jit = kernel_njit(inline="always")(film_rate_energy)
film_start_jit = kernel_njit(inline="always")(ly.film_start)
energy_start_jit = kernel_njit(inline="always")(ly.energy_start)


@kernel_njit(inline="always")
def point_kinematics(i, y, nr, nt, phi_c, psi_c):
    """Reed deflection w, its rate, retainer deflection v and its rate at contact point i."""
    w = 0.0
    wd = 0.0
    for j in range(nr):
        w += phi_c[i, j] * y[j]
        wd += phi_c[i, j] * y[nr + j]
    v = 0.0
    vd = 0.0
    for j in range(nt):
        v += psi_c[i, j] * y[2 * nr + j]
        vd += psi_c[i, j] * y[2 * nr + nt + j]
    return w, wd, v, vd


@kernel_njit
def point_accelerations(i, dy, nr, nt, phi_c, psi_c):
    """Reed and retainer accelerations at contact point i from a state derivative."""
    aw = 0.0
    for j in range(nr):
        aw += phi_c[i, j] * dy[nr + j]
    av = 0.0
    for j in range(nt):
        av += psi_c[i, j] * dy[2 * nr + nt + j]
    return aw, av


@kernel_njit
def crossing_approach_speed(g0, r0, a0, h):
    """Approach speed where a gap g0 + r0 s + a0 s^2 / 2 (g0 >= 0) first reaches 0 in [0, h].

    The step's start values (the point still free there) extrapolated to second
    order; where that quadratic has no root in [0, h] (the contact force acted on
    the rest of the step), the linear crossing time clipped to [0, h] is used.
    """
    s = -1.0
    if a0 != 0.0:
        disc = r0 * r0 - 2.0 * a0 * g0
        if disc >= 0.0:
            sq = math.sqrt(disc)
            s1 = (-r0 - sq) / a0
            s2 = (-r0 + sq) / a0
            lo = min(s1, s2)
            hi = max(s1, s2)
            s = lo if lo >= 0.0 else hi
    elif r0 < 0.0:
        s = -g0 / r0
    if s < 0.0 or s > h:
        s = -g0 / r0 if r0 < 0.0 else 0.0
        s = min(max(s, 0.0), h)
    return -(r0 + a0 * s)


@kernel_njit
def init_contact_memory(y, par, st, vin, kin):
    """Approach speeds of every point at the initial state (0 where it moves away), and
    its kinematics ``kin`` (rows w, w', v, v') for :func:`update_contact_memory`."""
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    phi_c, psi_c = st[4], st[7]
    for i in range(int(par[ly.P_NC])):
        w, wd, v, vd = point_kinematics(i, y, nr, nt, phi_c, psi_c)
        vin[0, i] = max(-wd, 0.0)
        vin[1, i] = max(wd - vd, 0.0)
        kin[0, i], kin[1, i], kin[2, i], kin[3, i] = w, wd, v, vd


@kernel_njit
def update_contact_memory(kin, dy0, y1, h, par, st, vin):
    """Update the memory after an accepted step of size h from a state with point
    kinematics ``kin`` (rows w, w', v, v') and derivative dy0 to y1; ``kin`` becomes
    y1's.

    Returns
    -------
    bool
        True when a contact began within the step: the memory of a point that is in
        contact changed, so the right-hand side at y1 must be evaluated again.
    """
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    phi_c, psi_c, k_seat, k_ret, gap0 = st[4], st[7], st[9], st[10], st[11]
    changed = False
    for i in range(int(par[ly.P_NC])):
        w1, wd1, v1, vd1 = point_kinematics(i, y1, nr, nt, phi_c, psi_c)
        w0, wd0, v0, vd0 = kin[0, i], kin[1, i], kin[2, i], kin[3, i]
        kin[0, i], kin[1, i], kin[2, i], kin[3, i] = w1, wd1, v1, vd1
        if k_seat[i] > 0.0:
            if w1 >= 0.0:
                vin[0, i] = max(-wd1, 0.0)
            elif w0 >= 0.0:
                aw, av = point_accelerations(i, dy0, nr, nt, phi_c, psi_c)
                vin[0, i] = max(crossing_approach_speed(w0, wd0, aw, h), 0.0)
                changed = True
        if k_ret[i] > 0.0:
            g1 = gap0[i] + v1 - w1
            if g1 >= 0.0:
                vin[1, i] = max(wd1 - vd1, 0.0)
            else:
                g0 = gap0[i] + v0 - w0
                if g0 >= 0.0:
                    aw, av = point_accelerations(i, dy0, nr, nt, phi_c, psi_c)
                    vin[1, i] = max(crossing_approach_speed(g0, vd0 - wd0, av - aw, h), 0.0)
                    changed = True
    return changed


@kernel_njit(inline="always")
def contact_loads(y, par, st, vin, fq, fr, dy):
    """Add the contact and squeeze-film loads to the modal forces fq (reed), fr (retainer),
    and write the film forces' rates and the energy balance's contact and film powers
    (``ly.E_CONT``, ``ly.E_FILM``, ``ly.E_FSTIFF``) into dy (zeros, and no stored
    energies, where ``par[ly.P_NOENERGY]`` is set).

    The contact force ``F(d, d')`` does the work ``-F d'`` on the structure: its elastic
    part ``k d^1.5`` is the rate of the stored ``2/5 k d^2.5``, the rest ``(F - k d^1.5)
    d'`` (>= 0: the damping term, or the elastic force the no-adhesion clip removes)
    is dissipated. The films: :func:`rom.transient.contact.film_rate_energy`.

    Returns
    -------
    f_seat, f_ret, pen_seat, pen_ret, n_seat, n_ret, e_contact, e_film
        Total contact force on seat and retainer [N], largest penetrations [m],
        contact points touching each, the stored energies of contacts and films [J].
    """
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    nc = int(par[ly.P_NC])
    iff = film_start_jit(nr, nt)
    phi_c, psi_c = st[4], st[7]
    k_seat, k_ret, gap0, c_seat, c_ret = st[9], st[10], st[11], st[12], st[13]
    a_seat, a_ret, area_seat, area_ret = st[14], st[15], st[16], st[17]
    chi = par[ly.P_CHI]
    h_f = par[ly.P_HSQ]
    tau_min = par[ly.P_TAUMIN]
    p_a = par[ly.P_P1]
    f_seat_tot = 0.0
    f_ret_tot = 0.0
    pen_seat = 0.0
    pen_ret = 0.0
    n_seat = 0
    n_ret = 0
    e_cont = 0.0
    p_cont = 0.0
    e_film = 0.0
    p_film = 0.0
    p_fstiff = 0.0
    energy = par[ly.P_NOENERGY] == 0.0
    for i in range(nc):
        w, wd, v, vd = point_kinematics(i, y, nr, nt, phi_c, psi_c)
        f_seat_film = y[iff + i]
        f_ret_film = y[iff + nc + i]
        f_reed = f_seat_film - f_ret_film  # the films push the surfaces apart
        f_on_ret = f_ret_film
        # Seat: force only while pressing (no adhesion).
        if w < 0.0 and k_seat[i] > 0.0:
            d = -w
            fc = contact_force_jit(k_seat[i], d, -wd, chi, vin[0, i], a_seat[i])
            f_reed += fc
            f_seat_tot += fc
            if energy:
                fe = k_seat[i] * d * math.sqrt(d)
                e_cont += 0.4 * fe * d
                p_cont += (fc - fe) * (-wd)
            if d > pen_seat:
                pen_seat = d
            n_seat += 1
        if energy:
            dy[iff + i], es, pd, ps = film_rate_energy_jit(c_seat[i], area_seat[i], p_a, w, h_f,
                                                           tau_min, -wd, f_seat_film)
            e_film += es
            p_film += pd
            p_fstiff += ps
        else:
            dy[iff + i] = film_force_rate_jit(c_seat[i], area_seat[i], p_a, w, h_f, tau_min,
                                              -wd, f_seat_film)
        # Retainer contact: the gap closes when the reed rises above the deflected retainer.
        g = gap0[i] + v - w
        if g < 0.0 and k_ret[i] > 0.0:
            d = -g
            fc = contact_force_jit(k_ret[i], d, wd - vd, chi, vin[1, i], a_ret[i])
            f_reed -= fc
            f_on_ret += fc
            f_ret_tot += fc
            if energy:
                fe = k_ret[i] * d * math.sqrt(d)
                e_cont += 0.4 * fe * d
                p_cont += (fc - fe) * (wd - vd)
            if d > pen_ret:
                pen_ret = d
            n_ret += 1
        if energy:
            dy[iff + nc + i], es, pd, ps = film_rate_energy_jit(
                c_ret[i], area_ret[i], p_a, g, h_f, tau_min, wd - vd, f_ret_film)
            e_film += es
            p_film += pd
            p_fstiff += ps
        else:
            dy[iff + nc + i] = film_force_rate_jit(c_ret[i], area_ret[i], p_a, g, h_f, tau_min,
                                                   wd - vd, f_ret_film)
        for j in range(nr):
            fq[j] += phi_c[i, j] * f_reed
        for j in range(nt):
            fr[j] += psi_c[i, j] * f_on_ret
    ie = energy_start_jit(nr, nt, nc)
    dy[ie + ly.E_CONT] = p_cont
    dy[ie + ly.E_FILM] = p_film
    dy[ie + ly.E_FSTIFF] = p_fstiff
    return f_seat_tot, f_ret_tot, pen_seat, pen_ret, n_seat, n_ret, e_cont, e_film


@kernel_njit
def film_relaxation_rates(y, par, st, lam_f):
    """The film forces' linear coefficients ``-1 / tau`` at the state y into ``lam_f``
    (seat strips, then retainer strips; 0 where a strip has no film).

    The rate ``(c v / h^3 - F) / tau`` is linear in F: its value at ``v = 0, F = 1`` is
    that coefficient, so it comes from :func:`rom.transient.contact.film_force_rate`
    itself and the law has one definition (the exponential integrator freezes it over
    a step, :mod:`rom.transient.expint`).
    """
    nr = int(par[ly.P_NR])
    nt = int(par[ly.P_NT])
    nc = int(par[ly.P_NC])
    phi_c, psi_c = st[4], st[7]
    gap0, c_seat, c_ret, area_seat, area_ret = st[11], st[12], st[13], st[16], st[17]
    h_f = par[ly.P_HSQ]
    tau_min = par[ly.P_TAUMIN]
    p_a = par[ly.P_P1]
    for i in range(nc):
        w, _, v, _ = point_kinematics(i, y, nr, nt, phi_c, psi_c)
        lam_f[i] = film_force_rate_jit(c_seat[i], area_seat[i], p_a, w, h_f, tau_min, 0.0, 1.0)
        lam_f[nc + i] = film_force_rate_jit(c_ret[i], area_ret[i], p_a, gap0[i] + v - w, h_f,
                                            tau_min, 0.0, 1.0)
