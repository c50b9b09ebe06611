"""The output predictor (EKF2's OutputPredictor: calculateOutputStates, correctOutputStates):
an output state (q, v, p) propagated with every IMU reading to the current time and pulled
towards the filter's horizon state.

Propagation with the reading (w, f) over dt, the horizon's biases and the delta-angle
correction c:

    q_o <- normalise(q_o (x) Exp((w - b_g) dt + c)),  dv = R(q_o) (f - b_a) dt + g e3 dt,
    v_o <- v_o + dv,  p_o <- p_o + (v_o,old + v_o) dt / 2

Each entry of the IMU ring (one prediction period, ``downsample``) keeps the output state after
the period's last reading. When the horizon reaches that period's end t_h, with q_e = q_h^-1
(x) q_o(t_h) and the horizon's v_h, p_h:

    dtheta = -2 sign(q_e,w) vec(q_e),  c = dtheta * 0.5 dt_imu / max(t_now - t_h, dt_imu)
    e_v = v_h - v_o(t_h),  I_v += e_v,  dv = e_v k_v + I_v k_v^2 / 10,  k_v = dt_h / tau_v
    e_p = p_h - p_o(t_h),  I_p += e_p,  dp = e_p k_p + I_p k_p^2 / 10,  k_p = dt_h / tau_p

and dv, dp are added to every stored output state and to the current one (tau clamped to
[dt_h, 10] s; dt_imu, dt_h the averaged IMU and horizon-step intervals, as EKF2's
_dt_update_states_avg, _dt_correct_states_avg); c is added at every reading until the next
correction, as EKF2's _delta_angle_corr. Adding one correction to every entry of the
ring is done in O(1): the ring stores v_o - off_v and p_o - off_p, and the correction adds to
the running offsets ``M_OUT_OFF_V``, ``M_OUT_OFF_P``. EKF2's separate vertical output buffer
(a vertical position that is the integral of the vertical velocity) is not kept.
"""

from __future__ import annotations

import numpy as np

from autopilot.estimation.layout import (
    IMU_CAP,
    K_GRAVITY,
    K_TAU_POS_S,
    K_TAU_VEL_S,
    M_BA,
    M_BG,
    M_DT_HOR_AVG,
    M_DT_IMU_AVG,
    M_IMU_COUNT,
    M_IMU_HEAD,
    M_IMU_RING,
    M_OUT_DANG,
    M_OUT_OFF_P,
    M_OUT_OFF_V,
    M_OUT_P,
    M_OUT_POS_INT,
    M_OUT_Q,
    M_OUT_V,
    M_OUT_VEL_INT,
    M_P,
    M_Q,
    M_T_HORIZON,
    M_T_IMU,
    M_V,
    R_P,
    R_Q,
    R_STRIDE,
    R_V,
)
from autopilot.estimation.rotation import dcm, exp_q, normalized, quat_mul
from link.jit import kernel


@kernel
def propagate_output(m: np.ndarray, gyro: tuple, accel: tuple, dt: float,
                     params: np.ndarray) -> None:
    """Advance the output state of memory row ``m`` over one IMU reading (see the module
    docstring)."""
    c = M_OUT_DANG
    dq = exp_q((gyro[0] - m[M_BG]) * dt + m[c], (gyro[1] - m[M_BG + 1]) * dt + m[c + 1],
               (gyro[2] - m[M_BG + 2]) * dt + m[c + 2])
    q = normalized(*quat_mul(m[M_OUT_Q], m[M_OUT_Q + 1], m[M_OUT_Q + 2], m[M_OUT_Q + 3], *dq))
    for k in range(4):
        m[M_OUT_Q + k] = q[k]
    r = dcm(*q)
    fx, fy, fz = accel[0] - m[M_BA], accel[1] - m[M_BA + 1], accel[2] - m[M_BA + 2]
    v0, v1, v2 = m[M_OUT_V], m[M_OUT_V + 1], m[M_OUT_V + 2]
    m[M_OUT_V] = v0 + (r[0] * fx + r[1] * fy + r[2] * fz) * dt
    m[M_OUT_V + 1] = v1 + (r[3] * fx + r[4] * fy + r[5] * fz) * dt
    m[M_OUT_V + 2] = v2 + (r[6] * fx + r[7] * fy + r[8] * fz) * dt + params[K_GRAVITY] * dt
    h = 0.5 * dt
    m[M_OUT_P] += (v0 + m[M_OUT_V]) * h
    m[M_OUT_P + 1] += (v1 + m[M_OUT_V + 1]) * h
    m[M_OUT_P + 2] += (v2 + m[M_OUT_V + 2]) * h


