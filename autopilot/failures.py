"""Injected failures of the sensors and motors, as PX4's failure injection (SYS_FAILURE_EN,
MAV_CMD_INJECT_FAILURE) does them: at the autopilot's own inputs and outputs.

PX4 SITL applies an injected sensor failure where its simulated sensor drivers publish (a GPS
that is "off" publishes nothing) and a motor failure at its actuator outputs (the motor's
channel is sent as 0). Here the same happens at the same places: ``apply_sensor_failures``
edits the estimator's input row of a tick (``autopilot.estimation.layout`` ``I_*``) before the
filter sees it, ``apply_motor_failures`` the motor commands before they are sent. So a failure
asked for over MAVLink (MAVSDK's Failure plugin), scheduled in a scenario or by ``quadsitl fly
--fail UNIT:TYPE@TIME`` runs the same compiled code in the process and in the in-process flight.

Failure state: one row per slot (``SLOT_*``: gyro, accel, mag, baro, gps, motors 1-4) holding
its MAV ``FAILURE_TYPE`` and, for STUCK, the values it froze at (captured from the first reading
after the failure began). Types: OK, OFF (no readings: the sensor's "new" flag is cleared; an
IMU that is off reads zeros; a motor that is off gets 0), STUCK (the last value before is
repeated), WRONG (GPS only: a position glitch, ``GLITCH_NORTH_M`` north of the truth).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.estimation.layout import (I_ACCEL, I_BARO_ALT_M, I_BARO_NEW, I_GPS_NEW, I_GPS_POS,
                                         I_GPS_VEL, I_GYRO, I_MAG, I_MAG_NEW)
from link.jit import inlined_kernel, kernel

(SLOT_GYRO, SLOT_ACCEL, SLOT_MAG, SLOT_BARO, SLOT_GPS, SLOT_MOTOR1, SLOT_MOTOR2, SLOT_MOTOR3,
 SLOT_MOTOR4, N_SLOTS) = range(10)
F_TYPE, F_CAPTURED, F_VALUES, F_COUNT = 0, 1, 2, 8  # a slot's row: type, 1 once captured, 6 values
OK, OFF, STUCK, WRONG = (mavlink.FAILURE_TYPE_OK, mavlink.FAILURE_TYPE_OFF,
                         mavlink.FAILURE_TYPE_STUCK, mavlink.FAILURE_TYPE_WRONG)
GLITCH_NORTH_M = 50.0
GLITCH_DEFAULT_S = 5.0  # a scheduled glitch without a duration: a multipath jump of 5 s

UNIT_SLOTS = {"gyro": SLOT_GYRO, "accel": SLOT_ACCEL, "mag": SLOT_MAG, "baro": SLOT_BARO,
              "gps": SLOT_GPS, "motor1": SLOT_MOTOR1, "motor2": SLOT_MOTOR2,
              "motor3": SLOT_MOTOR3, "motor4": SLOT_MOTOR4}
TYPE_NAMES = {"ok": OK, "off": OFF, "stuck": STUCK, "glitch": WRONG}
SLOT_NAMES = {slot: name for name, slot in UNIT_SLOTS.items()}
FAILURE_NAMES = {kind: name for name, kind in TYPE_NAMES.items()}
# MAV_CMD_INJECT_FAILURE's FAILURE_UNIT (param1) of each sensor slot
MAV_UNIT_SLOTS = {mavlink.FAILURE_UNIT_SENSOR_GYRO: SLOT_GYRO,
                  mavlink.FAILURE_UNIT_SENSOR_ACCEL: SLOT_ACCEL,
                  mavlink.FAILURE_UNIT_SENSOR_MAG: SLOT_MAG,
                  mavlink.FAILURE_UNIT_SENSOR_BARO: SLOT_BARO,
                  mavlink.FAILURE_UNIT_SENSOR_GPS: SLOT_GPS}


MOTOR_SLOTS = (SLOT_MOTOR1, SLOT_MOTOR2, SLOT_MOTOR3, SLOT_MOTOR4)


def injection_slots(unit: int, instance: int) -> tuple[int, ...]:
    """The slots MAV_CMD_INJECT_FAILURE's ``unit`` (FAILURE_UNIT, param1) and ``instance``
    (param3: 0 every instance, else 1-based, as PX4 reads it) name; () when this vehicle has no
    such unit or instance (one of each sensor, four motors)."""
    if unit == mavlink.FAILURE_UNIT_SYSTEM_MOTOR:
        if instance == 0:
            return MOTOR_SLOTS
        return (MOTOR_SLOTS[instance - 1],) if 1 <= instance <= len(MOTOR_SLOTS) else ()
    slot = MAV_UNIT_SLOTS.get(unit)
    return (slot,) if slot is not None and instance in (0, 1) else ()


def new_failure_state() -> np.ndarray:
    """Every slot OK."""
    return np.zeros((N_SLOTS, F_COUNT))


def supported(slot: int, failure_type: int) -> bool:
    """Whether this slot can fail that way (WRONG is a GPS glitch only)."""
    return failure_type in (OK, OFF, STUCK) or (failure_type == WRONG and slot == SLOT_GPS)


def set_failure(state: np.ndarray, slot: int, failure_type: int) -> None:
    """Make ``slot`` fail as ``failure_type`` from the next reading on (OK ends a failure)."""
    state[slot, :] = 0.0
    state[slot, F_TYPE] = failure_type


@kernel
def _hold(state: np.ndarray, slot: int, row: np.ndarray, first: int, n: int) -> None:
    """STUCK: capture ``row[first:first + n]`` once, then write the captured values back."""
    if state[slot, F_CAPTURED] == 0.0:
        for j in range(n):
            state[slot, F_VALUES + j] = row[first + j]
        state[slot, F_CAPTURED] = 1.0
    for j in range(n):
        row[first + j] = state[slot, F_VALUES + j]


@inlined_kernel
def apply_sensor_failures(state: np.ndarray, row: np.ndarray) -> None:
    """Edit one vehicle's estimator input row (``I_*``) as the failing sensors would give it."""
    for slot, first, n in ((SLOT_GYRO, I_GYRO, 3), (SLOT_ACCEL, I_ACCEL, 3)):
        kind = state[slot, F_TYPE]
        if kind == OFF:
            for j in range(n):
                row[first + j] = 0.0
        elif kind == STUCK:
            _hold(state, slot, row, first, n)
    for slot, new, first, n in ((SLOT_MAG, I_MAG_NEW, I_MAG, 3),
                                (SLOT_BARO, I_BARO_NEW, I_BARO_ALT_M, 1)):
        kind = state[slot, F_TYPE]
        if kind == OFF:
            row[new] = 0.0
        elif kind == STUCK and row[new] != 0.0:
            _hold(state, slot, row, first, n)
    kind = state[SLOT_GPS, F_TYPE]
    if kind == OFF:
        row[I_GPS_NEW] = 0.0
    elif row[I_GPS_NEW] != 0.0:
        if kind == STUCK:
            _hold(state, SLOT_GPS, row, I_GPS_POS, 3)
            for j in range(3):
                row[I_GPS_VEL + j] = 0.0  # a frozen receiver reports no motion
        elif kind == WRONG:
            row[I_GPS_POS] += GLITCH_NORTH_M


