"""The lockstep datagrams through compiled kernels: ``HotPath`` for a process's Python loop, and
the kernels that read and write whole datagrams for the compiled loops (``plant.lockstep``,
``autopilot.lockstep``). The packets are ``link.fastcodec``'s, byte for byte pymavlink's.
"""

from __future__ import annotations

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from link.fastcodec import (FastCodec, decode_actuators, decode_odometry, decode_sensor,
                            decode_sensor_row, encode_into, find_frame)
from link.hil import VALID, bound_motor_commands, problem, saturate_sensor, sendable_state
from link.jit import kernel

_ODOMETRY = mavlink.MAVLink_odometry_message
_SENSOR = mavlink.MAVLink_hil_sensor_message
_ACTUATORS = mavlink.MAVLink_hil_actuator_controls_message
_SENSOR_ID, _GPS_ID = _SENSOR.id, mavlink.MAVLINK_MSG_ID_HIL_GPS

_SENSOR_CRC, _ODOMETRY_ID, _ODOMETRY_CRC = _SENSOR.crc_extra, _ODOMETRY.id, _ODOMETRY.crc_extra
_ACTUATORS_ID, _ACTUATORS_CRC = _ACTUATORS.id, _ACTUATORS.crc_extra
_ACTUATORS_SIZE = _ACTUATORS.unpacker.size
_ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED


@kernel
def encode_sensor_datagram(buf: np.ndarray, seq: int, system_id: int, component_id: int,
                           head: np.ndarray, sensor13: np.ndarray, odometry: np.ndarray,
                           fields_updated: int, sensor_floats: np.ndarray,
                           odometry_floats: np.ndarray, odometry_tail: np.ndarray) -> int:
    """HIL_SENSOR (sequence ``seq``) then ODOMETRY (``seq + 1``), both stamped ``head[0]``,
    written at ``buf[0:]``; the datagram's length (``HotPath.sensor_datagram``)."""
    saturate_sensor(sensor13, sensor_floats)  # a sensor reports its full scale at most
    tail = np.zeros(5, np.uint8)
    for b in range(4):
        tail[b] = (fields_updated >> (8 * b)) & 0xFF
    end = encode_into(buf, 0, seq, system_id, component_id, _SENSOR_ID, _SENSOR_CRC, head[:1],
                      sensor_floats, tail)
    f = odometry_floats
    f[0:3], f[3:7] = odometry[0:3], odometry[6:10]  # wire order: x y z, q, v, rates
    f[7:10], f[10:13] = odometry[3:6], odometry[10:13]
    return encode_into(buf, end, (seq + 1) % 256, system_id, component_id, _ODOMETRY_ID,
                       _ODOMETRY_CRC, head[:1], f, odometry_tail)


@kernel
def decode_answer(buf: np.ndarray, out: np.ndarray) -> tuple[bool, int, bool]:
    """(valid, time_usec, armed) of a datagram ``buf`` that is one HIL_ACTUATOR_CONTROLS
    packet and nothing else, its 16 controls in ``out`` (``HotPath.actuators``, compiled);
    not valid for anything else (left to the slow path, which counts what is invalid)."""
    start, end = find_frame(buf, _ACTUATORS_ID)
    if start != 0 or end != buf.shape[0]:
        return False, 0, False
    code, stamp, mode = decode_actuators(buf, 0, _ACTUATORS_CRC, _ACTUATORS_SIZE, out)
    return code == VALID, stamp, (mode & _ARMED) != 0


_ODOMETRY_SIZE, _SENSOR_SIZE = _ODOMETRY.unpacker.size, _SENSOR.unpacker.size


@kernel
def decode_sample(buf: np.ndarray, want_odometry: bool, want_readings: bool,
                  odometry: np.ndarray, readings: np.ndarray) -> tuple[bool, int]:
    """(plain, time_usec) of a plant datagram ``buf``: plain when it holds what is wanted
    (ODOMETRY's 13 values into ``odometry``, HIL_SENSOR's readings and ``fields_updated`` into
    ``readings[0:14]``), valid, with the same stamp, and no HIL_GPS. Anything else is not
    plain and is left to the slow path (``HotPath.odometry``, ``HotPath.sensor_row``)."""
    stamp = -1
    if want_readings:
        code, stamp, gps_start, _ = decode_sensor_row(buf, _SENSOR_CRC, _SENSOR_SIZE, _GPS_ID,
                                                      readings)
        if code != VALID or gps_start >= 0:
            return False, 0
    if want_odometry:
        start, _ = find_frame(buf, _ODOMETRY_ID)
        if start < 0:
            return False, 0
        code, odometry_stamp = decode_odometry(buf, start, _ODOMETRY_CRC, _ODOMETRY_SIZE,
                                               odometry)
        if code != VALID or (want_readings and odometry_stamp != stamp):
            return False, 0
        stamp = odometry_stamp
    return stamp >= 0, stamp


