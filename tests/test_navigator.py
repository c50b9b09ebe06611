"""The navigator alone: each mode's commanded point with numbers (a jerk-limited climb at
MPC_Z_VEL_MAX_UP against the closed-form profile, takeoff done within 0.1 m and |vz| < 0.3 m/s, descent at MPC_LAND_SPEED to a touchdown, RTL's
go-then-descend, a two-waypoint mission's events in order, offboard velocity, hold's stopping
point) and offboard refused without a fresh setpoint. The vehicle is an ideal follower of the
commanded point on the plant's clock; no sockets."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.arming import HomePosition
from autopilot.commander.commander import VehicleCommander
from autopilot.commander.events import (
    ACCEPTED,
    DENIED,
    TEMPORARILY_REJECTED,
    MissionEvent,
    OffboardSetpoint,
)
from autopilot.commander.land_detector import LandDetector
from autopilot.commander.mission import MissionItem, MissionStore
from autopilot.commander.modes import Mode
from autopilot.commander.navigator import Navigator, Phase
from autopilot.control.gains import load_gains
from autopilot.control.layout import R_POS, R_VEL
from autopilot.gcs.parameters import Parameters

TICK_S = 0.004
LEVEL = (1.0, 0.0, 0.0, 0.0)


def odometry(position, velocity=(0.0, 0.0, 0.0)) -> np.ndarray:
    """13 values: position NED m, velocity NED m/s, level attitude, no rotation."""
    return np.concatenate([position, velocity, LEVEL, np.zeros(3)])


class Flight:
    """A navigator flying an ideal vehicle that is where the commanded point is (not below the
    ground at z = 0, where it stands still); ``t_s`` is the plant's clock."""

    def __init__(self, params: Parameters, store: MissionStore | None = None,
                 start=(0.0, 0.0, 0.0)) -> None:
        self.params = params
        self.home = HomePosition()
        self.detector = LandDetector()
        self.outbox: deque = deque()
        self.store = store or MissionStore()
        self.nav = Navigator(params, self.store, self.home, self.detector, self.outbox)
        self.position = np.array(start, dtype=float)
        self.velocity = np.zeros(3)
        self.t_s = 0.0
        self.touchdowns: list[float] = []
        self.home.set(np.zeros(3))
        self.nav.on_armed(self.position, 0.0)
        self.detector.check_liftoff(-self.position[2])

    def odometry(self) -> np.ndarray:
        return odometry(self.position, self.velocity)

    def tick(self) -> None:
        """One control tick: the navigator moves the point, the vehicle follows it."""
        self.t_s = round(self.t_s + TICK_S, 9)
        if self.nav.fly(self.t_s, TICK_S, self.odometry()):
            self.touchdowns.append(self.t_s)
        self.position = self.nav.shaper.p.copy()
        self.velocity = self.nav.shaper.v.copy()
        if self.position[2] >= 0.0:
            self.position[2], self.velocity[2] = 0.0, 0.0
        self.detector.check_liftoff(-self.position[2])

    def run(self, duration_s: float, until=None) -> float:
        """Fly ``duration_s`` (or until ``until()``); returns the time flown."""
        start = self.t_s
        for _ in range(round(duration_s / TICK_S)):
            self.tick()
            if until is not None and until():
                break
        return self.t_s - start

    def events(self, kind=MissionEvent) -> list:
        return [e for e in self.outbox if isinstance(e, kind)]

    def texts(self) -> list[str]:
        return [e.text for e in self.outbox if hasattr(e, "text")]


@pytest.fixture
def params():
    return Parameters(load_gains("pd-ga"))


def local_waypoint(seq, north, east, down, radius_m=0.0, hold_s=0.0) -> MissionItem:
    return MissionItem(seq, mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_CMD_NAV_WAYPOINT,
                       param1=hold_s, param2=radius_m, x=north, y=east, z=down)


# --- takeoff ------------------------------------------------------------------------------------

