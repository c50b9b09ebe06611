"""The geofence, as PX4's: zones uploaded as MISSION_TYPE_FENCE, the distance limits around
home, and what a breach makes the vehicle do.

Zones are inclusion and exclusion polygons (NAV_FENCE_POLYGON_VERTEX_INCLUSION/EXCLUSION:
consecutive vertices, param1 the polygon's vertex count) and circles
(NAV_FENCE_CIRCLE_INCLUSION/EXCLUSION: param1 the radius, m), in latitude and longitude; a
return point (NAV_FENCE_RETURN_POINT) is taken and not used. They are flown in local NE (m)
from the NED origin. A position breaches the fence when it lies outside every inclusion zone
(if there is one), inside an exclusion zone, farther than GF_MAX_HOR_DIST from home
horizontally or higher than GF_MAX_VER_DIST above it (0: no limit), as PX4 reads them.

With GF_PREDICT 1 (PX4's default) the point the vehicle would stop at is checked too: the
position plus v |v| / (2 MPC_ACC_HOR), the commanded point's braking distance, so a hold
stops it at the fence rather than a braking distance beyond it. GF_ACTION then: 0 none,
1 warning, 2 hold, 3 return, 4 terminate (the motors stop), 5 land; the breach is said once
in STATUSTEXT, and again when the vehicle is back inside.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.events import StatusText
from autopilot.commander.failsafes import Decision, FailsafeAction
from autopilot.commander.mission import GLOBAL_FRAMES, RELATIVE_FRAMES, MissionItem
from autopilot.commander.settings import Settings
from link.geo import Home, geodetic_to_ned

M = mavlink
POLYGON_IN = M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
POLYGON_OUT = M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
CIRCLE_IN = M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
CIRCLE_OUT = M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
RETURN_POINT = M.MAV_CMD_NAV_FENCE_RETURN_POINT
FENCE_COMMANDS = (POLYGON_IN, POLYGON_OUT, CIRCLE_IN, CIRCLE_OUT, RETURN_POINT)
MAX_RADIUS_M = 100_000.0
MAX_VERTICES = 100


@dataclass(frozen=True)
class Zone:
    """A polygon (``vertices_ne``, m) or a circle (``center_ne``, ``radius_m``) in local NE;
    ``inclusion``: the vehicle must stay inside (else outside)."""

    inclusion: bool
    vertices_ne: tuple[tuple[float, float], ...] = ()
    center_ne: tuple[float, float] = (0.0, 0.0)
    radius_m: float = 0.0

    def signed_distance_m(self, point_ne: np.ndarray) -> float:
        """Distance from ``point_ne`` to the zone's edge, m: negative inside, positive outside
        (for a polygon, the nearest edge, inside by the even-odd rule)."""
        p = np.asarray(point_ne, dtype=float)
        if not self.vertices_ne:
            return float(np.hypot(*(p - self.center_ne))) - self.radius_m
        v = np.asarray(self.vertices_ne)
        a, b = v, np.roll(v, -1, axis=0)
        ab = b - a
        t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
        nearest = float(np.min(np.hypot(*(a + t[:, None] * ab - p).T)))
        crosses = (a[:, 1] > p[1]) != (b[:, 1] > p[1])
        with np.errstate(divide="ignore", invalid="ignore"):
            x_at = a[:, 0] + (p[1] - a[:, 1]) * ab[:, 0] / ab[:, 1]
        inside = bool(np.count_nonzero(crosses & (p[0] < x_at)) % 2)
        return -nearest if inside else nearest


def item_check(item: MissionItem) -> int:
    """MAV_MISSION_ACCEPTED, or why a fence item is refused: an unknown command, a frame that
    is not global, latitude or longitude off the globe, a polygon of fewer than 3 (or more than
    ``MAX_VERTICES``) vertices, a circle's radius not in (0, ``MAX_RADIUS_M``]."""
    if item.command not in FENCE_COMMANDS:
        return M.MAV_MISSION_UNSUPPORTED
    if item.frame not in GLOBAL_FRAMES + RELATIVE_FRAMES:
        return M.MAV_MISSION_UNSUPPORTED_FRAME
    if not abs(item.x) <= 90.0:
        return M.MAV_MISSION_INVALID_PARAM5_X
    if not abs(item.y) <= 180.0:
        return M.MAV_MISSION_INVALID_PARAM6_Y
    if item.command in (POLYGON_IN, POLYGON_OUT) and not (
            3 <= item.param1 <= MAX_VERTICES and item.param1 == int(item.param1)):
        return M.MAV_MISSION_INVALID_PARAM1
    if item.command in (CIRCLE_IN, CIRCLE_OUT) and not 0.0 < item.param1 <= MAX_RADIUS_M:
        return M.MAV_MISSION_INVALID_PARAM1
    return M.MAV_MISSION_ACCEPTED


def fence_check(items: tuple[MissionItem, ...]) -> int:
    """MAV_MISSION_ACCEPTED when the items make whole polygons: each polygon's ``param1``
    consecutive vertices of one kind (else MAV_MISSION_INVALID_PARAM1)."""
    i = 0
    while i < len(items):
        item = items[i]
        if item.command in (POLYGON_IN, POLYGON_OUT):
            n = int(item.param1)
            group = items[i:i + n]
            if len(group) < n or any(g.command != item.command or g.param1 != item.param1
                                     for g in group):
                return M.MAV_MISSION_INVALID_PARAM1
            i += n
        else:
            i += 1
    return M.MAV_MISSION_ACCEPTED


