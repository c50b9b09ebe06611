"""Telemetry a PX4-flavoured vehicle streams, built from one snapshot of the vehicle.

``VehicleView`` is what the ground-station face knows at one instant (odometry, commander
state, home, the sensors' latest readings and the estimator's status); ``build(msg_id, view)``
turns it into a MAVLink message. Positions are local NED (m) around the geodetic origin
``view.origin``; GLOBAL_POSITION_INT's ``relative_alt`` is the height above home; times are the
plant's (simulated) time.

The odometry is what the controllers fly: the filter's estimate on ``--estimator ekf``, so
ATTITUDE, LOCAL_POSITION_NED and GLOBAL_POSITION_INT say what the vehicle believes, as PX4's
do, and the two positions are not sent while the estimate has no horizontal position (PX4's
streams send only a valid one; MAVSDK would otherwise take each as a valid position).
GPS_RAW_INT, SCALED_PRESSURE and HIGHRES_IMU give the readings as the plant's sensors sent
them (an injected failure shows in the health bits, and a GPS that is off or silent for
``autopilot.sitl.GPS_STALE_S`` reports no fix); ESTIMATOR_STATUS gives the filter's flags, test ratios and
accuracies (on the truth: everything valid, ratios 0).
"""

from __future__ import annotations

import functools
import math
import operator
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.modes import Mode
from autopilot.estimation.layout import (
    FLAG_ATTITUDE,
    FLAG_POS_HORIZ_ABS,
    FLAG_POS_HORIZ_REL,
    FLAG_POS_VERT_ABS,
    FLAG_PRED_POS_HORIZ_ABS,
    FLAG_PRED_POS_HORIZ_REL,
    FLAG_VELOCITY_HORIZ,
    FLAG_VELOCITY_VERT,
    ST_ALIGNED,
    ST_FLAGS,
    ST_HGT_TEST_RATIO,
    ST_MAG_TEST_RATIO,
    ST_POS_HORIZ_ACCURACY,
    ST_POS_HORIZ_VALID,
    ST_POS_TEST_RATIO,
    ST_POS_VERT_ACCURACY,
    ST_VEL_TEST_RATIO,
)
from autopilot.failures import F_TYPE, OFF, SLOT_ACCEL, SLOT_BARO, SLOT_GPS, SLOT_GYRO, SLOT_MAG
from link.geo import Home, ned_to_geodetic
from link.hil_battery import PowerReading, cell_voltages_mv
from link.hil_sensors import (W_FIELDS, W_GPS_ALT_MM, W_GPS_COG_CDEG, W_GPS_EPH_CM,
                              W_GPS_EPV_CM, W_GPS_FIX, W_GPS_LAT_E7, W_GPS_LON_E7, W_GPS_SATS,
                              W_GPS_VEL_CMS, W_SENSOR)

M = mavlink
# the sensors' health bits, each cleared while that sensor is failed off
SENSOR_BITS = MappingProxyType({SLOT_GYRO: M.MAV_SYS_STATUS_SENSOR_3D_GYRO,
                                SLOT_ACCEL: M.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
                                SLOT_MAG: M.MAV_SYS_STATUS_SENSOR_3D_MAG,
                                SLOT_BARO: M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE,
                                SLOT_GPS: M.MAV_SYS_STATUS_SENSOR_GPS})
SENSORS = functools.reduce(operator.or_, SENSOR_BITS.values())  # 0x2f: gyro, accel, mag, baro, GPS
AHRS = M.MAV_SYS_STATUS_AHRS
PREARM = M.MAV_SYS_STATUS_PREARM_CHECK
ALL_VALID = float(FLAG_ATTITUDE | FLAG_VELOCITY_HORIZ | FLAG_VELOCITY_VERT | FLAG_POS_HORIZ_REL
                  | FLAG_POS_HORIZ_ABS | FLAG_POS_VERT_ABS | FLAG_PRED_POS_HORIZ_REL
                  | FLAG_PRED_POS_HORIZ_ABS)
