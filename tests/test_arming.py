"""Arming alone and through the commander: the pre-arm checks with numbers (tilt against
COM_ARM_MAX_TILT, speed against 0.5 m/s, no position), force arming, disarming, home set where
the vehicle armed. Synthetic odometry on the plant's clock; no sockets."""

import math

import numpy as np
import pytest

from autopilot.commander.arming import (
    ARM_MAX_SPEED_M_S,
    Arming,
    ArmingState,
    HomePosition,
    tilt_deg,
)
from autopilot.commander.commander import VehicleCommander
from autopilot.commander.events import ACCEPTED, DENIED, StatusText
from autopilot.commander.mission import MissionStore
from autopilot.control.gains import load_gains
from autopilot.gcs.parameters import Parameters
from link.frames import quat_to_euler


def quaternion(roll_deg=0.0, pitch_deg=0.0, yaw_deg=0.0) -> np.ndarray:
    """(w, x, y, z) of ZYX Euler angles in degrees."""
    r, p, y = (math.radians(a) / 2 for a in (roll_deg, pitch_deg, yaw_deg))
    return np.array([
        math.cos(r) * math.cos(p) * math.cos(y) + math.sin(r) * math.sin(p) * math.sin(y),
        math.sin(r) * math.cos(p) * math.cos(y) - math.cos(r) * math.sin(p) * math.sin(y),
        math.cos(r) * math.sin(p) * math.cos(y) + math.sin(r) * math.cos(p) * math.sin(y),
        math.cos(r) * math.cos(p) * math.sin(y) - math.sin(r) * math.sin(p) * math.cos(y)])


def odometry(position=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0), roll_deg=0.0, pitch_deg=0.0,
             yaw_deg=0.0) -> np.ndarray:
    """13 values: position NED m, velocity NED m/s, quaternion wxyz, body rates rad/s."""
    attitude = quaternion(roll_deg, pitch_deg, yaw_deg)
    return np.concatenate([position, velocity, attitude, np.zeros(3)])


@pytest.fixture
def params():
    return Parameters(load_gains("pd-ga"))


@pytest.fixture
def arming(params):
    return Arming(params, HomePosition())


def euler_of(odom):
    return quat_to_euler(odom[6:10])


def test_the_tilt_of_the_test_quaternions():
    assert tilt_deg(euler_of(odometry(roll_deg=20.0))) == pytest.approx(20.0)
    assert tilt_deg(euler_of(odometry(pitch_deg=-10.0))) == pytest.approx(10.0)
    assert tilt_deg(euler_of(odometry(yaw_deg=170.0))) == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize(("odom", "problem"), [
    (odometry(), ""),
    (odometry(roll_deg=10.0), ""),
    (odometry(roll_deg=20.0), "vehicle not level"),
    (odometry(pitch_deg=16.0), "vehicle not level"),
    (odometry(roll_deg=10.0, pitch_deg=12.0), "vehicle not level"),  # 15.6 deg together
    (odometry(velocity=(0.4, 0.0, 0.0)), ""),
    (odometry(velocity=(0.4, 0.4, 0.0)), "vehicle moving"),          # 0.57 m/s
    (odometry(velocity=(0.0, 0.0, 0.6)), "vehicle moving"),
    (None, "no position data yet"),
])
def test_pre_arm_checks(arming, params, odom, problem):
    assert params.value("COM_ARM_MAX_TILT") == 15.0 and ARM_MAX_SPEED_M_S == 0.5
    euler = (0.0, 0.0, 0.0) if odom is None else euler_of(odom)
    assert arming.problem(odom, euler) == problem


@pytest.mark.parametrize(("roll_deg", "max_tilt_deg", "result"), [
    (20.0, 15.0, DENIED), (10.0, 15.0, ACCEPTED), (20.0, 25.0, ACCEPTED), (5.0, 4.0, DENIED),
])
def test_arming_against_com_arm_max_tilt(arming, params, roll_deg, max_tilt_deg, result):
    params.set("COM_ARM_MAX_TILT", max_tilt_deg)
    odom = odometry(roll_deg=roll_deg)
    verdict = arming.arm(odom, euler_of(odom))
    assert verdict.result == result
    assert arming.armed is (result == ACCEPTED)
    if result == DENIED:
        assert verdict.reason == "Arming denied: vehicle not level"


