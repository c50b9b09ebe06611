"""Saturation of the virtual inputs (eq. 17-18) and the mixer that inverts eq. (8).

Two mixers keep the rotors in their speed range under airframe saturation (``Options.mixer``):
``priority`` shrinks roll and pitch at the bottom of the range and never raises the thrust;
``airmode`` keeps roll and pitch whole and moves the collective instead, as PX4's sequential
desaturation does with ``MC_AIRMODE`` on roll/pitch. Both give up yaw first.

Why air mode on the ESC-driven ST-450: the PWM floor (25, hover needs 27.7) lets a rotor slow
down only along the motor's own decay, dOmega/dt = -a (Omega - Omega_min) with a = 4.416 1/s
(140 rad/s^2 at hover, time constant 226 ms), while it speeds up through the 20 ms ESC loop (up
to about 1950 rad/s^2). The priority mixer's roll or pitch torque is capped, whatever
``saturate`` allows (2.6 N m), at 2 l C_T (U1 / (4 C_T) - Omega_min^2): 0.21 N m at hover, 0 at
the thrust floor; and half of even that comes from the rotor that has to slow down. Air mode
holds the low rotor at Omega_min and puts the rest of the torque on its partner, which speeds up.
"""

from __future__ import annotations

import math

import numpy as np
from link.jit import kernel

from autopilot.control.layout import (M_ARM, M_CD, M_CT, M_SATURATE, M_SPEED_MAX, M_SPEED_MIN, M_TX_MAX,
                             M_TY_MAX, M_TZ_MAX, M_U1_MAX, M_U1_MIN, SATURATE_AIRMODE)


@kernel
def saturate(u: np.ndarray, model: np.ndarray) -> None:
    """Clip U = (U1, tau_phi, tau_theta, tau_psi) in place, eq. (17)-(18).

    With airframe saturation the limits come from the rotor-speed range (``pack_model``); with
    thrust saturation only U1 is clipped, to [0, max thrust]. Non-finite inputs become hover-neutral zeros
    of the torques and the lower thrust limit, so NaN never reaches the motors.
    """
    for i in range(4):
        if not math.isfinite(u[i]):
            u[i] = model[M_U1_MIN] if i == 0 else 0.0
    if model[M_SATURATE] > 0.0:
        u[0] = min(model[M_U1_MAX], max(model[M_U1_MIN], u[0]))
        u[1] = min(model[M_TX_MAX], max(-model[M_TX_MAX], u[1]))
        u[2] = min(model[M_TY_MAX], max(-model[M_TY_MAX], u[2]))
        u[3] = min(model[M_TZ_MAX], max(-model[M_TZ_MAX], u[3]))
    else:
        u[0] = min(model[M_U1_MAX], max(0.0, u[0]))


@kernel
def mix(u: np.ndarray, model: np.ndarray, command: np.ndarray) -> None:
    """Normalized motor commands (Omega_i / Omega_max) for the virtual inputs U, eq. (8) inverted.

    Squared speeds: Omega1^2 = b + dp/2 + dy/4, Omega2^2 = b - dr/2 - dy/4, Omega3^2 = b - dp/2
    + dy/4, Omega4^2 = b + dr/2 - dy/4, with b = U1 / (4 CT), dr = tau_phi / (l CT),
    dp = tau_theta / (l CT), dy = tau_psi / CD. With airframe saturation every square is kept in
    [Omega_min^2, Omega_max^2]. ``priority`` mixer (``M_SATURATE`` = ``SATURATE_PRIORITY``):
    roll/pitch shrink only if their spread alone exceeds the range; at the top the collective
    gives way (less thrust keeps the attitude), at the bottom roll/pitch shrink (thrust is never
    raised to make room); yaw gets what is left. ``airmode`` (``SATURATE_AIRMODE``): see
    ``mix_airmode``. With thrust saturation nothing is clipped: a negative square becomes a
    negative (reversed) speed sign(s) sqrt(|s|), which only the ideal actuator can fly. The
    result is finite for the inputs ``saturate`` leaves (in air mode for any input).
    """
    if model[M_SATURATE] == SATURATE_AIRMODE:
        mix_airmode(u, model, command)
        return
    ct = model[M_CT]
    base = u[0] / (4.0 * ct)
    dr = u[1] / (model[M_ARM] * ct)
    dp = u[2] / (model[M_ARM] * ct)
    yaw = 0.25 * u[3] / model[M_CD]
    a0, a1, a2, a3 = 0.5 * dp, -0.5 * dr, -0.5 * dp, 0.5 * dr
    sign = (1.0, -1.0, 1.0, -1.0)  # yaw share of each rotor
    scale = 1.0
    if model[M_SATURATE] > 0.0:
        lo, hi = model[M_SPEED_MIN] ** 2, model[M_SPEED_MAX] ** 2
        top, bottom = max(a0, a1, a2, a3), min(a0, a1, a2, a3)
        if top - bottom > hi - lo:
            shrink = (hi - lo) / (top - bottom)
            a0, a1, a2, a3, top, bottom = (a0 * shrink, a1 * shrink, a2 * shrink, a3 * shrink,
                                           top * shrink, bottom * shrink)
        base = min(hi, max(lo, base))
        if base + top > hi:
            base = hi - top
        elif base + bottom < lo:
            shrink = (base - lo) / -bottom
            a0, a1, a2, a3 = a0 * shrink, a1 * shrink, a2 * shrink, a3 * shrink
        for i, a in enumerate((a0, a1, a2, a3)):
            share = sign[i] * yaw
            if share != 0.0:
                room = (hi - base - a) if share > 0.0 else (lo - base - a)
                scale = min(scale, max(0.0, room / share))
        for i, a in enumerate((a0, a1, a2, a3)):
            sq = min(hi, max(lo, base + a + scale * sign[i] * yaw))
            command[i] = math.sqrt(sq) / model[M_SPEED_MAX]
    else:
        for i, a in enumerate((a0, a1, a2, a3)):
            sq = base + a + sign[i] * yaw
            command[i] = math.copysign(math.sqrt(abs(sq)), sq) / model[M_SPEED_MAX]


