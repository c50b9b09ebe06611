"""The pack's reading on the plant link: BATTERY_STATUS from the plant to the autopilot.

The plant is the vehicle's smart battery: every 0.1 s of simulated time it sends one
BATTERY_STATUS with the cells' voltages (mV; the pack's split evenly: the model has one
series string), the current (cA), what the pack has given since the start (mAh, hJ) and its
charge (%). The autopilot judges the levels (``charge_state``) itself, as PX4 does from its
BAT_*_THR, so the plant leaves that field OK.

``battery_problem`` is the check of meaning a received one passes before it is used (a
``link.hil.PROBLEMS`` code): the enums defined, at least one cell and every given cell
within 0..``CELL_LIMIT_MV`` (65535: not given), the current within -1..``CURRENT_LIMIT_CA``
(-1: unknown), the consumption -1 or more, the charge -1..100.
"""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from link.hil import BAD_ENUM, OUT_OF_RANGE, VALID

UNKNOWN_MV = 65535
CELL_LIMIT_MV = 5000  # no lithium cell holds 5 V
CURRENT_LIMIT_CA = 100_000  # 1000 A
CELLS = 10  # voltages[] of BATTERY_STATUS
PERIOD_S = 0.1


@dataclass(frozen=True)
class PowerReading:
    """What one BATTERY_STATUS says, SI: pack voltage (V), current (A, NaN unknown), given
    since the start (A h, J; NaN unknown), charge (0..1, NaN unknown), cells reported."""

    voltage_v: float
    current_a: float
    consumed_ah: float
    consumed_j: float
    remaining: float
    cells: int


def battery_status(mav, cells: int, voltage_v: float, current_a: float, consumed_ah: float,
                   consumed_j: float, soc: float):
    """The plant's BATTERY_STATUS of a pack of ``cells`` at these values (rounded to the
    fields' units, clipped to their ranges)."""
    cell_mv = min(CELL_LIMIT_MV, max(0, round(voltage_v / cells * 1000)))
    voltages = [cell_mv] * min(cells, CELLS) + [UNKNOWN_MV] * (CELLS - min(cells, CELLS))
    return mav.battery_status_encode(
        0, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO, 32767, voltages,
        min(CURRENT_LIMIT_CA, max(0, round(current_a * 100))), round(consumed_ah * 1000),
        round(consumed_j / 100), min(100, max(0, round(soc * 100))), 0,
        mavlink.MAV_BATTERY_CHARGE_STATE_OK)


def battery_problem(msg) -> int:
    """The problem code of a received BATTERY_STATUS (VALID when its values are usable)."""
    if not (0 <= msg.battery_function < mavlink.MAV_BATTERY_FUNCTION_ENUM_END
            and 0 <= msg.type < mavlink.MAV_BATTERY_TYPE_ENUM_END):
        return BAD_ENUM
    given = [v for v in msg.voltages if v != UNKNOWN_MV]
    if not given or any(not 0 <= v <= CELL_LIMIT_MV for v in given):
        return OUT_OF_RANGE
    if not (-1 <= msg.current_battery <= CURRENT_LIMIT_CA and msg.current_consumed >= -1
            and msg.energy_consumed >= -1 and -1 <= msg.battery_remaining <= 100):
        return OUT_OF_RANGE
    return VALID


def power_reading(msg) -> PowerReading:
    """A valid BATTERY_STATUS in SI units."""
    given = [v for v in msg.voltages if v != UNKNOWN_MV]
    nan = float("nan")
    return PowerReading(
        voltage_v=sum(given) / 1000.0,
        current_a=nan if msg.current_battery == -1 else msg.current_battery / 100.0,
        consumed_ah=nan if msg.current_consumed == -1 else msg.current_consumed / 1000.0,
        consumed_j=nan if msg.energy_consumed == -1 else msg.energy_consumed * 100.0,
        remaining=nan if msg.battery_remaining == -1 else msg.battery_remaining / 100.0,
        cells=len(given))
