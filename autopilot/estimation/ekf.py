"""One estimator tick for a batch of vehicles: PX4 EKF2's design as a compiled kernel.

Per vehicle and call (one IMU reading per call):

1. The first call initialises from its own readings (``initialise``), never from the truth:
   tilt from the accelerometer, yaw from the magnetometer (tilt-compensated, with
   EKF2_MAG_DECL) if it has one, position and velocity from the GPS if it has one (the reading
   was taken EKF2_GPS_DELAY earlier: p = p_gps + v_gps delay), the baro offset from the baro if
   it has one (refined by the mean of the first baro readings, ``aiding.BARO_INIT_SAMPLES``).
   Without a GPS, position and velocity start at 0 with EKF2's initial variances
   and the first GPS at the horizon resets them; without a magnetometer the yaw starts at 0 and
   the first reading at the horizon aligns it (GPS fusion waits for that). The estimate of the
   first call is this initial state.
2. Later calls buffer the new baro, magnetometer and GPS readings with their measurement times
   (arrival - EKF2_*_DELAY; a reading older than the horizon is dropped), propagate the output
   predictor with the IMU reading and add it to the prediction period (``downsample``: EKF2's
   down-sampler, EKF2_PREDICT_US), a complete period going onto the IMU ring, then advance the
   horizon over every period that ends at or before t_now - max(EKF2_*_DELAY)
   (``horizon_step``: predict, fuse the due magnetometer, GPS and baro readings, correct the
   output predictor). The IMU interval is the difference of the stamps; a repeated or older
   stamp propagates nothing, an interval over ``DT_MAX_S`` is clamped (and counted in
   ``ST_N_IMU_GAPS``).
3. The estimate is the output predictor's state at the reading's time (the plant's ODOMETRY
   layout, ``layout.E_*``), body rates = gyro - gyro bias; the status is rewritten.

The horizon's state and covariance (``horizon_state``, ``covariance``, ``horizon_time``) are the
filter's own, at ``ST_HORIZON_TIME_S``: NEES tests compare them with the truth at that time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from autopilot.estimation.aiding import control_baro, control_gps, control_mag
from autopilot.estimation.buffers import ring_drop_oldest, ring_due, ring_entry, ring_push
from autopilot.estimation.downsample import accumulate, period_means, start_period
from autopilot.estimation.fusion import reset_yaw
from autopilot.estimation.layout import (
    B_ALT,
    B_STRIDE,
    B_T,
    BARO_CAP,
    E_COUNT,
    G_EPH,
    G_EPV,
    G_POS,
    G_SACC,
    G_STRIDE,
    G_T,
    G_VEL,
    GPS_CAP,
    I_ACCEL,
    I_BARO_ALT_M,
    I_BARO_NEW,
    I_GPS_EPH_M,
    I_GPS_EPV_M,
    I_GPS_NEW,
    I_GPS_POS,
    I_GPS_SACC_M_S,
    I_GPS_VEL,
    I_GYRO,
    I_MAG,
    I_MAG_NEW,
    I_TIME_S,
    IMU_CAP,
    K_ABIAS_INIT,
    K_ANGERR_INIT,
    K_BARO_DELAY_S,
    K_BARO_NOISE,
    K_GBIAS_INIT,
    K_GPS_DELAY_S,
    K_GPS_P_NOISE,
    K_GPS_V_NOISE,
    K_GRAVITY,
    K_HEAD_NOISE,
    K_HORIZON_S,
    K_MAG_DECL_RAD,
    K_MAG_DELAY_S,
    K_PREDICT_S,
    M_BA,
    M_BARO_HEAD,
    M_BARO_INIT,
    M_BARO_OFFSET,
    M_BARO_SAMPLES,
    M_BG,
    M_COUNT,
    M_COV,
    M_DS_Q,
    M_DT_HOR_AVG,
    M_DT_IMU_AVG,
    M_GPS_HEAD,
    M_GPS_INIT,
    M_HGT_FROM_GPS,
    M_IMU_COUNT,
    M_IMU_HEAD,
    M_IMU_RING,
    M_INITIALISED,
    M_MAG_HEAD,
    M_N_DROPPED,
    M_N_IMU_GAPS,
    M_OUT_P,
    M_OUT_Q,
    M_OUT_V,
    M_P,
    M_Q,
    M_SCRATCH,
    M_T_BARO_FUSED,
    M_T_GPS_POS_FUSED,
    M_T_GPS_VEL_FUSED,
    M_T_HOR_AID,
    M_T_HORIZON,
    M_T_IMU,
    M_T_MAG_FUSED,
    M_TILT_ALIGNED,
    M_UPDATED,
    M_V,
    M_YAW_ALIGNED,
    MAG_CAP,
    MG_FIELD,
    MG_STRIDE,
    MG_T,
    N_ERR,
    R_ACCEL,
    R_DT,
    R_DT2,
    R_GYRO,
    R_STRIDE,
    R_T,
    X_ABIAS,
    X_GBIAS,
    X_POS,
    X_THETA,
    X_VEL,
)
from autopilot.estimation.output import correct_output, propagate_output, store_output
from autopilot.estimation.predict import fix_covariance, predict
from autopilot.estimation.rotation import dcm, tilt_quat
from autopilot.estimation.status import write_status
from link.jit import kernel

DT_MAX_S = 0.1     # the longest IMU interval integrated as it is, s
TIME_EPS_S = 1e-7  # stamps are whole microseconds: closer than this is the same time


@kernel
def _averaged(avg: float, dt: float) -> float:
    """EKF2's interval average 0.8 avg + 0.2 dt with dt in [1e-4, 0.03] s (the first: dt)."""
    dt = min(max(dt, 1e-4), 0.03)
    return dt if avg == 0.0 else 0.8 * avg + 0.2 * dt


