"""What a command's parameters may hold before the vehicle acts on it.

The MAVLink command protocol answers a supported command whose parameters are invalid with
MAV_RESULT_DENIED. Each command this vehicle runs lists the parameters it reads and their
accepted range; ``invalid_parameter`` names the first one outside it. A parameter the command
does not read is ignored, whatever it holds (as PX4 does). NaN means "unused / current value"
where the spec allows it (``unused_ok``); infinities never pass.

Ranges are the spec's (latitude, longitude in degrees, yaw in degrees, message ids 24-bit) or
this vehicle's sanity bounds (altitudes AMSL between -500 m and 10 km, speeds up to 100 m/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

from pymavlink.dialects.v20 import common as mavlink

from autopilot.gcs.commands import Command


@dataclass(frozen=True)
class Accepted:
    """The accepted values of one command parameter: [low, high], whole numbers or not, NaN."""

    name: str
    low: float
    high: float
    whole: bool = False
    unused_ok: bool = True

    def problem(self, value: float) -> str:
        """Why ``value`` is not accepted ('' when it is)."""
        if math.isnan(value):
            return "" if self.unused_ok else "is required"
        if not self.low <= value <= self.high:
            return f"{value:g} out of range {self.low:g}..{self.high:g}"
        if self.whole and value != int(value):
            return f"{value:g} is not a whole number"
        return ""


LAT = Accepted("latitude deg", -90.0, 90.0)
LON = Accepted("longitude deg", -180.0, 180.0)
ALT = Accepted("altitude m", -500.0, 10_000.0)
YAW = Accepted("yaw deg", -360.0, 360.0)
BOOL = Accepted("flag", 0.0, 1.0, whole=True, unused_ok=False)
SEQ = Accepted("item", 0.0, 65535.0, whole=True)
MESSAGE_ID = Accepted("message id", 0.0, 2.0 ** 24 - 1, whole=True, unused_ok=False)
MODE_BYTE = Accepted("mode", 0.0, 255.0, whole=True, unused_ok=False)
M = mavlink
PARAMETERS: MappingProxyType = MappingProxyType({
    M.MAV_CMD_COMPONENT_ARM_DISARM: {1: BOOL},
    M.MAV_CMD_NAV_TAKEOFF: {4: YAW, 5: LAT, 6: LON, 7: ALT},
    M.MAV_CMD_NAV_LAND: {4: YAW, 5: LAT, 6: LON},
    M.MAV_CMD_DO_REPOSITION: {1: Accepted("speed m/s", -1.0, 100.0), 4: YAW, 5: LAT, 6: LON, 7: ALT},
    M.MAV_CMD_DO_SET_HOME: {1: BOOL, 5: LAT, 6: LON, 7: ALT},
    M.MAV_CMD_DO_SET_MODE: {1: MODE_BYTE, 2: Accepted("main mode", 0.0, 255.0, whole=True),
                            3: Accepted("sub mode", 0.0, 255.0, whole=True)},
    M.MAV_CMD_MISSION_START: {1: SEQ, 2: SEQ},
    M.MAV_CMD_DO_SET_MISSION_CURRENT: {1: Accepted("item", -1.0, 65535.0, whole=True,
                                                   unused_ok=False)},
    M.MAV_CMD_REQUEST_MESSAGE: {1: MESSAGE_ID},
    M.MAV_CMD_INJECT_FAILURE: {1: Accepted("failure unit", 0.0, 255.0, whole=True, unused_ok=False),
                               2: Accepted("failure type", 0.0, 255.0, whole=True, unused_ok=False),
                               3: Accepted("instance", 0.0, 255.0, whole=True, unused_ok=False)},
    M.MAV_CMD_SET_MESSAGE_INTERVAL: {1: MESSAGE_ID},  # the interval: GroundStationLink.set_interval
})


def invalid_parameter(cmd: Command) -> str:
    """Why ``cmd`` must be DENIED for a parameter it reads ('' when every one is accepted).

    For COMMAND_INT in a global frame, params 5 and 6 are the degrees of x, y / 1e7.
    """
    for n, accepted in PARAMETERS.get(cmd.command, {}).items():
        problem = accepted.problem(cmd.p(n))
        if problem:
            return f"param{n} ({accepted.name}) {problem}"
    return ""
