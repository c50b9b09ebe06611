"""The compiled estimator against an independent reference written here from the equations:
plain numpy, dense 15 x 15 matrices, its transition matrix written out block by block, no code
shared with the kernel. On a synthetic stream without sensor delays (every EKF2_*_DELAY 0, so
the horizon is the end of the latest prediction period) the two agree step by step: the horizon
state, the covariance and the output predictor's estimate, to ~1e-9 relative, with one reading
per prediction and with EKF2's default of 10 ms (five 500 Hz readings) per prediction.

The reference's equations (EKF2's, as the estimator documents them):

* the down-sampler: a period's readings accumulated (rotation quaternion, delta velocity in the
  latest body frame) until it lasts EKF2_PREDICT_US less half a reading; its mean rates are
  scipy's rotation vector of the rotation and the delta velocity, over its length T;
* prediction over T: q' = q Exp((w - b_g) T), v' = v + R(q') (f - b_a) T + g e3 T, p' = p +
  (v + v') T / 2; P' = F P F^T + Q, Q = T2 diag(s_g^2 I, s_a^2 I, 0, s_bg^2 I, s_ba^2 I)
  (T2 the sum of the readings' squared intervals), variances bounded per block; the aiding
  readings of the period are fused after it (each kind's newest);
* scalar updates y = h(x) - z, S = H P H^T + R, K = P H^T / S, x <- x (+) (-K y), P <- P - K S
  K^T; gates y^2 / (gate^2 S) <= 1 (GPS velocity's three and position's two together); order
  magnetometer heading, GPS velocity N E D, GPS position N E, baro;
* the output predictor (EKF2's calculateOutputStates / correctOutputStates);
* initialisation: tilt from the accelerometer (its errors correlated with the accel bias's),
  yaw from the magnetometer, position and velocity from the GPS, the baro offset the mean of
  the first 20 readings' baro altitude + p_D.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from ekf_synthetic import FIELD_NED, Noise, stream

from autopilot.estimation import layout as L
from autopilot.estimation.ekf import covariance, ekf_tick, horizon_state, new_memory
from autopilot.estimation.params import EkfParams, pack_ekf_params
from scipy.spatial.transform import Rotation

VAR_MIN = np.repeat([1e-12, 1e-6, 1e-6, 1e-14, 1e-12], 3)
VAR_MAX = np.repeat([1.0, 1e6, 1e6, 1.0, 0.0961], 3)


def skew(a: np.ndarray) -> np.ndarray:
    """[a]x."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def q_exp(phi: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z) of rotation vector phi."""
    a = np.linalg.norm(phi)
    if a < 1e-12:
        return np.concatenate([[1.0], 0.5 * phi])
    return np.concatenate([[math.cos(a / 2)], math.sin(a / 2) / a * phi])


def q_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a b = (w1 w2 - v1.v2, w1 v2 + w2 v1 + v1 x v2)."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + w2 * x1 + y1 * z2 - z1 * y2,
                     w1 * y2 + w2 * y1 + z1 * x2 - x1 * z2,
                     w1 * z2 + w2 * z1 + x1 * y2 - y1 * x2])


def rot(q: np.ndarray) -> np.ndarray:
    """Body -> NED rotation matrix of unit q: R = (w^2 - v.v) I + 2 v v^T + 2 w [v]x."""
    w, v = q[0], q[1:]
    return (w * w - v @ v) * np.eye(3) + 2.0 * np.outer(v, v) + 2.0 * w * skew(v)


def right_jacobian(phi: np.ndarray) -> np.ndarray:
    """J_r(phi) of SO(3)."""
    a = np.linalg.norm(phi)
    k = skew(phi)
    if a < 1e-6:
        return np.eye(3) - 0.5 * k + k @ k / 6.0
    return np.eye(3) - (1 - math.cos(a)) / a ** 2 * k + (a - math.sin(a)) / a ** 3 * k @ k


def averaged(avg: float, dt: float) -> float:
    """EKF2's interval average."""
    dt = min(max(dt, 1e-4), 0.03)
    return dt if avg == 0.0 else 0.8 * avg + 0.2 * dt


