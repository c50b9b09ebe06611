"""The plant-autopilot contract in messages (PX4 style): what crosses the link, and how.

Plant -> autopilot, every control tick: HIL_SENSOR (IMU, mag, baro; ``fields_updated`` names
what is filled) and ODOMETRY (the true state, local NED, float32) with the same ``time_usec``;
HIL_GPS at a lower rate. Autopilot -> plant: exactly one HIL_ACTUATOR_CONTROLS per tick, echoing
``time_usec``, motors in ``controls[0..3]`` (0..1, zero when disarmed), the armed bit in ``mode``
and the lockstep bit in ``flags``.

The hot messages are written by ``link.fastcodec.HotPath`` (compiled, byte for byte what
pymavlink writes); this module holds the layout facts, the readers for everything else and the
checks of meaning (``problem``): a HIL message whose values are outside the ranges below is
treated as a lost packet by its receiver, never flown or used. Both decode paths (the compiled
one of ``HotPath`` and pymavlink's) call the same check kernels, so they agree by construction.
The writers stay inside the ranges (the plant saturates sensor readings as a sensor would, the
autopilot bounds its motor commands, and a plant state ODOMETRY cannot carry ends the flight
as diverged), so a valid flight never loses a packet to a check.

Valid ranges, per field (anything else is a ``PROBLEMS`` code):

* every message: ``time_usec`` below ``MAX_TIME_USEC`` (2^52 us, 142 years: no plant clock
  gets there, and every stamp is exact in float64 seconds);
* HIL_ACTUATOR_CONTROLS: ``controls`` finite; the motor channels 0-3 within
  +-``MOTOR_COMMAND_LIMIT`` (the spec's -1..1 is widened: the paper's ideal rotors are reversible
  and unbounded, commands above 1 spin faster than the motor can, and tuning candidates fly up to
  +-7 without diverging; 1000 is a million times a full-speed rotor's thrust), the unused channels
  4-15 within the spec's -1..1; ``flags`` only the defined LOCKSTEP bit; ``mode`` any (every bit
  of MAV_MODE_FLAG is defined; only SAFETY_ARMED is read);
* ODOMETRY: position, velocity, quaternion and body rates finite; position within
  +-``POSITION_LIMIT_M``, velocity within +-``VELOCITY_LIMIT_M_S``, rates within
  +-``RATE_LIMIT_RAD_S`` (ten times the plant's divergence bound); the quaternion of unit norm
  within ``QUATERNION_TOLERANCE``; ``frame_id`` and ``child_frame_id`` MAV_FRAME_LOCAL_NED (the
  only frames this autopilot reads: velocity in NED); ``estimator_type`` a MAV_ESTIMATOR_TYPE;
  ``quality`` -1..100; the covariances are not read (the spec allows NaN there);
* HIL_SENSOR: the 13 readings finite and within ``SENSOR_LOW``..``SENSOR_HIGH`` (a real sensor's
  full scale: 160 m/s^2, 35 rad/s, 16 gauss, 10-1200 hPa, +-100 hPa differential, -2000..32000 m
  pressure altitude, -60..100 deg C); ``fields_updated`` only defined HIL_SENSOR_UPDATED bits;
* HIL_GPS: ``fix_type`` a GPS_FIX_TYPE (0-8); latitude within +-90 deg, longitude within
  +-180 deg; ``cog`` 0..35999 or 65535 (unknown); ``yaw`` 0..36000 (0: not available);
* BATTERY_STATUS (the plant's pack, ``link.hil_battery``): the enums defined; at least one
  cell, every given one within 0..``CELL_LIMIT_MV`` (65535: not given); the current within
  -1..``CURRENT_LIMIT_CA`` (-1: unknown); the consumption -1 or more; the charge -1..100.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from link.geo import Home, ned_to_geodetic
from link.jit import kernel

SENSOR_FIELDS = (mavlink.HIL_SENSOR_UPDATED_XACC | mavlink.HIL_SENSOR_UPDATED_YACC
                 | mavlink.HIL_SENSOR_UPDATED_ZACC | mavlink.HIL_SENSOR_UPDATED_XGYRO
                 | mavlink.HIL_SENSOR_UPDATED_YGYRO | mavlink.HIL_SENSOR_UPDATED_ZGYRO
                 | mavlink.HIL_SENSOR_UPDATED_XMAG | mavlink.HIL_SENSOR_UPDATED_YMAG
                 | mavlink.HIL_SENSOR_UPDATED_ZMAG | mavlink.HIL_SENSOR_UPDATED_ABS_PRESSURE
                 | mavlink.HIL_SENSOR_UPDATED_PRESSURE_ALT | mavlink.HIL_SENSOR_UPDATED_TEMPERATURE)
SENSOR_FIELDS_DEFINED = 0x1FFF | mavlink.HIL_SENSOR_UPDATED_RESET  # bits 0-12 and 31
LOCKSTEP_FLAG = 1  # HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP, the only defined flag

MAX_TIME_USEC = 1 << 52
UNKNOWN_MV = 65535
CELL_LIMIT_MV = 5000  # no lithium cell holds 5 V
CURRENT_LIMIT_CA = 30_000  # 300 A: far beyond what a pack of this class gives (66 A)
STAMP_CLAMP = 1 << 62  # wider stamps are read as this (still invalid), so they fit an int64
MOTOR_COMMAND_LIMIT = 1000.0
CONTROL_LIMIT = 1.0
POSITION_LIMIT_M = 1e6
VELOCITY_LIMIT_M_S = 1e6
RATE_LIMIT_RAD_S = 1e6
QUATERNION_TOLERANCE = 0.01
LOCAL_NED = mavlink.MAV_FRAME_LOCAL_NED
ESTIMATOR_TYPES = mavlink.MAV_ESTIMATOR_TYPE_ENUM_END  # 0..8
NAIVE_ESTIMATOR = mavlink.MAV_ESTIMATOR_TYPE_NAIVE  # what the plant sends (the true state)
# HIL_SENSOR's readings in wire order: acc xyz m/s^2, gyro xyz rad/s, mag xyz gauss, abs and
# diff pressure hPa, pressure altitude m, temperature deg C (float32-exact bounds)
SENSOR_LOW = (-160.0, -160.0, -160.0, -35.0, -35.0, -35.0, -16.0, -16.0, -16.0, 10.0, -100.0,
              -2000.0, -60.0)
SENSOR_HIGH = (160.0, 160.0, 160.0, 35.0, 35.0, 35.0, 16.0, 16.0, 16.0, 1200.0, 100.0,
               32000.0, 100.0)

# problem codes: why a HIL message is dropped (VALID: it is not)
VALID, BAD_TIME, NOT_FINITE, OUT_OF_RANGE, UNDEFINED_BITS, WRONG_FRAME, NOT_UNIT, BAD_ENUM = range(8)
PROBLEMS = ("valid", "time_usec beyond 2^52 us", "a value is not finite", "a value out of range",
            "undefined flag bits", "frame is not MAV_FRAME_LOCAL_NED", "quaternion not of unit norm",
            "enum value out of range")


@kernel
def actuators_problem(stamp: int, flags: int, controls: np.ndarray) -> int:
    """The problem code of HIL_ACTUATOR_CONTROLS fields (``stamp``, ``flags`` at most
    ``STAMP_CLAMP``; ``controls`` the 16 values); VALID when it may be flown."""
    if not 0 <= stamp < MAX_TIME_USEC:
        return BAD_TIME
    if flags < 0 or flags > LOCKSTEP_FLAG:
        return UNDEFINED_BITS
    for i in range(16):
        if not math.isfinite(controls[i]):
            return NOT_FINITE
    for i in range(16):
        limit = MOTOR_COMMAND_LIMIT if i < 4 else CONTROL_LIMIT
        if not -limit <= controls[i] <= limit:
            return OUT_OF_RANGE
    return VALID


@kernel
def odometry_problem(stamp: int, odometry: np.ndarray, frame_id: int, child_frame_id: int,
                     estimator_type: int, quality: int) -> int:
    """The problem code of ODOMETRY fields; ``odometry`` is ``[pos, vel, quat wxyz, rates]``."""
    if not 0 <= stamp < MAX_TIME_USEC:
        return BAD_TIME
    for j in range(13):
        if not math.isfinite(odometry[j]):
            return NOT_FINITE
    for j in range(13):
        if j < 3:
            limit = POSITION_LIMIT_M
        elif j < 6:
            limit = VELOCITY_LIMIT_M_S
        elif j < 10:
            limit = 1.0 + QUATERNION_TOLERANCE
        else:
            limit = RATE_LIMIT_RAD_S
        if not abs(odometry[j]) <= limit:
            return OUT_OF_RANGE
    norm = math.sqrt(odometry[6] ** 2 + odometry[7] ** 2 + odometry[8] ** 2 + odometry[9] ** 2)
    if not abs(norm - 1.0) <= QUATERNION_TOLERANCE:
        return NOT_UNIT
    if frame_id != LOCAL_NED or child_frame_id != LOCAL_NED:
        return WRONG_FRAME
    if not 0 <= estimator_type < ESTIMATOR_TYPES or not -1 <= quality <= 100:
        return BAD_ENUM
    return VALID


@kernel
def sendable_state(x: np.ndarray) -> int:
    """The problem code ODOMETRY of the plant state ``x`` (its first 13 values, rounded to the
    wire's float32) would have, with the frames the plant sends; VALID when it can be sent."""
    odometry = np.empty(13)
    for j in range(13):
        odometry[j] = np.float32(x[j])
    return odometry_problem(0, odometry, LOCAL_NED, LOCAL_NED, NAIVE_ESTIMATOR, 100)


@kernel
def sensor_problem(stamp: int, values: np.ndarray, fields_updated: int) -> int:
    """The problem code of HIL_SENSOR fields (``values``: the 13 readings in wire order)."""
    if not 0 <= stamp < MAX_TIME_USEC:
        return BAD_TIME
    for j in range(13):
        if not math.isfinite(values[j]):
            return NOT_FINITE
    for j in range(13):
        if not SENSOR_LOW[j] <= values[j] <= SENSOR_HIGH[j]:
            return OUT_OF_RANGE
    if fields_updated & ~SENSOR_FIELDS_DEFINED:
        return UNDEFINED_BITS
    return VALID


@kernel
def saturated_reading(j: int, value: float) -> float:
    """HIL_SENSOR reading ``j`` (wire order) clipped to its full scale, as a sensor reports a
    value beyond it (NaN stays NaN: only a non-finite state gives one, which is never sent)."""
    return min(SENSOR_HIGH[j], max(SENSOR_LOW[j], value)) if math.isfinite(value) else value


@kernel
def saturate_sensor(values: np.ndarray, out: np.ndarray) -> None:
    """``out`` = the 13 HIL_SENSOR readings clipped to their full scale (``saturated_reading``)."""
    for j in range(13):
        out[j] = saturated_reading(j, values[j])


@kernel
def bound_motor_commands(controls: np.ndarray) -> None:
    """Motor commands clipped in place to +-``MOTOR_COMMAND_LIMIT`` (NaN becomes 0: motor off),
    so the answer the autopilot sends is one the plant flies (only a runaway flight gets there)."""
    for i in range(controls.shape[0]):
        c = controls[i]
        controls[i] = min(MOTOR_COMMAND_LIMIT, max(-MOTOR_COMMAND_LIMIT, c)) if not math.isnan(c) else 0.0


def _stamp(value: int) -> int:
    """A uint64 wire value as the check kernels take it (at most ``STAMP_CLAMP``)."""
    return min(int(value), STAMP_CLAMP)


def gps_problem(msg) -> int:
    """The problem code of a HIL_GPS message (its integer fields are all finite by type)."""
    if not 0 <= msg.time_usec < MAX_TIME_USEC:
        return BAD_TIME
    if not 0 <= msg.fix_type < mavlink.GPS_FIX_TYPE_ENUM_END:
        return BAD_ENUM
    if not (-900_000_000 <= msg.lat <= 900_000_000 and -1_800_000_000 <= msg.lon <= 1_800_000_000
            and (msg.cog <= 35999 or msg.cog == 65535) and getattr(msg, "yaw", 0) <= 36000):
        return OUT_OF_RANGE
    return VALID


def battery_problem(msg) -> int:
    """The problem code of a BATTERY_STATUS (VALID when its values are usable)."""
    if not (0 <= msg.battery_function < mavlink.MAV_BATTERY_FUNCTION_ENUM_END
            and 0 <= msg.type < mavlink.MAV_BATTERY_TYPE_ENUM_END):
        return BAD_ENUM
    given = [v for v in msg.voltages if v != UNKNOWN_MV]
    if not given or any(not 0 <= v <= CELL_LIMIT_MV for v in given):
        return OUT_OF_RANGE
    if not (-1 <= msg.current_battery <= CURRENT_LIMIT_CA and msg.current_consumed >= -1
            and msg.energy_consumed >= -1 and -1 <= msg.battery_remaining <= 100):
        return OUT_OF_RANGE
    return VALID


def problem(msg) -> int:
    """Why a received message must be treated as lost: a ``PROBLEMS`` code, VALID for a HIL
    message within its ranges and for any message that is not HIL_ACTUATOR_CONTROLS, ODOMETRY,
    HIL_SENSOR, HIL_GPS or BATTERY_STATUS. Takes pymavlink messages and ``link.fastcodec.FastMessage``."""
    kind = msg.get_type()
    if kind == "HIL_ACTUATOR_CONTROLS":
        return actuators_problem(_stamp(msg.time_usec), _stamp(msg.flags),
                                 np.array(msg.controls, dtype=float))
    if kind == "ODOMETRY":
        return odometry_problem(_stamp(msg.time_usec), odometry_array(msg), msg.frame_id,
                                msg.child_frame_id, msg.estimator_type, msg.quality)
    if kind == "HIL_SENSOR":
        values = np.array([msg.xacc, msg.yacc, msg.zacc, msg.xgyro, msg.ygyro, msg.zgyro,
                           msg.xmag, msg.ymag, msg.zmag, msg.abs_pressure, msg.diff_pressure,
                           msg.pressure_alt, msg.temperature], dtype=float)
        return sensor_problem(_stamp(msg.time_usec), values, msg.fields_updated)
    if kind == "HIL_GPS":
        return gps_problem(msg)
    if kind == "BATTERY_STATUS":
        return battery_problem(msg)
    return VALID


_ODOMETRY_PICK = (1, 2, 3, 8, 9, 10, 4, 5, 6, 7, 11, 12, 13)  # wire order -> our layout


def odometry_array(msg) -> np.ndarray:
    """The 13-value odometry vector ``[pos NED, vel NED, quat wxyz, body rates]`` of an ODOMETRY."""
    values = getattr(msg, "values", None)
    if values is not None:  # a FastMessage: pick straight from the unpacked wire tuple
        return np.array([values[i] for i in _ODOMETRY_PICK], dtype=float)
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
    receiver would report them, instead of failing to pack; the latitude is held within +-90
    deg and the longitude wrapped into +-180 deg, so the message passes ``gps_problem``.
    """
    lat, lon, alt = ned_to_geodetic(odometry[0], odometry[1], odometry[2], home)
    lat = min(90.0, max(-90.0, lat)) if math.isfinite(lat) else 0.0
    lon = (lon + 180.0) % 360.0 - 180.0 if math.isfinite(lon) else 0.0
    vn, ve, vd = (float(v) for v in odometry[3:6])
    ground = math.hypot(vn, ve)
    cog = int(round(math.degrees(math.atan2(ve, vn)) % 360.0 * 100)) % 36000 \
        if 0.05 < ground < math.inf else 65535
    return mav.hil_gps_encode(time_usec, 3, _field(lat, 1e7, INT32), _field(lon, 1e7, INT32),
                              _field(alt, 1000, INT32), 50, 80, _field(ground, 100, UINT16),
                              _field(vn, 100, INT16), _field(ve, 100, INT16),
                              _field(vd, 100, INT16), cog, 12)


def actuator_command(msg) -> tuple[np.ndarray, bool]:
    """(motor commands (4,), armed) of a HIL_ACTUATOR_CONTROLS message; disarmed means zeros."""
    armed = bool(msg.mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    command = np.array(msg.controls[:4], dtype=float) if armed else np.zeros(4)
    return command, armed