@kernel
def initialise(m: np.ndarray, row: np.ndarray, params: np.ndarray) -> None:
    """Initialise memory row ``m`` from the first input row (see the module docstring).

    Covariance: tilt EKF2_ANGERR_INIT^2, yaw 1 rad^2 until aligned; velocity and position the
    GPS's variances (EKF2's, also without a GPS), height EKF2_BARO_NOISE^2, biases
    EKF2_GBIAS_INIT^2, EKF2_ABIAS_INIT^2. The tilt taken from the accelerometer carries its bias
    b_a: theta_N = (R b_a)_E / g, theta_E = -(R b_a)_N / g, so the tilt and accel-bias errors
    start correlated (EKF2 starts them uncorrelated), scaled down if needed to keep P definite.
    The yaw alignment (``fusion.reset_yaw``) then sets the yaw's row."""
    t0 = row[I_TIME_S]
    q = tilt_quat(row[I_ACCEL], row[I_ACCEL + 1], row[I_ACCEL + 2])
    for k in range(4):
        m[M_Q + k] = q[k]
    for k in range(M_V, M_COV + N_ERR * N_ERR):
        m[k] = 0.0
    P = m[M_COV:M_COV + N_ERR * N_ERR].reshape((N_ERR, N_ERR))
    tilt, sb, g = params[K_ANGERR_INIT], params[K_ABIAS_INIT], params[K_GRAVITY]
    P[X_THETA, X_THETA], P[X_THETA + 1, X_THETA + 1] = tilt * tilt, tilt * tilt
    P[X_THETA + 2, X_THETA + 2] = 1.0  # unknown yaw: the cap of its variance
    vel = max(params[K_GPS_V_NOISE], 0.01)
    pos = max(params[K_GPS_P_NOISE], 0.01)
    if row[I_GPS_NEW] > 0.5:
        vel = max(vel, row[I_GPS_SACC_M_S])
        pos = max(pos, row[I_GPS_EPH_M])
        for k in range(3):
            m[M_V + k] = row[I_GPS_VEL + k]
            m[M_P + k] = row[I_GPS_POS + k] + row[I_GPS_VEL + k] * params[K_GPS_DELAY_S]
        m[M_GPS_INIT], m[M_HGT_FROM_GPS] = 1.0, 1.0
        m[M_T_HOR_AID], m[M_T_GPS_POS_FUSED], m[M_T_GPS_VEL_FUSED] = t0, t0, t0
    for k in range(3):
        P[X_VEL + k, X_VEL + k] = vel * vel * (2.25 if k == 2 else 1.0)
        P[X_GBIAS + k, X_GBIAS + k] = params[K_GBIAS_INIT] ** 2
        P[X_ABIAS + k, X_ABIAS + k] = sb * sb
    P[X_POS, X_POS], P[X_POS + 1, X_POS + 1] = pos * pos, pos * pos
    P[X_POS + 2, X_POS + 2] = max(params[K_BARO_NOISE], 0.01) ** 2
    if sb > 0.0 and tilt > 0.0:
        rho = min(1.0, 0.9 * tilt * g / sb)
        r = dcm(q[0], q[1], q[2], q[3])
        for j in range(3):
            P[X_THETA, X_ABIAS + j] = rho * sb * sb * r[3 + j] / g
            P[X_THETA + 1, X_ABIAS + j] = -rho * sb * sb * r[j] / g
            P[X_ABIAS + j, X_THETA] = P[X_THETA, X_ABIAS + j]
            P[X_ABIAS + j, X_THETA + 1] = P[X_THETA + 1, X_ABIAS + j]
    m[M_TILT_ALIGNED] = 1.0
    if row[I_MAG_NEW] > 0.5:
        done, _ = reset_yaw(m, row[I_MAG], row[I_MAG + 1], row[I_MAG + 2],
                            params[K_MAG_DECL_RAD], params[K_HEAD_NOISE] ** 2)
        if done:
            m[M_YAW_ALIGNED] = 1.0
            m[M_T_MAG_FUSED] = t0
    if row[I_BARO_NEW] > 0.5:
        m[M_BARO_OFFSET] = row[I_BARO_ALT_M] + m[M_P + 2]
        m[M_BARO_SAMPLES] = 1.0
        m[M_BARO_INIT] = 1.0
        m[M_T_BARO_FUSED] = t0
    fix_covariance(P)
    m[M_T_IMU], m[M_T_HORIZON] = t0, t0
    for k in range(4):
        m[M_OUT_Q + k] = m[M_Q + k]
    for k in range(3):
        m[M_OUT_V + k], m[M_OUT_P + k] = m[M_V + k], m[M_P + k]
    for base in (M_IMU_HEAD, M_GPS_HEAD, M_BARO_HEAD, M_MAG_HEAD):
        m[base], m[base + 1] = 0.0, 0.0
    start_period(m)
    m[M_INITIALISED] = 1.0