CAPABILITIES = (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
FLIGHT_SW_VERSION = (0 << 24) | (1 << 16) | (0 << 8) | 255  # 0.1.0, release (PX4 layout)
UINT16_MAX = 65535


@dataclass(frozen=True)
class VehicleView:
    """The vehicle at one instant, as the ground stations are told about it.

    ``time_boot_ms``: the plant's (simulated) time, as PX4's clock is in lockstep SITL, so a
    ground station can time a flight in the vehicle's time on any machine; ``odometry``: ``[pos NED m, vel NED m/s, quat wxyz, body rates rad/s]`` or None before the
    first; ``euler`` ZYX rad; ``home_ned`` m; ``throttle`` 0..1; ``sensors_ok``: the state
    stream is fresh; ``prearm_ok``: arming would pass its checks (or the vehicle is armed);
    ``battery``: the pack's latest report (None: an ideal supply), ``battery_level`` its
    MAV_BATTERY_CHARGE_STATE; ``geofence`` (a fence is set, it is breached now).
    """

    time_boot_ms: int
    odometry: np.ndarray | None
    euler: tuple[float, float, float]
    armed: bool
    mode: Mode
    landed_state: int
    critical: bool
    sensors_ok: bool
    prearm_ok: bool
    home_ned: tuple[float, float, float] | None
    throttle: float
    mission_seq: int
    mission_total: int
    mission_state: int
    origin: Home
    uid: int = 1
    readings: np.ndarray | None = None
    gps_fresh: bool = False
    estimator: np.ndarray | None = None
    failures: np.ndarray | None = None
    battery: PowerReading | None = None
    battery_level: int = 0
    geofence: tuple[bool, bool] = (False, False)


def sensor_health(v: VehicleView) -> int:
    """SYS_STATUS health: each sensor while the stream is fresh and it is not failed off; GPS
    also while it has a fix and the estimate has a horizontal position (MAVSDK reads local
    and global position health from this bit); the AHRS while the filter is aligned."""
    if not v.sensors_ok:
        return 0
    health = SENSORS | AHRS
    if v.failures is not None:
        for slot, bit in SENSOR_BITS.items():
            if v.failures[slot, F_TYPE] == OFF:
                health &= ~bit
    if not v.gps_fresh:
        health &= ~M.MAV_SYS_STATUS_SENSOR_GPS
    if v.estimator is not None:
        if v.estimator[ST_POS_HORIZ_VALID] == 0.0:
            health &= ~M.MAV_SYS_STATUS_SENSOR_GPS
        if v.estimator[ST_ALIGNED] == 0.0:
            health &= ~AHRS
    return health


def base_mode(mode: Mode, armed: bool) -> int:
    """HEARTBEAT base_mode as PX4 sets it: custom mode enabled, armed, and the mode's kind."""
    flags = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
    if armed:
        flags |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    if mode in (Mode.POSCTL, Mode.ALTCTL):
        flags |= mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    else:
        flags |= mavlink.MAV_MODE_FLAG_AUTO_ENABLED | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
    return flags


def heartbeat(v: VehicleView):
    """HEARTBEAT: quadrotor, PX4, PX4 custom mode; STANDBY, ACTIVE, or CRITICAL in a failsafe."""
    status = (mavlink.MAV_STATE_CRITICAL if v.armed and v.critical else
              mavlink.MAV_STATE_ACTIVE if v.armed else mavlink.MAV_STATE_STANDBY)
    return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
                                             base_mode(v.mode, v.armed), v.mode.custom_mode, status, 3)


def sys_status(v: VehicleView):
    """SYS_STATUS: gyro, accel, mag, baro, GPS, the AHRS and the pre-arm check present and
    enabled, healthy as ``sensor_health`` and the arming checks say; the geofence present and
    enabled when there is one, its health bit cleared while it is breached; with a pack, the
    battery too (healthy above the critical level) and its voltage, current and charge
    (unknown without: 65535 mV, -1)."""
    present = SENSORS | AHRS | PREARM
    fenced, breached = v.geofence
    if fenced:
        present |= M.MAV_SYS_STATUS_GEOFENCE
    # unbreached (and without a fence) its health bit is set, or MAVProxy announces a breach
    health = (sensor_health(v) | (PREARM if v.prearm_ok else 0)
              | (0 if breached else M.MAV_SYS_STATUS_GEOFENCE))
    voltage_mv, current_ca, remaining = UINT16_MAX, -1, -1
    b = v.battery
    if b is not None:
        present |= M.MAV_SYS_STATUS_SENSOR_BATTERY
        if v.battery_level < M.MAV_BATTERY_CHARGE_STATE_CRITICAL:
            health |= M.MAV_SYS_STATUS_SENSOR_BATTERY
        voltage_mv = min(UINT16_MAX - 1, round(b.voltage_v * 1000))
        current_ca = -1 if math.isnan(b.current_a) else min(32767, round(b.current_a * 100))
        remaining = -1 if math.isnan(b.remaining) else round(b.remaining * 100)
    return mavlink.MAVLink_sys_status_message(present, present, health, 0, voltage_mv,
                                              current_ca, remaining, 0, 0, 0, 0, 0, 0)


def battery_status(v: VehicleView):
    """BATTERY_STATUS of the pack (PX4's fields: cells' voltages, current, consumption,
    charge) with the autopilot's judgement of its level in ``charge_state``."""
    b = v.battery

    def whole(value: float, scale: float) -> int:
        return -1 if math.isnan(value) else round(value * scale)
    return mavlink.MAVLink_battery_status_message(
        0, M.MAV_BATTERY_FUNCTION_ALL, M.MAV_BATTERY_TYPE_LIPO, 32767,
        cell_voltages_mv(b.voltage_v, b.cells),
        whole(b.current_a, 100), whole(b.consumed_ah, 1000), whole(b.consumed_j, 0.01),
        whole(b.remaining, 100), 0, v.battery_level, [0, 0, 0, 0], 0, 0)


