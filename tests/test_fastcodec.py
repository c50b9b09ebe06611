"""The compiled hot-path codec against pymavlink, byte for byte, and the decoders."""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from link.fastcodec import FastCodec
from link.hotpath import HotPath
from link.hil import SENSOR_FIELDS, actuator_command, odometry_array


def reference_packet(ref, msg):
    packet = msg.pack(ref)
    ref.seq = (ref.seq + 1) % 256
    return packet


@pytest.mark.parametrize("seed", range(3))
def test_packets_are_byte_identical_to_pymavlink(seed):
    rng = np.random.default_rng(seed)
    hot = HotPath(mavlink.MAVLink(None, srcSystem=7, srcComponent=1))
    ref = mavlink.MAVLink(None, srcSystem=7, srcComponent=1)
    cov = [math.nan] + [0.0] * 20
    for k in range(200):  # crosses the sequence wrap at 256
        t = int(rng.integers(0, 2 ** 40))
        odom = rng.normal(0, 5, 13)
        odom[6:10] /= np.linalg.norm(odom[6:10])
        s13 = np.concatenate([rng.normal(0, 3, 9), [1000.5, 0.0, 12.0, 14.9]])
        expected = reference_packet(ref, ref.hil_sensor_encode(t, *s13, SENSOR_FIELDS, 0))
        expected += reference_packet(ref, ref.odometry_encode(
            t, 1, 1, *odom[0:3], list(odom[6:10]), *odom[3:6], *odom[10:13], cov, cov, 0,
            mavlink.MAV_ESTIMATOR_TYPE_NAIVE, 100))
        assert hot.sensor_datagram(t, s13, odom, SENSOR_FIELDS) == expected
        command, armed = rng.uniform(0, 1, 4), bool(k % 2)
        controls = (list(command) if armed else [0.0] * 4) + [0.0] * 12
        expected = reference_packet(ref, ref.hil_actuator_controls_encode(
            t, controls, 128 if armed else 0, 1))
        assert hot.actuator_packet(t, command, armed, lockstep=True) == expected


def test_decoders_round_trip_and_reject_corruption():
    hot = HotPath(mavlink.MAVLink(None, srcSystem=1, srcComponent=1))
    odom = np.array([1.5, -2.25, -3.0, 0.1, 0.2, -0.3, 0.9, 0.1, -0.2, 0.3742, 0.5, -0.6, 0.7])
    datagram = hot.sensor_datagram(123456, np.arange(13.0), odom, SENSOR_FIELDS)
    stamp, decoded = hot.odometry(datagram)
    assert stamp == 123456
    np.testing.assert_allclose(decoded, odom, rtol=1e-7, atol=1e-7)  # float32 on the wire
    sensor, odometry = FastCodec().decode_all(datagram)
    assert sensor.get_type() == "HIL_SENSOR" and sensor.fields_updated == SENSOR_FIELDS
    parsed = mavlink.MAVLink(None).parse_buffer(datagram)  # pymavlink reads the same
    assert [m.get_type() for m in parsed] == ["HIL_SENSOR", "ODOMETRY"]
    np.testing.assert_array_equal(odometry_array(parsed[1]), odometry_array(odometry))
    np.testing.assert_array_equal(odometry_array(odometry), decoded)
    corrupt = bytearray(datagram)
    corrupt[-20] ^= 0x01
    assert hot.odometry(bytes(corrupt)) is None and FastCodec().decode_all(bytes(corrupt)) is None
    for armed in (True, False):
        packet = hot.actuator_packet(9, np.full(4, 0.25), armed, True)
        stamp, command, was_armed = hot.actuators(packet)
        assert stamp == 9 and was_armed == armed
        assert np.allclose(command, 0.25 if armed else 0.0)
        slow, slow_armed = actuator_command(mavlink.MAVLink(None).parse_buffer(packet)[0])
        assert slow_armed == armed and np.array_equal(slow, command)


@pytest.mark.parametrize("velocity, expected", [
    ((1.5, -2.0, 0.25), (150, -200, 25, 250)),
    ((500.0, -400.0, 1e9), (32767, -32768, 32767, 64031)),  # a diverging flight: saturated
    ((0.0, 0.0, math.nan), (0, 0, 0, 0)),
])
def test_gps_fields_saturate_at_their_wire_range(velocity, expected):
    from link.geo import Home
    from link.hil import gps_message
    mav = mavlink.MAVLink(None)
    odometry = np.zeros(13)
    odometry[6] = 1.0
    odometry[3:6] = velocity
    msg = gps_message(mav, 1, odometry, Home())
    decoded = mav.decode(bytearray(msg.pack(mav)))
    assert (decoded.vn, decoded.ve, decoded.vd, decoded.vel) == expected
