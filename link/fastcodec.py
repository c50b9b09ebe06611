"""A lean MAVLink 2 codec for the hot lockstep messages, byte-for-byte identical to pymavlink.

pymavlink builds a message object per packet and computes the X.25 checksum in a Python loop;
at 250-500 ticks a second that is most of a lockstep round trip. ``link.hotpath`` writes and reads
whole packets in one compiled call (payload in the message's wire order, trailing zero bytes
trimmed as MAVLink 2 requires, checksum with the message's CRC_EXTRA); ``FastCodec`` decodes
any hot message into a light ``FastMessage`` with pymavlink's field names, using pymavlink's own
``struct`` layout. Signed packets and other messages go through pymavlink unchanged.
"""

from __future__ import annotations

import struct

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from link.hil import (STAMP_CLAMP, actuators_problem, odometry_problem, sensor_problem)
from link.jit import kernel

HOT_MESSAGES = (mavlink.MAVLink_hil_sensor_message, mavlink.MAVLink_odometry_message,
                mavlink.MAVLink_hil_actuator_controls_message)
_HEADER = struct.Struct("<BBBBBBBHB")
_STX = 0xFD


@kernel
def x25_crc(buf: np.ndarray, extra: int) -> int:
    """MAVLink's X.25 checksum of ``buf`` (uint8) followed by the CRC_EXTRA byte."""
    crc = 0xFFFF
    for i in range(buf.shape[0] + 1):
        b = buf[i] if i < buf.shape[0] else extra
        tmp = (b ^ (crc & 0xFF)) & 0xFF
        tmp = (tmp ^ (tmp << 4)) & 0xFF
        crc = ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF
    return crc


class FastMessage:
    """A decoded hot message: its fields as attributes (arrays as lists), and ``get_type()``.

    Fields are looked up in the unpacked tuple on access, so a 49-field ODOMETRY costs nothing
    for the fields nobody reads.
    """

    __slots__ = ("_layout", "_values")

    def __init__(self, layout: _Layout, values: tuple) -> None:
        self._layout = layout
        self._values = values

    def get_type(self) -> str:
        return self._layout.cls.msgname

    @property
    def values(self) -> tuple:
        """All fields in wire order (``ordered_fieldnames``, arrays flattened)."""
        return self._values

    def __getattr__(self, name: str):
        try:
            start, length = self._layout.offsets[name]
        except KeyError:
            raise AttributeError(name) from None
        return list(self._values[start:start + length]) if length else self._values[start]


class _Layout:
    """Wire layout of one message class, taken from pymavlink's generated code."""

    def __init__(self, cls) -> None:
        self.cls = cls
        self.struct = cls.unpacker
        self.size = cls.unpacker.size
        self.offsets: dict[str, tuple[int, int]] = {}  # name -> (index in the tuple, array length)
        i = 0
        for name, length in zip(cls.ordered_fieldnames, cls.array_lengths):  # both in wire order
            self.offsets[name] = (i, length)
            i += max(1, length)


def crc_extras() -> np.ndarray:
    """CRC_EXTRA of every message id of the dialect (-1 for ids it does not know)."""
    table = np.full(max(mavlink.mavlink_map) + 1, -1, np.int64)
    for msg_id, cls in mavlink.mavlink_map.items():
        table[msg_id] = cls.crc_extra
    return table


@kernel
def acceptable_frames(buf: np.ndarray, extras: np.ndarray) -> int:
    """How many packets a robust MAVLink parser could accept anywhere in ``buf``: at any offset,
    a MAVLink 2 start (incompatibility flags 0 or signed) or MAVLink 1 start, a message id the
    dialect knows, the whole packet inside ``buf`` and its checksum right. Stops counting at 1:
    the question is whether there is any."""
    n = buf.shape[0]
    for i in range(n):
        if buf[i] == 0xFD and i + 12 <= n:
            length, flags = buf[i + 1], buf[i + 2]
            msg_id = np.int64(buf[i + 7]) | np.int64(buf[i + 8]) << 8 | np.int64(buf[i + 9]) << 16
            end = i + 12 + length + (13 if flags == 1 else 0)
            crc_at = i + 10 + length
            header = 9
        elif buf[i] == 0xFE and i + 8 <= n:
            length, flags = buf[i + 1], 0
            msg_id = np.int64(buf[i + 5])
            end = i + 8 + length
            crc_at = i + 6 + length
            header = 5
        else:
            continue
        if flags > 1 or msg_id >= extras.shape[0] or extras[msg_id] < 0 or end > n:
            continue
        crc = x25_crc(buf[i + 1:i + 1 + header + length], extras[msg_id])
        if crc == (buf[crc_at] | (buf[crc_at + 1] << 8)):
            return 1
    return 0