@kernel
def store_output(m: np.ndarray, entry: int) -> None:
    """Write the current output state into IMU ring entry ``entry`` (velocity and position less
    the running offsets)."""
    e = M_IMU_RING + R_STRIDE * entry
    for k in range(4):
        m[e + R_Q + k] = m[M_OUT_Q + k]
    for k in range(3):
        m[e + R_V + k] = m[M_OUT_V + k] - m[M_OUT_OFF_V + k]
        m[e + R_P + k] = m[M_OUT_P + k] - m[M_OUT_OFF_P + k]


@kernel
def correct_output(m: np.ndarray, entry: int, params: np.ndarray) -> None:
    """Pull the output predictor towards the horizon state, using the output state stored with
    IMU ring entry ``entry`` (the reading the horizon has just reached); see the module
    docstring."""
    e = M_IMU_RING + R_STRIDE * entry
    # attitude: the body-frame rotation from the stored output to the horizon quaternion
    qe = normalized(*quat_mul(m[M_Q], -m[M_Q + 1], -m[M_Q + 2], -m[M_Q + 3],
                              m[e + R_Q], m[e + R_Q + 1], m[e + R_Q + 2], m[e + R_Q + 3]))
    scalar = -2.0 if qe[0] >= 0.0 else 2.0
    dt_imu = m[M_DT_IMU_AVG]
    delay = max(m[M_T_IMU] - m[M_T_HORIZON], dt_imu)
    gain = 0.5 * dt_imu / delay
    for k in range(3):
        m[M_OUT_DANG + k] = scalar * qe[k + 1] * gain
    # velocity and position: PI corrections of every stored state and the current one
    dt_h = m[M_DT_HOR_AVG]
    k_v = dt_h / min(max(params[K_TAU_VEL_S], dt_h), 10.0)
    k_p = dt_h / min(max(params[K_TAU_POS_S], dt_h), 10.0)
    for k in range(3):
        e_v = m[M_V + k] - (m[e + R_V + k] + m[M_OUT_OFF_V + k])
        e_p = m[M_P + k] - (m[e + R_P + k] + m[M_OUT_OFF_P + k])
        m[M_OUT_VEL_INT + k] += e_v
        m[M_OUT_POS_INT + k] += e_p
        dv = e_v * k_v + m[M_OUT_VEL_INT + k] * k_v * k_v * 0.1
        dp = e_p * k_p + m[M_OUT_POS_INT + k] * k_p * k_p * 0.1
        m[M_OUT_OFF_V + k] += dv
        m[M_OUT_OFF_P + k] += dp
        m[M_OUT_V + k] += dv
        m[M_OUT_P + k] += dp


@kernel
def shift_output(m: np.ndarray, k: int, delta: float, position: bool) -> None:
    """Add ``delta`` to axis ``k`` of the output's position (or velocity) now and in every stored
    state: the output predictor's half of a position or velocity reset (EKF2's
    resetHorizontalPositionTo and resetVelocityTo)."""
    if position:
        m[M_OUT_OFF_P + k] += delta
        m[M_OUT_P + k] += delta
    else:
        m[M_OUT_OFF_V + k] += delta
        m[M_OUT_V + k] += delta


@kernel
def rotate_output(m: np.ndarray, dq: tuple) -> None:
    """Left-multiply the current and every stored output quaternion by ``dq`` (the output
    predictor's half of a yaw reset, EKF2's resetQuaternion)."""
    q = normalized(*quat_mul(dq[0], dq[1], dq[2], dq[3], m[M_OUT_Q], m[M_OUT_Q + 1],
                             m[M_OUT_Q + 2], m[M_OUT_Q + 3]))
    for k in range(4):
        m[M_OUT_Q + k] = q[k]
    head, count = int(m[M_IMU_HEAD]), int(m[M_IMU_COUNT])
    for i in range(count):
        e = M_IMU_RING + R_STRIDE * ((head + i) % IMU_CAP) + R_Q
        q = normalized(*quat_mul(dq[0], dq[1], dq[2], dq[3], m[e], m[e + 1], m[e + 2],
                                 m[e + 3]))
        for k in range(4):
            m[e + k] = q[k]
