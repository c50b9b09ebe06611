"""The ground-station vehicle on its estimate, from a pymavlink ground station.

Real processes over real UDP: a plant with the ``sitl`` sensors and an autopilot flying its
EKF (``--estimator ekf``). The vehicle reports its sensors (GPS_RAW_INT, SCALED_PRESSURE,
HIGHRES_IMU) and its filter (ESTIMATOR_STATUS, the SYS_STATUS health bits); it refuses to arm
until the filter has aligned with a position, and it takes MAV_CMD_INJECT_FAILURE only while
SYS_FAILURE_EN is 1, as PX4 does. The flight with the GPS turned off is in
``test_quadsitl_sitl.py`` (MAVSDK's Failure plugin).
"""

import math

import pytest

from gcs_helpers import Vehicle, command_long, connect, mavlink, recv
from link.geo import Home
from test_gcs_pymavlink import set_param

PACE = 3.0
EKF = ("--estimator", "ekf")
SITL_SENSORS = ("--sensors", "sitl")
FLAGS_ALIGNED = 1 | 8 | 32  # ESTIMATOR_STATUS_FLAGS ATTITUDE, POS_HORIZ_REL, POS_VERT_ABS
MAG, GPS, AHRS, PREARM = (mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG, mavlink.MAV_SYS_STATUS_SENSOR_GPS,
                          mavlink.MAV_SYS_STATUS_AHRS, mavlink.MAV_SYS_STATUS_PREARM_CHECK)
SENSORS = 0x2F  # gyro, accel, mag, baro (absolute pressure), GPS
G = 9.80665
pytestmark = pytest.mark.timeout(120)


def isa_pressure_hpa(altitude_m: float) -> float:
    """The International Standard Atmosphere's pressure at ``altitude_m`` AMSL (troposphere)."""
    return 1013.25 * (1.0 - 2.25577e-5 * altitude_m) ** 5.25588


@pytest.fixture(scope="module")
def vehicle_on_its_estimate():
    """(processes, pymavlink GCS) of a vehicle flying its filter, once the filter is aligned."""
    with Vehicle(pace=PACE, actuator="esc", plant_args=SITL_SENSORS,
                 autopilot_args=EKF) as vehicle:
        conn = connect(vehicle.gcs_port, vehicle)
        try:
            aligned = recv(conn, "ESTIMATOR_STATUS", 30.0,
                           lambda m: m.flags & FLAGS_ALIGNED == FLAGS_ALIGNED, vehicle_clock=True)
            assert aligned is not None, vehicle.output()
            yield vehicle, conn
        finally:
            conn.close()


def sys_status(conn, condition=lambda m: True, timeout_s: float = 5.0):
    return recv(conn, "SYS_STATUS", timeout_s, condition, vehicle_clock=True)


def test_the_vehicle_reports_its_readings_and_its_filter(vehicle_on_its_estimate):
    _, conn = vehicle_on_its_estimate
    home = Home()
    status = sys_status(conn, lambda m: m.onboard_control_sensors_health & PREARM)
    assert status is not None
    for field in ("present", "enabled", "health"):
        bits = getattr(status, f"onboard_control_sensors_{field}")
        assert bits & (SENSORS | AHRS | PREARM) == SENSORS | AHRS | PREARM, (field, hex(bits))

    gps = recv(conn, "GPS_RAW_INT", 3.0)
    assert gps.fix_type == mavlink.GPS_FIX_TYPE_3D_FIX and gps.satellites_visible > 0
    # the sitl receiver's error is a few cm: within a metre of home (1e-7 deg ~ 1.1 cm)
    assert abs(gps.lat - home.lat_deg * 1e7) < 90 and abs(gps.lon - home.lon_deg * 1e7) < 130
    assert abs(gps.alt - home.alt_m * 1000) < 1000 and gps.eph < 100

    baro = recv(conn, "SCALED_PRESSURE", 3.0)
    assert baro.press_abs == pytest.approx(isa_pressure_hpa(home.alt_m), abs=0.5)

    imu = recv(conn, "HIGHRES_IMU", 3.0)
    assert imu.zacc == pytest.approx(-G, abs=0.5)  # at rest: the specific force is -g (FRD)
    assert math.hypot(imu.xacc, imu.yacc) < 0.5
    assert max(abs(imu.xgyro), abs(imu.ygyro), abs(imu.zgyro)) < 0.06  # sitl noise: 0.01 rad/s
    # NOAA's World Magnetic Model puts about 0.48 gauss at Zurich; sitl noise 0.02 gauss
    assert math.sqrt(imu.xmag ** 2 + imu.ymag ** 2 + imu.zmag ** 2) == pytest.approx(0.48, abs=0.06)

    est = recv(conn, "ESTIMATOR_STATUS", 3.0)
    assert est.flags & FLAGS_ALIGNED == FLAGS_ALIGNED
    assert max(est.vel_ratio, est.pos_horiz_ratio, est.pos_vert_ratio, est.mag_ratio) < 1.0
    assert 0.0 < est.pos_horiz_accuracy < 1.0 and 0.0 < est.pos_vert_accuracy < 1.0


def inject(conn, unit: int, failure_type: int, instance: int = 0):
    return command_long(conn, mavlink.MAV_CMD_INJECT_FAILURE, unit, failure_type, instance)