class Reference:
    """A dense error-state EKF with EKF2's output predictor, for delay-free streams."""

    def __init__(self, p: EkfParams, row: np.ndarray) -> None:
        self.p, self.g = p, p.gravity_m_s2
        self.decl = math.radians(p.mag_declination_deg)
        f = row[L.I_ACCEL:L.I_ACCEL + 3]
        roll, pitch = math.atan2(-f[1], -f[2]), math.atan2(f[0], math.hypot(f[1], f[2]))
        self.q = q_mul(q_exp(np.array([0.0, pitch, 0.0])), q_exp(np.array([roll, 0.0, 0.0])))
        self.v, self.pos = np.zeros(3), np.zeros(3)
        self.bg, self.ba = np.zeros(3), np.zeros(3)
        self.P = np.zeros((15, 15))
        self.P[[0, 1], [0, 1]] = p.tilt_error_init_rad ** 2
        self.P[2, 2] = 1.0
        assert row[L.I_MAG_NEW] and row[L.I_GPS_NEW] and row[L.I_BARO_NEW]
        self.q_tilt = self.q.copy()
        self.v = row[L.I_GPS_VEL:L.I_GPS_VEL + 3].copy()
        self.pos = row[L.I_GPS_POS:L.I_GPS_POS + 3].copy()  # no delay: nothing to add
        vel = max(p.gps_vel_noise_m_s, 0.01, row[L.I_GPS_SACC_M_S])
        pos = max(p.gps_pos_noise_m, 0.01, row[L.I_GPS_EPH_M])
        for k in range(3):
            self.P[3 + k, 3 + k] = vel ** 2 * (2.25 if k == 2 else 1.0)
            self.P[9 + k, 9 + k] = p.gyro_bias_init_rad_s ** 2
            self.P[12 + k, 12 + k] = p.accel_bias_init_m_s2 ** 2
        self.P[6, 6] = self.P[7, 7] = pos ** 2
        self.P[8, 8] = p.baro_noise_m ** 2
        # the accelerometer's tilt carries its bias: theta_h = M b_a, M = [R_E; -R_N] / g
        sb, a = p.accel_bias_init_m_s2, p.tilt_error_init_rad
        rho = min(1.0, 0.9 * a * self.g / sb)
        R0 = rot(self.q_tilt)
        M = np.vstack([R0[1], -R0[0]]) / self.g
        self.P[0:2, 12:15] = rho * sb ** 2 * M
        self.P[12:15, 0:2] = self.P[0:2, 12:15].T
        self.yaw_reset(row[L.I_MAG:L.I_MAG + 3])
        self.offset = row[L.I_BARO_ALT_M] + self.pos[2]
        self.baro_samples = 1  # the offset is the mean of the first 20 readings' baro + p_D
        self.fix()
        self.t = row[L.I_TIME_S]
        self.qo, self.vo, self.po = self.q.copy(), self.v.copy(), self.pos.copy()
        self.dang, self.vint, self.pint = np.zeros(3), np.zeros(3), np.zeros(3)
        self.dt_imu = self.dt_hor = 0.0
        self.t_h = self.t
        self.ds_q, self.ds_v, self.ds_t, self.ds_t2 = np.array([1.0, 0, 0, 0]), np.zeros(3), 0, 0
        self.pending: dict[str, np.ndarray] = {}
        self.counts = np.zeros(8)

    def fix(self) -> None:
        """Symmetrise (upper triangle) and bound the variances."""
        self.P = np.triu(self.P) + np.triu(self.P, 1).T
        d = np.clip(np.diag(self.P), VAR_MIN, VAR_MAX)
        self.P[np.diag_indices(15)] = d

    def heading(self, mag: np.ndarray) -> tuple[float, np.ndarray]:
        """(innovation, H) of a magnetometer reading: the field's heading through the attitude
        minus the declination; H at zero innovation."""
        e = rot(self.q) @ mag
        y = (math.atan2(e[1], e[0]) - self.decl + math.pi) % (2 * math.pi) - math.pi
        t = e[2] / math.hypot(e[0], e[1])
        H = np.zeros(15)
        H[0:3] = [-t * math.cos(self.decl), -t * math.sin(self.decl), 1.0]
        return y, H

    def yaw_reset(self, mag: np.ndarray) -> None:
        """Rotate about down so the field's heading is the declination; the tilt rows rotate
        along, and theta_D = n - H_h theta_h."""
        y, _ = self.heading(mag)
        T = np.eye(15)
        T[0:3, 0:3] = rot(q_exp(np.array([0.0, 0.0, -y])))
        self.q = q_mul(q_exp(np.array([0.0, 0.0, -y])), self.q)
        self.q /= np.linalg.norm(self.q)
        self.P = T @ self.P @ T.T
        _, H = self.heading(mag)
        G = np.eye(15)
        G[2, :] = 0.0
        G[2, 0:2] = -H[0:2]
        self.P = G @ self.P @ G.T
        self.P[2, 2] += self.p.heading_noise_rad ** 2

    def inject(self, dx: np.ndarray) -> None:
        """x <- x (+) dx."""
        self.q = q_mul(q_exp(dx[0:3]), self.q)
        self.q /= np.linalg.norm(self.q)
        self.v = self.v + dx[3:6]
        self.pos = self.pos + dx[6:9]
        self.bg = self.bg + dx[9:12]
        self.ba = self.ba + dx[12:15]

    def update(self, H: np.ndarray, y: float, r: float) -> None:
        """One scalar update."""
        S = H @ self.P @ H + r
        K = self.P @ H / S
        self.inject(-K * y)
        self.P = self.P - np.outer(K, K) * S

    def predict(self, w: np.ndarray, f: np.ndarray, dt: float, dt2: float) -> None:
        """Nominal propagation over a period dt with mean rates (w, f) and P = F P F^T + Q, Q
        the readings' noise (dt2 the sum of their squared intervals)."""
        phi = (w - self.bg) * dt
        q1 = q_mul(self.q, q_exp(phi))
        q1 /= np.linalg.norm(q1)
        R1 = rot(q1)
        dv = R1 @ (f - self.ba) * dt
        F = np.eye(15)
        A = R1 @ right_jacobian(phi) * dt
        S = skew(dv)
        F[0:3, 9:12] = -A
        F[3:6, 0:3] = -S
        F[3:6, 9:12] = S @ A
        F[3:6, 12:15] = -R1 * dt
        F[6:9, 3:6] = dt * np.eye(3)
        F[6:9, 0:3] = -0.5 * dt * S
        F[6:9, 9:12] = 0.5 * dt * S @ A
        F[6:9, 12:15] = -0.5 * dt * dt * R1
        p = self.p
        Q = dt2 * np.diag(np.repeat([p.gyro_noise_rad_s, p.accel_noise_m_s2, 0.0,
                                     p.gyro_bias_noise_rad_s2, p.accel_bias_noise_m_s3], 3) ** 2)
        self.P = F @ self.P @ F.T + Q
        self.fix()
        v1 = self.v + dv + np.array([0.0, 0.0, self.g * dt])
        self.pos = self.pos + (self.v + v1) * dt / 2
        self.q, self.v = q1, v1

    def step(self, row: np.ndarray) -> bool:
        """One later call: output propagation, the reading added to the prediction period
        and, when that is complete, prediction, fusion of the readings that arrived in it and
        output correction (whether it was)."""
        t = row[L.I_TIME_S]
        dt = t - self.t
        self.t = t
        self.dt_imu = averaged(self.dt_imu, dt)
        w, f = row[L.I_GYRO:L.I_GYRO + 3], row[L.I_ACCEL:L.I_ACCEL + 3]
        # output predictor
        self.qo = q_mul(self.qo, q_exp((w - self.bg) * dt + self.dang))
        self.qo /= np.linalg.norm(self.qo)
        vo = self.vo + rot(self.qo) @ (f - self.ba) * dt + np.array([0.0, 0.0, self.g * dt])
        self.po = self.po + (self.vo + vo) * dt / 2
        self.vo = vo
        # the down-sampler: rotation, delta velocity in the latest body frame, time
        dq = q_exp(w * dt)
        self.ds_q = q_mul(self.ds_q, dq)
        self.ds_q /= np.linalg.norm(self.ds_q)
        self.ds_v = rot(dq).T @ self.ds_v + f * dt
        self.ds_t += dt
        self.ds_t2 += dt * dt
        for kind in ("mag", "gps", "baro"):  # each kind's newest reading of the period
            if row[{"mag": L.I_MAG_NEW, "gps": L.I_GPS_NEW, "baro": L.I_BARO_NEW}[kind]]:
                self.pending[kind] = row
        if self.ds_t < self.p.predict_us * 1e-6 - 0.5 * self.dt_imu:
            return False
        stored = (self.qo.copy(), self.vo.copy(), self.po.copy())
        self.dt_hor = averaged(self.dt_hor, t - self.t_h)
        self.t_h = t
        w_dq = self.ds_q[[1, 2, 3, 0]] * (1.0 if self.ds_q[0] >= 0 else -1.0)
        self.predict(Rotation.from_quat(w_dq).as_rotvec() / self.ds_t, self.ds_v / self.ds_t,
                     self.ds_t, self.ds_t2)
        self.ds_q, self.ds_v, self.ds_t, self.ds_t2 = np.array([1.0, 0, 0, 0]), np.zeros(3), 0, 0
        mag, gps, baro = (self.pending.pop(kind, None) for kind in ("mag", "gps", "baro"))
        p = self.p
        fused = False
        if mag is not None:
            y, H = self.heading(mag[L.I_MAG:L.I_MAG + 3])
            r = p.heading_noise_rad ** 2
            if y * y / (p.heading_gate_sd ** 2 * (H @ self.P @ H + r)) <= 1:
                self.update(H, y, r)
                self.counts[6] += 1
            fused = True
        if gps is not None:
            vel = max(gps[L.I_GPS_SACC_M_S], p.gps_vel_noise_m_s, 0.01) ** 2
            z = gps[L.I_GPS_VEL:L.I_GPS_VEL + 3]
            r = vel * np.array([1.0, 1.0, 2.25])
            ratios = (self.v - z) ** 2 / (p.gps_vel_gate_sd ** 2 * (np.diag(self.P)[3:6] + r))
            if np.all(ratios <= 1):
                for k in range(3):
                    self.update(np.eye(15)[3 + k], self.v[k] - z[k], r[k])
                self.counts[0] += 1
            pos = max(gps[L.I_GPS_EPH_M], p.gps_pos_noise_m, 0.01) ** 2
            z = gps[L.I_GPS_POS:L.I_GPS_POS + 2]
            ratios = (self.pos[:2] - z) ** 2 / (p.gps_pos_gate_sd ** 2 * (np.diag(self.P)[6:8]
                                                                         + pos))
            if np.all(ratios <= 1):
                for k in range(2):
                    self.update(np.eye(15)[6 + k], self.pos[k] - z[k], pos)
                self.counts[2] += 1
            fused = True
        if baro is not None and self.baro_samples < 20:
            self.baro_samples += 1
            self.offset += (baro[L.I_BARO_ALT_M] + self.pos[2] - self.offset) / self.baro_samples
            fused = True
        elif baro is not None:
            y = self.offset - self.pos[2] - baro[L.I_BARO_ALT_M]
            r = p.baro_noise_m ** 2
            H = -np.eye(15)[8]
            if y * y / (p.baro_gate_sd ** 2 * (H @ self.P @ H + r)) <= 1:
                self.update(H, y, r)
                self.counts[4] += 1
            fused = True
        if fused:
            self.fix()
        # output correction against the output stored with this reading
        qs, vs, ps = stored
        qe = q_mul(self.q * [1, -1, -1, -1], qs)
        qe /= np.linalg.norm(qe)
        gain = 0.5 * self.dt_imu / max(self.t - self.t, self.dt_imu)  # horizon = now
        self.dang = (-2.0 if qe[0] >= 0 else 2.0) * qe[1:] * gain
        kv = self.dt_hor / min(max(p.tau_vel_s, self.dt_hor), 10.0)
        kp = self.dt_hor / min(max(p.tau_pos_s, self.dt_hor), 10.0)
        ev, ep = self.v - vs, self.pos - ps
        self.vint += ev
        self.pint += ep
        self.vo = self.vo + ev * kv + self.vint * kv * kv * 0.1
        self.po = self.po + ep * kp + self.pint * kp * kp * 0.1
        return True


