"""The messages between the commander and the ground-station face: command verdicts, events
for the ground stations, the offboard setpoint and the vehicle's status snapshot.

All frozen: the ground-station face reads them, never changes the commander through them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.modes import Mode
from link.geo import Home
from link.hil_battery import PowerReading

ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
DENIED = mavlink.MAV_RESULT_DENIED
TEMPORARILY_REJECTED = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
POSITION_BITS, VELOCITY_BITS, YAW_BIT = 0x7, 0x38, 0x400  # SET_POSITION_TARGET type_mask
OFFBOARD_LIMIT_M = 10_000.0  # the farthest offboard position setpoint taken, m (per axis)
OFFBOARD_SPEED_LIMIT_M_S = 100.0


@dataclass(frozen=True)
class Verdict:
    """A command's MAV_RESULT and, when it was refused, why."""

    result: int
    reason: str = ""

    @property
    def accepted(self) -> bool:
        """True for MAV_RESULT_ACCEPTED."""
        return self.result == ACCEPTED


@dataclass(frozen=True)
class StatusText:
    """An event for the ground stations: MAV_SEVERITY and at most 50 characters of text."""

    severity: int
    text: str

    @classmethod
    def of(cls, severity: int, text: str) -> StatusText:
        """The event with ``text`` cut to STATUSTEXT's 50 characters."""
        return cls(severity, text[:50])

    @classmethod
    def refusal(cls, verdict: Verdict) -> StatusText:
        """What a refused command tells the ground stations: CRITICAL when DENIED, else WARNING."""
        denied = verdict.result == DENIED
        return cls.of(mavlink.MAV_SEVERITY_CRITICAL if denied else mavlink.MAV_SEVERITY_WARNING,
                      verdict.reason)


@dataclass(frozen=True)
class MissionEvent:
    """``reached`` (MISSION_ITEM_REACHED) or ``current`` (MISSION_CURRENT) for item ``seq``."""

    kind: str
    seq: int


@dataclass(frozen=True)
class OffboardSetpoint:
    """The last SET_POSITION_TARGET_LOCAL_NED: NED position (m) and/or velocity (m/s), yaw (rad,
    NaN: keep), and when it arrived (wall clock, s)."""

    position: tuple[float, float, float] | None
    velocity: tuple[float, float, float] | None
    yaw: float
    received_s: float


def offboard_setpoint(msg, now_s: float) -> OffboardSetpoint | None:
    """The setpoint of a SET_POSITION_TARGET_LOCAL_NED in LOCAL_NED, or None if unusable.

    Unusable: another frame, neither position nor velocity, a non-finite value, a position
    farther than ``OFFBOARD_LIMIT_M`` or a velocity above ``OFFBOARD_SPEED_LIMIT_M_S`` on an
    axis (the setpoint is dropped, as a lost one: the offboard-loss failsafe counts on).
    """
    if msg.coordinate_frame != mavlink.MAV_FRAME_LOCAL_NED:
        return None
    mask = msg.type_mask
    position = (msg.x, msg.y, msg.z) if not mask & POSITION_BITS else None
    velocity = (msg.vx, msg.vy, msg.vz) if not mask & VELOCITY_BITS else None
    if position is None and velocity is None:
        return None
    if position is not None and not all(abs(v) <= OFFBOARD_LIMIT_M for v in position):
        return None  # also NaN
    if velocity is not None and not all(abs(v) <= OFFBOARD_SPEED_LIMIT_M_S for v in velocity):
        return None
    yaw = msg.yaw if not mask & YAW_BIT and math.isfinite(msg.yaw) else math.nan
    return OffboardSetpoint(position, velocity, yaw, now_s)


@dataclass(frozen=True)
class VehicleStatus:
    """What the ground stations may know of the commander at one instant (telemetry's source).

    ``odometry``: the last 13-value odometry (read-only copy) or None before the first;
    ``euler`` ZYX rad; ``landed_state`` MAV_LANDED_STATE; ``home_ned`` m (None before the first
    position) and ``home_version`` (counts every change of home); ``arming_problem`` why arming
    would be refused ('' when it would pass); ``mission_seq``/``mission_total``/``mission_state``
    as MISSION_CURRENT reports them; ``origin`` the geodetic origin of the local NED frame;
    ``plant_time_s`` the plant (simulated) time of the last control tick, 0 before one;
    ``battery`` the pack's latest report (None: an ideal supply, never reported) and
    ``battery_level`` its MAV_BATTERY_CHARGE_STATE (``autopilot.commander.battery``);
    ``geofence`` (a fence is set, it is breached now).
    """

    armed: bool
    mode: Mode
    landed: bool
    landed_state: int
    odometry: np.ndarray | None
    euler: tuple[float, float, float]
    home_ned: tuple[float, float, float] | None
    home_version: int
    gcs_lost: bool
    arming_problem: str
    mission_seq: int
    mission_total: int
    mission_state: int
    origin: Home
    plant_time_s: float
    battery: PowerReading | None = None
    battery_level: int = 0
    geofence: tuple[bool, bool] = (False, False)
