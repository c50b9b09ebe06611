"""The lean codec against pymavlink, byte for byte, and the HIL mapping round trip."""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from link.fastcodec import FastCodec
from link.hil import (actuator_command, actuator_packet, odometry_array, odometry_packet,
                      sensor_packet)


def pair():
    ours = mavlink.MAVLink(None, srcSystem=7, srcComponent=1)
    ref = mavlink.MAVLink(None, srcSystem=7, srcComponent=1)
    return FastCodec(ours), ref


def reference_packet(ref, msg):
    packet = msg.pack(ref)
    ref.seq = (ref.seq + 1) % 256
    return packet


@pytest.mark.parametrize("seed", range(5))
def test_packets_are_byte_identical_to_pymavlink(seed):
    rng = np.random.default_rng(seed)
    codec, ref = pair()
    for k in range(300):  # crosses the sequence wrap at 256
        t = int(rng.integers(0, 2 ** 40))
        odom = rng.normal(0, 5, 13)
        odom[6:10] /= np.linalg.norm(odom[6:10])
        force, rates, mag = rng.normal(0, 3, 3), rng.normal(0, 1, 3), rng.normal(0, 0.4, 3)
        command = rng.uniform(0, 1, 4)
        which = k % 3
        if which == 0:
            ours = sensor_packet(codec, t, force, rates, mag, 1000.5, 12.0, 14.9)
            theirs = reference_packet(ref, ref.hil_sensor_encode(
                t, *force, *rates, *mag, 1000.5, 0.0, 12.0, 14.9, 0x1BFF, 0))
        elif which == 1:
            ours = odometry_packet(codec, t, odom)
            cov = [math.nan] + [0.0] * 20
            theirs = reference_packet(ref, ref.odometry_encode(
                t, 1, 1, *odom[0:3], list(odom[6:10]), *odom[3:6], *odom[10:13], cov, cov, 0,
                mavlink.MAV_ESTIMATOR_TYPE_NAIVE, 100))
        else:
            armed = bool(k % 2)
            ours = actuator_packet(codec, t, command, armed, lockstep=True)
            controls = (list(command) if armed else [0.0] * 4) + [0.0] * 12
            theirs = reference_packet(ref, ref.hil_actuator_controls_encode(
                t, controls, 128 if armed else 0, 1))
        assert ours == theirs


def test_decode_round_trip_and_rejects_corruption():
    codec, ref = pair()
    odom = np.array([1.5, -2.25, -3.0, 0.1, 0.2, -0.3, 0.9, 0.1, -0.2, 0.3742, 0.5, -0.6, 0.7])
    packet = odometry_packet(codec, 123456, odom)
    msg = codec.decode(packet)
    assert msg.get_type() == "ODOMETRY" and msg.time_usec == 123456
    np.testing.assert_allclose(odometry_array(msg), odom, rtol=1e-7, atol=1e-7)  # float32
    parsed = mavlink.MAVLink(None).parse_buffer(packet)[0]  # pymavlink agrees
    np.testing.assert_array_equal(odometry_array(parsed), odometry_array(msg))
    corrupt = bytearray(packet)
    corrupt[20] ^= 0x01
    assert codec.decode(bytes(corrupt)) is None
    command, armed = actuator_command(codec.decode(actuator_packet(codec, 9, np.full(4, 0.25), True, True)))
    assert armed and np.allclose(command, 0.25)
    command, armed = actuator_command(codec.decode(actuator_packet(codec, 9, np.full(4, 0.25), False, True)))
    assert not armed and not command.any()
