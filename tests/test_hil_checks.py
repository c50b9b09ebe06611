"""HIL messages are checked for meaning (issue 11, point 2): a value outside ``link.hil``'s
ranges makes the packet a lost one, on the compiled path (``HotPath``) and on pymavlink's alike.

Unit tests with the boundary values of every range, the writers that keep a flight inside the
ranges, malformed lengths that used to raise, and one flight: a plant and an autopilot through
a relay that puts an invalid packet with the current stamp in front of every real one, in both
directions, fly bit for bit the states of a clean link and count every injected packet.
"""

from __future__ import annotations

import math
import struct
import subprocess
import sys

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink
from relay import Relay

from link import hil
from link.fastcodec import FastCodec, x25_crc
from link.hotpath import HotPath
from link.hil import (
    BAD_ENUM,
    BAD_TIME,
    NOT_FINITE,
    NOT_UNIT,
    OUT_OF_RANGE,
    UNDEFINED_BITS,
    VALID,
    WRONG_FRAME,
    problem,
)

NAN, INF = math.nan, math.inf
ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED


def packed(msg) -> bytes:
    return msg.pack(mavlink.MAVLink(None, srcSystem=1, srcComponent=1))


def both_paths(packet: bytes) -> tuple[int, int]:
    """(problem code read by pymavlink, code read by the lean codec) of a one-packet datagram."""
    slow = mavlink.MAVLink(None).parse_buffer(packet)[0]
    fast = FastCodec().decode_all(packet)[0]
    return problem(slow), problem(fast)


def actuators(controls=(0.5, 0.5, 0.5, 0.5), stamp=4000, flags=1, mode=ARMED, aux=0.0) -> bytes:
    return packed(mavlink.MAVLink_hil_actuator_controls_message(
        stamp, list(controls) + [aux] * 12, mode, flags))


@pytest.mark.parametrize("controls, aux, stamp, flags, expected", [
    ((0.5, 0.5, 0.5, 0.5), 0.0, 4000, 1, VALID),
    ((1000.0, -1000.0, 0.0, 1.0), -1.0, 4000, 0, VALID),        # the bounds themselves
    ((0.5, 0.5, 0.5, 0.5), 0.0, 2 ** 52 - 1, 1, VALID),
    ((NAN, 0.5, 0.5, 0.5), 0.0, 4000, 1, NOT_FINITE),
    ((0.5, 0.5, INF, 0.5), 0.0, 4000, 1, NOT_FINITE),
    ((0.5, 0.5, 0.5, -INF), 0.0, 4000, 1, NOT_FINITE),
    ((1000.1, 0.5, 0.5, 0.5), 0.0, 4000, 1, OUT_OF_RANGE),
    ((0.5, -3e38, 0.5, 0.5), 0.0, 4000, 1, OUT_OF_RANGE),
    ((0.5, 0.5, 0.5, 0.5), 1.01, 4000, 1, OUT_OF_RANGE),        # channels 4-15: -1..1
    ((0.5, 0.5, 0.5, 0.5), NAN, 4000, 1, NOT_FINITE),
    ((0.5, 0.5, 0.5, 0.5), 0.0, 2 ** 52, 1, BAD_TIME),
    ((0.5, 0.5, 0.5, 0.5), 0.0, 2 ** 64 - 1, 1, BAD_TIME),
    ((0.5, 0.5, 0.5, 0.5), 0.0, 4000, 2, UNDEFINED_BITS),
    ((0.5, 0.5, 0.5, 0.5), 0.0, 4000, 2 ** 63, UNDEFINED_BITS),
])
def test_actuator_controls_are_checked_on_both_paths(controls, aux, stamp, flags, expected):
    packet = actuators(controls, stamp, flags, aux=aux)
    assert both_paths(packet) == (expected, expected)
    fast = HotPath(mavlink.MAVLink(None)).actuators(packet)
    if expected == VALID:
        assert fast[0] == stamp and np.array_equal(fast[1], np.float32(controls))
    else:
        assert fast is None  # left to the slow path, which counts it


def test_any_mode_is_valid_and_only_the_armed_bit_is_read():
    for mode in (0, ARMED, 255, 1):
        packet = actuators(mode=mode)
        assert both_paths(packet) == (VALID, VALID)
        _, command, armed = HotPath(mavlink.MAVLink(None)).actuators(packet)
        assert armed == bool(mode & ARMED) and command.sum() == (2.0 if mode & ARMED else 0.0)