@kernel
def apply_motor_failures(state: np.ndarray, command: np.ndarray) -> None:
    """Edit one vehicle's four motor commands as the failing motors' channels would carry them."""
    for i in range(4):
        kind = state[SLOT_MOTOR1 + i, F_TYPE]
        if kind == OFF:
            command[i] = 0.0
        elif kind == STUCK:
            if state[SLOT_MOTOR1 + i, F_CAPTURED] == 0.0:
                state[SLOT_MOTOR1 + i, F_VALUES] = command[i]
                state[SLOT_MOTOR1 + i, F_CAPTURED] = 1.0
            command[i] = state[SLOT_MOTOR1 + i, F_VALUES]


@dataclass(frozen=True)
class ScheduledFailure:
    """``unit`` fails as ``kind`` from simulated time ``at_s`` for ``duration_s`` (None: to the
    end; a glitch without one lasts ``GLITCH_DEFAULT_S``)."""

    unit: str
    kind: str
    at_s: float
    duration_s: float | None = None

    def __post_init__(self) -> None:
        if self.unit not in UNIT_SLOTS:
            raise ValueError(f"failure unit must be one of {', '.join(UNIT_SLOTS)}, "
                             f"got {self.unit!r}")
        if self.kind not in TYPE_NAMES or self.kind == "ok":
            raise ValueError(f"failure type must be off, stuck or glitch, got {self.kind!r}")
        if not supported(UNIT_SLOTS[self.unit], TYPE_NAMES[self.kind]):
            raise ValueError(f"a {self.kind} failure is for the gps only, not {self.unit}")
        if not (math.isfinite(self.at_s) and self.at_s >= 0):
            raise ValueError(f"failure time must be a finite time >= 0 s, got {self.at_s!r}")
        if self.duration_s is not None and not (math.isfinite(self.duration_s)
                                                and self.duration_s > 0):
            raise ValueError(f"failure duration must be > 0 s, got {self.duration_s!r}")

    @property
    def end_s(self) -> float:
        """When the failure ends (inf: never)."""
        if self.duration_s is not None:
            return self.at_s + self.duration_s
        return self.at_s + GLITCH_DEFAULT_S if self.kind == "glitch" else math.inf