class FastCodec:
    """Decoder of HIL_SENSOR, ODOMETRY and HIL_ACTUATOR_CONTROLS into ``FastMessage`` objects."""

    def __init__(self) -> None:
        self.layouts = {cls.id: _Layout(cls) for cls in HOT_MESSAGES}
        self.extras = crc_extras()

    def decode_all(self, data: bytes) -> list[FastMessage] | None:
        """All messages of a datagram if every packet in it is an unsigned hot message with a
        valid CRC; [] if no packet in it could be accepted at all (junk, truncated or corrupt
        packets: ``acceptable_frames``, compiled, instead of pymavlink's byte-by-byte search,
        which also makes UNKNOWN_<id> messages of unknown ids whose checksum it cannot check,
        of no use to anyone); otherwise None (leave the datagram to pymavlink)."""
        fast = self._hot(data)
        if fast is None and not acceptable_frames(np.frombuffer(data, np.uint8), self.extras):
            return []
        return fast

    def _hot(self, data: bytes) -> list[FastMessage] | None:
        out, start = [], 0
        while start < len(data):
            if len(data) - start < 12 or data[start] != _STX or data[start + 2] != 0:
                return None
            length = data[start + 1]
            end = start + 12 + length
            layout = self.layouts.get(data[start + 7] | data[start + 8] << 8 | data[start + 9] << 16)
            if layout is None or end > len(data):
                return None
            crc = x25_crc(np.frombuffer(data, dtype=np.uint8, count=9 + length, offset=start + 1),
                          layout.cls.crc_extra)
            if crc != (data[end - 2] | data[end - 1] << 8):
                return None
            # zero-extended if trimmed; a longer payload than the message's is cut, as pymavlink does
            payload = data[start + 10:end - 2][:layout.size].ljust(layout.size, b"\x00")
            out.append(FastMessage(layout, layout.struct.unpack(payload)))
            start = end
        return out


def split_packets(data: bytes) -> list[bytes]:
    """The MAVLink packets (v1 or v2, signed or not) of a datagram, by their header lengths."""
    out, start = [], 0
    while start < len(data):
        if data[start] == _STX and start + 3 <= len(data):
            end = start + 12 + data[start + 1] + (13 if data[start + 2] & 0x01 else 0)
        elif data[start] == 0xFE and start + 2 <= len(data):
            end = start + 8 + data[start + 1]
        else:
            break
        out.append(data[start:end])
        start = end
    return out


# -- compiled whole-packet paths for the lockstep loop ------------------------------------------
#
# The Python path above costs a few microseconds per layer (struct, bytes, numpy views, the
# checksum call); at 250-500 ticks per second on both sides of the link that glue is most of a
# round trip. These kernels write or read a whole packet in one call, byte for byte what
# ``FastCodec.encode`` and pymavlink produce (tested).

_SENSOR_ID = mavlink.MAVLINK_MSG_ID_HIL_SENSOR


@kernel
def encode_into(buf: np.ndarray, start: int, seq: int, system_id: int, component_id: int,
                msg_id: int, crc_extra: int, head: np.ndarray, floats: np.ndarray,
                tail: np.ndarray) -> int:
    """Write one MAVLink 2 packet at ``buf[start:]``; returns the index after it.

    Payload: the uint64 values ``head``, then ``floats`` as float32, then the bytes ``tail``
    (all little-endian, the wire order of the message), trailing zero bytes trimmed.
    """
    p = start + 10
    for v in head:
        for b in range(8):
            buf[p + b] = (v >> np.uint64(8 * b)) & np.uint64(0xFF)
        p += 8
    scratch = np.empty(1, np.float32)
    bits = scratch.view(np.uint32)
    for f in floats:
        scratch[0] = f
        u = bits[0]
        buf[p] = u & 0xFF
        buf[p + 1] = (u >> 8) & 0xFF
        buf[p + 2] = (u >> 16) & 0xFF
        buf[p + 3] = (u >> 24) & 0xFF
        p += 4
    for t in tail:
        buf[p] = t
        p += 1
    length = p - (start + 10)
    while length > 1 and buf[start + 9 + length] == 0:
        length -= 1
    buf[start] = 0xFD
    buf[start + 1] = length
    buf[start + 2] = 0
    buf[start + 3] = 0
    buf[start + 4] = seq
    buf[start + 5] = system_id
    buf[start + 6] = component_id
    buf[start + 7] = msg_id & 0xFF
    buf[start + 8] = (msg_id >> 8) & 0xFF
    buf[start + 9] = (msg_id >> 16) & 0xFF
    crc = x25_crc(buf[start + 1:start + 10 + length], crc_extra)
    buf[start + 10 + length] = crc & 0xFF
    buf[start + 11 + length] = crc >> 8
    return start + 12 + length


@kernel
def read_payload(buf: np.ndarray, start: int, crc_extra: int, payload: np.ndarray) -> bool:
    """Check the checksum of the packet at ``buf[start:]`` and copy its payload into ``payload``
    (the message's size): trimmed trailing bytes read as zero, as MAVLink 2 requires, and a
    payload longer than the message's is cut (as pymavlink reads it). False on a bad checksum."""
    length = buf[start + 1]
    if x25_crc(buf[start + 1:start + 10 + length], crc_extra) != (
            buf[start + 10 + length] | (buf[start + 11 + length] << 8)):
        return False
    n = min(length, payload.shape[0])
    payload[:] = 0
    payload[:n] = buf[start + 10:start + 10 + n]
    return True


