"""The pack's reading on the plant link: BATTERY_STATUS from the plant to the autopilot.

The plant is the vehicle's smart battery: every 0.1 s of simulated time (``plant.battery_link``)
it sends one
BATTERY_STATUS with the cells' voltages (mV; the pack's split evenly: the model has one
series string), the current (cA), what the pack has given since the start (mAh, hJ) and its
charge (%). The autopilot judges the levels (``charge_state``) itself, as PX4 does from its
BAT_*_THR, so the plant leaves that field OK.

A received one is used only when ``link.hil.problem`` finds it VALID (its ranges are there,
with the other plant messages').
"""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from link.hil import CELL_LIMIT_MV, CURRENT_LIMIT_CA, UNKNOWN_MV

CELLS = 10  # voltages[] of BATTERY_STATUS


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


def cell_voltages_mv(voltage_v: float, cells: int) -> list[int]:
    """BATTERY_STATUS's ``voltages``: the pack's voltage split evenly over its ``cells`` (mV,
    within 0..``CELL_LIMIT_MV``), the rest of the ten not given (65535)."""
    cell_mv = min(CELL_LIMIT_MV, max(0, round(voltage_v / cells * 1000)))
    return [cell_mv] * min(cells, CELLS) + [UNKNOWN_MV] * (CELLS - min(cells, CELLS))


def battery_status(mav, cells: int, voltage_v: float, current_a: float, consumed_ah: float,
                   consumed_j: float, soc: float):
    """The plant's BATTERY_STATUS of a pack of ``cells`` at these values (rounded to the
    fields' units, clipped to their ranges)."""
    return mav.battery_status_encode(
        0, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO, 32767,
        cell_voltages_mv(voltage_v, cells),
        min(CURRENT_LIMIT_CA, max(0, round(current_a * 100))), round(consumed_ah * 1000),
        round(consumed_j / 100), min(100, max(0, round(soc * 100))), 0,
        mavlink.MAV_BATTERY_CHARGE_STATE_OK)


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