def test_failure_injection_is_refused_until_sys_failure_en_and_shows_in_the_health(
        vehicle_on_its_estimate):
    _, conn = vehicle_on_its_estimate
    mag, off, ok = mavlink.FAILURE_UNIT_SENSOR_MAG, mavlink.FAILURE_TYPE_OFF, mavlink.FAILURE_TYPE_OK
    assert inject(conn, mag, off).result == mavlink.MAV_RESULT_DENIED
    assert recv(conn, "STATUSTEXT", 2.0, lambda m: "Failure injection disabled" in m.text) or \
        any("Failure injection disabled" in t for t in conn.texts)
    assert set_param(conn, "SYS_FAILURE_EN", 1, integer=True) is not None
    try:
        for unit, failure_type, instance in (
                (mavlink.FAILURE_UNIT_SENSOR_OPTICAL_FLOW, off, 0),  # no such sensor here
                (mag, mavlink.FAILURE_TYPE_WRONG, 0),  # a glitch is for the GPS only
                (mag, off, 2),  # one magnetometer
                (mavlink.FAILURE_UNIT_SYSTEM_MOTOR, off, 5)):  # four motors
            assert inject(conn, unit, failure_type, instance).result == \
                mavlink.MAV_RESULT_UNSUPPORTED, (unit, failure_type, instance)
        assert inject(conn, mag, 300).result == mavlink.MAV_RESULT_DENIED  # not a FAILURE_TYPE

        assert inject(conn, mag, off).result == mavlink.MAV_RESULT_ACCEPTED
        assert sys_status(conn, lambda m: not m.onboard_control_sensors_health & MAG) is not None
        assert inject(conn, mag, ok).result == mavlink.MAV_RESULT_ACCEPTED
        assert sys_status(conn, lambda m: m.onboard_control_sensors_health & MAG) is not None
    finally:
        set_param(conn, "SYS_FAILURE_EN", 0, integer=True)


@pytest.mark.parametrize("failure, reason", [
    ("mag:off@0", "estimator not aligned"),  # no heading: the filter never aligns its yaw
    ("gps:off@0", "no valid position estimate"),
])
def test_arming_waits_for_the_filter(failure, reason):
    with Vehicle(pace=PACE, actuator="esc", plant_args=SITL_SENSORS,
                 autopilot_args=(*EKF, "--fail", failure)) as vehicle:
        conn = connect(vehicle.gcs_port, vehicle)
        try:
            recv(conn, "HIGHRES_IMU", 5.0, lambda m: conn.vehicle_ms > 3000, vehicle_clock=True)
            status = sys_status(conn)
            assert not status.onboard_control_sensors_health & PREARM
            ack = command_long(conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            assert ack.result == mavlink.MAV_RESULT_DENIED
            said = recv(conn, "STATUSTEXT", 2.0, lambda m: "Arming denied" in m.text)
            text = said.text if said else next(t for t in conn.texts if "Arming denied" in t)
            assert text == f"Arming denied: {reason}", vehicle.output()
        finally:
            conn.close()


def test_an_invalid_hil_sensor_never_reaches_the_readings():
    """A HIL_SENSOR with a value out of ``link.hil``'s ranges is counted and dropped: the
    readings the ground stations are told (and the filter reads) keep the last valid ones."""
    import numpy as np

    from autopilot.control.gains import load_gains
    from autopilot.model import load_model
    from autopilot.references import StepsReference
    from autopilot.sitl import AutopilotProcess, ReferenceCommander
    from link.hil_sensors import W_GPS_FIX
    from link.mavlink import UdpEndpoint

    plant = UdpEndpoint(("127.0.0.1", 0))
    try:
        gains = load_gains("pd-esc-pso")
        process = AutopilotProcess(gains, load_model(), plant, ReferenceCommander(
            StepsReference(axis="roll", times_s=(0.0,), values=(0.0,)), 0.002))

        def datagram(stamp_us: int, temperature_c: float) -> bytes:
            return mavlink.MAVLink_hil_sensor_message(
                stamp_us, 0.0, 0.0, -G, 0.0, 0.0, 0.0, 0.2, 0.0, 0.4, 956.0, 0.0, 488.0,
                temperature_c, 0x1FFF).pack(plant.mav)

        assert process._sensors(datagram(2000, 12.0)) == 2000
        valid = process.wire.copy()
        assert valid[0, 12] == pytest.approx(12.0)
        assert process._sensors(datagram(4000, 1e4)) is None  # 10000 deg C: out of range
        assert process._sensors(datagram(6000, math.nan)) is None
        np.testing.assert_array_equal(process.wire, valid)
        assert process.stats["invalid_sensor"] == 2 and process.sensor_stamp_us == 2000
        # a frame with HIL_GPS's id that does not parse as one (a bad checksum) is no fix
        gps = bytearray(mavlink.MAVLink_hil_gps_message(
            8000, 3, 473977420, 85455940, 488000, 80, 120, 0, 0, 0, 0, 65535, 12).pack(plant.mav))
        gps[-1] ^= 0xFF
        assert process._sensors(datagram(8000, 12.0) + bytes(gps)) == 8000
        assert process.gps_stamp_us == -1 and process.wire[0, W_GPS_FIX] == 0.0
    finally:
        plant.close()