def odometry(position=(1.0, -2.0, -3.0), velocity=(0.1, 0.2, -0.3), q=(1.0, 0.0, 0.0, 0.0),
             rates=(0.01, -0.02, 0.03), stamp=4000, frames=(1, 1), estimator=1, quality=100):
    cov = [NAN] + [0.0] * 20
    return packed(mavlink.MAVLink_odometry_message(
        stamp, *frames, *position, list(q), *velocity, *rates, cov, cov, 0, estimator, quality))


@pytest.mark.parametrize("change, expected", [
    ({}, VALID),
    ({"position": (1e6, -1e6, 0.0), "velocity": (1e6, 0, 0), "rates": (0, 0, -1e6)}, VALID),
    ({"q": (0.7, 0.7, 0.1, 0.0)}, VALID),                     # norm 0.995: within 0.01
    ({"quality": -1, "estimator": 8}, VALID),
    ({"position": (NAN, 0.0, 0.0)}, NOT_FINITE),
    ({"velocity": (0.0, 0.0, INF)}, NOT_FINITE),
    ({"rates": (0.0, -INF, 0.0)}, NOT_FINITE),
    ({"q": (NAN, 0.0, 0.0, 0.0)}, NOT_FINITE),
    ({"position": (1.0001e6, 0.0, 0.0)}, OUT_OF_RANGE),
    ({"rates": (3e38, 0.0, 0.0)}, OUT_OF_RANGE),
    ({"q": (1.02, 0.0, 0.0, 0.0)}, OUT_OF_RANGE),             # a component beyond 1.01
    ({"q": (0.5, 0.5, 0.5, 0.4)}, NOT_UNIT),                   # norm 0.947
    ({"q": (0.0, 0.0, 0.0, 0.0)}, NOT_UNIT),
    ({"frames": (mavlink.MAV_FRAME_BODY_FRD, 1)}, WRONG_FRAME),
    ({"frames": (1, mavlink.MAV_FRAME_BODY_FRD)}, WRONG_FRAME),
    ({"estimator": 9}, BAD_ENUM),
    ({"quality": -2}, BAD_ENUM),
    ({"quality": 101}, BAD_ENUM),
    ({"stamp": 2 ** 52}, BAD_TIME),
])
def test_odometry_is_checked_on_both_paths(change, expected):
    packet = odometry(**change)
    assert both_paths(packet) == (expected, expected)
    hot = HotPath(mavlink.MAVLink(None))
    plant_datagram = hot.sensor_datagram(0, np.full(13, 20.0), np.r_[np.zeros(6), 1.0, np.zeros(6)],
                                         hil.SENSOR_FIELDS)
    _, sensor_end = hot.find(plant_datagram, mavlink.MAVLINK_MSG_ID_HIL_SENSOR)
    fast = hot.odometry(plant_datagram[:sensor_end] + packet)  # behind a HIL_SENSOR, as the plant sends it
    assert (fast is None) == (expected != VALID)
    if expected == VALID:
        assert fast[0] == change.get("stamp", 4000)
        assert fast[1][:3].tolist() == list(np.float32(change.get("position", (1.0, -2.0, -3.0))))


def sensor(values, fields=hil.SENSOR_FIELDS, stamp=4000) -> bytes:
    return packed(mavlink.MAVLink_hil_sensor_message(stamp, *values, fields, 0))


GOOD_SENSOR = [0.1, -0.2, -9.81, 0.01, 0.02, 0.03, 0.2, 0.01, 0.4, 955.0, 0.0, 488.0, 11.8]


@pytest.mark.parametrize("index, value, fields, expected", [
    (None, None, hil.SENSOR_FIELDS, VALID),
    (0, 160.0, hil.SENSOR_FIELDS | mavlink.HIL_SENSOR_UPDATED_RESET, VALID),
    (9, 10.0, hil.SENSOR_FIELDS, VALID),
    (0, 160.01, hil.SENSOR_FIELDS, OUT_OF_RANGE),
    (4, -35.01, hil.SENSOR_FIELDS, OUT_OF_RANGE),
    (9, 9.99, hil.SENSOR_FIELDS, OUT_OF_RANGE),
    (12, 100.5, hil.SENSOR_FIELDS, OUT_OF_RANGE),
    (12, NAN, hil.SENSOR_FIELDS, NOT_FINITE),
    (6, -INF, hil.SENSOR_FIELDS, NOT_FINITE),
    (None, None, hil.SENSOR_FIELDS | 1 << 13, UNDEFINED_BITS),
])
def test_hil_sensor_is_checked_on_both_paths(index, value, fields, expected):
    values = list(GOOD_SENSOR)
    if index is not None:
        values[index] = value
    assert both_paths(sensor(values, fields)) == (expected, expected)


