"""The battery failsafe, as PX4's: the pack's charge against three levels, and what to do.

The plant reports the pack (BATTERY_STATUS, ``link.hil_battery``); its charge is judged
against BAT_LOW_THR, BAT_CRIT_THR and BAT_EMERGEN_THR (fractions, PX4's defaults 0.15, 0.07,
0.05). Each level reached is said once in STATUSTEXT; in the air COM_LOW_BAT_ACT decides what
follows (PX4's values):

* 0: warn only;
* 1: return at the critical level (PX4's older "Return mode"), and at the emergency level;
* 2: land at the critical level, and at the emergency level;
* 3: return at the critical level, land at the emergency level.

A level, once reached, holds while armed (a sagging pack recovers a little when the load
falls: PX4 does not take its warning back either); disarmed it follows the charge. Arming is
refused at the critical level and below. Without a report (an ideal supply) nothing happens:
the level is unknown.
"""

from __future__ import annotations

import math
from enum import IntEnum
from types import MappingProxyType

from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.events import StatusText
from autopilot.commander.failsafes import Decision, FailsafeAction
from autopilot.commander.settings import Settings
from link.hil_battery import PowerReading


class Level(IntEnum):
    """The pack's level; the values are MAV_BATTERY_CHARGE_STATE's."""

    UNKNOWN = mavlink.MAV_BATTERY_CHARGE_STATE_UNDEFINED
    OK = mavlink.MAV_BATTERY_CHARGE_STATE_OK
    LOW = mavlink.MAV_BATTERY_CHARGE_STATE_LOW
    CRITICAL = mavlink.MAV_BATTERY_CHARGE_STATE_CRITICAL
    EMERGENCY = mavlink.MAV_BATTERY_CHARGE_STATE_EMERGENCY


SAID = MappingProxyType({
    Level.LOW: (mavlink.MAV_SEVERITY_WARNING, "Low battery level"),
    Level.CRITICAL: (mavlink.MAV_SEVERITY_CRITICAL, "Critical battery level"),
    Level.EMERGENCY: (mavlink.MAV_SEVERITY_EMERGENCY, "Emergency battery level")})
ACTION_TEXT = MappingProxyType({FailsafeAction.RETURN: "Failsafe: low battery, returning",
                                FailsafeAction.LAND: "Failsafe: low battery, landing"})


def level_of(remaining: float, settings: Settings) -> Level:
    """The level of a charge ``remaining`` (0..1; NaN: unknown) by the BAT_*_THR settings."""
    if math.isnan(remaining):
        return Level.UNKNOWN
    if remaining < settings.value("BAT_EMERGEN_THR"):
        return Level.EMERGENCY
    if remaining < settings.value("BAT_CRIT_THR"):
        return Level.CRITICAL
    if remaining < settings.value("BAT_LOW_THR"):
        return Level.LOW
    return Level.OK


def action_at(level: Level, setting: int) -> FailsafeAction:
    """What COM_LOW_BAT_ACT ``setting`` does on reaching ``level`` in the air."""
    if level < Level.CRITICAL or setting == 0:
        return FailsafeAction.NONE
    if setting == 2 or (setting == 3 and level is Level.EMERGENCY):
        return FailsafeAction.LAND
    return FailsafeAction.RETURN


class BatteryMonitor:
    """The latest report of the pack and its level (``level``)."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.reading: PowerReading | None = None
        self.level = Level.UNKNOWN

    def report(self, reading: PowerReading, armed: bool, flying: bool) -> Decision | None:
        """A BATTERY_STATUS from the plant: the level it gives (held while ``armed``), and a
        Decision when a worse level is reached now (None: nothing new)."""
        self.reading = reading
        previous = self.level
        now = level_of(reading.remaining, self.settings)
        self.level = max(previous, now) if armed else now
        if self.level <= previous or self.level < Level.LOW:
            return None
        severity, text = SAID[self.level]
        texts = [StatusText.of(severity, text)]
        action = action_at(self.level, int(self.settings.value("COM_LOW_BAT_ACT")))
        if not flying:
            action = FailsafeAction.NONE
        if action is not FailsafeAction.NONE:
            texts.append(StatusText.of(mavlink.MAV_SEVERITY_WARNING, ACTION_TEXT[action]))
        return Decision(action, tuple(texts))

    def arming_problem(self) -> str:
        """Why the pack refuses arming ('' when it does not): the critical level or below."""
        if self.level >= Level.CRITICAL:
            return f"battery level {self.level.name.lower()}"
        return ""