def test_force_arms_tilted_or_moving_but_never_without_position(arming):
    verdict = arming.arm(None, (0.0, 0.0, 0.0), force=True)
    assert verdict.reason == "Arming denied: no position data yet"
    assert arming.state is ArmingState.DISARMED
    odom = odometry(velocity=(1.0, 0.0, 0.0), roll_deg=30.0)
    assert arming.arm(odom, euler_of(odom)).result == DENIED
    assert arming.arm(odom, euler_of(odom), force=True).result == ACCEPTED
    assert arming.state is ArmingState.ARMED


def test_home_is_set_at_arming(arming):
    assert arming.home.position_ned is None
    odom = odometry(position=(1.0, -2.0, -0.1))
    arming.arm(odom, euler_of(odom))
    np.testing.assert_allclose(arming.home.position_ned, (1.0, -2.0, -0.1))
    assert arming.home.version == 1
    again = odometry(position=(5.0, 5.0, -3.0))
    assert arming.arm(again, euler_of(again)).result == ACCEPTED   # already armed: nothing moves
    assert arming.home.version == 1


@pytest.mark.parametrize(("landed", "force", "result", "state"), [
    (True, False, ACCEPTED, ArmingState.DISARMED),
    (False, False, DENIED, ArmingState.ARMED),
    (False, True, ACCEPTED, ArmingState.DISARMED),
])
def test_disarming_in_the_air_needs_force(arming, landed, force, result, state):
    odom = odometry()
    arming.arm(odom, euler_of(odom))
    verdict = arming.disarm(landed, force)
    assert verdict.result == result and arming.state is state
    if result == DENIED:
        assert verdict.reason == "Disarming denied: not landed"


# --- through the commander --------------------------------------------------------------------

def test_commander_refuses_arming_tilted_and_says_why(params):
    commander = VehicleCommander(params, MissionStore())
    commander.setpoint(0.0, odometry(roll_deg=20.0))
    verdict = commander.arm()
    assert verdict.result == DENIED and not commander.armed
    assert commander.drain_events() == [StatusText(2, "Arming denied: vehicle not level")]
    assert commander.status().arming_problem == "vehicle not level"
    commander.setpoint(0.004, odometry(roll_deg=10.0))
    assert commander.status().arming_problem == ""
    assert commander.arm().result == ACCEPTED and commander.armed
    assert [e.text for e in commander.drain_events()] == ["Armed by external command"]


def test_commander_home_is_the_first_position_then_where_it_armed(params):
    commander = VehicleCommander(params, MissionStore())
    assert commander.home_ned is None and commander.position_ned() is None
    assert commander.arm().reason == "Arming denied: no position data yet"
    commander.setpoint(0.0, odometry(position=(0.0, 0.0, 0.0)))
    assert commander.home_ned == (0.0, 0.0, 0.0)
    for k in range(1, 50):  # the vehicle is carried to another spot, disarmed
        commander.setpoint(k * 0.004, odometry(position=(2.0, 1.0, -0.05)))
    assert commander.home_ned == (0.0, 0.0, 0.0)
    version = commander.home_version
    assert commander.arm().result == ACCEPTED
    assert commander.home_ned == pytest.approx((2.0, 1.0, -0.05))
    assert commander.home_version == version + 1
    assert commander.home_geodetic[2] == pytest.approx(commander.origin.alt_m + 0.05)


def test_commander_disarms_on_the_ground_and_not_in_the_air(params):
    commander = VehicleCommander(params, MissionStore())
    commander.setpoint(0.0, odometry())
    commander.arm()
    commander.setpoint(0.004, odometry(position=(0.0, 0.0, -1.0)))  # lifted off (> 0.3 m)
    assert not commander.landed
    assert commander.disarm().result == DENIED and commander.armed
    assert commander.disarm(force=True).result == ACCEPTED and not commander.armed
    assert commander.landed
    texts = [e.text for e in commander.drain_events()]
    assert texts[-2:] == ["Disarming denied: not landed", "Disarmed by external command"]
