"""The sensor wire row (``link.hil_sensors``): what HIL_SENSOR and HIL_GPS carry, losslessly
through real pymavlink packets and the compiled codec, and its geodetic kernels against
``link.geo``'s Python formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from link.hotpath import HotPath
from link.geo import Home, geodetic_to_ned, ned_to_geodetic
from link.hil import SENSOR_HIGH, gps_message
from link.hil_sensors import (W_COUNT, W_GPS_ALT_MM, W_GPS_COG_CDEG, W_GPS_LAT_E7,
                              W_GPS_LON_E7, W_GPS_VN_CMS, W_SENSOR, gps_from_wire,
                              gps_to_wire, hil_gps, wire_from_hil_gps, wire_reading)

HOME = Home(47.397742, 8.545594, 488.0)


def mav() -> mavlink.MAVLink:
    return mavlink.MAVLink(None, srcSystem=1, srcComponent=1)


def wire_of_fix(pos, vel, home=HOME, eph=0.5, epv=0.8) -> np.ndarray:
    row = np.zeros(W_COUNT)
    gps_to_wire(np.asarray(pos, float), np.asarray(vel, float), home.lat_deg, home.lon_deg,
                home.alt_m, eph, epv, 3, 12, row)
    return row


@pytest.mark.parametrize("pos, vel", [((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
                                      ((12.34, -56.78, -2.5), (1.23, -0.45, 0.2)),
                                      ((-900.0, 1500.0, -120.0), (-8.0, 3.0, -1.5)),
                                      ((3.0, 4.0, -1.0), (0.0, 0.0, 400.0))])  # saturating vd
def test_the_compiled_fix_is_the_python_one(pos, vel):
    """``gps_to_wire`` writes the integers ``link.hil.gps_message`` (Python, ``link.geo``) writes."""
    odometry = np.r_[pos, vel, 1.0, 0, 0, 0, 0, 0, 0]
    reference = gps_message(mav(), 7, odometry, HOME)
    row = wire_of_fix(pos, vel)
    got = hil_gps(mav(), 7, row)
    for name in ("lat", "lon", "alt", "vel", "vn", "ve", "vd", "cog", "fix_type",
                 "satellites_visible", "eph", "epv"):
        assert getattr(got, name) == getattr(reference, name), name


def test_a_fix_crosses_the_wire_unchanged():
    row = wire_of_fix((12.34, -56.78, -2.5), (1.23, -0.45, 0.2))
    sender, receiver = mav(), mavlink.MAVLink(None)
    packet = hil_gps(sender, 123456, row).pack(sender)
    msg = receiver.parse_char(packet)
    back = np.zeros(W_COUNT)
    wire_from_hil_gps(msg, back)
    np.testing.assert_array_equal(back, row)
    assert msg.time_usec == 123456


def test_the_fix_reads_back_in_the_local_frame_to_the_wire_rounding():
    pos, vel = np.array([12.34, -56.78, -2.5]), np.array([1.234, -0.456, 0.2])
    row = wire_of_fix(pos, vel)
    p, v = np.empty(3), np.empty(3)
    gps_from_wire(row, HOME.lat_deg, HOME.lon_deg, HOME.alt_m, p, v)
    # 1e-7 deg of latitude is 1.1 cm; altitude in mm; speeds in cm/s
    assert np.abs(p[:2] - pos[:2]).max() <= 0.5e-7 * math.radians(1) * 6_371_000 * 1.01
    assert abs(p[2] - pos[2]) <= 0.0005 + 1e-12
    assert np.abs(v - vel).max() <= 0.005 + 1e-12
    lat, lon, alt = ned_to_geodetic(*pos, HOME)
    x, y, z = geodetic_to_ned(row[W_GPS_LAT_E7] * 1e-7, row[W_GPS_LON_E7] * 1e-7,
                              row[W_GPS_ALT_MM] * 1e-3, HOME)
    np.testing.assert_allclose(p, (x, y, z), rtol=0, atol=1e-9)  # the Python inverse agrees
    assert row[W_GPS_LAT_E7] == round(lat * 1e7) and row[W_GPS_LON_E7] == round(lon * 1e7)


def test_another_origin_sees_the_fix_where_it_is():
    """A fix encoded around the plant's home and read around another origin lands where
    ``link.geo`` puts it (vehicles of ``--count N`` have homes apart)."""
    other = Home(HOME.lat_deg, HOME.lon_deg + 3.0 / (6_371_000 * math.cos(math.radians(47.4))) * 180 / math.pi, 488.0)
    row = wire_of_fix((0.0, 0.0, -1.0), (0.0, 0.0, 0.0), home=other)
    p, v = np.empty(3), np.empty(3)
    gps_from_wire(row, HOME.lat_deg, HOME.lon_deg, HOME.alt_m, p, v)
    assert p[1] == pytest.approx(3.0, abs=0.01) and p[0] == pytest.approx(0.0, abs=0.01)
    assert p[2] == pytest.approx(-1.0, abs=1e-9)


def test_no_course_below_5_cm_s_and_course_in_cdeg():
    assert wire_of_fix((0, 0, 0), (0.03, 0.0, 0.0))[W_GPS_COG_CDEG] == 65535
    assert wire_of_fix((0, 0, 0), (0.0, 1.0, 0.0))[W_GPS_COG_CDEG] == 9000
    assert wire_of_fix((0, 0, 0), (0.0, -1.0, 0.0))[W_GPS_COG_CDEG] == 27000
    assert wire_of_fix((0, 0, 0), (1.0, 2.0, -400.0))[W_GPS_VN_CMS + 2] == -32768


def test_hil_sensor_readings_are_float32_and_saturated_as_on_the_wire():
    readings = np.array([1.1, -2.2, -9.81, 0.123456789, 40.0, -0.3, 0.21, 0.015, 0.43,
                         955.123456, 0.0, 488.0, 11.8])
    row = np.zeros(W_COUNT)
    row[W_SENSOR:W_SENSOR + 13] = [wire_reading(j, value) for j, value in enumerate(readings)]
    assert row[W_SENSOR + 4] == SENSOR_HIGH[4]  # 40 rad/s beyond the gyro's full scale
    expected = np.float32(np.minimum(readings, SENSOR_HIGH)).astype(float)
    np.testing.assert_array_equal(row[W_SENSOR:W_SENSOR + 13], expected)
    # the compiled codec carries exactly these values and bits
    hot = HotPath(mav())
    odometry = np.r_[np.zeros(6), 1.0, np.zeros(6)]
    datagram = hot.sensor_datagram(999, row[W_SENSOR:W_SENSOR + 13], odometry, 0x0C7)
    stamp, values, fields = hot.sensor(datagram)
    assert stamp == 999 and fields == 0x0C7
    np.testing.assert_array_equal(values, row[W_SENSOR:W_SENSOR + 13])
    msg = mavlink.MAVLink(None).parse_buffer(datagram)[0]  # and pymavlink reads the same
    assert msg.get_type() == "HIL_SENSOR" and msg.fields_updated == 0x0C7
    assert msg.zacc == values[2] and msg.abs_pressure == values[9]


def test_a_sensor_datagram_with_invalid_readings_is_not_decoded():
    hot = HotPath(mav())
    odometry = np.r_[np.zeros(6), 1.0, np.zeros(6)]
    bad = np.zeros(13)
    bad[9] = 5.0  # 5 hPa: below the barometer's range (link.hil)
    assert hot.sensor(hot.sensor_datagram(1, bad, odometry, 0x1BFF)) is not None  # saturated
    raw = bytearray(hot.sensor_datagram(1, np.full(13, 1.0), odometry, 0x1BFF))
    raw[10 + 8 + 36:10 + 8 + 40] = np.float32(np.nan).tobytes()  # abs_pressure NaN, then re-CRC
    from link.fastcodec import x25_crc
    length = raw[1]
    crc = x25_crc(np.frombuffer(bytes(raw[1:10 + length]), np.uint8),
                  mavlink.MAVLink_hil_sensor_message.crc_extra)
    raw[10 + length], raw[11 + length] = crc & 0xFF, crc >> 8
    assert hot.sensor(bytes(raw)) is None