_NUMBER = r"([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)"
_FAIL = re.compile(rf"^(\w+):(\w+)@{_NUMBER}s?(?:\+{_NUMBER}s?)?$")


def parse_failure(text: str, where: str = "--fail") -> ScheduledFailure:
    """``UNIT:TYPE@TIME[+DURATION]`` (``gps:off@30s``, ``gps:glitch@20s+3s``, ``motor2:off@10``);
    a bad one is refused with ``where`` (the flag or key it came from) in the message."""
    match = _FAIL.match(text.strip())
    if match is None:
        raise ValueError(f"{where}: expected UNIT:TYPE@TIME[+DURATION] (e.g. gps:off@30s, units "
                         f"{', '.join(UNIT_SLOTS)}; types off, stuck, glitch), got {text!r}")
    unit, kind, at, duration = match.groups()
    try:
        return ScheduledFailure(unit, kind, float(at), None if duration is None else float(duration))
    except ValueError as exc:
        raise ValueError(f"{where} {text}: {exc}") from None


def failure_table(failures: tuple[ScheduledFailure, ...], tick_s: float) -> np.ndarray:
    """The schedule as rows (slot, type, first tick, first tick after; -1: never ends), sorted
    by start, for ``schedule_failures``."""
    rows = []
    for f in sorted(failures, key=lambda f: f.at_s):
        end = -1 if math.isinf(f.end_s) else int(math.ceil(f.end_s / tick_s - 1e-9))
        rows.append((UNIT_SLOTS[f.unit], TYPE_NAMES[f.kind],
                     int(math.ceil(f.at_s / tick_s - 1e-9)), end))
    return np.array(rows, dtype=np.int64).reshape(-1, 4)


@inlined_kernel
def schedule_failures(tick: int, table: np.ndarray, state: np.ndarray) -> None:
    """Start and end the scheduled failures for control tick ``tick``: a slot fails as its row
    says from the row's first tick until the tick it ends at (whichever ticks the autopilot
    computes: one lost to the link does not skip a start)."""
    for r in range(table.shape[0]):
        slot, kind, first, end = table[r, 0], table[r, 1], table[r, 2], table[r, 3]
        active = first <= tick and (end < 0 or tick < end)
        if active and state[slot, F_TYPE] != kind:
            state[slot, :] = 0.0
            state[slot, F_TYPE] = kind
        elif not active and tick >= first and state[slot, F_TYPE] == kind:
            state[slot, :] = 0.0
