"""Missions: the items a ground station uploads, the vehicle's store of them, and what each one
asks the vehicle to fly (the navigator flies the legs; the mission protocol that fills the store
is the ground-station face's, ``autopilot.gcs.mission_protocol``).

Items keep their coordinates as numbers (``x``, ``y``: latitude and longitude in degrees in the
global frames, metres in LOCAL_NED; ``z`` altitude in m or NED down in m) and are turned into
local NED legs when flown, with the vehicle's home at that moment. Latitude and longitude both
0 mean "here" (where the vehicle is when the item starts), as PX4 reads takeoff and land items;
takeoff and land items may also leave both NaN. ``MissionItem.check`` refuses what cannot be
flown (non-finite or off-globe coordinates) with the mission protocol's result code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from link.geo import Home, geodetic_to_ned

GLOBAL_FRAMES = (mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT)
RELATIVE_FRAMES = (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
LOCAL_FRAMES = (mavlink.MAV_FRAME_LOCAL_NED,)
NAV_KINDS = MappingProxyType({mavlink.MAV_CMD_NAV_WAYPOINT: "goto", mavlink.MAV_CMD_NAV_LOITER_UNLIM: "goto",
             mavlink.MAV_CMD_NAV_LOITER_TIME: "goto", mavlink.MAV_CMD_NAV_TAKEOFF: "takeoff",
             mavlink.MAV_CMD_NAV_LAND: "land", mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: "rtl"})
LAST_NAV_COMMAND = 95  # MAV_CMD_NAV_LAST: ids below are navigation commands
UNUSED_INT = 2**31 - 1  # MISSION_ITEM_INT's x, y for "unused"
LOCAL_LIMIT_M = 10_000.0  # the farthest a local coordinate or an altitude may be, m
MAX_SPEED_M_S = 100.0
INVALID_PARAM = MappingProxyType({1: mavlink.MAV_MISSION_INVALID_PARAM1, 2: mavlink.MAV_MISSION_INVALID_PARAM2,
                                  3: mavlink.MAV_MISSION_INVALID_PARAM3, 4: mavlink.MAV_MISSION_INVALID_PARAM4})


@dataclass(frozen=True)
class MissionItem:
    """One mission item as uploaded (MISSION_ITEM_INT or MISSION_ITEM, coordinates unscaled)."""

    seq: int
    frame: int
    command: int
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = math.nan
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    autocontinue: int = 1

    @classmethod
    def from_message(cls, msg) -> "MissionItem":
        """The item of a MISSION_ITEM_INT (x, y scaled by 1e7 or 1e4) or a MISSION_ITEM."""
        x, y = float(msg.x), float(msg.y)
        if msg.get_type() == "MISSION_ITEM_INT":
            scale = 1e4 if msg.frame in LOCAL_FRAMES else 1e7
            x, y = x / scale, y / scale
        return cls(msg.seq, msg.frame, msg.command, msg.param1, msg.param2, msg.param3,
                   msg.param4, x, y, float(msg.z), msg.autocontinue)

    def message(self, target_system: int, target_component: int, as_int: bool, current: bool,
                mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION):
        """This item as MISSION_ITEM_INT (``as_int``) or MISSION_ITEM, addressed to the target."""
        args = (target_system, target_component, self.seq, self.frame, self.command, int(current),
                self.autocontinue, self.param1, self.param2, self.param3, self.param4)
        if as_int:
            scale = 1e4 if self.frame in LOCAL_FRAMES else 1e7
            x, y = (int(round(v * scale)) if math.isfinite(v) and abs(v * scale) < UNUSED_INT
                    else UNUSED_INT for v in (self.x, self.y))  # NaN (unused) or what int32 cannot hold
            return mavlink.MAVLink_mission_item_int_message(*args, x, y, self.z, mission_type)
        return mavlink.MAVLink_mission_item_message(*args, self.x, self.y, self.z, mission_type)

    def check(self) -> int:
        """MAV_MISSION_ACCEPTED, or why this vehicle cannot fly the item (a MAV_MISSION_RESULT).

        Params 1-4 may be NaN (unused) but not infinite (INVALID_PARAMn). A navigation item's
        coordinates must be finite and on the globe (latitude within +-90 deg: INVALID_PARAM5_X,
        longitude +-180 deg: INVALID_PARAM6_Y, in local frames within +-``LOCAL_LIMIT_M``), its
        altitude finite within +-``LOCAL_LIMIT_M`` (INVALID_PARAM7); only takeoff and land may
        leave latitude and longitude NaN together ("here"). DO_CHANGE_SPEED's speed (param2)
        is -1 (no change) or 0..100 m/s.
        """
        for n, value in enumerate((self.param1, self.param2, self.param3, self.param4), start=1):
            if math.isinf(value):
                return INVALID_PARAM[n]
        if self.command == mavlink.MAV_CMD_DO_CHANGE_SPEED and not (
                self.param2 == -1 or 0 <= self.param2 <= MAX_SPEED_M_S):
            return mavlink.MAV_MISSION_INVALID_PARAM2
        if self.command >= LAST_NAV_COMMAND:
            return mavlink.MAV_MISSION_ACCEPTED  # DO_/CONDITION_ items: speed is used, others skipped
        if self.command not in NAV_KINDS:
            return mavlink.MAV_MISSION_UNSUPPORTED
        if self.frame not in GLOBAL_FRAMES + RELATIVE_FRAMES + LOCAL_FRAMES:
            return mavlink.MAV_MISSION_UNSUPPORTED_FRAME
        if NAV_KINDS[self.command] == "rtl":
            return mavlink.MAV_MISSION_ACCEPTED
        here = NAV_KINDS[self.command] in ("takeoff", "land") and math.isnan(self.x) and math.isnan(self.y)
        x_limit, y_limit = (LOCAL_LIMIT_M, LOCAL_LIMIT_M) if self.frame in LOCAL_FRAMES else (90.0, 180.0)
        if not here and not abs(self.x) <= x_limit:  # also NaN
            return mavlink.MAV_MISSION_INVALID_PARAM5_X
        if not here and not abs(self.y) <= y_limit:
            return mavlink.MAV_MISSION_INVALID_PARAM6_Y
        if not abs(self.z) <= LOCAL_LIMIT_M:
            return mavlink.MAV_MISSION_INVALID_PARAM7
        return mavlink.MAV_MISSION_ACCEPTED


@dataclass(frozen=True)
class Leg:
    """What one item asks: ``kind`` goto, takeoff, land, rtl, speed or skip.

    ``target`` NED m (NaN components: keep the current one), ``yaw`` rad (NaN: keep),
    ``hold_s`` time to wait at the target, ``radius_m`` acceptance radius (NaN: the default),
    ``speed_m_s`` for a speed change.
    """

    kind: str
    target: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    yaw: float = math.nan
    hold_s: float = 0.0
    radius_m: float = math.nan
    speed_m_s: float = math.nan


def leg_of(item: MissionItem, origin: Home, home_ned: np.ndarray) -> Leg:
    """The leg of ``item`` in local NED; ``origin`` is the NED origin, ``home_ned`` the home point."""
    if item.command == mavlink.MAV_CMD_DO_CHANGE_SPEED:
        return Leg("speed", speed_m_s=item.param2)
    kind = NAV_KINDS.get(item.command)
    if kind is None:
        return Leg("skip")
    if kind == "rtl":
        return Leg("rtl")
    if item.frame in LOCAL_FRAMES:
        target = (item.x, item.y, item.z)
    else:
        here = not (math.isfinite(item.x) and math.isfinite(item.y)) or (item.x == 0 and item.y == 0)
        x, y, z = geodetic_to_ned(item.x, item.y, item.z, origin) if not here else (math.nan,) * 3
        if item.frame in RELATIVE_FRAMES:
            z = float(home_ned[2]) - item.z
        else:
            z = origin.alt_m - item.z
        target = (x, y, z) if not here else (math.nan, math.nan, z)
    if kind == "land":
        target = (target[0], target[1], math.nan)
    yaw = math.radians(item.param4) if math.isfinite(item.param4) else math.nan
    if item.command == mavlink.MAV_CMD_NAV_LOITER_UNLIM:
        hold = math.inf
    elif kind == "goto" and math.isfinite(item.param1):
        hold = max(0.0, item.param1)
    else:
        hold = 0.0
    radius = item.param2 if item.command == mavlink.MAV_CMD_NAV_WAYPOINT and item.param2 > 0 else math.nan
    return Leg(kind, target, yaw, hold, radius)


class MissionStore:
    """The vehicle's mission: its items and the current item's index."""

    def __init__(self) -> None:
        self.items: tuple[MissionItem, ...] = ()
        self.current = 0
        self.version = 0

    def set_current(self, seq: int) -> bool:
        """Make item ``seq`` the current one; False (nothing changes) when there is no such item."""
        if not 0 <= seq < len(self.items):
            return False
        self.current = seq
        return True

    def replace(self, items) -> None:
        """A new mission (uploaded or cleared); the current item goes back to the first."""
        self.items = tuple(items)
        self.current = 0
        self.version += 1

    def __len__(self) -> int:
        return len(self.items)
