"""Inner loop: what every law shares: the measurement mapping, the loop errors, the model inversion.

Every law maps (measurement, reference, gains, model) to the virtual inputs
``U = (U1 thrust in N, tau_phi, tau_theta, tau_psi in N m)`` and is designed on the model
(15) of the paper, written for this plant's conventions (NED, z down, FRD):

    z_dd     = g - U1 cos(phi) cos(theta) / m
    phi_dd   = a1 theta_d psi_d + tau_phi / Ix,     a1 = (Iy - Iz) / Ix
    theta_dd = a3 phi_d psi_d   + tau_theta / Iy,   a3 = (Iz - Ix) / Iy
    psi_dd   = a5 phi_d theta_d + tau_psi / Iz,     a5 = (Ix - Iy) / Iz

Each law chooses a commanded second derivative ``w`` per loop; ``U1 = m (g - w_z) / (c phi c
theta)`` and ``tau = I (w - cross coupling)`` then invert the model exactly (tilt compensation
included). Errors are ``e = reference - measurement`` and ``de = reference rate - rate``; the yaw
error is wrapped to [-pi, pi). The rotor gyroscopic term is left to the loops as a disturbance.
"""

from __future__ import annotations

import math

import numpy as np
from link.jit import kernel

from autopilot.control.layout import (M_G, M_IX, M_IY, M_IZ, M_MASS, M_TILT_INPUT_SCALE, R_ACC,
                                      R_EUL, R_EUL_ACC, R_EUL_RATE, R_POS, R_VEL)
from link.frames import euler_rates, quat_to_euler, wrap_pi

# loop order inside the laws: altitude, roll, pitch, yaw
MIN_TILT_COS = 0.5


@kernel
def measurement(odom: np.ndarray, out: np.ndarray) -> None:
    """The eq. (13) state from odometry ``[pos NED, vel NED, quat wxyz, body rates FRD]``."""
    roll, pitch, yaw = quat_to_euler(odom[6:10])
    droll, dpitch, dyaw = euler_rates(roll, pitch, odom[10], odom[11], odom[12])
    out[0], out[1], out[2] = odom[0], odom[1], odom[2]
    out[3], out[4], out[5] = roll, pitch, yaw
    out[6], out[7], out[8] = odom[3], odom[4], odom[5]
    out[9], out[10], out[11] = droll, dpitch, dyaw


@kernel
def loop_errors(meas: np.ndarray, ref: np.ndarray, e: np.ndarray, de: np.ndarray,
                acc_ref: np.ndarray, angle_scale: float) -> None:
    """Errors, error rates and reference accelerations of the altitude, roll, pitch, yaw loops.

    The angle errors and their rates are multiplied by ``angle_scale`` (1: radians; 180/pi:
    the ``law_angle_unit`` reading ``deg``)."""
    e[0] = ref[R_POS + 2] - meas[2]
    de[0] = ref[R_VEL + 2] - meas[8]
    acc_ref[0] = ref[R_ACC + 2]
    for i in range(3):
        e[1 + i] = ref[R_EUL + i] - meas[3 + i]
        de[1 + i] = angle_scale * (ref[R_EUL_RATE + i] - meas[9 + i])
        acc_ref[1 + i] = ref[R_EUL_ACC + i]
    e[3] = wrap_pi(e[3])
    for i in range(1, 4):
        e[i] *= angle_scale


@kernel
def invert_model(meas: np.ndarray, w: np.ndarray, model: np.ndarray, out: np.ndarray) -> None:
    """Virtual inputs U that produce the commanded accelerations ``w`` (z, phi, theta, psi).

    ``out[i]`` depends on ``w[i]`` alone, so ``out`` may be ``w`` itself. With the printed
    input factors (``model[M_TILT_INPUT_SCALE]`` = 1/l) the roll and pitch torques are those of
    eq. (31)-(32) and (48)-(49), (w - coupling) / b with b1 = l/Ix, b2 = l/Iy: 1/l times the
    exact inversion.
    """
    ix, iy, iz = model[M_IX], model[M_IY], model[M_IZ]
    tilt = max(MIN_TILT_COS, math.cos(meas[3]) * math.cos(meas[4]))
    dphi, dtheta, dpsi = meas[9], meas[10], meas[11]
    out[0] = model[M_MASS] * (model[M_G] - w[0]) / tilt
    scale = model[M_TILT_INPUT_SCALE]
    out[1] = scale * ix * (w[1] - (iy - iz) / ix * dtheta * dpsi)
    out[2] = scale * iy * (w[2] - (iz - ix) / iy * dphi * dpsi)
    out[3] = iz * (w[3] - (ix - iy) / iz * dphi * dtheta)