@kernel
def buffer_readings(m: np.ndarray, row: np.ndarray, params: np.ndarray) -> None:
    """Push this row's new baro, magnetometer and GPS readings onto their rings, stamped with
    their measurement time (arrival - delay); one older than the horizon is dropped (counted in
    ``M_N_DROPPED``, as is a reading overwritten in a full ring)."""
    t = row[I_TIME_S]
    oldest = m[M_T_HORIZON] - TIME_EPS_S
    if row[I_BARO_NEW] > 0.5:
        tm = t - params[K_BARO_DELAY_S]
        b = stamped_entry(m, tm, oldest, M_BARO_HEAD, BARO_CAP, B_STRIDE)
        if b >= 0:
            m[b + B_T], m[b + B_ALT] = tm, row[I_BARO_ALT_M]
    if row[I_MAG_NEW] > 0.5:
        tm = t - params[K_MAG_DELAY_S]
        e = stamped_entry(m, tm, oldest, M_MAG_HEAD, MAG_CAP, MG_STRIDE)
        if e >= 0:
            m[e + MG_T] = tm
            for k in range(3):
                m[e + MG_FIELD + k] = row[I_MAG + k]
    if row[I_GPS_NEW] > 0.5:
        tm = t - params[K_GPS_DELAY_S]
        g = stamped_entry(m, tm, oldest, M_GPS_HEAD, GPS_CAP, G_STRIDE)
        if g >= 0:
            m[g + G_T] = tm
            for k in range(3):
                m[g + G_POS + k] = row[I_GPS_POS + k]
                m[g + G_VEL + k] = row[I_GPS_VEL + k]
            m[g + G_EPH], m[g + G_EPV], m[g + G_SACC] = (
                row[I_GPS_EPH_M], row[I_GPS_EPV_M], row[I_GPS_SACC_M_S])