def test_takeoff_climbs_the_point_at_mpc_z_vel_max_up_then_loiters(params):
    flight = Flight(params)
    up_m_s = params.value("MPC_Z_VEL_MAX_UP")
    assert flight.nav.takeoff().result == ACCEPTED
    assert flight.nav.mode is Mode.TAKEOFF and flight.nav.taking_off
    np.testing.assert_allclose(flight.nav.target, (0.0, 0.0, -params.value("MIS_TAKEOFF_ALT")))
    accel, jerk = params.value("MPC_ACC_UP_MAX"), params.value("MPC_JERK_AUTO")
    # the time-optimal jerk-limited climb: jerk to the acceleration limit, hold it, jerk back
    # to zero at the climb speed after v/a + a/j; the climb's mean speed is then half of it
    ramp_s = up_m_s / accel + accel / jerk
    flight.run(ramp_s)
    assert flight.nav.shaper.v[2] == pytest.approx(-up_m_s, abs=1e-9)
    assert flight.position[2] == pytest.approx(-up_m_s * ramp_s / 2, rel=1e-6)
    z0 = flight.position[2]
    flight.run(1.0)
    assert z0 - flight.position[2] == pytest.approx(up_m_s * 1.0, rel=1e-6)
    flight.run(10.0, until=lambda: flight.nav.mode is Mode.LOITER)
    assert flight.nav.mode is Mode.LOITER
    assert abs(flight.position[2] + 2.5) < 0.1 and abs(flight.velocity[2]) < 0.3
    assert flight.texts() == ["Takeoff to 2.5 m", "Takeoff complete"]
    # the point arrives at rest after d/v + v/a + a/j (4 s); it is slower than 0.3 m/s (and
    # within 0.1 m) from 0.55 s before: 0.5 s of jerk down from 0.25 m/s, 0.05 s of braking
    arrival_s = 2.5 / up_m_s + ramp_s
    assert flight.t_s == pytest.approx(arrival_s - 0.55, abs=2 * TICK_S)


@pytest.mark.parametrize(("height_error_m", "vz_m_s", "done"), [
    (0.05, 0.2, True), (0.0, -0.29, True), (0.09, 0.0, True),
    (0.15, 0.0, False), (0.05, 0.35, False), (0.05, -0.3, False),
])
def test_takeoff_is_complete_within_0_1_m_and_slower_than_0_3_m_s(params, height_error_m, vz_m_s,
                                                                  done):
    flight = Flight(params)
    flight.nav.takeoff(2.0)
    target_z = flight.nav.target[2]
    flight.nav.fly(1.0, TICK_S, odometry((0.0, 0.0, target_z + height_error_m), (0.0, 0.0, vz_m_s)))
    assert (flight.nav.mode is Mode.LOITER) is done


def test_takeoff_below_home_is_refused(params):
    flight = Flight(params)
    verdict = flight.nav.takeoff(-1.0)
    assert verdict == type(verdict)(DENIED, "Takeoff denied: altitude below home")
    assert flight.nav.mode is Mode.LOITER


# --- land and return ----------------------------------------------------------------------------

def test_land_descends_at_mpc_land_speed_and_touches_down(params):
    flight = Flight(params, start=(1.0, 2.0, -3.0))
    flight.nav.land()
    assert flight.nav.mode is Mode.LAND and flight.nav.phase is Phase.DESCEND
    flight.run(1.5)
    assert flight.nav.shaper.v[2] == pytest.approx(params.value("MPC_LAND_SPEED"))
    # the last MPC_LAND_ALT3 (1 m) above home: down to MPC_LAND_CRWL
    flight.run(10.0, until=lambda: flight.position[2] > -0.15)  # after the jerk-limited slow-down
    assert flight.nav.shaper.v[2] == pytest.approx(params.value("MPC_LAND_CRWL"))
    flight.run(10.0, until=lambda: bool(flight.touchdowns))
    assert flight.touchdowns and flight.detector.landed
    on_ground_s = flight.detector.stalled_since_s
    # the first tick at or after 1 s (the clocks are sums of ticks: within one tick and rounding)
    assert flight.touchdowns[0] - on_ground_s == pytest.approx(1.0, abs=TICK_S + 1e-9)
    np.testing.assert_allclose(flight.position[:2], (1.0, 2.0), atol=1e-9)


def test_rtl_goes_home_at_altitude_then_descends(params):
    flight = Flight(params, start=(6.0, -8.0, -4.0))
    flight.nav.return_to_launch()
    assert flight.nav.mode is Mode.RTL and flight.nav.phase is Phase.GO
    heights = []

    def descending() -> bool:
        heights.append(flight.position[2])
        return flight.nav.phase is Phase.DESCEND
    flight.run(20.0, until=descending)
    assert flight.nav.phase is Phase.DESCEND
    assert max(abs(z + 4.0) for z in heights) < 1e-9  # at the altitude of the start
    assert math.hypot(*flight.position[:2]) < params.value("NAV_ACC_RAD")
    assert max(abs(v) for v in flight.nav.shaper.v[:2]) <= params.value("MPC_XY_VEL_MAX") + 1e-9
    flight.run(20.0, until=lambda: bool(flight.touchdowns))
    assert flight.touchdowns and abs(flight.position[2]) < 1e-9


# --- mission ------------------------------------------------------------------------------------

