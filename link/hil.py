"""The plant-autopilot contract in messages (PX4 style): what crosses the link, and how.

Plant -> autopilot, every control tick: HIL_SENSOR (IMU, mag, baro; ``fields_updated`` names
what is filled) and ODOMETRY (the true state, local NED, float32) with the same ``time_usec``;
HIL_GPS at a lower rate. Autopilot -> plant: exactly one HIL_ACTUATOR_CONTROLS per tick, echoing
``time_usec``, motors in ``controls[0..3]`` (0..1, zero when disarmed), the armed bit in ``mode``
and the lockstep bit in ``flags``.

The hot messages are written by ``link.fastcodec.HotPath`` (compiled, byte for byte what
pymavlink writes); this module holds the layout facts and the readers for everything else.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from link.geo import Home, ned_to_geodetic

SENSOR_FIELDS = (mavlink.HIL_SENSOR_UPDATED_XACC | mavlink.HIL_SENSOR_UPDATED_YACC
                 | mavlink.HIL_SENSOR_UPDATED_ZACC | mavlink.HIL_SENSOR_UPDATED_XGYRO
                 | mavlink.HIL_SENSOR_UPDATED_YGYRO | mavlink.HIL_SENSOR_UPDATED_ZGYRO
                 | mavlink.HIL_SENSOR_UPDATED_XMAG | mavlink.HIL_SENSOR_UPDATED_YMAG
                 | mavlink.HIL_SENSOR_UPDATED_ZMAG | mavlink.HIL_SENSOR_UPDATED_ABS_PRESSURE
                 | mavlink.HIL_SENSOR_UPDATED_PRESSURE_ALT | mavlink.HIL_SENSOR_UPDATED_TEMPERATURE)
LOCKSTEP_FLAG = 1  # HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP



_ODOMETRY_PICK = (1, 2, 3, 8, 9, 10, 4, 5, 6, 7, 11, 12, 13)  # wire order -> our layout


def odometry_array(msg) -> np.ndarray:
    """The 13-value odometry vector ``[pos NED, vel NED, quat wxyz, body rates]`` of an ODOMETRY."""
    values = getattr(msg, "values", None)
    if values is not None:  # a FastMessage: pick straight from the unpacked wire tuple
        return np.array([values[i] for i in _ODOMETRY_PICK])
    return np.array([msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz, *msg.q,
                     msg.rollspeed, msg.pitchspeed, msg.yawspeed], dtype=float)


INT16, UINT16, INT32 = (-32768, 32767), (0, 65534), (-2**31, 2**31 - 1)


def _field(value: float, scale: float, bounds: tuple[int, int]) -> int:
    """``value * scale`` rounded and saturated to the wire field's range (NaN reads as 0)."""
    scaled = value * scale if math.isfinite(value) else 0.0
    return int(round(min(max(scaled, bounds[0]), bounds[1])))


def gps_message(mav, time_usec: int, odometry: np.ndarray, home: Home):
    """HIL_GPS (3-D fix) of the true position and velocity.

    Values beyond a field's range (a diverging flight: over 327 m/s) are sent saturated, as a
    receiver would report them, instead of failing to pack.
    """
    lat, lon, alt = ned_to_geodetic(odometry[0], odometry[1], odometry[2], home)
    vn, ve, vd = (float(v) for v in odometry[3:6])
    ground = math.hypot(vn, ve)
    cog = int(round(math.degrees(math.atan2(ve, vn)) % 360.0 * 100)) if 0.05 < ground < math.inf else 65535
    return mav.hil_gps_encode(time_usec, 3, _field(lat, 1e7, INT32), _field(lon, 1e7, INT32),
                              _field(alt, 1000, INT32), 50, 80, _field(ground, 100, UINT16),
                              _field(vn, 100, INT16), _field(ve, 100, INT16),
                              _field(vd, 100, INT16), cog, 12)


def actuator_command(msg) -> tuple[np.ndarray, bool]:
    """(motor commands (4,), armed) of a HIL_ACTUATOR_CONTROLS message; disarmed means zeros."""
    armed = bool(msg.mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    command = np.array(msg.controls[:4], dtype=float) if armed else np.zeros(4)
    return command, armed
