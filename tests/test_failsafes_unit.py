"""The failsafes alone and applied by the commander, on clocks the test drives: offboard
setpoints lost after COM_OF_LOSS_T, the ground-station heartbeat lost after COM_DL_LOSS_T with
NAV_GCS_ACT's action and "regained", the sensor stream lost with COM_SNS_LOSS_ACT; a silence
counts the lesser of wall-clock and simulated time (the same timeouts at any speed). No sockets.

(The end-to-end failsafes over real processes are in test_failsafes.py.)"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.commander import VehicleCommander
from autopilot.commander.events import OffboardSetpoint
from autopilot.commander.failsafes import FailsafeAction, Failsafes, Instant
from autopilot.commander.mission import MissionStore
from autopilot.commander.modes import Mode
from autopilot.control.gains import load_gains
from autopilot.estimation.layout import ST_ALIGNED, ST_COUNT, ST_POS_HORIZ_VALID, ST_POS_VERT_VALID
from autopilot.gcs.parameters import Parameters

TICK_S = 0.004


def odometry(down_m: float) -> np.ndarray:
    """13 values at north 0, east 0, ``down_m``, at rest and level."""
    return np.concatenate([(0.0, 0.0, down_m), np.zeros(3), (1.0, 0.0, 0.0, 0.0), np.zeros(3)])


@pytest.fixture
def params():
    return Parameters(load_gains("pd-ga"))


class Flight:
    """A commander hovering 2 m up, its plant clock driven by ``to``; at speed 1 the wall clock
    reads ``WALL_OFFSET_S`` more than the plant's."""

    WALL_OFFSET_S = 100.0

    def __init__(self, commander: VehicleCommander, t_s: float) -> None:
        self.commander = commander
        self.t_s = t_s

    def to(self, t_s: float) -> None:
        """Control ticks (hovering 2 m up) until plant time ``t_s``."""
        while self.t_s + TICK_S <= t_s + 1e-12:
            self.t_s += TICK_S
            self.commander.setpoint(self.t_s, odometry(-2.0))

    def supervise_at(self, wall_s: float) -> None:
        """Run the plant clock to ``wall_s - WALL_OFFSET_S``, then the link failsafes at ``wall_s``."""
        self.to(wall_s - self.WALL_OFFSET_S)
        self.commander.supervise(wall_s)


@pytest.fixture
def flight(params):
    """A commander armed on the ground, then hovering 2 m up in POSCTL (plant time 0.1 s)."""
    commander = VehicleCommander(params, MissionStore())
    commander.setpoint(0.0, odometry(0.0))
    assert commander.arm().accepted
    commander.setpoint(TICK_S, odometry(-2.0))
    commander.hold(Mode.POSCTL)
    for k in range(2, 25):
        commander.setpoint(k * TICK_S, odometry(-2.0))
    assert not commander.landed and commander.mode is Mode.POSCTL
    commander.drain_events()
    return Flight(commander, 24 * TICK_S)


@pytest.fixture
def flying(flight):
    return flight.commander


def texts(commander) -> list[str]:
    return [e.text for e in commander.drain_events() if hasattr(e, "text")]


# --- the unit -----------------------------------------------------------------------------------

def at(s: float) -> Instant:
    """The instant ``s`` on both clocks (real time)."""
    return Instant(s, s)


def test_offboard_setpoints_are_fresh_for_com_of_loss_t(params):
    failsafes = Failsafes(params)
    received = at(10.0)
    assert params.value("COM_OF_LOSS_T") == 0.5
    assert failsafes.offboard_fresh(received, at(10.5))
    assert not failsafes.offboard_fresh(received, at(10.51))
    assert not failsafes.offboard_fresh(None, at(10.0))
    assert failsafes.check_offboard(True, received, at(10.5)) is None
    assert failsafes.check_offboard(False, received, at(99.0)) is None  # not in OFFBOARD: nothing
    decision = failsafes.check_offboard(True, received, at(10.51))
    assert decision.action is FailsafeAction.HOLD
    assert [t.text for t in decision.texts] == ["Offboard setpoints lost: holding"]


@pytest.mark.parametrize(("speed", "wall_gap_s", "fresh"), [
    (5.0, 0.5, True),     # 2.5 s of plant time, but the wall-clock sender kept its rate
    (5.0, 0.51, False),
    (0.1, 0.51, True),    # a slowed simulation: 51 ms of plant time, far from a loss
    (0.1, 5.0, True),     # 0.5 s of plant time: exactly COM_OF_LOSS_T, not yet
    (0.1, 5.2, False),
    (0.0, 1e6, True),     # the plant stopped (lockstep, paused): no time passes, nothing lost
])
def test_a_silence_counts_the_lesser_of_wall_and_plant_time(params, speed, wall_gap_s, fresh):
    received = Instant(10.0, 3.0)
    now = Instant(10.0 + wall_gap_s, 3.0 + speed * wall_gap_s)
    assert now.since(received) == pytest.approx(min(wall_gap_s, speed * wall_gap_s))
    assert Failsafes(params).offboard_fresh(received, now) is fresh


