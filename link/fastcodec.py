"""A lean MAVLink 2 codec for the hot lockstep messages, byte-for-byte identical to pymavlink.

pymavlink builds a message object per packet and computes the X.25 checksum in a Python loop;
at 250-500 ticks a second that is most of a lockstep round trip. Here the payload is packed with
pymavlink's own ``struct`` layout of the message class, trailing zero bytes are trimmed as
MAVLink 2 requires, and the checksum (with the message's CRC_EXTRA) runs compiled. Decoding
verifies the checksum the same way and returns a light ``FastMessage`` with the message's field
names. Signed packets and other messages go through pymavlink unchanged.
"""

from __future__ import annotations

import struct

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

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

    def __init__(self, layout: "_Layout", values: tuple) -> None:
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


class FastCodec:
    """Encoder/decoder of HIL_SENSOR, ODOMETRY and HIL_ACTUATOR_CONTROLS sharing ``mav``'s sequence.

    ``mav`` is the pymavlink ``MAVLink`` object of the endpoint, so packets from either path
    carry one continuous sequence number and the same system and component ids.
    """

    def __init__(self, mav) -> None:
        self.mav = mav
        self.layouts = {cls.id: _Layout(cls) for cls in HOT_MESSAGES}

    def encode(self, cls, *values) -> bytes:
        """Packet of message class ``cls`` from its field values in wire order (``ordered_fieldnames``)."""
        payload = cls.unpacker.pack(*values).rstrip(b"\x00") or b"\x00"
        mav = self.mav
        header = _HEADER.pack(_STX, len(payload), 0, 0, mav.seq, mav.srcSystem, mav.srcComponent,
                              cls.id & 0xFFFF, cls.id >> 16)
        body = header + payload
        crc = x25_crc(np.frombuffer(body, dtype=np.uint8)[1:], cls.crc_extra)
        mav.seq = (mav.seq + 1) % 256
        return body + struct.pack("<H", crc)

    def decode(self, packet: bytes) -> FastMessage | None:
        """The message in ``packet`` if it is exactly one unsigned hot message with a valid CRC."""
        messages = self.decode_all(packet)
        return messages[0] if messages is not None and len(messages) == 1 else None

    def decode_all(self, data: bytes) -> list[FastMessage] | None:
        """All messages of a datagram if every packet in it is an unsigned hot message with a
        valid CRC; otherwise None (leave the datagram to pymavlink)."""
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
            payload = data[start + 10:end - 2].ljust(layout.size, b"\x00")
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
