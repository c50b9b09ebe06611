"""Saturation of the virtual inputs (eq. 17-18) and the mixer that inverts eq. (8)."""

from __future__ import annotations

import math

import numpy as np
from link.jit import kernel

from autopilot.control.layout import (M_ARM, M_CD, M_CT, M_SATURATE, M_SPEED_MAX, M_SPEED_MIN, M_TX_MAX,
                             M_TY_MAX, M_TZ_MAX, M_U1_MAX, M_U1_MIN)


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
    [Omega_min^2, Omega_max^2] by priority: roll/pitch shrink only if their spread alone exceeds
    the range; at the top the collective gives way (less thrust keeps the attitude), at the
    bottom roll/pitch shrink (thrust is never raised to make room); yaw gets what is left. With thrust saturation nothing is
    clipped: a negative square becomes a negative (reversed) speed sign(s) sqrt(|s|), which only
    the ideal actuator can fly. The result is always finite.
    """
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
