"""The horizon's IMU prediction: nominal state and error covariance, EKF2's discrete model.

Nominal propagation over one prediction period dt with the gyro rate w and specific force f
(body FRD, each the mean over the period, as PX4's delta angle / dt and delta velocity / dt):

    q' = q (x) Exp((w - b_g) dt)          (normalised)
    v' = v + R(q') (f - b_a) dt + g e3 dt   (NED, gravity down; flat, non-rotating earth)
    p' = p + (v + v') dt / 2               (trapezoidal)
    b_g' = b_g,  b_a' = b_a

Error state (``layout.X_*``): theta with true q = Exp(theta) (x) q (earth frame, EKF2's), and
additive errors of v, p, b_g, b_a. Its exact first-order transition, with R' = R(q'),
phi = (w - b_g) dt, A = R' J_r(phi) dt, B = R' dt, S = [R' (f - b_a) dt]x, is

    theta' = theta - A db_g
    v'     = v - S theta' - B db_a
    p'     = p + (v + v') dt / 2
    b'     = b

(EKF2's generated F drops the dt^2 terms; these are kept so F is the Jacobian of the
propagation above, which ``tests/test_ekf_jacobians.py`` checks by finite differences.) The
covariance is propagated as P' = F P F^T + Q with F applied as the product of its three block
row operations (theta, then p with the old v, then v), each costing one 3 x 15 block product,
never a dense 15 x 15 product. Q is EKF2's with the sum of the readings' squared intervals
T2 = sum dt_i^2 where EKF2 has dt^2 (``downsample``: one prediction may carry several readings):
T2 EKF2_GYR_NOISE^2 on theta, T2 EKF2_ACC_NOISE^2 on v, T2 EKF2_GYR_B_NOISE^2 and T2
EKF2_ACC_B_NOISE^2 on the biases. So the noise parameters are the readings' 1-sigma noise, as
for EKF2 with one reading per prediction, whatever EKF2_PREDICT_US is (EKF2's dt^2 makes them
noises per prediction period). The dt^2 couplings of the IMU noise into p and of the gyro noise
into v are dropped, as EKF2 does.

After every prediction and update ``fix_covariance`` symmetrises P (upper triangle copied down)
and bounds its variances as EKF2's fixCovarianceErrors does (``VAR_MIN``, ``VAR_MAX`` per
block, state units squared); a variance pushed to a bound keeps its correlations.
"""

from __future__ import annotations

import numpy as np

from autopilot.estimation.layout import (
    K_ACC_B_NOISE,
    K_ACC_NOISE,
    K_GRAVITY,
    K_GYR_B_NOISE,
    K_GYR_NOISE,
    M_BA,
    M_BG,
    M_COV,
    M_P,
    M_Q,
    M_V,
    N_ERR,
    X_ABIAS,
    X_GBIAS,
    X_POS,
    X_THETA,
    X_VEL,
)
from autopilot.estimation.rotation import dcm, exp_q, normalized, quat_mul, right_jacobian
from link.jit import kernel

# variance bounds per block (theta rad^2, v (m/s)^2, p m^2, b_g (rad/s)^2, b_a (m/s^2)^2):
# EKF2's fixCovarianceErrors caps (1, 1e6, 1e6, 1, (0.1 g)^2) and floors (v and p 1e-6;
# small positive floors instead of EKF2's zero for theta and the biases, to keep P definite)
VAR_MIN = (1e-12, 1e-6, 1e-6, 1e-14, 1e-12)
VAR_MAX = (1.0, 1e6, 1e6, 1.0, 0.0961)


@kernel
def _row_op(P: np.ndarray, i: int, j: int, m: tuple, scale: float) -> None:
    """Rows i..i+2 of P += ``scale`` M rows j..j+2 (M 3 x 3 row by row, ``m``): the row half of
    x_i <- x_i + scale M x_j applied to P."""
    m0, m1, m2, m3, m4, m5, m6, m7, m8 = m
    for c in range(N_ERR):
        a, b, d = scale * P[j, c], scale * P[j + 1, c], scale * P[j + 2, c]
        P[i, c] += m0 * a + m1 * b + m2 * d
        P[i + 1, c] += m3 * a + m4 * b + m5 * d
        P[i + 2, c] += m6 * a + m7 * b + m8 * d


@kernel
def _diag_op(P: np.ndarray, i: int, j: int, m: tuple, scale: float) -> None:
    """Block (i, i) of P += ``scale`` (block (i, j) of P) M^T: the column half of x_i <- x_i +
    scale M x_j on the diagonal block, after every row half of the block (the off-diagonal
    columns are copied from the rows)."""
    m0, m1, m2, m3, m4, m5, m6, m7, m8 = m
    for r in range(3):
        a, b, d = scale * P[i + r, j], scale * P[i + r, j + 1], scale * P[i + r, j + 2]
        P[i + r, i] += a * m0 + b * m1 + d * m2
        P[i + r, i + 1] += a * m3 + b * m4 + d * m5
        P[i + r, i + 2] += a * m6 + b * m7 + d * m8


