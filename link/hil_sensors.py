"""What the plant's sensors put on the wire, as one flat row both processes and the in-process
flight share: HIL_SENSOR's readings and, on ticks with a fix, HIL_GPS's integer fields.

A *wire row* (``W_*``, float64) holds exactly what the two messages carry, already rounded the
way the wire rounds it: the 13 HIL_SENSOR readings as float32 values (wire order: accel xyz
m/s^2, gyro xyz rad/s, mag xyz gauss, abs and diff pressure hPa, pressure altitude m,
temperature deg C) and ``fields_updated``; then, when ``W_GPS_NEW`` is 1, HIL_GPS's fields as
the integers they are on the wire (latitude and longitude in 1e-7 deg, altitude in mm AMSL,
eph/epv in cm, speeds in cm/s, course in cdeg). The plant writes a row from what its sensors
read (``gps_to_wire``), the processes turn it into messages and back (``hil_gps``,
``wire_from_hil_gps``) losslessly, and the autopilot reads positions back in its own local frame
(``gps_from_wire``). Because the row *is* the wire, an in-process flight that passes the row
straight from the plant's kernel to the autopilot's flies what a lockstep pair flies, bit for
bit.

Latitude, longitude and altitude follow ``link.geo``'s flat earth around a home point; these
kernels are its compiled twins, so the plant's encoder, the autopilot's decoder and the
in-process flight compute them with one and the same code.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from link.geo import EARTH_RADIUS_M
from link.hil import saturated_reading
from link.jit import kernel

W_SENSOR = 0  # the 13 HIL_SENSOR readings in wire order
W_FIELDS = 13  # HIL_SENSOR fields_updated
W_GPS_NEW = 14  # 1.0: the row carries a HIL_GPS
(W_GPS_FIX, W_GPS_LAT_E7, W_GPS_LON_E7, W_GPS_ALT_MM, W_GPS_EPH_CM, W_GPS_EPV_CM, W_GPS_VEL_CMS,
 W_GPS_VN_CMS, W_GPS_VE_CMS, W_GPS_VD_CMS, W_GPS_COG_CDEG, W_GPS_SATS, W_COUNT) = range(15, 28)

IMU_FIELDS = 0x3F  # HIL_SENSOR_UPDATED_{X,Y,Z}{ACC,GYRO}
MAG_FIELDS = 0x1C0  # HIL_SENSOR_UPDATED_{X,Y,Z}MAG
BARO_FIELDS = (mavlink.HIL_SENSOR_UPDATED_ABS_PRESSURE | mavlink.HIL_SENSOR_UPDATED_PRESSURE_ALT
               | mavlink.HIL_SENSOR_UPDATED_TEMPERATURE)
COG_UNKNOWN = 65535
INT16_MAX, UINT16_MAX, INT32_MAX = 32767, 65534, 2**31 - 1


@kernel
def wire_int(value: float, scale: float, low: float, high: float) -> float:
    """``value * scale`` rounded half to even and saturated to a wire field's ``[low, high]``
    (a non-finite value reads as 0), as a float64 holding that integer."""
    scaled = value * scale if math.isfinite(value) else 0.0
    return float(round(min(max(scaled, low), high)))


@kernel
def wire_reading(j: int, value: float) -> float:
    """HIL_SENSOR reading ``j`` (wire order) as the wire carries it: saturated at its full scale
    (``link.hil.saturated_reading``) and rounded to float32."""
    return float(np.float32(saturated_reading(j, value)))


@kernel
def gps_to_wire(pos_ned_m: np.ndarray, vel_ned_m_s: np.ndarray, home_lat_deg: float,
                home_lon_deg: float, home_alt_m: float, eph_m: float, epv_m: float,
                fix_type: int, satellites: int, out: np.ndarray) -> None:
    """HIL_GPS's fields of a fix at local NED ``pos_ned_m`` moving at ``vel_ned_m_s``, written
    to ``out[W_GPS_*]`` as their wire integers (``W_GPS_NEW`` set to 1).

    Position: lat = lat0 + deg(x / R), lon = lon0 + deg(y / (R cos lat0)), alt = alt0 - z
    (``link.geo``, R = 6371 km); the latitude is held within +-90 deg and the longitude wrapped
    into +-180 deg. Speeds saturate at their int16 range (327 m/s), as a receiver would report a
    diverging flight; the course is the direction of the horizontal velocity (unknown below
    5 cm/s).
    """
    lat = home_lat_deg + math.degrees(pos_ned_m[0] / EARTH_RADIUS_M)
    lon = home_lon_deg + math.degrees(
        pos_ned_m[1] / (EARTH_RADIUS_M * math.cos(math.radians(home_lat_deg))))
    lat = min(90.0, max(-90.0, lat)) if math.isfinite(lat) else 0.0
    lon = (lon + 180.0) % 360.0 - 180.0 if math.isfinite(lon) else 0.0
    out[W_GPS_NEW] = 1.0
    out[W_GPS_FIX] = fix_type
    out[W_GPS_LAT_E7] = wire_int(lat, 1e7, -900_000_000.0, 900_000_000.0)
    out[W_GPS_LON_E7] = wire_int(lon, 1e7, -1_800_000_000.0, 1_800_000_000.0)
    out[W_GPS_ALT_MM] = wire_int(home_alt_m - pos_ned_m[2], 1000.0, -INT32_MAX, INT32_MAX)
    out[W_GPS_EPH_CM] = wire_int(eph_m, 100.0, 0.0, UINT16_MAX)
    out[W_GPS_EPV_CM] = wire_int(epv_m, 100.0, 0.0, UINT16_MAX)
    vn, ve = vel_ned_m_s[0], vel_ned_m_s[1]
    ground = math.sqrt(vn * vn + ve * ve)
    out[W_GPS_VEL_CMS] = wire_int(ground, 100.0, 0.0, UINT16_MAX)
    for j in range(3):
        out[W_GPS_VN_CMS + j] = wire_int(vel_ned_m_s[j], 100.0, -INT16_MAX - 1.0, INT16_MAX)
    if 0.05 < ground < math.inf:
        out[W_GPS_COG_CDEG] = float(round(math.degrees(math.atan2(ve, vn)) % 360.0 * 100) % 36000)
    else:
        out[W_GPS_COG_CDEG] = COG_UNKNOWN
    out[W_GPS_SATS] = satellites


@kernel
def gps_from_wire(row: np.ndarray, origin_lat_deg: float, origin_lon_deg: float,
                  origin_alt_m: float, pos_ned_m: np.ndarray, vel_ned_m_s: np.ndarray) -> None:
    """The fix of a wire row in the local NED frame of ``origin`` (the inverse of
    ``gps_to_wire`` up to the wire's rounding): x = rad(lat - lat0) R,
    y = rad(lon - lon0) R cos lat0, z = alt0 - alt; velocity in m/s."""
    lat = row[W_GPS_LAT_E7] * 1e-7
    lon = row[W_GPS_LON_E7] * 1e-7
    pos_ned_m[0] = math.radians(lat - origin_lat_deg) * EARTH_RADIUS_M
    pos_ned_m[1] = (math.radians(lon - origin_lon_deg) * EARTH_RADIUS_M
                    * math.cos(math.radians(origin_lat_deg)))
    pos_ned_m[2] = origin_alt_m - row[W_GPS_ALT_MM] * 1e-3
    for j in range(3):
        vel_ned_m_s[j] = row[W_GPS_VN_CMS + j] * 1e-2


def hil_gps(mav, time_usec: int, row: np.ndarray):
    """The HIL_GPS message of a wire row (its fields are already wire integers)."""
    i = [int(v) for v in row[W_GPS_FIX:W_COUNT]]
    fix, lat, lon, alt, eph, epv, vel, vn, ve, vd, cog, sats = i
    return mav.hil_gps_encode(time_usec, fix, lat, lon, alt, eph, epv, vel, vn, ve, vd, cog, sats)


def wire_from_hil_gps(msg, row: np.ndarray) -> None:
    """Write a HIL_GPS message's fields into a wire row (``W_GPS_NEW`` set to 1)."""
    row[W_GPS_NEW] = 1.0
    row[W_GPS_FIX:W_COUNT] = (msg.fix_type, msg.lat, msg.lon, msg.alt, msg.eph, msg.epv, msg.vel,
                              msg.vn, msg.ve, msg.vd, msg.cog, msg.satellites_visible)