@kernel
def _bounded(x: float, lo: float, hi: float, fallback: float) -> float:
    """x clipped to [lo, hi]; ``fallback`` for NaN and infinities (as ``saturate`` does)."""
    if not math.isfinite(x):
        return fallback
    return min(hi, max(lo, x))


@kernel
def mix_airmode(u: np.ndarray, model: np.ndarray, command: np.ndarray) -> None:
    """Normalized motor commands for U by the air-mode mixer: eq. (8) inverted, roll and pitch
    kept whole, then the thrust, then the yaw (given up first).

    With roll and pitch exact, the squares of ``mix`` have two free parameters, the collective
    b and the yaw offset t (t = dy/4 is the demand): Omega_i^2 = b + r_i + t for rotors 1, 3
    and b + r_i - t for rotors 2, 4, r = (dp/2, -dr/2, -dp/2, dr/2). Every rotor in
    [lo, hi] = [Omega_min^2, Omega_max^2] is four intervals for b + t and b - t:
    A_lo <= b + t <= A_hi with A_lo = lo - min(r_1, r_3), A_hi = hi - max(r_1, r_3), and
    B_lo <= b - t <= B_hi likewise for rotors 2, 4; t lies between 0 and dy/4 (yaw shrinks,
    never reverses). The mixer solves, in order of priority:
    1. roll/pitch: r is scaled down (direction kept) only if its spread max r - min r exceeds
       hi - lo, which never happens after ``saturate`` (torque_max_nm is l C_T (hi - lo));
    2. thrust: b = the feasible collective nearest U1 / (4 C_T): over the feasible t the
       collective spans [min_t max(A_lo - t, B_lo + t), max_t min(A_hi - t, B_hi + t)], whose
       extremes lie at t = (A_lo - B_lo)/2 and (A_hi - B_hi)/2 clipped to the feasible t. At
       the bottom the collective rises (the low rotor stays at Omega_min and its partner speeds
       up by the whole difference: the rotor that speeds up makes the torque, which the ESC
       does in 20 ms while a rotor slows down at 140 rad/s^2), at the top it falls;
    3. yaw: at that b, the feasible t nearest the demand,
       max(A_lo - b, b - B_hi) <= t <= min(A_hi - b, b - B_lo).
    Inside the limits b = U1 / (4 C_T), t = dy/4: the inverse is exact. U is first bounded as
    ``saturate`` bounds it (non-finite to hover-neutral), so the commands are always finite
    and in [Omega_min, Omega_max] / Omega_max, and ``mix_airmode(saturate(U)) ==
    mix_airmode(U)``.
    """
    lo, hi = model[M_SPEED_MIN] ** 2, model[M_SPEED_MAX] ** 2
    ct, arm = model[M_CT], model[M_ARM]
    base = _bounded(u[0], model[M_U1_MIN], model[M_U1_MAX], model[M_U1_MIN]) / (4.0 * ct)
    dr = _bounded(u[1], -model[M_TX_MAX], model[M_TX_MAX], 0.0) / (arm * ct)
    dp = _bounded(u[2], -model[M_TY_MAX], model[M_TY_MAX], 0.0) / (arm * ct)
    yaw = 0.25 * _bounded(u[3], -model[M_TZ_MAX], model[M_TZ_MAX], 0.0) / model[M_CD]
    spread = max(abs(dr), abs(dp))  # max r - min r
    if spread > hi - lo:
        dr, dp = dr * (hi - lo) / spread, dp * (hi - lo) / spread
    r0, r1, r2, r3 = 0.5 * dp, -0.5 * dr, -0.5 * dp, 0.5 * dr
    a_lo, a_hi = lo - min(r0, r2), hi - max(r0, r2)
    b_lo, b_hi = lo - min(r1, r3), hi - max(r1, r3)
    # feasible yaw offsets: between 0 and the demand, and b + t, b - t both in range for some b
    t_min = max(min(0.0, yaw), 0.5 * (a_lo - b_hi))
    t_max = min(max(0.0, yaw), 0.5 * (a_hi - b_lo))
    t_min = min(t_min, t_max)  # equal unless rounding: t = 0 is always feasible
    t = min(t_max, max(t_min, 0.5 * (a_lo - b_lo)))
    lowest = max(a_lo - t, b_lo + t)
    t = min(t_max, max(t_min, 0.5 * (a_hi - b_hi)))
    highest = min(a_hi - t, b_hi + t)
    b = min(highest, max(lowest, base))
    lower = max(t_min, max(a_lo - b, b - b_hi))
    upper = min(t_max, min(a_hi - b, b - b_lo))
    t = min(upper, max(lower, yaw))
    for i, (r, sign) in enumerate(((r0, 1.0), (r1, -1.0), (r2, 1.0), (r3, -1.0))):
        sq = min(hi, max(lo, b + r + sign * t))
        command[i] = math.sqrt(sq) / model[M_SPEED_MAX]