def test_a_two_waypoint_mission_reaches_its_items_in_order(params):
    store = MissionStore()
    store.replace([local_waypoint(0, 4.0, 0.0, -2.0),
                   local_waypoint(1, 4.0, 3.0, -3.0, hold_s=1.0)])
    flight = Flight(params, store, start=(0.0, 0.0, -2.0))
    assert flight.nav.start_mission().result == ACCEPTED
    reached_at = {}

    def note():
        for e in flight.events():
            if e.kind == "reached":
                reached_at.setdefault(e.seq, flight.t_s)
        return flight.nav.mission_finished
    flight.run(30.0, until=note)
    assert flight.nav.mission_finished
    assert flight.events() == [MissionEvent("current", 0), MissionEvent("reached", 0),
                               MissionEvent("current", 1), MissionEvent("reached", 1)]
    assert flight.texts() == ["Mission finished"]
    assert 0 < reached_at[0] < reached_at[1]
    assert flight.t_s - reached_at[1] >= 1.0  # held 1 s at the last item before finishing
    assert math.dist(flight.position, (4.0, 3.0, -3.0)) < params.value("NAV_ACC_RAD")


def test_a_mission_from_the_ground_climbs_first(params):
    store = MissionStore()
    store.replace([local_waypoint(0, 3.0, 0.0, -2.0)])
    flight = Flight(params, store)
    flight.nav.start_mission()
    flight.tick()
    assert flight.nav.phase is Phase.CLIMB and flight.nav.taking_off
    flight.run(10.0, until=lambda: flight.nav.phase is Phase.NONE)
    assert abs(flight.position[2] + 2.0) < params.value("NAV_ACC_RAD")
    assert abs(flight.position[0]) < 1e-9  # straight up, not yet toward the item


def test_mission_refused_without_items_and_set_current_checks_the_index(params):
    flight = Flight(params)
    assert flight.nav.start_mission().result == DENIED
    flight.store.replace([local_waypoint(0, 1.0, 0.0, -2.0), local_waypoint(1, 2.0, 0.0, -2.0)])
    assert flight.nav.set_mission_current(1) and flight.store.current == 1
    assert not flight.nav.set_mission_current(2) and flight.store.current == 1


# --- offboard and hold --------------------------------------------------------------------------

def test_offboard_velocity_is_followed_within_the_speed_limit(params):
    flight = Flight(params, start=(0.0, 0.0, -2.0))
    flight.nav.set_offboard_setpoint(OffboardSetpoint(None, (3.0, 0.0, 0.0), math.nan, 0.0))
    flight.nav.start_offboard()
    flight.run(3.0)
    np.testing.assert_allclose(flight.nav.shaper.v, (params.value("MPC_XY_VEL_MAX"), 0.0, 0.0))
    ref = flight.nav.reference()
    np.testing.assert_allclose(ref[R_POS:R_POS + 3], flight.nav.shaper.p)
    np.testing.assert_allclose(ref[R_VEL:R_VEL + 3], flight.nav.shaper.v)


def test_hold_while_moving_targets_the_stopping_point(params):
    flight = Flight(params, start=(0.0, 0.0, -2.0))
    flight.nav.set_offboard_setpoint(OffboardSetpoint(None, (2.0, 0.0, 0.0), math.nan, 0.0))
    flight.nav.start_offboard()
    flight.run(3.0)  # at 2 m/s after v/a + a/j = 2.25 s
    x, v = flight.nav.shaper.p[0], flight.nav.shaper.v[0]
    assert v == pytest.approx(2.0, abs=1e-9)
    flight.nav.hold(Mode.POSCTL)
    accel, jerk = params.value("MPC_ACC_HOR"), params.value("MPC_JERK_AUTO")
    # jerk-limited braking lasts v/a + a/j with a mean speed of v/2
    assert flight.nav.target[0] == pytest.approx(x + v * v / (2 * accel) + v * accel / (2 * jerk))
    flight.run(5.0)
    assert flight.position[0] == pytest.approx(flight.nav.target[0], abs=1e-3)


@pytest.mark.parametrize(("setpoint_age_s", "result"), [
    (None, TEMPORARILY_REJECTED), (0.0, ACCEPTED), (0.5, ACCEPTED), (0.6, TEMPORARILY_REJECTED),
])
def test_offboard_needs_a_fresh_setpoint(params, setpoint_age_s, result):
    commander = VehicleCommander(params, MissionStore())
    commander.setpoint(0.0, odometry((0.0, 0.0, 0.0)))
    commander.arm()
    now_s = 100.0
    if setpoint_age_s is not None:
        commander.set_offboard_setpoint(OffboardSetpoint((1.0, 0.0, -2.0), None, math.nan,
                                                         now_s - setpoint_age_s))
    commander.setpoint(setpoint_age_s or 0.0, odometry((0.0, 0.0, 0.0)))  # as old in plant time
    verdict = commander.start_offboard(now_s)
    assert verdict.result == result
    assert (commander.mode is Mode.OFFBOARD) is (result == ACCEPTED)
    if result == TEMPORARILY_REJECTED:
        assert verdict.reason == "Offboard denied: no setpoints"
        assert commander.drain_events()[-1].text == "Offboard denied: no setpoints"