def test_the_ground_station_is_watched_only_once_heard(params):
    failsafes = Failsafes(params)
    assert failsafes.check_gcs(at(1000.0), flying=True) is None
    failsafes.gcs_heartbeat(at(0.0))
    assert failsafes.check_gcs(at(params.value("COM_DL_LOSS_T")), flying=True) is None  # not yet
    assert failsafes.check_gcs(at(5.01), flying=True) is not None
    assert failsafes.check_gcs(at(6.0), flying=True) is None  # said once
    assert failsafes.gcs_lost


@pytest.mark.parametrize(("nav_gcs_act", "flying", "action", "said"), [
    (0, True, FailsafeAction.NONE, []),
    (1, True, FailsafeAction.HOLD, ["Failsafe: holding"]),
    (2, True, FailsafeAction.LAND, ["Failsafe: landing"]),
    (3, True, FailsafeAction.RETURN, ["Failsafe: returning"]),
    (2, False, FailsafeAction.NONE, []),  # on the ground: only told
])
def test_gcs_loss_decisions(params, nav_gcs_act, flying, action, said):
    params.set("NAV_GCS_ACT", nav_gcs_act)
    failsafes = Failsafes(params)
    failsafes.gcs_heartbeat(at(0.0))
    decision = failsafes.check_gcs(at(5.5), flying)
    assert decision.action is action
    assert [t.text for t in decision.texts] == ["Connection to ground station lost"] + said
    failsafes.gcs_heartbeat(at(6.0))
    back = failsafes.check_gcs(at(6.1), flying)
    assert back.action is FailsafeAction.NONE and not failsafes.gcs_lost
    assert [t.text for t in back.texts] == ["Ground station connection regained"]


@pytest.mark.parametrize(("com_sns_loss_act", "flying", "action"), [
    (0, True, None), (1, True, FailsafeAction.HOLD), (2, True, FailsafeAction.LAND),
    (2, False, None),
])
def test_sensor_loss_decisions(params, com_sns_loss_act, flying, action):
    params.set("COM_SNS_LOSS_ACT", com_sns_loss_act)
    decision = Failsafes(params).check_sensors(flying)
    assert (None if decision is None else decision.action) is action


# --- applied by the commander -------------------------------------------------------------------

def test_nav_gcs_act_2_lands_once_the_heartbeat_is_silent_then_says_regained(params, flight):
    flying = flight.commander
    params.set("NAV_GCS_ACT", 2)
    params.set("COM_DL_LOSS_T", 1.0)
    flight.to(0.2)
    flying.gcs_heartbeat(100.2)
    for now_s in np.arange(100.2, 101.2, 0.01):   # the ground-station poll, every 10 ms
        flight.supervise_at(float(now_s))
    flight.supervise_at(101.2)                      # silent exactly COM_DL_LOSS_T: not yet
    assert flying.mode is Mode.POSCTL and not flying.gcs_lost
    flight.supervise_at(101.212)
    assert flying.mode is Mode.LAND and flying.gcs_lost
    assert flying.status().gcs_lost
    assert texts(flying) == ["Connection to ground station lost", "Failsafe: landing"]
    flight.to(1.22)
    assert flying.landed_state == mavlink.MAV_LANDED_STATE_LANDING
    flying.gcs_heartbeat(103.0)
    flying.supervise(103.0)
    assert not flying.gcs_lost and flying.mode is Mode.LAND  # regained does not undo the landing
    assert texts(flying) == ["Ground station connection regained"]


def test_a_ground_station_silent_on_the_wall_clock_only_is_not_lost(params, flight):
    """A stalled plant (no control ticks) never runs the 5 s out, however long the wall says."""
    flying = flight.commander
    params.set("NAV_GCS_ACT", 2)
    flying.gcs_heartbeat(100.1)
    flying.supervise(1000.0)
    assert not flying.gcs_lost and flying.mode is Mode.POSCTL
    flight.to(0.1 + params.value("COM_DL_LOSS_T") + 0.01)   # the plant runs again
    flying.supervise(1000.0)
    assert flying.gcs_lost and flying.mode is Mode.LAND


@pytest.mark.parametrize(("nav_gcs_act", "mode"), [
    (0, Mode.POSCTL), (1, Mode.LOITER), (2, Mode.LAND), (3, Mode.RTL),
])
def test_nav_gcs_act_picks_the_mode(params, flight, nav_gcs_act, mode):
    params.set("NAV_GCS_ACT", nav_gcs_act)
    flight.commander.gcs_heartbeat(100.1)
    flight.supervise_at(100.1 + params.value("COM_DL_LOSS_T") + 0.01)
    assert flight.commander.mode is mode


