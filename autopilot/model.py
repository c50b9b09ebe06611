"""The model the autopilot designs against, and the layouts of its measurement and reference.

The autopilot keeps its own copy of the airframe parameters (by default from the same file as
the plant) so that model mismatch can be studied. Compiled laws read them packed (``M_*``).

Measurement: the paper's state vector of eq. (13), ``[x y z phi theta psi  dx dy dz  dphi
dtheta dpsi]`` (NED, m, m/s, ZYX Euler angles in rad and their rates in rad/s).

Reference (18 values): position (3), velocity (3), acceleration (3), Euler angles (3), Euler
rates (3), Euler accelerations (3). With position control on, the outer loop overwrites the
roll and pitch references (and their derivatives with zero).
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.gains import Options
from plant.airframe import Airframe

(M_MASS, M_G, M_IX, M_IY, M_IZ, M_ARM, M_CT, M_CD, M_SPEED_MIN, M_SPEED_MAX, M_ATT_SCALE,
 M_SATURATE, M_TILT_MAX, M_U1_MIN, M_U1_MAX, M_TX_MAX, M_TY_MAX, M_TZ_MAX, M_COUNT) = range(19)

N_MEAS = 12
N_REF = 18
R_POS, R_VEL, R_ACC, R_EUL, R_EUL_RATE, R_EUL_ACC = 0, 3, 6, 9, 12, 15


def pack_model(airframe: Airframe, options: Options) -> np.ndarray:
    """Model parameters and limits for the compiled laws (layout ``M_*``).

    With airframe saturation, the limits of eq. (17)-(18) follow from the rotor-speed range [Omega_min, Omega_max] of the
    running ESC: U1 in [4 CT Omega_min^2, 4 CT Omega_max^2], |tau_x|, |tau_y| <= l CT
    (Omega_max^2 - Omega_min^2), |tau_z| <= 2 CD (Omega_max^2 - Omega_min^2). With thrust
    saturation only U1 is bounded, to [0, max_thrust_to_weight m g].
    """
    out = np.zeros(M_COUNT)
    out[M_MASS] = airframe.mass_kg
    out[M_G] = airframe.gravity_m_s2
    out[M_IX], out[M_IY], out[M_IZ] = airframe.inertia_kg_m2
    out[M_ARM] = airframe.arm_length_m
    out[M_CT] = ct = airframe.thrust_coeff_n_s2
    out[M_CD] = cd = airframe.drag_coeff_nm_s2
    lo, hi = airframe.motor.speed_min_rad_s, airframe.motor.speed_max_rad_s
    out[M_SPEED_MIN], out[M_SPEED_MAX] = lo, hi
    out[M_ATT_SCALE] = 1.0 if options.attitude_input == "torque" else airframe.arm_length_m
    out[M_SATURATE] = 1.0 if options.saturation == "airframe" else 0.0
    out[M_TILT_MAX] = math.radians(options.tilt_limit_deg)
    span = hi ** 2 - lo ** 2
    if options.saturation == "airframe":
        out[M_U1_MIN], out[M_U1_MAX] = 4 * ct * lo ** 2, 4 * ct * hi ** 2
    else:
        out[M_U1_MAX] = options.max_thrust_to_weight * airframe.mass_kg * airframe.gravity_m_s2
    out[M_TX_MAX] = out[M_TY_MAX] = airframe.arm_length_m * ct * span
    out[M_TZ_MAX] = 2 * cd * span
    return out
