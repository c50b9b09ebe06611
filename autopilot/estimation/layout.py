"""Layouts of the estimator's packed arrays: inputs ``I_*``, parameters ``K_*``, the per-vehicle
memory ``M_*``, the status ``ST_*`` and the error state ``X_*``.

Inputs (one row per vehicle and computed control tick, float64): the IMU reading (its stamp in
s, gyro rad/s and specific force m/s^2, body FRD), and for the barometer, magnetometer and GPS a
"new" flag (1.0 when a reading arrived at this tick) followed by the reading: pressure altitude
AMSL m; field in gauss, body FRD; GPS position NED m relative to the autopilot's origin,
velocity NED m/s and the receiver's 1-sigma accuracies eph m, epv m, speed m/s.

Error state (15, indices ``X_*``): attitude error theta (rad, earth NED: the true attitude is
Exp(theta) q, EKF2's convention), velocity (m/s NED), position (m NED), gyro bias (rad/s FRD),
accel bias (m/s^2 FRD).

Memory (one row per vehicle, ``M_COUNT`` floats): the horizon's nominal state and covariance,
the output predictor, timers, flags, counters, the last innovations and the ring buffers: the
IMU ring (``IMU_CAP`` prediction periods, each with the output predictor's state after it, ``R_*`` within
an entry) and one ring per aiding sensor (``GPS_CAP``, ``BARO_CAP``, ``MAG_CAP`` entries, ``G_*``,
``B_*``, ``MG_*`` within an entry). A ring holds ``head`` (index of its oldest entry) and
``count``; the entries follow.

Status (``ST_COUNT`` floats per vehicle, rewritten every call): ESTIMATOR_STATUS-like fields.
``ST_FLAGS`` is MAVLink's ESTIMATOR_STATUS_FLAGS bitmask (``FLAG_*``), ``ST_UPDATED`` says which
measurement kinds reached the horizon during this call (``UPD_*`` bits), the counts grow from
the first call on.
"""

from __future__ import annotations

# --- inputs -----------------------------------------------------------------------------------
I_TIME_S = 0
I_GYRO = 1
I_ACCEL = 4
I_BARO_NEW = 7
I_BARO_ALT_M = 8
I_MAG_NEW = 9
I_MAG = 10
I_GPS_NEW = 13
I_GPS_POS = 14
I_GPS_VEL = 17
I_GPS_EPH_M = 20
I_GPS_EPV_M = 21
I_GPS_SACC_M_S = 22
I_COUNT = 23

# --- packed parameters (SI units: s, rad) ------------------------------------------------------
(K_GYR_NOISE, K_ACC_NOISE, K_GYR_B_NOISE, K_ACC_B_NOISE, K_GPS_P_NOISE, K_GPS_V_NOISE,
 K_BARO_NOISE, K_HEAD_NOISE, K_GPS_P_GATE, K_GPS_V_GATE, K_BARO_GATE, K_HDG_GATE,
 K_GPS_DELAY_S, K_BARO_DELAY_S, K_MAG_DELAY_S, K_HORIZON_S, K_NOAID_TOUT_S, K_TAU_VEL_S,
 K_TAU_POS_S, K_ANGERR_INIT, K_GBIAS_INIT, K_ABIAS_INIT, K_MAG_DECL_RAD, K_GRAVITY,
 K_PREDICT_S, K_COUNT) = range(26)

# --- error state ------------------------------------------------------------------------------
X_THETA, X_VEL, X_POS, X_GBIAS, X_ABIAS, N_ERR = 0, 3, 6, 9, 12, 15

# --- ring buffers -----------------------------------------------------------------------------
IMU_CAP = 320  # 300 ms of predictions at 1 kHz (EKF2_*_DELAY's and EKF2_PREDICT_US's extremes)
GPS_CAP = 8    # 8 Hz for 300 ms is 3 readings in flight
BARO_CAP = 32  # 100 Hz for 300 ms is 30
MAG_CAP = 32
# one IMU ring entry (one prediction period, ``downsample``): stamp of its last reading, its
# length, the sum of its readings' squared intervals, mean gyro and accel, then the output
# predictor's state after it (quaternion, and velocity and position less the output's running
# corrections)
R_T, R_DT, R_DT2, R_GYRO, R_ACCEL, R_Q, R_V, R_P, R_STRIDE = 0, 1, 2, 3, 6, 9, 13, 16, 19
# one GPS entry: measurement time, position NED, velocity NED, eph, epv, speed accuracy
G_T, G_POS, G_VEL, G_EPH, G_EPV, G_SACC, G_STRIDE = 0, 1, 4, 7, 8, 9, 10
B_T, B_ALT, B_STRIDE = 0, 1, 2          # baro: measurement time, pressure altitude
MG_T, MG_FIELD, MG_STRIDE = 0, 1, 4     # mag: measurement time, field (body FRD)


def _block(start: int, *sizes: int) -> tuple[int, ...]:
    """The offsets of consecutive blocks of ``sizes`` from ``start``, then the end."""
    out = [start]
    for size in sizes:
        out.append(out[-1] + size)
    return tuple(out)