def params_without_delays(predict_us: int) -> EkfParams:
    """The synthetic sensors' noises, every delay 0, EKF2_PREDICT_US ``predict_us``."""
    noise = Noise()
    return EkfParams(
        predict_us=predict_us,
        gyro_noise_rad_s=noise.gyro, accel_noise_m_s2=noise.accel,
        gyro_bias_noise_rad_s2=noise.gyro_bias_walk, accel_bias_noise_m_s3=noise.accel_bias_walk,
        gyro_bias_init_rad_s=noise.gyro_bias_init, accel_bias_init_m_s2=noise.accel_bias_init,
        tilt_error_init_rad=0.011, gps_pos_noise_m=noise.gps_pos,
        gps_vel_noise_m_s=noise.gps_vel, baro_noise_m=noise.baro,
        heading_noise_rad=noise.mag / math.hypot(*FIELD_NED[:2]),
        mag_declination_deg=math.degrees(math.atan2(FIELD_NED[1], FIELD_NED[0])),
        gps_delay_ms=0.0, baro_delay_ms=0.0, mag_delay_ms=0.0, gravity_m_s2=9.81)


@pytest.mark.parametrize("predict_us, readings_per_prediction", [(1000, 1), (10_000, 5)])
def test_kernel_equals_the_dense_reference_step_by_step(predict_us, readings_per_prediction):
    p = params_without_delays(predict_us)
    s = stream(8.0, 3, gps_delay_s=0.0)
    packed = pack_ekf_params(p)
    mem, est, st = new_memory(1), np.zeros((1, 13)), np.zeros((1, L.ST_COUNT))
    ekf_tick(s.inputs[:1], packed, mem, est, st)
    ref = Reference(p, s.inputs[0])
    worst_state = worst_cov = worst_out = 0.0
    predictions = 0
    for k in range(1, len(s.inputs)):
        ekf_tick(s.inputs[k:k + 1], packed, mem, est, st)
        predictions += ref.step(s.inputs[k])
        h = horizon_state(mem[0])
        assert h.time_s == ref.t_h
        mine = np.concatenate([h.q, h.v, h.p, h.gyro_bias, h.accel_bias])
        theirs = np.concatenate([ref.q, ref.v, ref.pos, ref.bg, ref.ba])
        scale = np.repeat([1.0, 1.0, 10.0, 0.01, 0.1], [4, 3, 3, 3, 3])
        worst_state = max(worst_state, np.max(np.abs(mine - theirs) / scale))
        P = covariance(mem[0])
        d = np.sqrt(np.outer(np.diag(ref.P), np.diag(ref.P)))
        worst_cov = max(worst_cov, np.max(np.abs(P - ref.P) / d))
        out = np.concatenate([ref.po, ref.vo, ref.qo])
        worst_out = max(worst_out, np.max(np.abs(est[0, :10] - out) / scale[[7, 7, 7, 4, 4, 4,
                                                                                 0, 0, 0, 0]]))
    print(f"worst relative differences: state {worst_state:.1e}, covariance {worst_cov:.1e}, "
          f"estimate {worst_out:.1e}")
    assert predictions == (len(s.inputs) - 1) // readings_per_prediction
    assert worst_state < 1e-9
    assert worst_cov < 1e-9
    assert worst_out < 1e-9
    # the stream exercised every update: all kinds fused
    assert st[0, L.ST_N_VEL_FUSED] == ref.counts[0] > 60
    assert st[0, L.ST_N_POS_FUSED] == ref.counts[2] > 60
    assert st[0, L.ST_N_BARO_FUSED] == ref.counts[4] > 130
    assert st[0, L.ST_N_MAG_FUSED] == ref.counts[6] > 380