class HotPath:
    """The lockstep messages through the compiled kernels, sharing an endpoint's sequence."""

    def __init__(self, mav) -> None:
        self.mav = mav
        self.buf = np.zeros(512, np.uint8)
        self.head = np.zeros(2, np.uint64)
        self.sensor_floats = np.zeros(13)
        self.odometry_floats = np.zeros(55)
        self.odometry_floats[13] = np.nan  # pose covariance unknown
        self.odometry_floats[34] = np.nan  # velocity covariance unknown
        self.odometry_tail = np.array([mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_NED, 0,
                                       mavlink.MAV_ESTIMATOR_TYPE_NAIVE, 100], np.uint8)
        self.controls = np.zeros(16)
        self.mode = np.zeros(1, np.uint8)
        self.out = np.zeros(16)

    def warm_up(self) -> None:
        """Run every kernel once (loads them from numba's cache), the checks of ``link.hil``
        too, leaving the sequence as it was."""
        seq = self.mav.seq
        odometry = np.zeros(13)
        odometry[6] = 1.0
        sample = self.sensor_datagram(0, np.zeros(13), odometry, 0x1BFF)
        self.odometry(sample)
        self.sensor(sample)
        self.sensor_row(sample, np.zeros(14))
        answer = self.actuator_packet(0, np.zeros(4), True, True)
        self.actuators(answer)
        codec = FastCodec()
        for msg in codec.decode_all(sample + answer):  # the checks of the slow path
            problem(msg)
        codec.decode_all(sample[:-1])  # a truncated packet: the frame search
        sendable_state(np.r_[odometry, np.zeros(8)])
        self.mav.seq = seq

    def next_seq(self) -> int:
        """The endpoint's next packet sequence number (taken)."""
        seq = self.mav.seq
        self.mav.seq = (seq + 1) % 256
        return seq

    def sensor_datagram(self, time_usec: int, sensor13: np.ndarray, odometry: np.ndarray,
                        fields_updated: int) -> np.ndarray:
        """HIL_SENSOR (13 floats: accel, gyro, mag, abs and diff pressure, pressure altitude,
        temperature, each saturated at ``link.hil``'s full scale) then ODOMETRY of ``[pos, vel,
        quat, rates]``, as one datagram (a view)."""
        mav = self.mav
        self.head[0] = time_usec
        seq = self.mav.seq
        self.mav.seq = (seq + 2) % 256
        end = encode_sensor_datagram(self.buf, seq, mav.srcSystem, mav.srcComponent, self.head,
                                     sensor13, odometry, fields_updated, self.sensor_floats,
                                     self.odometry_floats, self.odometry_tail)
        return self.buf[:end].tobytes()

    def actuator_packet(self, time_usec: int, command: np.ndarray, armed: bool,
                        lockstep: bool) -> np.ndarray:
        """HIL_ACTUATOR_CONTROLS; the motor commands bounded to ``link.hil.MOTOR_COMMAND_LIMIT``
        (NaN sent as 0), so the plant never has to drop the answer."""
        mav = self.mav
        self.head[0], self.head[1] = time_usec, 1 if lockstep else 0
        self.controls[:4] = command[:4] if armed else 0.0
        bound_motor_commands(self.controls[:4])
        self.mode[0] = mavlink.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0
        end = encode_into(self.buf, 0, self.next_seq(), mav.srcSystem, mav.srcComponent,
                          _ACTUATORS.id, _ACTUATORS.crc_extra, self.head, self.controls, self.mode)
        return self.buf[:end].tobytes()

    @staticmethod
    def find(data: bytes, msg_id: int) -> tuple[int, int]:
        """(start, end) of the first unsigned MAVLink 2 packet of ``msg_id`` in a datagram."""
        return find_frame(np.frombuffer(data, np.uint8), msg_id)

    def odometry(self, datagram: bytes) -> tuple[int, np.ndarray] | None:
        """(time_usec, 13-value odometry) of the first ODOMETRY in a datagram, or None: none
        there, a bad checksum, or values outside ``link.hil``'s ranges (left to the caller's
        slow path, which counts them)."""
        start, end = self.find(datagram, _ODOMETRY.id)
        if start < 0:
            return None
        raw = np.empty(13)
        code, stamp = decode_odometry(np.frombuffer(datagram, np.uint8), start, _ODOMETRY.crc_extra,
                                      _ODOMETRY.unpacker.size, raw)
        return (stamp, raw) if code == VALID else None

    def sensor(self, datagram: bytes) -> tuple[int, np.ndarray, int] | None:
        """(time_usec, 13 readings, fields_updated) of the first HIL_SENSOR in a datagram, or
        None (as ``odometry``: also for values outside ``link.hil``'s ranges)."""
        start, end = self.find(datagram, _SENSOR.id)
        if start < 0:
            return None
        raw = np.empty(13)
        code, stamp, fields = decode_sensor(np.frombuffer(datagram, np.uint8), start,
                                            _SENSOR.crc_extra, _SENSOR.unpacker.size, raw)
        return (stamp, raw, fields) if code == VALID else None

    def sensor_row(self, datagram: bytes, row: np.ndarray) -> tuple[int, int, int] | None:
        """(time_usec, start, end of a HIL_GPS packet or -1, -1) of a sensor datagram, its
        HIL_SENSOR's readings and ``fields_updated`` written to ``row[0:14]`` in one compiled
        call; None when it has no valid HIL_SENSOR (its readings are then not to be used)."""
        code, stamp, start, end = decode_sensor_row(np.frombuffer(datagram, np.uint8),
                                                    _SENSOR.crc_extra, _SENSOR.unpacker.size,
                                                    _GPS_ID, row)
        return (stamp, start, end) if code == VALID else None

    def actuators(self, datagram: bytes) -> tuple[int, np.ndarray, bool] | None:
        """(time_usec, four motor commands, armed) of a one-packet HIL_ACTUATOR_CONTROLS
        datagram, or None (as ``odometry``: also for values outside ``link.hil``'s ranges)."""
        valid, stamp, armed = decode_answer(np.frombuffer(datagram, np.uint8), self.out)
        if not valid:
            return None
        return stamp, (self.out[:4].copy() if armed else np.zeros(4)), armed
