"""Outer loop: PD position control producing the roll and pitch references (eq. 51-55)."""

from __future__ import annotations

import math

import numpy as np
from link.jit import kernel

from autopilot.control.layout import G_X, G_Y, M_G, M_TILT_MAX, R_POS, R_VEL


@kernel
def position_law(meas: np.ndarray, ref: np.ndarray, g: np.ndarray,
                 model: np.ndarray) -> tuple[float, float]:
    """Roll and pitch references (rad) that produce the PD accelerations of eq. (51)-(52).

    a_x = kp_x (x_d - x) + kd_x (dx_d - dx), likewise a_y (the integral gains are zero, as in
    Table 10-12). The thrust direction of eq. (53)-(54), with the altitude loop holding
    U1 cos(phi) cos(theta) = m g, gives in the heading frame of the current yaw psi
        a_fwd = -g tan(theta),   a_right = g tan(phi) / cos(theta),
    which is inverted exactly: theta_d = atan(-a_fwd / g), phi_d = atan(a_right cos(theta_d) / g).
    (Eq. 55 is its small-angle form.) The horizontal demand is first scaled, keeping its
    direction, to at most g tan(tilt limit), so the commanded tilt never exceeds the limit.
    """
    ax = g[G_X] * (ref[R_POS] - meas[0]) + g[G_X + 1] * (ref[R_VEL] - meas[6])
    ay = g[G_Y] * (ref[R_POS + 1] - meas[1]) + g[G_Y + 1] * (ref[R_VEL + 1] - meas[7])
    grav = model[M_G]
    cap = grav * math.tan(model[M_TILT_MAX])
    norm = math.hypot(ax, ay)
    if norm > cap:
        ax *= cap / norm
        ay *= cap / norm
    cy, sy = math.cos(meas[5]), math.sin(meas[5])
    fwd = cy * ax + sy * ay
    right = -sy * ax + cy * ay
    pitch = math.atan(-fwd / grav)
    roll = math.atan(right * math.cos(pitch) / grav)
    return roll, pitch
