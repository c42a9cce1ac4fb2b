"""The compiled kernel on one mode and one contact point, for the contact and film tests.

A unit modal mass whose coordinate *is* the reed's deflection at the point
(``phi = 1``), no retainer body (a rigid retainer at ``gap0``), no flow
(``source.kind = "free"`` of the free-oscillation scene gives dp = 0, so every table
term is zero). State (:mod:`rom.transient.layout`): ``[q, qdot]``, the rig's five slots
(unused: zero rates without a rig), ``[F_seat_film, F_ret_film]``.
"""

from __future__ import annotations

import numpy as np

from rom.sources.codes import SourceCode
from rom.transient import kernel as kn
from rom.transient import layout as ly
from rom.transient.contact import approach_speed_floor_coefficient

N_STATES = ly.state_size(1, 0, 1)
I_F_SEAT = ly.film_start(1, 0)
I_F_RET = I_F_SEAT + 1


def state(q: float, qd: float, f_seat: float = 0.0, f_ret: float = 0.0) -> np.ndarray:
    """The one-point system's state: deflection, speed, film forces (rig slots 0)."""
    y = np.zeros(N_STATES)
    y[0], y[1], y[I_F_SEAT], y[I_F_RET] = q, qd, f_seat, f_ret
    return y


def tolerances(q: float, qd: float, f_seat: float = 1.0, f_ret: float = 1.0) -> np.ndarray:
    """Absolute tolerances of the state's slots (1 on the unused rig slots)."""
    atol = np.ones(N_STATES)
    atol[0], atol[1], atol[I_F_SEAT], atol[I_F_RET] = q, qd, f_seat, f_ret
    return atol


def one_dof(asm, *, k_seat=0.0, c_seat=0.0, area_seat=1.0, k_ret=0.0, c_ret=0.0,
            area_ret=1.0, gap0=1.0, chi=0.0, h_floor=1e-6, tau_min=1e-9, omega=0.0,
            floor=True):
    """Kernel inputs (par, st, fl) of the one-mode, one-point system.

    The floor on the approach speed is the assembly's formula for this point's mass
    (1 kg); ``floor=False`` removes it. ``omega``: the mode's natural frequency.
    """
    a_seat = approach_speed_floor_coefficient(chi, k_seat, 1.0) if floor else 0.0
    a_ret = approach_speed_floor_coefficient(chi, k_ret, 1.0) if floor else 0.0

    def one(x):
        return np.array([float(x)])

    st = (one(omega), np.zeros(1), np.zeros(0), np.zeros(0), np.ones((1, 1)), np.ones(1),
          np.ones(1), np.zeros((1, 0)), np.zeros(0), one(k_seat), one(k_ret), one(gap0),
          one(c_seat), one(c_ret), one(a_seat), one(a_ret), one(area_seat), one(area_ret))
    fl = list(asm.fl)
    fl[2] = np.ascontiguousarray(fl[2][:, :, :1])  # modal load of one mode (times dp = 0)
    par = asm.par.copy()
    par[ly.P_NR], par[ly.P_NT], par[ly.P_NC] = 1, 0, 1
    par[ly.P_CHI] = chi
    par[ly.P_HSQ] = h_floor
    par[ly.P_TAUMIN] = tau_min
    assert int(par[ly.P_SRC]) == SourceCode.FREE  # p0 = p1, no fluid load, no flow
    return par, st, tuple(fl)


def kernel_rates(asm, q: float, qd: float, v_in: float = 0.0, f_seat: float = 0.0,
                 f_ret: float = 0.0, **kw) -> np.ndarray:
    """The state derivative at deflection q, speed qd and film forces f_seat, f_ret, with
    ``v_in`` the approach speed in the contact memory (seat and retainer)."""
    par, st, fl = one_dof(asm, **kw)
    dy = np.zeros(N_STATES)
    aux = np.zeros(ly.N_AUX)
    vin = np.full((2, 1), float(v_in))
    y = state(q, qd, f_seat, f_ret)
    kn.rhs(0.0, y, par, st, fl, asm.gs, asm.src, vin, dy, aux)
    return dy


def kernel_force(asm, q: float, qd: float, v_in: float = 0.0, **kw) -> float:
    """Generalised force on the unit modal mass (its acceleration)."""
    return float(kernel_rates(asm, q, qd, v_in, **kw)[1])


def pressed(asm, par, fl, force_n: float):
    """par, fl and src of the same system with a constant force on the mode (> 0: up):
    a prescribed p0 = p1 + 1e5 Pa and a modal load of force_n per 1e5 Pa."""
    par = par.copy()
    par[ly.P_SRC] = SourceCode.TABLE
    p1 = par[ly.P_P1]
    fl = list(fl)
    fl[2] = np.full_like(fl[2], force_n / 1e5)
    src = (np.array([0.0, 1e3]), np.array([p1 + 1e5, p1 + 1e5]))
    return par, tuple(fl), src