@kernel
def wire_uint64(payload: np.ndarray, offset: int) -> int:
    """The little-endian uint64 at ``payload[offset:]``; values from 2^62 on read as
    ``link.hil.STAMP_CLAMP`` (invalid as a stamp or flags, and within an int64)."""
    if payload[offset + 7] >= 0x40:
        return STAMP_CLAMP
    value = 0
    for b in range(8):
        value |= np.int64(payload[offset + b]) << (8 * b)
    return value


@kernel
def decode_odometry(buf: np.ndarray, start: int, crc_extra: int, payload_size: int,
                    out: np.ndarray) -> tuple[int, int]:
    """(problem code, time_usec) of the ODOMETRY packet at ``buf[start:]``, its 13 values
    ``[pos, vel, quat wxyz, rates]`` written to ``out``; the code is -1 for a bad checksum and
    ``link.hil.VALID`` when the values may be used (``link.hil.odometry_problem``)."""
    payload = np.empty(payload_size, np.uint8)
    if not read_payload(buf, start, crc_extra, payload):
        return -1, 0
    stamp = wire_uint64(payload, 0)
    f = payload[8:60].view(np.float32)  # x y z, q wxyz, vx vy vz, rates (wire order)
    for j in range(3):
        out[j], out[3 + j], out[10 + j] = f[j], f[7 + j], f[10 + j]
    for j in range(4):
        out[6 + j] = f[3 + j]
    quality = np.int64(payload[232]) - 256 if payload[232] > 127 else np.int64(payload[232])
    code = odometry_problem(stamp, out, np.int64(payload[228]), np.int64(payload[229]),
                            np.int64(payload[231]), quality)
    return code, stamp


@kernel
def decode_sensor(buf: np.ndarray, start: int, crc_extra: int, payload_size: int,
                  out: np.ndarray) -> tuple[int, int, int]:
    """(problem code, time_usec, fields_updated) of the HIL_SENSOR packet at ``buf[start:]``,
    its 13 readings (wire order) written to ``out``; the code is -1 for a bad checksum and
    ``link.hil.VALID`` when the readings may be used (``link.hil.sensor_problem``)."""
    payload = np.empty(payload_size, np.uint8)
    if not read_payload(buf, start, crc_extra, payload):
        return -1, 0, 0
    stamp = wire_uint64(payload, 0)
    values = payload[8:60].view(np.float32)
    for j in range(13):
        out[j] = values[j]
    fields = (np.int64(payload[60]) | np.int64(payload[61]) << 8 | np.int64(payload[62]) << 16
              | np.int64(payload[63]) << 24)
    return sensor_problem(stamp, out, fields), stamp, fields


@kernel
def find_frame(buf: np.ndarray, msg_id: int) -> tuple[int, int]:
    """(start, end) of the first unsigned MAVLink 2 packet of ``msg_id`` in ``buf``, (-1, -1)
    when there is none (``HotPath.find``, compiled)."""
    start, n = 0, buf.shape[0]
    while start + 12 <= n and buf[start] == _STX:
        signed = buf[start + 2] & 1
        end = start + 12 + buf[start + 1] + (13 if signed else 0)
        if (np.int64(buf[start + 7]) | np.int64(buf[start + 8]) << 8
                | np.int64(buf[start + 9]) << 16) == msg_id and not signed and end <= n:
            return start, end
        start = end
    return -1, -1


@kernel
def decode_sensor_row(buf: np.ndarray, crc_extra: int, payload_size: int, gps_id: int,
                      row: np.ndarray) -> tuple[int, int, int, int]:
    """(problem code, time_usec, start, end of a HIL_GPS) of a sensor datagram: the first
    HIL_SENSOR's readings and ``fields_updated`` written to ``row[0:14]`` (the wire row of
    ``link.hil_sensors``); code -2 when there is no HIL_SENSOR, -1 for a bad checksum."""
    start, _ = find_frame(buf, _SENSOR_ID)
    if start < 0:
        return -2, 0, -1, -1
    code, stamp, fields = decode_sensor(buf, start, crc_extra, payload_size, row[:13])
    row[13] = fields
    gps_start, gps_end = find_frame(buf, gps_id)
    return code, stamp, gps_start, gps_end


@kernel
def decode_actuators(buf: np.ndarray, start: int, crc_extra: int, payload_size: int,
                     out: np.ndarray) -> tuple[int, int, int]:
    """(problem code, time_usec, mode) of the HIL_ACTUATOR_CONTROLS packet at ``buf[start:]``,
    its 16 controls written to ``out``; the code is -1 for a bad checksum and ``link.hil.VALID``
    when it may be flown (``link.hil.actuators_problem``)."""
    payload = np.empty(payload_size, np.uint8)
    if not read_payload(buf, start, crc_extra, payload):
        return -1, 0, 0
    stamp = wire_uint64(payload, 0)
    values = payload[16:80].view(np.float32)
    for i in range(16):
        out[i] = values[i]
    return actuators_problem(stamp, wire_uint64(payload, 8), out), stamp, np.int64(payload[80])