def extended_sys_state(v: VehicleView):
    """EXTENDED_SYS_STATE: the landed state (MAVSDK's in-air and landed state come from here)."""
    return mavlink.MAVLink_extended_sys_state_message(mavlink.MAV_VTOL_STATE_UNDEFINED, v.landed_state)


def attitude(v: VehicleView):
    """ATTITUDE: ZYX Euler angles (rad) and FRD body rates (rad/s)."""
    o = v.odometry
    return mavlink.MAVLink_attitude_message(v.time_boot_ms, *v.euler, o[10], o[11], o[12])


def attitude_quaternion(v: VehicleView):
    """ATTITUDE_QUATERNION: (w, x, y, z) body to NED, body rates (rad/s)."""
    o = v.odometry
    return mavlink.MAVLink_attitude_quaternion_message(v.time_boot_ms, o[6], o[7], o[8], o[9],
                                                       o[10], o[11], o[12], (0.0, 0.0, 0.0, 0.0))


def local_position_ned(v: VehicleView):
    """LOCAL_POSITION_NED: position (m) and velocity (m/s) in the local NED frame."""
    o = v.odometry
    return mavlink.MAVLink_local_position_ned_message(v.time_boot_ms, *map(float, o[:6]))


def _geodetic(v: VehicleView) -> tuple[int, int, int]:
    lat, lon, alt = ned_to_geodetic(float(v.odometry[0]), float(v.odometry[1]), float(v.odometry[2]), v.origin)
    return int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000))


def _heading_deg(v: VehicleView) -> float:
    return math.degrees(v.euler[2]) % 360.0


def global_position_int(v: VehicleView):
    """GLOBAL_POSITION_INT: lat/lon (1e-7 deg), altitude AMSL and above home (mm), NED cm/s, heading."""
    lat, lon, alt = _geodetic(v)
    home_z = v.home_ned[2] if v.home_ned is not None else 0.0
    vel = [int(round(c * 100)) for c in v.odometry[3:6]]
    hdg = int(round(_heading_deg(v) * 100)) % 36000
    return mavlink.MAVLink_global_position_int_message(
        v.time_boot_ms, lat, lon, alt, int(round((home_z - v.odometry[2]) * 1000)), *vel, hdg)


def gps_raw_int(v: VehicleView):
    """GPS_RAW_INT: the receiver's last fix as HIL_GPS gave it (fix type, position, eph/epv,
    ground speed, course, satellites); no fix (type 0, no satellites) once it is stale."""
    g = [int(x) for x in v.readings[W_GPS_FIX:W_GPS_SATS + 1]]
    fix, sats = (g[0], g[W_GPS_SATS - W_GPS_FIX]) if v.gps_fresh else (mavlink.GPS_FIX_TYPE_NO_GPS, 0)
    return mavlink.MAVLink_gps_raw_int_message(
        v.time_boot_ms * 1000, fix, *(g[i - W_GPS_FIX] for i in (
            W_GPS_LAT_E7, W_GPS_LON_E7, W_GPS_ALT_MM, W_GPS_EPH_CM, W_GPS_EPV_CM, W_GPS_VEL_CMS,
            W_GPS_COG_CDEG)), sats)


def scaled_pressure(v: VehicleView):
    """SCALED_PRESSURE: the barometer's absolute pressure (hPa) and temperature (cdegC)."""
    r = v.readings
    return mavlink.MAVLink_scaled_pressure_message(
        v.time_boot_ms, float(r[W_SENSOR + 9]), float(r[W_SENSOR + 10]),
        int(round(r[W_SENSOR + 12] * 100)), 0)


def highres_imu(v: VehicleView):
    """HIGHRES_IMU: accelerometer (m/s^2), gyro (rad/s), magnetometer (gauss), pressures (hPa),
    pressure altitude (m) and temperature (deg C) as the last HIL_SENSOR read them, FRD body."""
    r = v.readings
    return mavlink.MAVLink_highres_imu_message(v.time_boot_ms * 1000,
                                               *(float(x) for x in r[W_SENSOR:W_SENSOR + 13]),
                                               int(r[W_FIELDS]) & 0xFFFF, 0)


