"""MAVLink commands (COMMAND_LONG and COMMAND_INT) turned into the commander's verbs.

``Command`` normalises both messages (COMMAND_INT's x, y become degrees in global frames);
``execute`` runs one and returns the ``Verdict`` for its COMMAND_ACK plus the ids of messages
to send the requester after the ACK (REQUEST_MESSAGE and friends). Unused parameters arrive as
NaN and mean "current position / heading". Unknown commands are UNSUPPORTED.

Altitudes: NAV_TAKEOFF's param7 is read as PX4 does, an altitude AMSL, except that a value
below home's altitude is taken as a height above home (what MAVProxy's ``takeoff 2`` sends);
COMMAND_INT in a relative-altitude frame is a height above home. Parameters are checked
before a command runs (``autopilot.gcs.command_checks``): this module sees only accepted values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.commander import VehicleCommander
from autopilot.commander.events import Verdict
from autopilot.commander.mission import RELATIVE_FRAMES
from autopilot.commander.modes import Mode
from link.geo import geodetic_to_ned

UNSUPPORTED = Verdict(mavlink.MAV_RESULT_UNSUPPORTED)
ACCEPTED = Verdict(mavlink.MAV_RESULT_ACCEPTED)
FORCE_MAGIC = 21196
UNUSED_INT = 2**31 - 1  # COMMAND_INT's x, y: INT32_MAX means unused (as NaN does for floats)
MANUAL_MAIN_MODES = (1, 5, 7, 8)  # MANUAL, ACRO, STABILIZED, RATTITUDE: need a pilot's sticks


@dataclass(frozen=True)
class Command:
    """One command: its id, params 1-7 (5, 6 in degrees for COMMAND_INT), frame (None: LONG)."""

    command: int
    params: tuple[float, float, float, float, float, float, float]
    frame: int | None = None

    @classmethod
    def from_message(cls, msg) -> "Command":
        if msg.get_type() == "COMMAND_INT":
            local = msg.frame in (mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_OFFSET_NED)
            scale = 1e4 if local else 1e7
            x, y = (math.nan if v == UNUSED_INT else v / scale for v in (msg.x, msg.y))
            return cls(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.z),
                       msg.frame)
        return cls(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5,
                                 msg.param6, msg.param7))

    def p(self, n: int) -> float:
        """Parameter ``n`` (1-7)."""
        return float(self.params[n - 1])


def _given(*values: float) -> bool:
    return all(math.isfinite(v) for v in values) and any(v != 0 for v in values)


def _xy(cmd: Command, commander: VehicleCommander) -> tuple[float, float] | None:
    """The NED x, y of lat/lon in params 5, 6 (None: 'here')."""
    lat, lon = cmd.p(5), cmd.p(6)
    if not _given(lat, lon):
        return None
    x, y, _ = geodetic_to_ned(lat, lon, commander.origin.alt_m, commander.origin)
    return x, y


def _height_above_home(cmd: Command, commander: VehicleCommander) -> float | None:
    alt = cmd.p(7)
    if not math.isfinite(alt):
        return None
    home_amsl = commander.home_geodetic[2]
    if cmd.frame in RELATIVE_FRAMES or alt < home_amsl:
        return alt
    return alt - home_amsl


# commands that only read the vehicle (or set up the link that asked): the view of the vehicle
# built for their answers stays valid for the rest of the poll
READ_ONLY = frozenset((mavlink.MAV_CMD_REQUEST_MESSAGE,
                       mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
                       mavlink.MAV_CMD_GET_HOME_POSITION, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL))


def execute(cmd: Command, commander: VehicleCommander, link, now_s: float) -> tuple[Verdict, list[int]]:
    """Run ``cmd``; returns (its verdict, ids of messages to send after the ACK).

    ``link`` is the ground-station link the command came on (``set_interval(msg_id, us)``
    and ``can_send(msg_id)`` for the message-interval and request commands).
    """
    c = cmd.command
    if c == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
        force = cmd.p(2) == FORCE_MAGIC
        if cmd.p(1) == 1:
            return commander.arm(force), []
        if cmd.p(1) == 0:
            return commander.disarm(force), []
        return Verdict(mavlink.MAV_RESULT_DENIED, "param1 must be 0 or 1"), []
    if c == mavlink.MAV_CMD_NAV_TAKEOFF:
        return commander.takeoff(_height_above_home(cmd, commander), _xy(cmd, commander)), []
    if c == mavlink.MAV_CMD_NAV_LAND:
        return commander.land(_xy(cmd, commander)), []
    if c == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        return commander.return_to_launch(), []
    if c == mavlink.MAV_CMD_DO_SET_MODE:
        return _set_mode(cmd, commander, now_s), []
    if c == mavlink.MAV_CMD_MISSION_START:
        first = int(cmd.p(1)) if math.isfinite(cmd.p(1)) and cmd.p(1) >= 0 else None
        return commander.start_mission(first), []
    if c == mavlink.MAV_CMD_DO_SET_MISSION_CURRENT:
        seq = int(cmd.p(1)) if math.isfinite(cmd.p(1)) else -1
        if not commander.set_mission_current(seq):
            return Verdict(mavlink.MAV_RESULT_DENIED, "no such mission item"), []
        return ACCEPTED, [mavlink.MAVLINK_MSG_ID_MISSION_CURRENT]
    if c == mavlink.MAV_CMD_DO_REPOSITION:
        return _reposition(cmd, commander), []
    if c == mavlink.MAV_CMD_DO_SET_HOME:
        return _set_home(cmd, commander), [mavlink.MAVLINK_MSG_ID_HOME_POSITION]
    if c == mavlink.MAV_CMD_REQUEST_MESSAGE:
        msg_id = int(cmd.p(1)) if math.isfinite(cmd.p(1)) else -1
        return (ACCEPTED, [msg_id]) if link.can_send(msg_id) else (UNSUPPORTED, [])
    if c == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        return ACCEPTED, [mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION]
    if c == mavlink.MAV_CMD_GET_HOME_POSITION:
        return ACCEPTED, [mavlink.MAVLINK_MSG_ID_HOME_POSITION]
    if c == mavlink.MAV_CMD_INJECT_FAILURE:
        return commander.inject_failure(int(cmd.p(1)), int(cmd.p(2)), int(cmd.p(3))), []
    if c == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
        msg_id = int(cmd.p(1)) if math.isfinite(cmd.p(1)) else -1
        return Verdict(link.set_interval(msg_id, cmd.p(2))), []
    return UNSUPPORTED, []


def _set_mode(cmd: Command, commander: VehicleCommander, now_s: float) -> Verdict:
    base = int(cmd.p(1)) if math.isfinite(cmd.p(1)) else 0
    if not base & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return UNSUPPORTED  # PX4 modes are custom modes; SAFETY_ARMED here is no arm request
    mode = Mode.from_px4(cmd.p(2), cmd.p(3))
    if mode is None:
        if math.isfinite(cmd.p(2)) and int(cmd.p(2)) in MANUAL_MAIN_MODES:
            return Verdict(mavlink.MAV_RESULT_DENIED, "manual modes need a pilot")
        return UNSUPPORTED
    return commander.set_mode(mode, now_s)


def _reposition(cmd: Command, commander: VehicleCommander) -> Verdict:
    if not commander.armed or commander.landed:
        return Verdict(mavlink.MAV_RESULT_DENIED, "Reposition denied: not flying")
    target = np.full(3, np.nan)
    xy = _xy(cmd, commander)
    if xy is not None:
        target[:2] = xy
    height = _height_above_home(cmd, commander)
    if height is not None:
        target[2] = commander.home_ned[2] - height
    yaw = cmd.p(4)
    return commander.hold(Mode.LOITER, target, yaw if math.isfinite(yaw) else math.nan)


def _set_home(cmd: Command, commander: VehicleCommander) -> Verdict:
    if cmd.p(1) == 1:
        here = commander.position_ned()
        if here is None:
            return Verdict(mavlink.MAV_RESULT_DENIED, "no position yet")
        commander.set_home(here)
        return ACCEPTED
    if not _given(cmd.p(5), cmd.p(6)) or not math.isfinite(cmd.p(7)):
        return Verdict(mavlink.MAV_RESULT_DENIED, "home needs latitude, longitude, altitude")
    commander.set_home(np.array(geodetic_to_ned(cmd.p(5), cmd.p(6), cmd.p(7), commander.origin)))
    return ACCEPTED
