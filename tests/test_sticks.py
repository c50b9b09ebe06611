"""Flying by sticks (``autopilot.commander.sticks``): PX4's deadzone and expo against their
closed forms, the stick-to-setpoint mapping in the heading frame, MANUAL_CONTROL's ranges,
and the stick-loss failsafe on both clocks."""

from __future__ import annotations

import math

import pytest

from autopilot.commander.failsafes import FailsafeAction, Failsafes, Instant
from autopilot.commander.sticks import Sticks, deadzone, expo, manual_setpoint


class _Settings:
    def __init__(self, **values):
        self.values = {"MPC_HOLD_DZ": 0.1, "MPC_XY_MAN_EXPO": 0.6, "MPC_Z_MAN_EXPO": 0.6,
                       "MPC_YAW_EXPO": 0.6, "MPC_VEL_MANUAL": 2.0, "MPC_Z_VEL_MAX_UP": 1.0,
                       "MPC_Z_VEL_MAX_DN": 0.5, "MPC_MAN_TILT_MAX": 20.0, "MPC_MAN_Y_MAX": 60.0,
                       "COM_RC_LOSS_T": 0.5, "NAV_RCL_ACT": 2, "AP_LINK_SIMTIME": 0, **values}

    def value(self, name):
        return self.values[name]


@pytest.mark.parametrize("v, dz, out", [
    (0.05, 0.1, 0.0), (-0.1, 0.1, 0.0), (0.55, 0.1, 0.5), (-1.0, 0.1, -1.0), (1.0, 0.0, 1.0),
])
def test_the_deadzone_is_zero_inside_and_rescaled_beyond(v, dz, out):
    assert deadzone(v, dz) == pytest.approx(out, abs=1e-15)


@pytest.mark.parametrize("v, e", [(0.5, 0.6), (-0.3, 0.2), (1.0, 0.6), (2.0, 0.6)])
def test_expo_is_the_cubic_blend(v, e):
    c = min(1.0, max(-1.0, v))
    assert expo(v, e) == pytest.approx((1 - e) * c + e * c ** 3, abs=1e-15)


def test_full_stick_is_the_manual_speed_in_the_heading_frame():
    s = _Settings()
    east_facing = manual_setpoint(Sticks(1.0, 0.0, 0.5, 0.0), math.pi / 2, s)
    assert east_facing.velocity_ned == pytest.approx((0.0, 2.0, 0.0), abs=1e-12)
    assert east_facing.tilt == pytest.approx((0.0, -math.radians(20.0)))  # nose down
    right = manual_setpoint(Sticks(0.0, 1.0, 0.5, 0.0), 0.0, s)
    assert right.velocity_ned == pytest.approx((0.0, 2.0, 0.0), abs=1e-12)
    assert right.tilt == pytest.approx((math.radians(20.0), 0.0))
    climb = manual_setpoint(Sticks(0.0, 0.0, 1.0, 0.0), 0.0, s)
    sink = manual_setpoint(Sticks(0.0, 0.0, 0.0, 0.0), 0.0, s)
    assert climb.velocity_ned[2] == pytest.approx(-1.0) and sink.velocity_ned[2] == pytest.approx(0.5)
    half = manual_setpoint(Sticks(0.0, 0.0, 0.5, 0.55), 0.0, s)
    assert half.yaw_rate == pytest.approx(math.radians(60.0) * (0.4 * 0.5 + 0.6 * 0.125))
    assert manual_setpoint(Sticks(0.05, -0.08, 0.52, 0.0), 1.0, s).centred
    assert not half.centred


@pytest.mark.parametrize("x, y, z, r, ok", [
    (0, 0, 500, 0, True), (1000, -1000, 1000, 1000, True), (1001, 0, 500, 0, False),
    (0, 0, -1, 0, False), (0, 0, 1001, 0, False), (0, 0, 500, -1001, False),
])
def test_manual_control_outside_its_ranges_is_dropped(x, y, z, r, ok):
    assert (Sticks.of(x, y, z, r) is not None) == ok


def test_sticks_lost_in_a_manual_mode_run_nav_rcl_act_once_and_say_when_back():
    failsafes = Failsafes(_Settings())
    heard = Instant(10.0, 10.0)
    assert failsafes.check_rc(True, None, Instant(99.0, 99.0), True) is None  # never heard
    assert failsafes.check_rc(True, heard, Instant(10.5, 10.5), True) is None
    lost = failsafes.check_rc(True, heard, Instant(10.51, 10.51), True)
    assert lost.action is FailsafeAction.RETURN
    assert [t.text for t in lost.texts] == ["Manual control lost", "Failsafe: returning"]
    assert failsafes.check_rc(True, heard, Instant(12.0, 12.0), True) is None  # once
    back = failsafes.check_rc(True, Instant(13.0, 13.0), Instant(13.01, 13.01), True)
    assert back.action is FailsafeAction.NONE and not failsafes.rc_lost
    # outside POSCTL/ALTCTL (a mission) the sticks may stop: nothing happens
    assert Failsafes(_Settings()).check_rc(False, heard, Instant(20.0, 20.0), True) is None
    # the lesser of the two clocks: a simulation at 5x does not lose them early
    assert failsafes.check_rc(True, heard, Instant(10.2, 11.0), True) is None
    landing = Failsafes(_Settings(NAV_RCL_ACT=3)).check_rc(True, heard, Instant(11.0, 11.0), True)
    assert landing.action is FailsafeAction.LAND