@kernel
def stamped_entry(m: np.ndarray, tm: float, oldest: float, head: int, cap: int,
                  stride: int) -> int:
    """The ring entry (``buffers.ring_push``) for a reading measured at ``tm``, or -1 when it
    is older than the horizon (``oldest``) and dropped; a drop or an overwrite in a full ring
    counts in ``M_N_DROPPED``."""
    if tm < oldest:
        m[M_N_DROPPED] += 1.0
        return -1
    entry, dropped = ring_push(m, head, cap, stride)
    m[M_N_DROPPED] += 1.0 if dropped else 0.0
    return entry


@kernel
def horizon_step(m: np.ndarray, params: np.ndarray) -> None:
    """Advance the horizon over the oldest prediction period of the IMU ring: predict, fuse the
    magnetometer, GPS and baro readings now due (EKF2's order), correct the output predictor
    with the output state stored with that period, and drop it from the ring."""
    scratch = m[M_SCRATCH:M_SCRATCH + 2 * N_ERR]  # the scalar updates' (see ``layout``)
    head = int(m[M_IMU_HEAD])
    e = M_IMU_RING + R_STRIDE * head
    t_h = m[e + R_T]
    m[M_DT_HOR_AVG] = _averaged(m[M_DT_HOR_AVG], t_h - m[M_T_HORIZON])
    predict(m, (m[e + R_GYRO], m[e + R_GYRO + 1], m[e + R_GYRO + 2]),
            (m[e + R_ACCEL], m[e + R_ACCEL + 1], m[e + R_ACCEL + 2]), m[e + R_DT],
            m[e + R_DT2], params)
    m[M_T_HORIZON] = t_h
    due = t_h + TIME_EPS_S
    mag = ring_due(m, M_MAG_HEAD, MAG_CAP, MG_STRIDE, due)
    if mag >= 0:
        control_mag(m, mag, params, scratch)
    gps = ring_due(m, M_GPS_HEAD, GPS_CAP, G_STRIDE, due)
    if gps >= 0:
        control_gps(m, gps, params, scratch)
    baro = ring_due(m, M_BARO_HEAD, BARO_CAP, B_STRIDE, due)
    if baro >= 0:
        control_baro(m, baro, params, scratch)
    if mag >= 0 or gps >= 0 or baro >= 0:
        fix_covariance(m[M_COV:M_COV + N_ERR * N_ERR].reshape((N_ERR, N_ERR)))
    correct_output(m, head, params)
    ring_drop_oldest(m, M_IMU_HEAD, IMU_CAP, 1)


