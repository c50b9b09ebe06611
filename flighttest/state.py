"""What a flight test sees of a vehicle at one moment: the truth and the vehicle's own report."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from link.mavlink import mavlink

LANDED_STATES = {0: "undefined", 1: "on_ground", 2: "in_air", 3: "takeoff", 4: "landing"}
# PX4's custom modes (px4_custom_mode.h): name -> (main mode, sub mode), as in its HEARTBEAT
PX4_MODES = {"MANUAL": (1, 0), "ALTCTL": (2, 0), "POSCTL": (3, 0), "READY": (4, 1),
             "TAKEOFF": (4, 2), "LOITER": (4, 3), "MISSION": (4, 4), "RTL": (4, 5),
             "LAND": (4, 6), "RTGS": (4, 7), "FOLLOWME": (4, 8), "PRECLAND": (4, 9),
             "ACRO": (5, 0), "OFFBOARD": (6, 0), "STABILIZED": (7, 0), "RATTITUDE": (8, 0)}
_MODE_NAMES = {v: k for k, v in PX4_MODES.items()}


@dataclass(frozen=True)
class Truth:
    """The plant's true state: NED m, m/s; quaternion (w, x, y, z) body FRD to NED; body
    rates rad/s; rotor speeds rad/s."""

    position_ned: np.ndarray
    velocity_ned: np.ndarray
    quaternion: np.ndarray
    rates_frd: np.ndarray
    rotor_speeds: np.ndarray

    @classmethod
    def from_state(cls, x: np.ndarray) -> "Truth":
        return cls(x[0:3].copy(), x[3:6].copy(), x[6:10].copy(), x[10:13].copy(),
                   x[13:17].copy())

    @property
    def tilt_deg(self) -> float:
        """The angle between the body's down axis and the vertical, deg."""
        w, x, y, z = self.quaternion
        cos_tilt = 1.0 - 2.0 * (x * x + y * y)
        return math.degrees(math.acos(max(-1.0, min(1.0, cos_tilt))))


@dataclass(frozen=True)
class Estimate:
    """What the vehicle reports of itself (LOCAL_POSITION_NED, ATTITUDE): NED m, m/s; roll,
    pitch, yaw rad."""

    position_ned: np.ndarray
    velocity_ned: np.ndarray
    euler: np.ndarray


@dataclass(frozen=True)
class Snapshot:
    """One moment of a vehicle, at simulated time ``t_s``.

    ``truth`` is the plant's state at ``t_s``; the rest is what the vehicle said when asked at
    that moment (its last control tick, one tick earlier): ``estimate``, ``armed``, ``mode``
    (PX4's name, e.g. "POSCTL", "MISSION", "RTL"), ``landed`` (on_ground, takeoff, in_air,
    landing), ``armable`` (its pre-arm checks pass), ``home_ned`` (None before it has one),
    ``battery_pct`` and ``battery_v`` (SYS_STATUS's charge and voltage; NaN without a pack).
    """

    t_s: float
    truth: Truth
    estimate: Estimate | None
    armed: bool
    mode: str
    landed: str
    armable: bool
    home_ned: np.ndarray | None
    battery_pct: float = math.nan
    battery_v: float = math.nan

    @property
    def height_m(self) -> float:
        """The estimate's height above home, m (above the start before home is set)."""
        home_d = 0.0 if self.home_ned is None else float(self.home_ned[2])
        d = self.truth.position_ned[2] if self.estimate is None else self.estimate.position_ned[2]
        return home_d - float(d)

    @property
    def true_height_m(self) -> float:
        """The true height above home, m."""
        home_d = 0.0 if self.home_ned is None else float(self.home_ned[2])
        return home_d - float(self.truth.position_ned[2])


def mode_name(heartbeat) -> str:
    """PX4's name of the mode a HEARTBEAT carries ("UNKNOWN" for another)."""
    main, sub = (heartbeat.custom_mode >> 16) & 0xFF, (heartbeat.custom_mode >> 24) & 0xFF
    return _MODE_NAMES.get((main, sub if main == 4 else 0), "UNKNOWN")


def armed(heartbeat) -> bool:
    """Whether a HEARTBEAT says the vehicle is armed."""
    return bool(heartbeat.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
