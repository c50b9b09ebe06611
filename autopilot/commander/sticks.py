"""Flying by sticks, as PX4's POSCTL and ALTCTL read them from MANUAL_CONTROL.

MANUAL_CONTROL carries x (pitch stick: forward), y (roll stick: right) and r (yaw stick:
clockwise) in -1000..1000 and z (throttle) in 0..1000, 500 the centre (MAVSDK's ManualControl
and QGroundControl's virtual sticks send it so). Each stick goes through PX4's deadzone and
expo (``math::expo_deadzone``): d(v) = (v - sign(v) dz) / (1 - dz) beyond the deadzone dz
(MPC_HOLD_DZ), 0 within it; expo(v) = (1 - e) v + e v^3 (MPC_XY_MAN_EXPO, MPC_Z_MAN_EXPO,
MPC_YAW_EXPO). Then (PX4's FlightTaskManualPosition / ManualAltitude):

* POSCTL: a velocity in the heading frame, x forward and y right at MPC_VEL_MANUAL full
  stick, rotated to NED by the heading; with every stick centred the vehicle brakes and holds;
* ALTCTL: roll and pitch at MPC_MAN_TILT_MAX full stick (forward: nose down), no horizontal
  position control;
* both: climb at MPC_Z_VEL_MAX_UP (throttle up) or descend at MPC_Z_VEL_MAX_DN (down), and
  yaw at MPC_MAN_Y_MAX (deg/s) full stick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.commander.settings import Settings

STICK_LIMIT = 1000  # MANUAL_CONTROL's x, y, r range (and z's upper end)


@dataclass(frozen=True)
class Sticks:
    """The sticks of one MANUAL_CONTROL, normalised: ``pitch`` forward, ``roll`` right and
    ``yaw`` clockwise in -1..1, ``throttle`` 0..1 (0.5 the centre)."""

    pitch: float
    roll: float
    throttle: float
    yaw: float

    @classmethod
    def of(cls, x: int, y: int, z: int, r: int) -> Sticks | None:
        """The sticks of MANUAL_CONTROL's x, y, z, r (None when one is out of its range)."""
        if not (all(-STICK_LIMIT <= v <= STICK_LIMIT for v in (x, y, r))
                and 0 <= z <= STICK_LIMIT):
            return None
        return cls(x / STICK_LIMIT, y / STICK_LIMIT, z / STICK_LIMIT, r / STICK_LIMIT)


def deadzone(v: float, dz: float) -> float:
    """PX4's ``math::deadzone``: 0 within ``dz`` of the centre, rescaled to -1..1 beyond."""
    if abs(v) <= dz:
        return 0.0
    return (v - math.copysign(dz, v)) / (1.0 - dz)


def expo(v: float, e: float) -> float:
    """PX4's ``math::expo``: (1 - e) v + e v^3, ``v`` clipped to -1..1."""
    v = min(1.0, max(-1.0, v))
    return (1.0 - e) * v + e * v ** 3


@dataclass(frozen=True)
class ManualSetpoint:
    """What the sticks ask: ``velocity_ned`` (m/s; the horizontal part for POSCTL),
    ``tilt`` (roll, pitch rad; for ALTCTL), ``yaw_rate`` (rad/s), ``centred`` (every stick
    in its deadzone: POSCTL holds)."""

    velocity_ned: tuple[float, float, float]
    tilt: tuple[float, float]
    yaw_rate: float
    centred: bool


def manual_setpoint(sticks: Sticks, heading: float, settings: Settings) -> ManualSetpoint:
    """The setpoint of ``sticks`` for a vehicle heading ``heading`` (rad from north)."""
    s = settings
    dz = s.value("MPC_HOLD_DZ")
    forward = expo(deadzone(sticks.pitch, dz), s.value("MPC_XY_MAN_EXPO"))
    right = expo(deadzone(sticks.roll, dz), s.value("MPC_XY_MAN_EXPO"))
    up = expo(deadzone(2.0 * sticks.throttle - 1.0, dz), s.value("MPC_Z_MAN_EXPO"))
    turn = expo(deadzone(sticks.yaw, dz), s.value("MPC_YAW_EXPO"))
    speed = s.value("MPC_VEL_MANUAL")
    c, si = math.cos(heading), math.sin(heading)
    vn, ve = speed * (c * forward - si * right), speed * (si * forward + c * right)
    vd = -up * (s.value("MPC_Z_VEL_MAX_UP") if up > 0 else s.value("MPC_Z_VEL_MAX_DN"))
    tilt_max = math.radians(s.value("MPC_MAN_TILT_MAX"))
    # FRD: a right roll banks right; a forward stick pitches the nose down (negative)
    return ManualSetpoint((vn, ve, vd), (right * tilt_max, -forward * tilt_max),
                          math.radians(s.value("MPC_MAN_Y_MAX")) * turn,
                          forward == right == up == turn == 0.0)

