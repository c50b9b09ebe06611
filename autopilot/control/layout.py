"""Layouts of the packed arrays the compiled laws read: vehicle model, measurement, reference.

The vehicle model (``autopilot.model``) with the limits of the running options is packed by
``pack_model`` (indices ``M_*``). ``M_SATURATE`` holds the saturation reading and the mixer in
one flag: ``SATURATE_THRUST`` (no clipping), ``SATURATE_PRIORITY`` or ``SATURATE_AIRMODE``
(airframe limits with the ``priority`` or ``airmode`` mixer of ``autopilot.control.mixer``).

Measurement: the paper's state vector of eq. (13), ``[x y z phi theta psi  dx dy dz  dphi
dtheta dpsi]`` (NED, m, m/s, ZYX Euler angles in rad and their rates in rad/s).

Reference (18 values): position (3), velocity (3), acceleration (3), Euler angles (3), Euler
rates (3), Euler accelerations (3). With position control on, the outer loop overwrites the
roll and pitch references (and their derivatives with zero).

Gains (18 values, ``G_*``, built by ``gains.pack_gains``): the two tuned gains of each loop in
the order altitude, roll, pitch, yaw, x, y; then the extra setting of each loop (same order;
SMC's boundary width, the position loops' integral gain, 0 for loops without one).
Outer-loop state (``O_*``, per vehicle): what the position loop holds between its ticks.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.control.options import Options
from autopilot.model import VehicleModel

(M_MASS, M_G, M_IX, M_IY, M_IZ, M_ARM, M_CT, M_CD, M_SPEED_MIN, M_SPEED_MAX, M_ATT_SCALE,
 M_SATURATE, M_TILT_MAX, M_U1_MIN, M_U1_MAX, M_TX_MAX, M_TY_MAX, M_TZ_MAX, M_OUTER_DT,
 M_TILT_STEP_MAX, M_CLIMB_STEP_MAX, M_DESCENT_STEP_MAX, M_INNER_DT, M_Z_ACCEL_MAX,
 M_XY_STEP_MAX, M_XY_ACCEL_MAX, M_ACC_FF, M_TILT_INPUT_SCALE, M_SMC_PRINTED, M_BSC_PRINTED,
 M_ANGLE_SCALE, M_COUNT) = range(32)

# values of model[M_SATURATE]: one flag, so the packed model keeps its size and layout
SATURATE_THRUST, SATURATE_PRIORITY, SATURATE_AIRMODE = 0.0, 1.0, 2.0

N_MEAS = 12
N_REF = 18
R_POS, R_VEL, R_ACC, R_EUL, R_EUL_RATE, R_EUL_ACC = 0, 3, 6, 9, 12, 15

(G_ALT, G_ROLL, G_PITCH, G_YAW, G_X, G_Y) = (0, 2, 4, 6, 8, 10)
G_EXTRA = 12
G_BOUNDARY = G_EXTRA  # SMC's name for its loops' extra setting
G_X_KI, G_Y_KI = G_EXTRA + 4, G_EXTRA + 5  # the position loops' extra setting: integral gain
G_COUNT = 18
# the state held per vehicle between ticks: the outer loop's roll and pitch setpoints (rad)
# and the integrals of the x and y position errors (m s); the rate-limited altitude setpoint
# (NED z, m), its rate (m/s) and whether it holds one yet (0 or 1); the same of the
# speed-limited horizontal setpoint (NED x, y in m, their rates in m/s, held 0 or 1)
(O_ROLL_SP, O_PITCH_SP, O_INT_X, O_INT_Y, O_Z_SP, O_VZ_SP, O_Z_HELD, O_X_SP, O_Y_SP, O_VX_SP,
 O_VY_SP, O_XY_HELD, O_COUNT) = range(13)


def pack_model(model: VehicleModel, options: Options) -> np.ndarray:
    """Model parameters and limits for the compiled laws (layout ``M_*``).

    With ``airframe`` saturation the limits of eq. (17)-(18) are the model's: U1 in
    [thrust_min_n, thrust_max_n], |tau| <= torque_max_nm, and the mixer keeps every rotor in
    [rotor_speed_min_rad_s, rotor_speed_max_rad_s] with the ``mixer`` of the options
    (``M_SATURATE`` = ``SATURATE_PRIORITY`` or ``SATURATE_AIRMODE``). With ``thrust`` saturation
    only U1 is bounded, to [0, max_thrust_to_weight m g], and the mixer option has no effect.
    """
    out = np.zeros(M_COUNT)
    out[M_MASS] = model.mass_kg
    out[M_G] = model.gravity_m_s2
    out[M_IX], out[M_IY], out[M_IZ] = model.inertia_kg_m2
    out[M_ARM] = model.arm_length_m
    out[M_CT] = model.thrust_coeff_n_s2
    out[M_CD] = model.drag_coeff_nm_s2
    out[M_SPEED_MIN], out[M_SPEED_MAX] = model.rotor_speed_min_rad_s, model.rotor_speed_max_rad_s
    out[M_ATT_SCALE] = 1.0 if options.attitude_input == "torque" else model.arm_length_m
    if options.saturation == "thrust":
        out[M_SATURATE] = SATURATE_THRUST
    else:
        out[M_SATURATE] = SATURATE_AIRMODE if options.mixer == "airmode" else SATURATE_PRIORITY
    out[M_TILT_MAX] = math.radians(options.tilt_limit_deg)
    if options.saturation == "airframe":
        out[M_U1_MIN], out[M_U1_MAX] = model.thrust_min_n, model.thrust_max_n
    else:
        out[M_U1_MAX] = options.max_thrust_to_weight * model.mass_kg * model.gravity_m_s2
    out[M_TX_MAX], out[M_TY_MAX], out[M_TZ_MAX] = model.torque_max_nm
    out[M_OUTER_DT] = 1.0 / options.outer_rate_hz
    # the most the roll or pitch setpoint may change per outer tick, rad (inf: no limit)
    rate = math.radians(options.tilt_rate_limit_deg_s)
    out[M_TILT_STEP_MAX] = rate / options.outer_rate_hz if rate > 0 else math.inf
    # the most the altitude setpoint may rise or sink per inner tick, m (inf: no limit)
    out[M_INNER_DT] = 1.0 / options.inner_rate_hz
    for index, speed in ((M_CLIMB_STEP_MAX, options.climb_rate_max_m_s),
                         (M_DESCENT_STEP_MAX, options.descent_rate_max_m_s)):
        out[index] = speed / options.inner_rate_hz if speed > 0 else math.inf
    accel = options.vertical_accel_max_m_s2
    out[M_Z_ACCEL_MAX] = accel if accel > 0 else math.inf
    # the most the horizontal setpoint may move per outer tick, m, and its acceleration
    speed = options.horizontal_speed_max_m_s
    out[M_XY_STEP_MAX] = speed / options.outer_rate_hz if speed > 0 else math.inf
    accel = options.horizontal_accel_max_m_s2
    out[M_XY_ACCEL_MAX] = accel if accel > 0 else math.inf
    out[M_ACC_FF] = options.acceleration_feedforward
    # the printed b1 = l/Ix, b2 = l/Iy: the roll and pitch torques of the inversion, times 1/l
    exact = options.input_factors == "exact"
    out[M_TILT_INPUT_SCALE] = 1.0 if exact else 1.0 / model.arm_length_m
    out[M_SMC_PRINTED] = 1.0 if options.smc_rate_term == "printed" else 0.0
    out[M_BSC_PRINTED] = 1.0 if options.bsc_second_error == "printed" else 0.0
    out[M_ANGLE_SCALE] = 1.0 if options.law_angle_unit == "rad" else math.degrees(1.0)
    return out
