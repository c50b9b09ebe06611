"""The jerk-limited commanded point against closed forms: the time-optimal rest-to-rest profile
(duration d/v + v/a + a/j when both limits are reached, (4 d/j)^(1/3) for a short move), the
jerk-limited stopping distance, the limits on the horizontal norm (not per axis) measured by
finite differences, straight lines, asymmetric vertical limits, continuity when the target
moves, velocity commands, and a planner failure that holds instead of raising."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.commander.setpoint_shaper import MotionLimits, SetpointShaper

DT_S = 0.002
LIMITS = MotionLimits(xy_speed_m_s=2.0, up_speed_m_s=1.0, down_speed_m_s=0.5,
                      xy_accel_m_s2=1.0, up_accel_m_s2=1.5, down_accel_m_s2=0.8, jerk_m_s3=2.0)


def fly(shaper: SetpointShaper, target, seconds: float, limits: MotionLimits = LIMITS,
        velocity=None) -> np.ndarray:
    """Step ``seconds``; rows of (t, p, v, a) after each step."""
    rows = []
    for k in range(round(seconds / DT_S)):
        shaper.step(None if target is None else np.asarray(target, dtype=float),
                    None if velocity is None else np.asarray(velocity, dtype=float),
                    math.nan, DT_S, limits)
        rows.append(((k + 1) * DT_S, *shaper.p, *shaper.v, *shaper.a))
    return np.array(rows)


def arrival_s(rows: np.ndarray, target, tol_m: float = 1e-9) -> float:
    """The first time the point is at ``target`` and at rest."""
    at = np.linalg.norm(rows[:, 1:4] - target, axis=1) < tol_m
    rest = np.linalg.norm(rows[:, 4:7], axis=1) < 1e-9
    return float(rows[np.nonzero(at & rest)[0][0], 0])


def rest_to_rest_s(d: float, v: float, a: float, j: float) -> float:
    """Duration of the time-optimal jerk-limited 1-D move of ``d`` from rest to rest.

    The acceleration pulse is symmetric, so each half covers its peak speed times half its
    length: d = v_p (v_p / a + a / j) while the acceleration limit is reached (v_p >= a^2/j),
    and T = d / v_p + v_p / a + a / j with v_p = min(v, that root); with neither limit reached
    the profile is four jerk phases of T / 4 and d = j T^3 / 32.
    """
    peak = a / 2 * (-a / j + math.sqrt((a / j) ** 2 + 4 * d / a))
    if min(peak, v) >= a * a / j:
        peak = min(peak, v)
        return d / peak + peak / a + a / j
    return (32 * d / j) ** (1 / 3)


@pytest.mark.parametrize("direction", [(1.0, 0.0), (0.0, -1.0), (1.0, 1.0), (-3.0, 4.0)])
@pytest.mark.parametrize("distance_m", [0.2, 1.0, 5.0, 20.0])
def test_a_horizontal_move_is_the_time_optimal_jerk_limited_profile(direction, distance_m):
    v, a, j = LIMITS.xy_speed_m_s, LIMITS.xy_accel_m_s2, LIMITS.jerk_m_s3
    u = np.array([*direction, 0.0]) / math.hypot(*direction)
    target = distance_m * u
    rows = fly(SetpointShaper(), target, distance_m / v + 6.0)
    expected_s = rest_to_rest_s(distance_m, v, a, j)
    assert arrival_s(rows, target) == pytest.approx(expected_s, abs=2 * DT_S)
    p, vel, acc = rows[:, 1:4], rows[:, 4:7], rows[:, 7:10]
    assert np.abs(p @ np.cross(u, (0, 0, 1))).max() < 1e-9   # on the straight line
    assert ((p - p[0]) @ u).max() <= distance_m + 1e-9          # never past the target
    assert np.linalg.norm(vel[:, :2], axis=1).max() <= v + 1e-9  # limits on the norm
    assert np.linalg.norm(acc[:, :2], axis=1).max() <= a + 1e-9
    jerk = np.linalg.norm(np.diff(acc[:, :2], axis=0), axis=1) / DT_S
    assert jerk.max() <= j * (1 + 1e-6)
    np.testing.assert_allclose(np.diff(p, axis=0) / DT_S, (vel[1:] + vel[:-1]) / 2, atol=2e-3)


def speed_change_s(v: float, a: float, j: float) -> float:
    """Duration of the fastest jerk-limited change of speed by ``v`` from and to zero
    acceleration: v / a + a / j when the acceleration limit is reached (v >= a^2 / j), else
    two jerk phases to the peak sqrt(v j): 2 sqrt(v / j)."""
    return v / a + a / j if v >= a * a / j else 2 * math.sqrt(v / j)


@pytest.mark.parametrize(("height_m", "speed", "accel_toward", "accel_away"), [
    (-3.0, LIMITS.up_speed_m_s, LIMITS.up_accel_m_s2, LIMITS.down_accel_m_s2),   # climb
    (3.0, LIMITS.down_speed_m_s, LIMITS.down_accel_m_s2, LIMITS.up_accel_m_s2),  # descent
])
def test_vertical_moves_use_their_own_speed_and_accelerations(height_m, speed, accel_toward,
                                                               accel_away):
    rows = fly(SetpointShaper(), (0.0, 0.0, height_m), 15.0)
    vz, az = rows[:, 6], rows[:, 9]
    j = LIMITS.jerk_m_s3
    assert np.abs(vz).max() == pytest.approx(speed, abs=1e-9)
    # speeding up toward the target, then braking with the other sign of acceleration; each
    # up to its limit or to the peak sqrt(v j) that the speed change leaves room for
    toward = np.sign(height_m)
    # (sampled every DT_S: a peak between samples is missed by at most j DT_S)
    assert (toward * az).max() == pytest.approx(min(accel_toward, math.sqrt(speed * j)), abs=j * DT_S)
    assert (-toward * az).max() == pytest.approx(min(accel_away, math.sqrt(speed * j)), abs=j * DT_S)
    ramps_s = speed_change_s(speed, accel_toward, j) + speed_change_s(speed, accel_away, j)
    expected_s = ramps_s + (abs(height_m) - speed * ramps_s / 2) / speed
    assert arrival_s(rows, (0.0, 0.0, height_m)) == pytest.approx(expected_s, abs=2 * DT_S)


def test_a_3d_move_from_rest_stays_on_the_straight_line():
    target = np.array([4.0, -2.0, -1.5])
    rows = fly(SetpointShaper(), target, 12.0)
    p = rows[:, 1:4]
    u = target / np.linalg.norm(target)
    off_line = p - np.outer(p @ u, u)
    assert np.linalg.norm(off_line, axis=1).max() < 1e-6
    assert arrival_s(rows, target, tol_m=1e-6) < 12.0


def test_the_stopping_point_is_the_jerk_limited_braking_distance():
    shaper = SetpointShaper()
    fly(shaper, None, 4.0, velocity=(0.0, 2.0, 0.0))     # cruising at 2 m/s east
    np.testing.assert_allclose(shaper.v, (0.0, 2.0, 0.0), atol=1e-9)
    v, a, j = 2.0, LIMITS.xy_accel_m_s2, LIMITS.jerk_m_s3
    stop = shaper.stopping_point(LIMITS)
    np.testing.assert_allclose(stop, shaper.p + (0.0, v * v / (2 * a) + v * a / (2 * j), 0.0),
                               atol=1e-9)
    rows = fly(shaper, stop, 6.0)                         # braking there is the fastest stop
    assert arrival_s(rows, stop, tol_m=1e-6) == pytest.approx(v / a + a / j, abs=2 * DT_S)


def test_a_new_target_mid_move_keeps_position_velocity_and_acceleration_continuous():
    shaper = SetpointShaper()
    first = fly(shaper, (10.0, 0.0, 0.0), 3.0)
    second = fly(shaper, (5.0, 5.0, -1.0), 15.0)
    rows = np.vstack([first, second])
    acc = rows[:, 7:10]
    jerk = np.linalg.norm(np.diff(acc, axis=0), axis=1) / DT_S
    assert jerk.max() <= math.sqrt(3) * LIMITS.jerk_m_s3 * (1 + 1e-6)  # per planning axis
    velocity_steps = np.linalg.norm(np.diff(rows[:, 4:7], axis=0), axis=1)
    assert velocity_steps.max() <= 2 * LIMITS.xy_accel_m_s2 * DT_S
    assert arrival_s(second, (5.0, 5.0, -1.0), tol_m=1e-6) < 15.0


def test_a_velocity_command_is_reached_within_the_limits_and_capped_at_the_speed_limit():
    shaper = SetpointShaper()
    rows = fly(shaper, None, 5.0, velocity=(3.0, 4.0, -2.0))  # 5 m/s asked, 2 m/s allowed
    np.testing.assert_allclose(shaper.v, (1.2, 1.6, -LIMITS.up_speed_m_s), atol=1e-9)
    np.testing.assert_allclose(shaper.a, 0.0, atol=1e-9)
    assert np.linalg.norm(rows[:, 7:9], axis=1).max() <= LIMITS.xy_accel_m_s2 + 1e-9


def test_non_finite_target_components_hold_the_points_own_coordinate():
    shaper = SetpointShaper()
    shaper.reset(np.array([1.0, 2.0, -3.0]), 0.0)
    fly(shaper, (math.nan, 4.0, math.inf), 6.0)
    np.testing.assert_allclose(shaper.p, (1.0, 4.0, -3.0), atol=1e-9)


def test_invalid_limits_hold_the_point_instead_of_raising():
    shaper = SetpointShaper()
    bad = MotionLimits(2.0, 1.0, 1.0, math.nan, 1.0, 1.0, 2.0)
    fly(shaper, (5.0, 0.0, 0.0), 1.0, limits=bad)
    np.testing.assert_allclose(shaper.p, 0.0)
    np.testing.assert_allclose(shaper.v, 0.0)
