"""The failsafes alone and applied by the commander, on clocks the test drives: offboard
setpoints lost after COM_OF_LOSS_T, the ground-station heartbeat lost after COM_DL_LOSS_T with
NAV_GCS_ACT's action and "regained", the sensor stream lost with COM_SNS_LOSS_ACT. No sockets.

(The end-to-end failsafes over real processes are in test_failsafes.py.)"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.commander import VehicleCommander
from autopilot.commander.events import OffboardSetpoint
from autopilot.commander.failsafes import FailsafeAction, Failsafes
from autopilot.commander.mission import MissionStore
from autopilot.commander.modes import Mode
from autopilot.control.gains import load_gains
from autopilot.gcs.parameters import Parameters

TICK_S = 0.004


def odometry(down_m: float) -> np.ndarray:
    """13 values at north 0, east 0, ``down_m``, at rest and level."""
    return np.concatenate([(0.0, 0.0, down_m), np.zeros(3), (1.0, 0.0, 0.0, 0.0), np.zeros(3)])


@pytest.fixture
def params():
    return Parameters(load_gains("pd-ga"))


@pytest.fixture
def flying(params):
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
    return commander


def texts(commander) -> list[str]:
    return [e.text for e in commander.drain_events() if hasattr(e, "text")]


# --- the unit -----------------------------------------------------------------------------------

def test_offboard_setpoints_are_fresh_for_com_of_loss_t(params):
    failsafes = Failsafes(params)
    setpoint = OffboardSetpoint((0.0, 0.0, -2.0), None, math.nan, received_s=10.0)
    assert params.value("COM_OF_LOSS_T") == 0.5
    assert failsafes.offboard_fresh(setpoint, 10.5)
    assert not failsafes.offboard_fresh(setpoint, 10.51)
    assert not failsafes.offboard_fresh(None, 10.0)
    assert failsafes.check_offboard(True, setpoint, 10.5) is None
    assert failsafes.check_offboard(False, setpoint, 99.0) is None   # not in OFFBOARD: nothing
    decision = failsafes.check_offboard(True, setpoint, 10.51)
    assert decision.action is FailsafeAction.HOLD
    assert [t.text for t in decision.texts] == ["Offboard setpoints lost: holding"]


def test_the_ground_station_is_watched_only_once_heard(params):
    failsafes = Failsafes(params)
    assert failsafes.check_gcs(1000.0, flying=True) is None
    failsafes.gcs_heartbeat(0.0)
    assert failsafes.check_gcs(params.value("COM_DL_LOSS_T"), flying=True) is None  # not yet
    assert failsafes.check_gcs(5.01, flying=True) is not None
    assert failsafes.check_gcs(6.0, flying=True) is None  # said once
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
    failsafes.gcs_heartbeat(0.0)
    decision = failsafes.check_gcs(5.5, flying)
    assert decision.action is action
    assert [t.text for t in decision.texts] == ["Connection to ground station lost"] + said
    failsafes.gcs_heartbeat(6.0)
    back = failsafes.check_gcs(6.1, flying)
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

def test_nav_gcs_act_2_lands_once_the_heartbeat_is_silent_then_says_regained(params, flying):
    params.set("NAV_GCS_ACT", 2)
    params.set("COM_DL_LOSS_T", 1.0)
    flying.gcs_heartbeat(100.0)
    for now_s in np.arange(100.0, 101.0, 0.01):   # the ground-station poll, every 10 ms
        flying.supervise(float(now_s))
    flying.supervise(101.0)                         # silent exactly COM_DL_LOSS_T: not yet
    assert flying.mode is Mode.POSCTL and not flying.gcs_lost
    flying.supervise(101.01)
    assert flying.mode is Mode.LAND and flying.gcs_lost
    assert flying.status().gcs_lost
    assert texts(flying) == ["Connection to ground station lost", "Failsafe: landing"]
    flying.setpoint(0.2, odometry(-2.0))
    assert flying.landed_state == mavlink.MAV_LANDED_STATE_LANDING
    flying.gcs_heartbeat(103.0)
    flying.supervise(103.0)
    assert not flying.gcs_lost and flying.mode is Mode.LAND  # regained does not undo the landing
    assert texts(flying) == ["Ground station connection regained"]


@pytest.mark.parametrize(("nav_gcs_act", "mode"), [
    (0, Mode.POSCTL), (1, Mode.LOITER), (2, Mode.LAND), (3, Mode.RTL),
])
def test_nav_gcs_act_picks_the_mode(params, flying, nav_gcs_act, mode):
    params.set("NAV_GCS_ACT", nav_gcs_act)
    flying.gcs_heartbeat(0.0)
    flying.supervise(params.value("COM_DL_LOSS_T") + 0.01)
    assert flying.mode is mode


def test_gcs_loss_on_the_ground_is_only_told(params):
    params.set("NAV_GCS_ACT", 2)
    commander = VehicleCommander(params, MissionStore())
    commander.setpoint(0.0, odometry(0.0))
    commander.gcs_heartbeat(0.0)
    commander.supervise(6.0)
    assert commander.gcs_lost and commander.mode is Mode.LOITER
    assert texts(commander) == ["Connection to ground station lost"]


def test_offboard_loss_holds_where_braking_ends(params, flying):
    flying.set_offboard_setpoint(OffboardSetpoint((1.0, 0.0, -2.0), None, math.nan, 50.0))
    assert flying.start_offboard(50.2).accepted
    flying.supervise(50.5)
    assert flying.mode is Mode.OFFBOARD
    flying.supervise(50.51)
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