def test_gcs_loss_on_the_ground_is_only_told(params):
    params.set("NAV_GCS_ACT", 2)
    commander = VehicleCommander(params, MissionStore())
    commander.setpoint(0.0, odometry(0.0))
    commander.gcs_heartbeat(0.0)
    commander.setpoint(6.0, odometry(0.0))
    commander.supervise(6.0)
    assert commander.gcs_lost and commander.mode is Mode.LOITER
    assert texts(commander) == ["Connection to ground station lost"]


def test_offboard_loss_holds_where_braking_ends(params, flight):
    flying = flight.commander
    flight.to(0.2)
    flying.set_offboard_setpoint(OffboardSetpoint((1.0, 0.0, -2.0), None, math.nan, 100.2))
    assert flying.start_offboard(100.4).accepted
    flight.supervise_at(100.7)
    assert flying.mode is Mode.OFFBOARD
    flight.supervise_at(100.712)
    assert flying.mode is Mode.LOITER
    assert texts(flying) == ["Offboard setpoints lost: holding"]


@pytest.mark.parametrize(("com_sns_loss_act", "mode", "said"), [
    (0, Mode.POSCTL, []),
    (1, Mode.LOITER, ["Failsafe: sensors lost, holding"]),
    (2, Mode.LAND, ["Failsafe: sensors lost, landing"]),
])
def test_sensor_loss_in_the_air(params, flying, com_sns_loss_act, mode, said):
    params.set("COM_SNS_LOSS_ACT", com_sns_loss_act)
    flying.sensors_lost("sensor stream lost for 0.5 s")
    assert flying.mode is mode
    assert texts(flying) == said


# --- the position failsafe (a vehicle on its estimate) ----------------------------------------

def test_the_position_loss_is_told_once_and_only_after_a_first_valid_position(params):
    failsafes = Failsafes(params)
    assert failsafes.check_position(False, flying=True) is None  # the filter is starting
    assert failsafes.check_position(True, flying=True) is None
    decision = failsafes.check_position(False, flying=True)
    assert decision.action is FailsafeAction.DESCEND
    assert [t.text for t in decision.texts] == ["Local position estimate invalid",
                                                "Failsafe: no position, descending"]
    assert failsafes.check_position(False, flying=True) is None  # said once
    back = failsafes.check_position(True, flying=True)
    assert back.action is FailsafeAction.NONE
    assert [t.text for t in back.texts] == ["Local position estimate valid"]
    on_ground = failsafes.check_position(False, flying=False)
    assert on_ground.action is FailsafeAction.NONE  # on the ground: only told


def test_a_lost_position_lands_level_on_the_height_and_refuses_the_position_modes(flight):
    commander = flight.commander
    status = np.zeros(ST_COUNT)
    status[[ST_ALIGNED, ST_POS_HORIZ_VALID, ST_POS_VERT_VALID]] = 1.0
    commander.watch_estimator(status)
    flight.to(flight.t_s + 0.1)
    assert commander.mode is Mode.POSCTL and texts(commander) == []
    status[ST_POS_HORIZ_VALID] = 0.0
    _, position_control = commander.setpoint(flight.t_s + TICK_S, odometry(-2.0))
    assert commander.mode is Mode.LAND and not position_control
    assert texts(commander) == ["Local position estimate invalid",
                                "Failsafe: no position, descending"]
    assert commander.landed_state == mavlink.MAV_LANDED_STATE_LANDING
    reference, _ = commander.setpoint(flight.t_s + 2 * TICK_S, odometry(-2.0))
    assert reference[9] == 0.0 and reference[10] == 0.0  # level: no roll, no pitch
    # a ground station asks for what needs a position: refused, as PX4 does, and said why
    for mode in (Mode.LOITER, Mode.POSCTL, Mode.RTL, Mode.MISSION, Mode.TAKEOFF):
        verdict = commander.set_mode(mode, flight.t_s)
        assert verdict.result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED, mode
    assert commander.land((5.0, 5.0)).result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    assert commander.land().accepted and commander.set_mode(Mode.LAND, flight.t_s).accepted
    assert texts(commander) == [f"{what} denied: no valid position estimate" for what in
                                ("LOITER", "POSCTL", "Return", "Mission", "Takeoff",
                                 "Reposition")]
    _, position_control = commander.setpoint(flight.t_s + 3 * TICK_S, odometry(-2.0))
    assert commander.mode is Mode.LAND and not position_control
    assert commander.arming_problem() == "no valid position estimate"