def gps(**change):
    fields = dict(time_usec=4000, fix_type=3, lat=473977420, lon=85455940, alt=488000, eph=50,
                  epv=80, vel=0, vn=0, ve=0, vd=0, cog=65535, satellites_visible=12, id=0, yaw=0)
    fields.update(change)
    msg = mavlink.MAVLink_hil_gps_message(**fields)
    return problem(mavlink.MAVLink(None).parse_buffer(packed(msg))[0])


@pytest.mark.parametrize("change, expected", [
    ({}, VALID), ({"lat": 900_000_000, "lon": -1_800_000_000, "cog": 35999, "yaw": 36000}, VALID),
    ({"lat": 900_000_001}, OUT_OF_RANGE), ({"lon": 1_800_000_001}, OUT_OF_RANGE),
    ({"cog": 36000}, OUT_OF_RANGE), ({"yaw": 36001}, OUT_OF_RANGE),
    ({"fix_type": 9}, BAD_ENUM), ({"time_usec": 2 ** 60}, BAD_TIME),
])
def test_hil_gps_is_checked(change, expected):
    assert gps(**change) == expected


def test_other_messages_have_no_problem():
    beat = mavlink.MAVLink(None).parse_buffer(packed(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)))
    assert problem(beat[0]) == VALID


def crc_framed(cls, payload: bytes) -> bytes:
    """A MAVLink 2 packet of ``cls`` with any payload and a correct checksum."""
    header = bytes([0xFD, len(payload), 0, 0, 0, 1, 1, cls.id & 255, cls.id >> 8 & 255, cls.id >> 16])
    crc = x25_crc(np.frombuffer(header[1:] + payload, np.uint8), cls.crc_extra)
    return header + payload + struct.pack("<H", crc)


def test_a_payload_longer_than_the_message_is_cut_not_raised():
    """Found by the fuzzer: these raised ValueError / struct.error and took the process down."""
    hot, codec = HotPath(mavlink.MAVLink(None)), FastCodec()
    too_long = crc_framed(mavlink.MAVLink_hil_actuator_controls_message,
                          bytes(16) + struct.pack("<4f", 0.5, 0.5, 0.5, 0.5) + bytes(48) + b"\x80" + bytes(19))
    stamp, command, armed = hot.actuators(too_long)  # 100 bytes: read as its first 81
    assert (stamp, armed) == (0, True) and command.tolist() == [0.5] * 4
    assert codec.decode_all(too_long)[0].controls[:4] == [0.5] * 4
    zeros = crc_framed(mavlink.MAVLink_odometry_message, bytes(250) + b"\x01")
    assert hot.odometry(zeros) is None  # a zero quaternion
    assert problem(codec.decode_all(zeros)[0]) == NOT_UNIT


def test_the_writers_stay_inside_the_ranges():
    hot = HotPath(mavlink.MAVLink(None))
    wild = np.array([500.0, -500.0, 9.0, 100.0, -100.0, 1.0, 40.0, -40.0, 0.4, 5.0, 0.0, 99999.0, -150.0])
    datagram = hot.sensor_datagram(4000, wild, np.r_[np.zeros(6), 1.0, np.zeros(6)], hil.SENSOR_FIELDS)
    sensor_msg = FastCodec().decode_all(datagram)[0]
    assert problem(sensor_msg) == VALID  # saturated as a sensor reports beyond its full scale
    assert [sensor_msg.xacc, sensor_msg.yacc, sensor_msg.xgyro, sensor_msg.xmag, sensor_msg.abs_pressure,
            sensor_msg.pressure_alt, sensor_msg.temperature] == [160.0, -160.0, 35.0, 16.0, 10.0, 32000.0, -60.0]
    packet = hot.actuator_packet(4000, np.array([2000.0, -INF, NAN, 3.0]), True, True)
    stamp, command, armed = hot.actuators(packet)  # bounded, so the plant flies it
    assert (stamp, armed) == (4000, True) and command.tolist() == [1000.0, -1000.0, 0.0, 3.0]
    assert hil.sendable_state(np.r_[np.zeros(6), 1.0, np.zeros(14)]) == VALID
    assert hil.sendable_state(np.r_[1e39, np.zeros(5), 1.0, np.zeros(14)]) == NOT_FINITE  # inf in float32
    assert hil.sendable_state(np.r_[np.zeros(6), 1.0, np.zeros(4), 2e6, np.zeros(9)]) == OUT_OF_RANGE
    far = hil.gps_message(mavlink.MAVLink(None), 1, np.r_[1e7, -3e7, 0.0, np.zeros(3), 1.0, np.zeros(6)],
                          hil.Home())
    decoded = mavlink.MAVLink(None).decode(bytearray(far.pack(mavlink.MAVLink(None))))
    assert decoded.lat == 900_000_000 and -1_800_000_000 <= decoded.lon <= 1_800_000_000
    assert hil.gps_problem(decoded) == VALID


