"""EKF2's IMU down-sampler (imu_down_sampler.cpp): the IMU readings of one prediction period,
EKF2_PREDICT_US, accumulated into one, so the delayed horizon predicts once per period while
the output predictor runs on every reading.

Per reading i (rate w_i rad/s, specific force f_i m/s^2, body FRD; interval dt_i s), with
dq_i = Exp(w_i dt_i) the reading's rotation:

    dq <- normalise(dq (x) dq_i)                 the rotation since the period began
    dv <- R(dq_i)^T dv + f_i dt_i                the delta velocity, in the body frame at the
                                                 reading's end
    T <- T + dt_i,  T2 <- T2 + dt_i^2

The period is complete when T >= EKF2_PREDICT_US - dt_avg / 2 (EKF2's test, dt_avg the
averaged reading interval): the horizon then predicts over T with the mean rate Log(dq) / T and
the mean specific force dv / T (``predict``), with the process noise the period's readings
carry, sigma^2 T2 (see ``predict``). A period of one reading is that reading.

Where it differs from EKF2: EKF2 adds each reading's delta velocity at the mid-point of its
rotation ((dv_i + R(dq_i)^T dv_i) / 2); here, as ``predict`` does for a single reading, the
specific force is taken in the frame at the reading's end, so a period of one reading predicts
exactly as a reading did before the down-sampler.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.estimation.layout import M_DS_DT, M_DS_DT2, M_DS_DV, M_DS_Q, M_DT_IMU_AVG
from autopilot.estimation.rotation import dcm, exp_q, normalized, quat_mul
from link.jit import kernel


@kernel
def start_period(m: np.ndarray) -> None:
    """Empty the down-sampler of memory row ``m``: no rotation, no delta velocity, no time."""
    m[M_DS_Q], m[M_DS_Q + 1], m[M_DS_Q + 2], m[M_DS_Q + 3] = 1.0, 0.0, 0.0, 0.0
    for k in range(3):
        m[M_DS_DV + k] = 0.0
    m[M_DS_DT], m[M_DS_DT2] = 0.0, 0.0


@kernel
def accumulate(m: np.ndarray, gyro: tuple, accel: tuple, dt: float, period_s: float) -> bool:
    """Add one reading (``gyro`` rad/s, ``accel`` m/s^2, over ``dt`` s) to the period in memory
    row ``m``; whether the period of ``period_s`` is now complete (see the module docstring)."""
    dq = exp_q(gyro[0] * dt, gyro[1] * dt, gyro[2] * dt)
    q = normalized(*quat_mul(m[M_DS_Q], m[M_DS_Q + 1], m[M_DS_Q + 2], m[M_DS_Q + 3], *dq))
    for k in range(4):
        m[M_DS_Q + k] = q[k]
    r = dcm(*dq)
    a, b, c = m[M_DS_DV], m[M_DS_DV + 1], m[M_DS_DV + 2]
    m[M_DS_DV] = r[0] * a + r[3] * b + r[6] * c + accel[0] * dt
    m[M_DS_DV + 1] = r[1] * a + r[4] * b + r[7] * c + accel[1] * dt
    m[M_DS_DV + 2] = r[2] * a + r[5] * b + r[8] * c + accel[2] * dt
    m[M_DS_DT] += dt
    m[M_DS_DT2] += dt * dt
    return m[M_DS_DT] >= period_s - 0.5 * m[M_DT_IMU_AVG]


@kernel
def period_means(m: np.ndarray) -> tuple:
    """The complete period of memory row ``m`` as one reading: (mean gyro rad/s, mean accel
    m/s^2, length T s, sum of squared reading intervals s^2). The mean rate is the rotation
    vector of the accumulated quaternion over T: 2 atan2(|v|, w) v / |v| for q = (w, v), w >= 0."""
    w, x, y, z = m[M_DS_Q], m[M_DS_Q + 1], m[M_DS_Q + 2], m[M_DS_Q + 3]
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    scale = 2.0 * math.atan2(n, w) / n if n > 1e-12 else 2.0 / w
    t = m[M_DS_DT]
    gyro = (scale * x / t, scale * y / t, scale * z / t)
    accel = (m[M_DS_DV] / t, m[M_DS_DV + 1] / t, m[M_DS_DV + 2] / t)
    return gyro, accel, t, m[M_DS_DT2]
