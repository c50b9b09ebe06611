"""The estimator on synthetic flights with known truth (``ekf_synthetic``: a closed-form
trajectory, exact IMU increments, seeded white noise at the SITL rates, the filter told the
matching noises).

* Consistency (Bar-Shalom, Li, Kirubarajan, Estimation with Applications to Tracking and
  Navigation, 5.4): over 20 seeds, the run-averaged NEES of the 15-state error at the horizon
  lies in its two-sided 95 % chi-square band [chi2(0.025, 300) / 20, chi2(0.975, 300) / 20] for
  about 95 % of the times after the first 10 s, and its time average is near 15; the normalised
  innovations squared average about 1 per scalar; the test ratios are small; position errors are
  centimetres, tilt below 0.5 deg, yaw below 2 deg; P stays exactly symmetric and positive
  definite. The height is compared in the filter's own height frame (-p_D = baro altitude -
  offset: the offset set at initialisation is not a state).
* Delay: GPS arriving 110 ms late with EKF2_GPS_DELAY saying so estimates as well as GPS
  without delay; EKF2_GPS_DELAY wrong by 100 ms degrades it measurably.
* Aiding loss, glitches, resets: GPS off -> horizontal position invalid after EKF2_NOAID_TOUT
  (dead reckoning continues); a 50 m GPS jump for 3 s is rejected by the gate; one that stays is
  reset to after 14 s (EKF2: the velocity still fuses, so only twice reset_timeout_max resets).
* Initialisation from the first readings: a usable estimate from the first call; without GPS
  and magnetometer at the first call, alignment and position wait for them.
* Batch: n vehicles in one call equal n single calls bit for bit.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from ekf_synthetic import (
    FIELD_NED,
    H0_M,
    Noise,
    Stream,
    error_state,
    error_states,
    stream,
    truth_stack,
)
from scipy.stats import chi2

from autopilot.estimation import layout as L
from autopilot.estimation.ekf import covariance, ekf_tick, horizon_state, new_memory
from autopilot.estimation.params import EkfParams, pack_ekf_params

NOISE = Noise()
SEEDS = 20
KINDS = {"vel": (L.UPD_GPS_VEL, L.ST_INNOV_VEL, L.ST_IVAR_VEL, 3),
         "pos": (L.UPD_GPS_POS, L.ST_INNOV_POS, L.ST_IVAR_POS, 2),
         "baro": (L.UPD_BARO, L.ST_INNOV_BARO, L.ST_IVAR_BARO, 1),
         "mag": (L.UPD_MAG, L.ST_INNOV_MAG, L.ST_IVAR_MAG, 1)}


def matched(gps_delay_ms: float = 110.0, **changes) -> EkfParams:
    """The filter told the synthetic sensors' noises (initial tilt: one accel reading's)."""
    params = EkfParams(
        gyro_noise_rad_s=NOISE.gyro, accel_noise_m_s2=NOISE.accel,
        gyro_bias_noise_rad_s2=NOISE.gyro_bias_walk, accel_bias_noise_m_s3=NOISE.accel_bias_walk,
        gyro_bias_init_rad_s=NOISE.gyro_bias_init, accel_bias_init_m_s2=NOISE.accel_bias_init,
        tilt_error_init_rad=math.hypot(NOISE.accel, NOISE.accel_bias_init) / 9.81,
        gps_pos_noise_m=NOISE.gps_pos, gps_vel_noise_m_s=NOISE.gps_vel, baro_noise_m=NOISE.baro,
        heading_noise_rad=NOISE.mag / math.hypot(*FIELD_NED[:2]),
        mag_declination_deg=math.degrees(math.atan2(FIELD_NED[1], FIELD_NED[0])),
        gps_delay_ms=gps_delay_ms, gravity_m_s2=9.81)
    return dataclasses.replace(params, **changes)


@dataclasses.dataclass
class Flight:
    """What a run recorded every ``every`` calls: times (T,), horizon errors and covariances
    (T, n, 15) and (T, n, 15, 15), the estimate's errors at the current time (T, n, 15; biases
    as at the horizon), status rows (T, n, ST_COUNT); and every call's normalised innovations
    squared per kind (stacked rows)."""

    times: np.ndarray
    errors: np.ndarray
    cov: np.ndarray
    out_errors: np.ndarray
    status: np.ndarray
    nis: dict[str, np.ndarray]
    estimates: np.ndarray


def fly(streams: list[Stream], params: EkfParams, every: int = 50) -> Flight:
    """Run the streams as one batch through ``ekf_tick`` and record (see ``Flight``)."""
    n = len(streams)
    inputs = np.stack([s.inputs for s in streams], axis=1)
    packed = pack_ekf_params(params)
    memory, estimate = new_memory(n), np.zeros((n, L.E_COUNT))
    status = np.zeros((n, L.ST_COUNT))
    times, errors, cov, out_errors, rows, estimates = [], [], [], [], [], []
    nis = {kind: [] for kind in KINDS}
    truth = truth_stack(streams)
    for k in range(len(inputs)):
        ekf_tick(inputs[k], packed, memory, estimate, status)
        updated = status[:, L.ST_UPDATED].astype(int)
        if updated.any():
            for kind, (bit, innov, ivar, size) in KINDS.items():
                sel = (updated & bit) != 0
                if sel.any():
                    nis[kind].append(status[sel, innov:innov + size] ** 2
                                     / status[sel, ivar:ivar + size])
        if k % every:
            continue
        states = [horizon_state(memory[i]) for i in range(n)]
        q, v, p, bg, ba = (np.array([getattr(h, name) for h in states])
                           for name in ("q", "v", "p", "gyro_bias", "accel_bias"))
        frame = np.array([h.baro_offset_m for h in states]) - H0_M  # the filter's height frame
        at = np.array([round(h.time_s / streams[0].dt) for h in states])
        e = error_states(truth, at, q, v, p, bg, ba)
        e[:, L.X_POS + 2] += frame
        eo = error_states(truth, np.full(n, k), estimate[:, L.E_QUAT:L.E_QUAT + 4],
                          estimate[:, L.E_VEL:L.E_VEL + 3], estimate[:, L.E_POS:L.E_POS + 3],
                          bg, ba)
        eo[:, L.X_POS + 2] += frame
        p = np.array([covariance(memory[i]) for i in range(n)])
        times.append(k * streams[0].dt)
        errors.append(e)
        cov.append(p)
        out_errors.append(eo)
        rows.append(status.copy())
        estimates.append(estimate.copy())
    return Flight(np.array(times), np.array(errors), np.array(cov), np.array(out_errors),
                  np.array(rows), {k: np.vstack(v) for k, v in nis.items() if v},
                  np.array(estimates))


def nees(flight: Flight) -> np.ndarray:
    """e^T P^-1 e at each record and vehicle (T, n)."""
    x = np.linalg.solve(flight.cov, flight.errors[..., None])[..., 0]
    return np.einsum("tni,tni->tn", flight.errors, x)


def rms(a: np.ndarray) -> np.ndarray:
    """Root mean square over the records and vehicles, per component."""
    return np.sqrt(np.mean(a ** 2, axis=(0, 1)))


@pytest.fixture(scope="module")
def consistent() -> Flight:
    """60 s of 20 seeds with every delay as the filter believes it."""
    return fly([stream(60.0, seed) for seed in range(SEEDS)], matched())


def test_nees_is_in_its_chi_square_band(consistent):
    after = consistent.times >= 10.0
    average = nees(consistent)[after].mean(axis=1)
    low, high = chi2.ppf(0.025, SEEDS * 15) / SEEDS, chi2.ppf(0.975, SEEDS * 15) / SEEDS
    inside = np.mean((average >= low) & (average <= high))
    print(f"NEES: time average {average.mean():.2f} (15), {inside:.1%} of {len(average)} times "
          f"in [{low:.2f}, {high:.2f}]")
    assert inside >= 0.9
    assert abs(average.mean() - 15.0) < 1.0


def test_normalised_innovations_and_test_ratios(consistent):
    for kind, values in consistent.nis.items():
        mean = values.mean(axis=0)
        print(f"NIS {kind}: {np.round(mean, 3)} over {len(values)} updates")
        assert np.all(np.abs(mean - 1.0) < 0.1), kind
    last = consistent.status[consistent.times >= 10.0]
    for column in (L.ST_VEL_TEST_RATIO, L.ST_POS_TEST_RATIO, L.ST_HGT_TEST_RATIO):
        assert np.median(last[..., column]) < 0.3  # sqrt(y^2 / (5^2 S)): about 0.2 sd / sd
    assert np.median(last[..., L.ST_MAG_TEST_RATIO]) < 0.45  # gate 2.6
    assert np.all(last[..., L.ST_N_POS_REJECTED] == 0)


def test_errors_are_small(consistent):
    after = consistent.times >= 10.0
    out = consistent.out_errors[after]
    pos, tilt, yaw = rms(out[..., 6:9]), rms(out[..., 0:2]), rms(out[..., 2:3])
    print(f"estimate RMS: position {np.round(pos, 4)} m, tilt {np.degrees(tilt).round(3)} deg, "
          f"yaw {np.degrees(yaw).round(3)} deg, velocity {rms(out[..., 3:6]).round(4)} m/s")
    assert np.all(pos < 0.04)
    assert np.all(np.degrees(tilt) < 0.5)
    assert np.degrees(yaw)[0] < 2.0
    assert np.degrees(np.abs(out[..., 0:2])).max() < 0.5


def test_covariance_stays_symmetric_positive_definite(consistent):
    cov = consistent.cov
    assert np.array_equal(cov, np.swapaxes(cov, -1, -2))
    assert np.linalg.eigvalsh(cov).min() > 0.0


def position_rms(gps_delay_s: float, delay_ms: float) -> tuple[float, float]:
    """(RMS horizontal position error of the estimate after 5 s, GPS position NIS) over 5
    seeds of 30 s with the GPS ``gps_delay_s`` late and EKF2_GPS_DELAY ``delay_ms``."""
    flight = fly([stream(30.0, 100 + seed, gps_delay_s=gps_delay_s) for seed in range(5)],
                 matched(delay_ms))
    after = flight.times >= 5.0
    return float(np.sqrt(np.mean(flight.out_errors[after][..., 6:8] ** 2))), float(
        flight.nis["pos"].mean())


def test_the_horizon_absorbs_the_gps_delay():
    none = position_rms(0.0, 0.0)
    delayed = position_rms(0.11, 110.0)
    wrong = position_rms(0.11, 10.0)
    print(f"position RMS, NIS: no delay {none}, 110 ms known {delayed}, 110 ms believed 10 ms "
          f"{wrong}")
    assert delayed[0] < 1.25 * none[0]
    assert delayed[1] < 1.2
    assert wrong[0] > 3.0 * delayed[0]


def test_without_gps_the_horizontal_position_turns_invalid_after_the_timeout():
    flight = fly([stream(30.0, 7, gps_off_s=15.0)], matched(), every=10)
    flags = flight.status[:, 0, L.ST_FLAGS].astype(int)
    valid = (flags & L.FLAG_POS_HORIZ_REL) != 0
    t = flight.times
    # the last fix arrives before 15 s, taken 110 ms earlier; the timeout runs on the horizon
    assert valid[t < 19.8].all() and not valid[t > 20.2].any()
    assert (flags[t > 20.2] & L.FLAG_CONST_POS_MODE).all()
    assert (flight.status[t > 20.2, 0, L.ST_POS_HORIZ_VALID] == 0).all()
    assert np.isfinite(flight.estimates).all()  # dead reckoning goes on


def test_gps_glitches_are_rejected_and_a_lasting_jump_is_reset_to():
    jump = np.array([50.0, 0.0, 0.0])
    streams = [stream(40.0, 9), stream(40.0, 9, gps_jump=(20.0, 23.0, jump)),
               stream(40.0, 9, gps_jump=(20.0, 99.0, jump))]
    flight = fly(streams, matched(), every=10)
    t = flight.times
    est = flight.estimates[..., L.E_POS:L.E_POS + 3]
    # a 3 s glitch: rejected, the estimate moves less than 0.5 m from the clean flight's
    moved = np.abs(est[:, 1] - est[:, 0]).max()
    assert moved < 0.5
    during = (t > 20.5) & (t < 22.9)
    assert (flight.status[during, 1, L.ST_FLAGS].astype(int) & L.FLAG_GPS_GLITCH).all()
    final = flight.status[-1]
    assert final[1, L.ST_N_POS_REJECTED] >= 22 and final[1, L.ST_N_POS_RESETS] == 0
    assert final[0, L.ST_N_POS_REJECTED] == 0
    # a jump that stays: rejected while the velocity still fuses, then after 14 s (EKF2's
    # 2 reset_timeout_max) the position is reset to the GPS; the velocity never is
    assert final[2, L.ST_N_POS_RESETS] == 1 and final[2, L.ST_N_VEL_RESETS] == 0
    reset_at = t[np.argmax(flight.status[:, 2, L.ST_N_POS_RESETS] > 0)]
    assert 33.9 < reset_at < 34.3  # 14 s after the last fused fix (taken at 19.88 s)
    assert abs(est[-1, 2, 0] - est[-1, 0, 0] - 50.0) < 0.5
    assert np.abs(est[t < 34.0, 2] - est[t < 34.0, 0]).max() < 0.5


def test_the_first_call_gives_a_usable_estimate():
    s = stream(1.0, 11)
    memory, estimate = new_memory(1), np.zeros((1, L.E_COUNT))
    status = np.zeros((1, L.ST_COUNT))
    ekf_tick(s.inputs[:1], pack_ekf_params(matched()), memory, estimate, status)
    e = error_state(s, 0, estimate[0, 6:10], estimate[0, 3:6], estimate[0, 0:3], np.zeros(3),
                    np.zeros(3))
    assert status[0, L.ST_ALIGNED] == 1.0 and status[0, L.ST_POS_HORIZ_VALID] == 1.0
    assert np.degrees(np.abs(e[0:2])).max() < 2.0 and np.degrees(abs(e[2])) < 10.0
    assert np.abs(e[3:6]).max() < 0.3 and np.abs(e[6:8]).max() < 0.3


def test_alignment_and_position_wait_for_their_first_readings():
    s = stream(3.0, 12)
    inputs = s.inputs.copy()
    inputs[:500, L.I_MAG_NEW] = 0.0    # the magnetometer from 1 s on
    inputs[:1000, L.I_GPS_NEW] = 0.0   # the GPS from 2 s on
    memory, estimate = new_memory(1), np.zeros((1, L.E_COUNT))
    status = np.zeros((1, L.ST_COUNT))
    packed = pack_ekf_params(matched())
    aligned, valid = [], []
    for k in range(len(inputs)):
        ekf_tick(inputs[k:k + 1], packed, memory, estimate, status)
        aligned.append(status[0, L.ST_ALIGNED])
        valid.append(status[0, L.ST_POS_HORIZ_VALID])
        assert np.isfinite(estimate).all()
        if k == 0:
            assert status[0, L.ST_TILT_ALIGNED] == 1.0 and status[0, L.ST_YAW_ALIGNED] == 0.0
            assert np.array_equal(estimate[0, 0:6], np.zeros(6))
    aligned, valid, t = np.array(aligned), np.array(valid), s.inputs[:, L.I_TIME_S]
    # the horizon reaches the magnetometer 110 ms (the largest delay) after it arrived, a GPS
    # fix (taken 110 ms before it arrived) at once
    assert not aligned[t < 1.1].any() and aligned[t > 1.11].all()
    assert not valid[t < 2.0].any() and valid[t > 2.01].all()
    e = error_state(s, len(t) - 1, estimate[0, 6:10], estimate[0, 3:6], estimate[0, 0:3],
                    np.zeros(3), np.zeros(3))
    assert np.abs(e[6:8]).max() < 0.2 and np.degrees(abs(e[2])) < 10.0


def test_a_batch_equals_single_calls_bit_for_bit():
    streams = [stream(4.0, 20 + seed) for seed in range(4)]
    packed = pack_ekf_params(matched())
    inputs = np.stack([s.inputs for s in streams], axis=1)
    batch = (new_memory(4), np.zeros((4, L.E_COUNT)), np.zeros((4, L.ST_COUNT)))
    singles = [(new_memory(1), np.zeros((1, L.E_COUNT)), np.zeros((1, L.ST_COUNT)))
               for _ in streams]
    for k in range(len(inputs)):
        ekf_tick(inputs[k], packed, *batch)
        for i, single in enumerate(singles):
            ekf_tick(inputs[k, i:i + 1], packed, *single)
    for i, (memory, estimate, status) in enumerate(singles):
        assert np.array_equal(batch[0][i], memory[0])
        assert np.array_equal(batch[1][i], estimate[0])
        assert np.array_equal(batch[2][i], status[0])


def test_repeated_and_older_stamps_propagate_nothing_and_gaps_are_clamped():
    s = stream(1.0, 13)
    inputs = s.inputs
    quiet = [k for k in range(100, 200)
             if not inputs[k, [L.I_GPS_NEW, L.I_MAG_NEW, L.I_BARO_NEW]].any()]
    last = quiet[-1]
    memory, estimate = new_memory(1), np.zeros((1, L.E_COUNT))
    status = np.zeros((1, L.ST_COUNT))
    packed = pack_ekf_params(matched())
    for k in range(last + 1):
        ekf_tick(inputs[k:k + 1], packed, memory, estimate, status)
    before = memory.copy()
    ekf_tick(inputs[last:last + 1], packed, memory, estimate, status)  # the same stamp again
    ekf_tick(inputs[quiet[0]:quiet[0] + 1], packed, memory, estimate, status)  # an older one
    assert np.array_equal(memory, before)
    gap = inputs[last + 1:last + 2].copy()
    gap[0, L.I_TIME_S] += 0.5  # half a second without IMU: integrated as 0.1 s, counted
    ekf_tick(gap, packed, memory, estimate, status)
    assert status[0, L.ST_N_IMU_GAPS] == 1.0
    assert np.isfinite(estimate).all()


def test_a_full_imu_ring_moves_the_horizon_early():
    # 1250 Hz readings, each its own prediction at EKF2_PREDICT_US's minimum (1 ms: a reading of
    # 0.8 ms completes it, being over 1 ms less half a reading), with a 300 ms delay need 375
    # entries: the ring holds IMU_CAP ahead of the horizon, so it runs IMU_CAP readings
    # behind, and readings older are dropped
    s = stream(1.0, 14, imu_hz=1250.0, gps_delay_s=0.3)
    memory, estimate = new_memory(1), np.zeros((1, L.E_COUNT))
    status = np.zeros((1, L.ST_COUNT))
    packed = pack_ekf_params(dataclasses.replace(matched(300.0), predict_us=1000))
    for k in range(len(s.inputs)):
        ekf_tick(s.inputs[k:k + 1], packed, memory, estimate, status)
    lag = s.inputs[-1, L.I_TIME_S] - status[0, L.ST_HORIZON_TIME_S]
    assert lag == pytest.approx(L.IMU_CAP * s.dt, abs=1e-9)
    assert status[0, L.ST_N_DROPPED] > 0 and np.isfinite(estimate).all()