@kernel
def _row_op_skew(P: np.ndarray, i: int, j: int, x: float, y: float, z: float,
                 scale: float) -> None:
    """``_row_op`` for M = [(x, y, z)]x (a skew matrix: 6 non-zeros)."""
    for c in range(N_ERR):
        a, b, d = scale * P[j, c], scale * P[j + 1, c], scale * P[j + 2, c]
        P[i, c] += y * d - z * b
        P[i + 1, c] += z * a - x * d
        P[i + 2, c] += x * b - y * a


@kernel
def _diag_op_skew(P: np.ndarray, i: int, j: int, x: float, y: float, z: float,
                  scale: float) -> None:
    """``_diag_op`` for M = [(x, y, z)]x."""
    for r in range(3):
        a, b, d = scale * P[i + r, j], scale * P[i + r, j + 1], scale * P[i + r, j + 2]
        P[i + r, i] += y * d - z * b
        P[i + r, i + 1] += z * a - x * d
        P[i + r, i + 2] += x * b - y * a


@kernel
def _row_op_scalar(P: np.ndarray, i: int, j: int, scale: float) -> None:
    """``_row_op`` for M = I."""
    for c in range(N_ERR):
        P[i, c] += scale * P[j, c]
        P[i + 1, c] += scale * P[j + 1, c]
        P[i + 2, c] += scale * P[j + 2, c]


@kernel
def _diag_op_scalar(P: np.ndarray, i: int, j: int, scale: float) -> None:
    """``_diag_op`` for M = I."""
    for r in range(3):
        for k in range(3):
            P[i + r, i + k] += scale * P[i + r, j + k]


@kernel
def _mirror_rows(P: np.ndarray, i: int) -> None:
    """Columns i..i+2 of P outside block (i, i) := rows i..i+2 transposed."""
    for c in range(N_ERR):
        if c < i or c >= i + 3:
            P[c, i], P[c, i + 1], P[c, i + 2] = P[i, c], P[i + 1, c], P[i + 2, c]


@kernel
def transition_blocks(m: np.ndarray, gyro: tuple, accel: tuple, dt: float) -> tuple:
    """The blocks of the error transition at the nominal state in memory row ``m`` before the
    prediction (see the module docstring): (A, B, q', dv) with A = R' J_r(phi) dt and B = R' dt
    3 x 3 row by row, the predicted quaternion q' and the velocity increment dv = R' (f - b_a)
    dt (NED, without gravity; S = [dv]x)."""
    wx, wy, wz = ((gyro[0] - m[M_BG]) * dt, (gyro[1] - m[M_BG + 1]) * dt,
                  (gyro[2] - m[M_BG + 2]) * dt)
    dq = exp_q(wx, wy, wz)
    q = normalized(*quat_mul(m[M_Q], m[M_Q + 1], m[M_Q + 2], m[M_Q + 3], *dq))
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = dcm(*q)
    j0, j1, j2, j3, j4, j5, j6, j7, j8 = right_jacobian(wx, wy, wz)
    fx, fy, fz = accel[0] - m[M_BA], accel[1] - m[M_BA + 1], accel[2] - m[M_BA + 2]
    dv = ((r0 * fx + r1 * fy + r2 * fz) * dt, (r3 * fx + r4 * fy + r5 * fz) * dt,
          (r6 * fx + r7 * fy + r8 * fz) * dt)
    big_a = ((r0 * j0 + r1 * j3 + r2 * j6) * dt, (r0 * j1 + r1 * j4 + r2 * j7) * dt,
             (r0 * j2 + r1 * j5 + r2 * j8) * dt, (r3 * j0 + r4 * j3 + r5 * j6) * dt,
             (r3 * j1 + r4 * j4 + r5 * j7) * dt, (r3 * j2 + r4 * j5 + r5 * j8) * dt,
             (r6 * j0 + r7 * j3 + r8 * j6) * dt, (r6 * j1 + r7 * j4 + r8 * j7) * dt,
             (r6 * j2 + r7 * j5 + r8 * j8) * dt)
    big_b = (r0 * dt, r1 * dt, r2 * dt, r3 * dt, r4 * dt, r5 * dt, r6 * dt, r7 * dt, r8 * dt)
    return big_a, big_b, q, dv


@kernel
def fix_covariance(P: np.ndarray) -> None:
    """Make P exactly symmetric (upper triangle copied down) and bound its variances per block
    to [``VAR_MIN``, ``VAR_MAX``] (EKF2's fixCovarianceErrors)."""
    for r in range(N_ERR):
        for c in range(r):
            P[r, c] = P[c, r]
    for b in range(5):
        lo, hi = VAR_MIN[b], VAR_MAX[b]
        for k in range(3 * b, 3 * b + 3):
            if P[k, k] < lo:
                P[k, k] = lo
            elif P[k, k] > hi:
                P[k, k] = hi


