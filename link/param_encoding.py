"""How a parameter's value travels in PARAM_VALUE and PARAM_SET's one float field.

A real (MAV_PARAM_TYPE_REAL32) travels as itself; an integer type travels bytewise: the
float's four bytes are the integer's (PX4's and QGroundControl's encoding, the MAVLink
parameter protocol's "bytewise" option), so an INT32 above 2^24 keeps every digit.
"""

from __future__ import annotations

import struct

from pymavlink.dialects.v20 import common as mavlink

INTEGER_TYPES = frozenset((mavlink.MAV_PARAM_TYPE_INT8, mavlink.MAV_PARAM_TYPE_UINT8,
                           mavlink.MAV_PARAM_TYPE_INT16, mavlink.MAV_PARAM_TYPE_UINT16,
                           mavlink.MAV_PARAM_TYPE_INT32, mavlink.MAV_PARAM_TYPE_UINT32))


def param_from_wire(raw: float, param_type: int) -> float:
    """The value that the float ``raw`` carries for ``param_type``."""
    if param_type in INTEGER_TYPES:
        return float(struct.unpack("<i", struct.pack("<f", raw))[0])
    return float(raw)


def param_to_wire(value: float, param_type: int) -> float:
    """The float that carries ``value`` of ``param_type`` (an integer type: rounded)."""
    if param_type in INTEGER_TYPES:
        return struct.unpack("<f", struct.pack("<i", int(round(value))))[0]
    return float(value)