class InjectingRelay(Relay):
    """A relay that puts an invalid packet with the current stamp in front of every datagram
    it forwards: invalid HIL_ACTUATOR_CONTROLS to the plant, invalid ODOMETRY to the autopilot
    (cycling through the ways each can be invalid). Counts what it injected."""

    BAD_CONTROLS = ((NAN, 0.5, 0.5, 0.5), (INF, INF, INF, INF), (2000.0, 0, 0, 0), (-3e38, 0, 0, 0))

    def __init__(self, plant_port: int) -> None:
        self.injected = {"actuators": 0, "odometry": 0}
        super().__init__(plant_port)

    def _bad_odometry(self, stamp: int, k: int) -> bytes:
        variants = ({"position": (NAN, 0.0, -2.0)}, {"q": (0.0, 0.0, 0.0, 0.0)},
                    {"velocity": (0.0, 1e30, 0.0)}, {"frames": (8, 1)}, {"quality": 120})
        return odometry(stamp=stamp, **variants[k % len(variants)])

    def forward(self, data: bytes, target) -> None:
        stamp = struct.unpack_from("<Q", data, 10)[0] if len(data) >= 18 and data[0] == 0xFD else 0
        if target != self.plant:
            super().forward(self._bad_odometry(stamp, self.injected["odometry"]), target)
            self.injected["odometry"] += 1
        elif data[7] == mavlink.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS:
            bad = self.BAD_CONTROLS[self.injected["actuators"] % len(self.BAD_CONTROLS)]
            super().forward(actuators(bad, stamp), target)
            self.injected["actuators"] += 1
        super().forward(data, target)


def fly(tmp_path, name: str, inject: bool) -> tuple[dict, dict, dict, str]:
    """A 2 s helix of a plant and an autopilot process, through an injecting relay or straight."""
    plant_log, autopilot_log = tmp_path / f"{name}-plant.npz", tmp_path / f"{name}-ap.npz"
    plant = subprocess.Popen([sys.executable, "-m", "plant", "--port", "0", "--start-ned=0,8,-2",
                              "--hover", "--no-ground", "--actuator", "ideal", "--duration-s", "2",
                              "--log", str(plant_log)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    line = plant.stdout.readline()
    port = int(line.rsplit(":", 1)[1])
    relay = InjectingRelay(port) if inject else None
    autopilot = subprocess.Popen([sys.executable, "-m", "autopilot", "--plant",
                                  f"127.0.0.1:{relay.port if relay else port}", "--reference",
                                  '{"kind": "helix"}', "--exit-after-s", "0.5", "--log",
                                  str(autopilot_log)], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
    try:
        assert plant.wait(60) == 0 and autopilot.wait(60) == 0
    finally:
        if relay is not None:
            relay.close()
        for p in (plant, autopilot):
            if p.poll() is None:
                p.kill()
    stderr = plant.stderr.read() + autopilot.stderr.read()
    return (dict(np.load(plant_log)), dict(np.load(autopilot_log)),
            relay.injected if relay else {}, stderr)


def test_invalid_hil_packets_with_the_current_stamp_are_never_flown(tmp_path):
    clean, _, _, _ = fly(tmp_path, "clean", inject=False)
    plant, autopilot, injected, stderr = fly(tmp_path, "hostile", inject=True)
    assert injected["actuators"] >= 1000 and injected["odometry"] >= 1000
    # each injected packet arrived first, carried the stamp the receiver waited for, and was
    # dropped and counted: the flight is the clean one to the bit
    np.testing.assert_array_equal(clean["state"], plant["state"])
    assert int(plant["stats_invalid_actuator_messages"]) == injected["actuators"]
    assert int(autopilot["stats_invalid_odometry"]) == injected["odometry"]
    assert int(plant["stats_ticks"]) == 1000 and int(autopilot["stats_ticks"]) == 1000
    assert "plant: dropping HIL_ACTUATOR_CONTROLS with invalid values" in stderr
    assert "autopilot: dropping ODOMETRY with invalid values" in stderr
    assert "Traceback" not in stderr