def zones_of(items: tuple[MissionItem, ...], origin: Home) -> tuple[Zone, ...]:
    """The zones of checked fence items in local NE from ``origin``."""
    zones, i = [], 0
    while i < len(items):
        item = items[i]
        if item.command in (POLYGON_IN, POLYGON_OUT):
            n = int(item.param1)
            vertices = tuple(geodetic_to_ned(g.x, g.y, 0.0, origin)[:2] for g in items[i:i + n])
            zones.append(Zone(item.command == POLYGON_IN, vertices_ne=vertices))
            i += n
            continue
        if item.command in (CIRCLE_IN, CIRCLE_OUT):
            center = geodetic_to_ned(item.x, item.y, 0.0, origin)[:2]
            zones.append(Zone(item.command == CIRCLE_IN, center_ne=center, radius_m=item.param1))
        i += 1
    return tuple(zones)


def breach(zones: tuple[Zone, ...], point_ne: np.ndarray, height_m: float,
           home_ne: np.ndarray, max_hor_m: float, max_ver_m: float) -> str:
    """Why ``point_ne`` (local NE, m) at ``height_m`` above home breaches the fence ('' when
    it does not)."""
    inclusions = [z for z in zones if z.inclusion]
    if inclusions and all(z.signed_distance_m(point_ne) > 0.0 for z in inclusions):
        return "outside the inclusion fence"
    if any(z.signed_distance_m(point_ne) < 0.0 for z in zones if not z.inclusion):
        return "inside an exclusion fence"
    if max_hor_m > 0.0 and float(np.hypot(*(np.asarray(point_ne) - home_ne))) > max_hor_m:
        return "beyond GF_MAX_HOR_DIST"
    if max_ver_m > 0.0 and height_m > max_ver_m:
        return "above GF_MAX_VER_DIST"
    return ""


def stopping_point(position_ne: np.ndarray, velocity_ne: np.ndarray,
                   accel_m_s2: float) -> np.ndarray:
    """Where a vehicle braking at ``accel_m_s2`` from ``velocity_ne`` stops: p + v |v| / (2 a)."""
    v = np.asarray(velocity_ne, dtype=float)
    return np.asarray(position_ne, dtype=float) + v * float(np.hypot(*v)) / (2.0 * accel_m_s2)


ACTIONS = MappingProxyType({  # GF_ACTION: 1 (warning) only says it
    0: FailsafeAction.NONE, 1: FailsafeAction.NONE, 2: FailsafeAction.HOLD,
    3: FailsafeAction.RETURN, 4: FailsafeAction.TERMINATE, 5: FailsafeAction.LAND})
ACTION_TEXT = MappingProxyType({
    FailsafeAction.HOLD: "holding", FailsafeAction.RETURN: "returning",
    FailsafeAction.TERMINATE: "terminating", FailsafeAction.LAND: "landing"})


class GeofenceMonitor:
    """The fence of the uploaded zones (``set_zones``) and the GF_* settings; ``check`` once
    per commander tick."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.zones: tuple[Zone, ...] = ()
        self.breached = False

    def set_zones(self, zones: tuple[Zone, ...]) -> None:
        """A new fence (uploaded or cleared)."""
        self.zones = zones

    @property
    def enabled(self) -> bool:
        """Whether there is a fence to keep: zones or a distance limit."""
        s = self.settings
        return bool(self.zones) or s.value("GF_MAX_HOR_DIST") > 0 or s.value("GF_MAX_VER_DIST") > 0

    def check(self, odometry: np.ndarray, home_ned: np.ndarray, flying: bool) -> Decision | None:
        """This tick's verdict: a Decision when a breach begins (GF_ACTION in the air) or ends
        (None: nothing new)."""
        if not self.enabled:
            self.breached = False
            return None
        s = self.settings
        height = float(home_ned[2] - odometry[2])
        points = [odometry[:2]]
        if s.value("GF_PREDICT"):
            points.append(stopping_point(odometry[:2], odometry[3:5], s.value("MPC_ACC_HOR")))
        why = next((w for w in (breach(self.zones, p, height, home_ned[:2],
                                       s.value("GF_MAX_HOR_DIST"), s.value("GF_MAX_VER_DIST"))
                                for p in points) if w), "")
        if why and not self.breached:
            self.breached = True
            action = ACTIONS[int(s.value("GF_ACTION"))] if flying else FailsafeAction.NONE
            texts = [StatusText.of(M.MAV_SEVERITY_CRITICAL, f"Geofence breached: {why}")]
            if action is not FailsafeAction.NONE:
                texts.append(StatusText.of(M.MAV_SEVERITY_WARNING,
                                           f"Failsafe: geofence, {ACTION_TEXT[action]}"))
            return Decision(action, tuple(texts))
        if not why and self.breached:
            self.breached = False
            return Decision(FailsafeAction.NONE,
                            (StatusText.of(M.MAV_SEVERITY_INFO, "Geofence: back inside"),))
        return None