# --- memory -----------------------------------------------------------------------------------
# scalars: initialised flag (0 until the first call), last IMU stamp, horizon time, averaged
# IMU and horizon-step intervals, baro height offset (m: -p_D = baro_alt - offset) and the
# number of readings averaged into it, alignment and initialisation flags, times of the last
# fusions (s, on the horizon's clock), the accumulated counters, this call's measurements
(M_INITIALISED, M_T_IMU, M_T_HORIZON, M_DT_IMU_AVG, M_DT_HOR_AVG, M_BARO_OFFSET,
 M_BARO_SAMPLES, M_TILT_ALIGNED, M_YAW_ALIGNED, M_GPS_INIT, M_BARO_INIT, M_HGT_FROM_GPS,
 M_T_HOR_AID, M_T_GPS_POS_FUSED, M_T_GPS_VEL_FUSED, M_T_BARO_FUSED, M_T_MAG_FUSED,
 M_N_VEL_FUSED, M_N_VEL_REJECTED, M_N_POS_FUSED, M_N_POS_REJECTED, M_N_BARO_FUSED,
 M_N_BARO_REJECTED, M_N_MAG_FUSED, M_N_MAG_REJECTED, M_N_POS_RESETS, M_N_VEL_RESETS,
 M_N_HGT_RESETS, M_N_YAW_RESETS, M_N_IMU_GAPS, M_N_DROPPED, M_UPDATED) = range(32)
# the horizon's nominal state: quaternion (w, x, y, z) body -> NED, velocity, position,
# gyro bias, accel bias
M_Q, M_V, M_P, M_BG, M_BA, M_COV = _block(32, 4, 3, 3, 3, 3)
# covariance (15 x 15, row-major), then the gating test ratios innov^2 / (gate^2 S) of the last
# measurement of each kind, the innovations (predicted - measured) and their variances S
(_, M_TR_VEL, M_TR_POS, M_TR_BARO, M_TR_MAG, M_INNOV_VEL, M_INNOV_POS, M_INNOV_BARO,
 M_INNOV_MAG, M_IVAR_VEL, M_IVAR_POS, M_IVAR_BARO, M_IVAR_MAG, _OUT) = _block(
    M_COV, N_ERR * N_ERR, 3, 2, 1, 1, 3, 2, 1, 1, 3, 2, 1, 1)
# output predictor: state at the current time (quaternion, velocity, position), the running
# corrections the IMU ring's stored velocities and positions lack, the delta-angle correction
# per IMU reading, the error integrals; the down-sampler's period so far (rotation quaternion,
# delta velocity in the body frame at its last reading, length, sum of squared intervals); the
# scalar updates' scratch (2 N_ERR: no allocation per call); then the rings
(M_OUT_Q, M_OUT_V, M_OUT_P, M_OUT_OFF_V, M_OUT_OFF_P, M_OUT_DANG, M_OUT_VEL_INT, M_OUT_POS_INT,
 M_DS_Q, M_DS_DV, M_DS_DT, M_DS_DT2, M_SCRATCH,
 M_IMU_HEAD, M_IMU_COUNT, M_IMU_RING, M_GPS_HEAD, M_GPS_COUNT, M_GPS_RING,
 M_BARO_HEAD, M_BARO_COUNT, M_BARO_RING, M_MAG_HEAD, M_MAG_COUNT, M_MAG_RING, M_COUNT) = _block(
    _OUT, 4, 3, 3, 3, 3, 3, 3, 3, 4, 3, 1, 1, 2 * N_ERR, 1, 1, IMU_CAP * R_STRIDE, 1, 1,
    GPS_CAP * G_STRIDE, 1, 1, BARO_CAP * B_STRIDE, 1, 1, MAG_CAP * MG_STRIDE)

# --- status -----------------------------------------------------------------------------------
(ST_FLAGS, ST_ALIGNED, ST_TILT_ALIGNED, ST_YAW_ALIGNED, ST_POS_HORIZ_VALID, ST_POS_VERT_VALID,
 ST_VEL_TEST_RATIO, ST_POS_TEST_RATIO, ST_HGT_TEST_RATIO, ST_MAG_TEST_RATIO,
 ST_POS_HORIZ_ACCURACY, ST_POS_VERT_ACCURACY, ST_TIME_HORIZ_AID_S, ST_HORIZON_TIME_S,
 ST_N_VEL_FUSED, ST_N_VEL_REJECTED, ST_N_POS_FUSED, ST_N_POS_REJECTED, ST_N_BARO_FUSED,
 ST_N_BARO_REJECTED, ST_N_MAG_FUSED, ST_N_MAG_REJECTED, ST_N_POS_RESETS, ST_N_VEL_RESETS,
 ST_N_HGT_RESETS, ST_N_YAW_RESETS, ST_N_IMU_GAPS, ST_N_DROPPED, ST_UPDATED) = range(29)
ST_INNOV_VEL, ST_INNOV_POS, ST_INNOV_BARO, ST_INNOV_MAG = 29, 32, 34, 35
ST_IVAR_VEL, ST_IVAR_POS, ST_IVAR_BARO, ST_IVAR_MAG = 36, 39, 41, 42
ST_COUNT = 43

# MAVLink ESTIMATOR_STATUS_FLAGS (common.xml)
FLAG_ATTITUDE = 1
FLAG_VELOCITY_HORIZ = 2
FLAG_VELOCITY_VERT = 4
FLAG_POS_HORIZ_REL = 8
FLAG_POS_HORIZ_ABS = 16
FLAG_POS_VERT_ABS = 32
FLAG_POS_VERT_AGL = 64
FLAG_CONST_POS_MODE = 128
FLAG_PRED_POS_HORIZ_REL = 256
FLAG_PRED_POS_HORIZ_ABS = 512
FLAG_GPS_GLITCH = 1024
FLAG_ACCEL_ERROR = 2048

# bits of ST_UPDATED: which measurements reached the horizon (fused or rejected) this call
UPD_GPS_VEL, UPD_GPS_POS, UPD_BARO, UPD_MAG = 1, 2, 4, 8

# estimate (the plant's ODOMETRY layout): position, velocity, quaternion, body rates
E_POS, E_VEL, E_QUAT, E_RATE, E_COUNT = 0, 3, 6, 10, 13