@kernel
def imu_step(m: np.ndarray, row: np.ndarray, params: np.ndarray) -> None:
    """One later call for one vehicle: buffer the aiding readings, propagate the output with the
    IMU reading, add it to the prediction period (pushed when complete, ``downsample``), and
    advance the horizon to t_now - max delay."""
    buffer_readings(m, row, params)
    t = row[I_TIME_S]
    dt = t - m[M_T_IMU]
    if not dt > 0.0:
        return
    if dt > DT_MAX_S:
        dt = DT_MAX_S
        m[M_N_IMU_GAPS] += 1.0
    m[M_T_IMU] = t
    m[M_DT_IMU_AVG] = _averaged(m[M_DT_IMU_AVG], dt)
    gyro = (row[I_GYRO], row[I_GYRO + 1], row[I_GYRO + 2])
    accel = (row[I_ACCEL], row[I_ACCEL + 1], row[I_ACCEL + 2])
    propagate_output(m, gyro, accel, dt, params)
    if accumulate(m, gyro, accel, dt, params[K_PREDICT_S]):
        if int(m[M_IMU_COUNT]) == IMU_CAP:  # the ring is full: the horizon must move now
            horizon_step(m, params)
        e, _ = ring_push(m, M_IMU_HEAD, IMU_CAP, R_STRIDE)
        mean_gyro, mean_accel, period, period2 = period_means(m)
        m[e + R_T], m[e + R_DT], m[e + R_DT2] = t, period, period2
        for k in range(3):
            m[e + R_GYRO + k], m[e + R_ACCEL + k] = mean_gyro[k], mean_accel[k]
        store_output(m, (e - M_IMU_RING) // R_STRIDE)
        start_period(m)
    horizon = t - params[K_HORIZON_S] + TIME_EPS_S
    while (int(m[M_IMU_COUNT]) > 0
           and m[ring_entry(m, M_IMU_HEAD, IMU_CAP, R_STRIDE, 0)] <= horizon):
        horizon_step(m, params)


@kernel
def write_estimate(m: np.ndarray, row: np.ndarray, out: np.ndarray) -> None:
    """The output predictor's position, velocity, quaternion and the body rates gyro - bias."""
    for k in range(3):
        out[k] = m[M_OUT_P + k]
        out[3 + k] = m[M_OUT_V + k]
        out[10 + k] = row[I_GYRO + k] - m[M_BG + k]
    for k in range(4):
        out[6 + k] = m[M_OUT_Q + k]


@kernel
def ekf_tick(inputs: np.ndarray, params: np.ndarray, memory: np.ndarray, estimate: np.ndarray,
             status: np.ndarray | None) -> None:
    """One estimator call for every vehicle: ``inputs`` (n, I_COUNT) -> ``estimate`` (n, 13:
    position NED m, velocity NED m/s, quaternion wxyz body -> NED, body rates rad/s, at the
    reading's time) and ``status`` (n, ST_COUNT; None writes none), updating ``memory``
    (n, M_COUNT) in place; ``params`` (K_COUNT,) from ``pack_ekf_params``. See the module
    docstring."""
    for n in range(inputs.shape[0]):
        m = memory[n]
        row = inputs[n]
        m[M_UPDATED] = 0.0
        if m[M_INITIALISED] == 0.0:
            initialise(m, row, params)
        else:
            imu_step(m, row, params)
        write_estimate(m, row, estimate[n])
        if status is not None:
            write_status(m, params, status[n])


def new_memory(n_vehicles: int) -> np.ndarray:
    """Memory for ``n_vehicles`` filters, not initialised (the first call initialises): zeros,
    with identity quaternions."""
    memory = np.zeros((n_vehicles, M_COUNT))
    memory[:, [M_Q, M_OUT_Q, M_DS_Q]] = 1.0
    return memory


def new_estimate(n_vehicles: int) -> np.ndarray:
    """An estimate array for ``n_vehicles`` (n, 13), NaN until the first call."""
    return np.full((n_vehicles, E_COUNT), np.nan)


@dataclass(frozen=True)
class HorizonState:
    """The filter's own state at the horizon: time s, quaternion wxyz body -> NED, velocity NED
    m/s, position NED m, gyro bias rad/s, accel bias m/s^2 (copies), and the baro offset m
    (the height frame: -p_D = baro altitude - offset; its error is not a state)."""

    time_s: float
    q: np.ndarray
    v: np.ndarray
    p: np.ndarray
    gyro_bias: np.ndarray
    accel_bias: np.ndarray
    baro_offset_m: float


def horizon_state(memory_row: np.ndarray) -> HorizonState:
    """The nominal state at the horizon of one vehicle's memory row."""
    return HorizonState(float(memory_row[M_T_HORIZON]), memory_row[M_Q:M_Q + 4].copy(),
                        memory_row[M_V:M_V + 3].copy(), memory_row[M_P:M_P + 3].copy(),
                        memory_row[M_BG:M_BG + 3].copy(), memory_row[M_BA:M_BA + 3].copy(),
                        float(memory_row[M_BARO_OFFSET]))


def covariance(memory_row: np.ndarray) -> np.ndarray:
    """The error covariance at the horizon (15 x 15 view into the memory row, layout ``X_*``)."""
    return memory_row[M_COV:M_COV + N_ERR * N_ERR].reshape(N_ERR, N_ERR)


def horizon_time(memory_row: np.ndarray) -> float:
    """The horizon's time, s (the IMU stamp the state and covariance belong to)."""
    return float(memory_row[M_T_HORIZON])