def estimator_status(v: VehicleView):
    """ESTIMATOR_STATUS: the filter's solution flags, test ratios (> 1: rejected) and
    horizontal and vertical position accuracies (m); on the truth every solution is valid."""
    e = v.estimator
    if e is None:
        return mavlink.MAVLink_estimator_status_message(v.time_boot_ms * 1000, int(ALL_VALID),
                                                        0, 0, 0, 0, 0, 0, 0, 0)
    return mavlink.MAVLink_estimator_status_message(
        v.time_boot_ms * 1000, int(e[ST_FLAGS]), float(e[ST_VEL_TEST_RATIO]),
        float(e[ST_POS_TEST_RATIO]), float(e[ST_HGT_TEST_RATIO]), float(e[ST_MAG_TEST_RATIO]),
        0.0, 0.0, float(e[ST_POS_HORIZ_ACCURACY]), float(e[ST_POS_VERT_ACCURACY]))


def vfr_hud(v: VehicleView):
    """VFR_HUD: ground speed as airspeed (no wind estimate), heading, throttle %, altitude, climb."""
    vn, ve, vd = (float(c) for c in v.odometry[3:6])
    ground = math.hypot(vn, ve)
    alt = v.origin.alt_m - float(v.odometry[2])
    return mavlink.MAVLink_vfr_hud_message(ground, ground, int(round(_heading_deg(v))) % 360,
                                           int(round(100 * min(1.0, max(0.0, v.throttle)))), alt, -vd)


def home_position(v: VehicleView):
    """HOME_POSITION: home in geodetic coordinates and local NED."""
    home = v.home_ned or (0.0, 0.0, 0.0)
    lat, lon, alt = ned_to_geodetic(*home, v.origin)
    return mavlink.MAVLink_home_position_message(int(round(lat * 1e7)), int(round(lon * 1e7)),
                                                 int(round(alt * 1000)), *home, (1.0, 0.0, 0.0, 0.0),
                                                 0.0, 0.0, 0.0, v.time_boot_ms * 1000)


def mission_current(v: VehicleView):
    """MISSION_CURRENT: the current item, the item count and the mission state."""
    return mavlink.MAVLink_mission_current_message(v.mission_seq, v.mission_total, v.mission_state, 0)


def autopilot_version(v: VehicleView):
    """AUTOPILOT_VERSION: the protocol capabilities (MISSION_INT, COMMAND_INT, PARAM_FLOAT, ...)."""
    zeros8 = [0] * 8
    return mavlink.MAVLink_autopilot_version_message(CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, zeros8,
                                                     zeros8, zeros8, 0, 0, v.uid, [0] * 18)


BUILDERS = MappingProxyType({
    mavlink.MAVLINK_MSG_ID_HEARTBEAT: heartbeat,
    mavlink.MAVLINK_MSG_ID_SYS_STATUS: sys_status,
    mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: extended_sys_state,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: attitude,
    mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: attitude_quaternion,
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: local_position_ned,
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: global_position_int,
    mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: gps_raw_int,
    mavlink.MAVLINK_MSG_ID_SCALED_PRESSURE: scaled_pressure,
    mavlink.MAVLINK_MSG_ID_HIGHRES_IMU: highres_imu,
    mavlink.MAVLINK_MSG_ID_ESTIMATOR_STATUS: estimator_status,
    mavlink.MAVLINK_MSG_ID_VFR_HUD: vfr_hud,
    mavlink.MAVLINK_MSG_ID_HOME_POSITION: home_position,
    mavlink.MAVLINK_MSG_ID_MISSION_CURRENT: mission_current,
    mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION: autopilot_version,
    mavlink.MAVLINK_MSG_ID_BATTERY_STATUS: battery_status,
})
NEEDS_ODOMETRY = frozenset({mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
                  mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
                  mavlink.MAVLINK_MSG_ID_VFR_HUD, mavlink.MAVLINK_MSG_ID_ESTIMATOR_STATUS})
NEEDS_POSITION = frozenset({mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
                            mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT})
NEEDS_READINGS = frozenset({mavlink.MAVLINK_MSG_ID_GPS_RAW_INT, mavlink.MAVLINK_MSG_ID_SCALED_PRESSURE,
                            mavlink.MAVLINK_MSG_ID_HIGHRES_IMU})


def build(msg_id: int, view: VehicleView):
    """The message ``msg_id`` for ``view``, or None (unknown id, or no odometry or readings
    for it yet)."""
    builder = BUILDERS.get(msg_id)
    if builder is None or (msg_id in NEEDS_ODOMETRY and view.odometry is None):
        return None
    if msg_id in NEEDS_READINGS and view.readings is None:
        return None
    if (msg_id in NEEDS_POSITION and view.estimator is not None
            and view.estimator[ST_POS_HORIZ_VALID] == 0.0):
        return None  # as PX4: no local or global position while the estimate has none
    if msg_id == mavlink.MAVLINK_MSG_ID_HOME_POSITION and view.home_ned is None:
        return None
    if msg_id == mavlink.MAVLINK_MSG_ID_BATTERY_STATUS and view.battery is None:
        return None  # an ideal supply: no pack to report
    return builder(view)