@kernel
def predict(m: np.ndarray, gyro: tuple, accel: tuple, dt: float, dt2: float,
            params: np.ndarray) -> None:
    """Propagate the horizon's nominal state and covariance in memory row ``m`` over one
    prediction period (mean ``gyro`` rad/s, mean ``accel`` m/s^2, FRD; length ``dt`` s, the sum of
    its readings' squared intervals ``dt2`` s^2); see the module docstring for the equations."""
    big_a, big_b, q, dv = transition_blocks(m, gyro, accel, dt)
    dvx, dvy, dvz = dv
    P = m[M_COV:M_COV + N_ERR * N_ERR].reshape((N_ERR, N_ERR))
    # each block row operation: the row halves of its terms on all columns, then the diagonal
    # block's column halves, then the other columns mirrored from the rows
    # theta <- theta - A b_g
    _row_op(P, X_THETA, X_GBIAS, big_a, -1.0)
    _diag_op(P, X_THETA, X_GBIAS, big_a, -1.0)
    _mirror_rows(P, X_THETA)
    # p <- p + dt v - dt/2 S theta' - dt/2 B b_a   (the old v, the new theta)
    h = 0.5 * dt
    _row_op_scalar(P, X_POS, X_VEL, dt)
    _row_op_skew(P, X_POS, X_THETA, dvx, dvy, dvz, -h)
    _row_op(P, X_POS, X_ABIAS, big_b, -h)
    _diag_op_scalar(P, X_POS, X_VEL, dt)
    _diag_op_skew(P, X_POS, X_THETA, dvx, dvy, dvz, -h)
    _diag_op(P, X_POS, X_ABIAS, big_b, -h)
    _mirror_rows(P, X_POS)
    # v <- v - S theta' - B b_a
    _row_op_skew(P, X_VEL, X_THETA, dvx, dvy, dvz, -1.0)
    _row_op(P, X_VEL, X_ABIAS, big_b, -1.0)
    _diag_op_skew(P, X_VEL, X_THETA, dvx, dvy, dvz, -1.0)
    _diag_op(P, X_VEL, X_ABIAS, big_b, -1.0)
    _mirror_rows(P, X_VEL)
    # process noise: the readings' (each dt_i^2 sigma^2)
    q_ang = dt2 * params[K_GYR_NOISE] ** 2
    q_vel = dt2 * params[K_ACC_NOISE] ** 2
    q_bg = dt2 * params[K_GYR_B_NOISE] ** 2
    q_ba = dt2 * params[K_ACC_B_NOISE] ** 2
    for k in range(3):
        P[X_THETA + k, X_THETA + k] += q_ang
        P[X_VEL + k, X_VEL + k] += q_vel
        P[X_GBIAS + k, X_GBIAS + k] += q_bg
        P[X_ABIAS + k, X_ABIAS + k] += q_ba
    fix_covariance(P)
    # nominal state
    g = params[K_GRAVITY]
    for k in range(4):
        m[M_Q + k] = q[k]
    v0, v1, v2 = m[M_V], m[M_V + 1], m[M_V + 2]
    m[M_V] = v0 + dvx
    m[M_V + 1] = v1 + dvy
    m[M_V + 2] = v2 + dvz + g * dt
    m[M_P] += (v0 + m[M_V]) * h
    m[M_P + 1] += (v1 + m[M_V + 1]) * h
    m[M_P + 2] += (v2 + m[M_V + 2]) * h


@kernel
def transition_matrix(m: np.ndarray, gyro: np.ndarray, accel: np.ndarray, dt: float,
                      F: np.ndarray) -> None:
    """The dense error transition F (15 x 15) of ``predict`` at the state in memory row ``m``,
    for tests and documentation: the product of its three block row operations."""
    big_a, big_b, _, dv = transition_blocks(
        m, (gyro[0], gyro[1], gyro[2]), (accel[0], accel[1], accel[2]), dt)
    big_s = (0.0, -dv[2], dv[1], dv[2], 0.0, -dv[0], -dv[1], dv[0], 0.0)
    F[:, :] = 0.0
    for k in range(N_ERR):
        F[k, k] = 1.0
    for i in range(3):
        for j in range(3):
            a, b, s = big_a[3 * i + j], big_b[3 * i + j], big_s[3 * i + j]
            F[X_THETA + i, X_GBIAS + j] = -a
            sa = 0.0
            for k in range(3):
                sa += big_s[3 * i + k] * big_a[3 * k + j]
            # v' = v - S theta + S A b_g - B b_a
            F[X_VEL + i, X_THETA + j] = -s
            F[X_VEL + i, X_GBIAS + j] = sa
            F[X_VEL + i, X_ABIAS + j] = -b
            # p' = p + dt v - dt/2 (S theta - S A b_g + B b_a)
            F[X_POS + i, X_THETA + j] = -0.5 * dt * s
            F[X_POS + i, X_GBIAS + j] = 0.5 * dt * sa
            F[X_POS + i, X_ABIAS + j] = -0.5 * dt * b
        F[X_POS + i, X_VEL + i] = dt


@kernel
def predict_arrays(m: np.ndarray, gyro: np.ndarray, accel: np.ndarray, dt: float,
                   params: np.ndarray) -> None:
    """``predict`` on memory row ``m`` over one reading (dt2 = dt^2), with array arguments (for
    tests and references)."""
    predict(m, (gyro[0], gyro[1], gyro[2]), (accel[0], accel[1], accel[2]), dt, dt * dt, params)
