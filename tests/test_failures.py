"""Injected failures (``autopilot.failures``): what each failing unit does to the filter's
inputs and the motor commands, the schedule, and the ``--fail`` syntax."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.estimation.layout import (I_ACCEL, I_BARO_ALT_M, I_BARO_NEW, I_COUNT, I_GPS_NEW,
                                         I_GPS_POS, I_GPS_VEL, I_GYRO, I_MAG, I_MAG_NEW)
from pymavlink.dialects.v20 import common as mavlink

from autopilot.failures import (GLITCH_NORTH_M, OFF, SLOT_GPS, SLOT_GYRO, SLOT_MAG, SLOT_MOTOR1,
                                SLOT_MOTOR2, STUCK, WRONG, ScheduledFailure, apply_motor_failures,
                                apply_sensor_failures, failure_table, injection_slots,
                                new_failure_state, parse_failure, schedule_failures, set_failure)


def row(seed: int) -> np.ndarray:
    r = np.random.default_rng(seed).normal(size=I_COUNT)
    r[[I_BARO_NEW, I_MAG_NEW, I_GPS_NEW]] = 1.0
    return r


def test_no_failure_changes_nothing():
    state, r = new_failure_state(), row(0)
    edited = r.copy()
    apply_sensor_failures(state, edited)
    np.testing.assert_array_equal(edited, r)


def test_an_off_gps_delivers_no_fix_and_a_glitch_moves_it_50_m_north():
    state = new_failure_state()
    set_failure(state, SLOT_GPS, OFF)
    r = row(1)
    apply_sensor_failures(state, r)
    assert r[I_GPS_NEW] == 0.0 and r[I_MAG_NEW] == 1.0
    set_failure(state, SLOT_GPS, WRONG)
    r, clean = row(1), row(1)
    apply_sensor_failures(state, r)
    assert r[I_GPS_POS] - clean[I_GPS_POS] == pytest.approx(GLITCH_NORTH_M)
    np.testing.assert_array_equal(r[I_GPS_POS + 1:I_GPS_POS + 3], clean[I_GPS_POS + 1:I_GPS_POS + 3])


def test_a_stuck_sensor_repeats_its_first_reading_after_the_failure():
    state = new_failure_state()
    set_failure(state, SLOT_MAG, STUCK)
    first = row(2)
    apply_sensor_failures(state, first)
    later = row(3)
    apply_sensor_failures(state, later)
    np.testing.assert_array_equal(later[I_MAG:I_MAG + 3], first[I_MAG:I_MAG + 3])
    assert later[I_MAG_NEW] == 1.0
    assert later[I_BARO_ALT_M] == row(3)[I_BARO_ALT_M]  # the others untouched
    set_failure(state, SLOT_GPS, STUCK)
    fix = row(4)
    apply_sensor_failures(state, fix)
    assert (fix[I_GPS_VEL:I_GPS_VEL + 3] == 0).all()  # a frozen receiver reports no motion


def test_an_imu_that_is_off_reads_zeros():
    for slot, first in ((0, I_GYRO), (1, I_ACCEL)):
        state = new_failure_state()
        set_failure(state, slot, OFF)
        r = row(5)
        apply_sensor_failures(state, r)
        assert (r[first:first + 3] == 0).all()


def test_a_motor_off_gets_zero_and_a_stuck_one_holds():
    state = new_failure_state()
    set_failure(state, SLOT_MOTOR2, OFF)
    command = np.array([0.5, 0.6, 0.7, 0.8])
    apply_motor_failures(state, command)
    np.testing.assert_array_equal(command, [0.5, 0.0, 0.7, 0.8])
    set_failure(state, SLOT_MOTOR2, STUCK)
    apply_motor_failures(state, command := np.array([0.5, 0.6, 0.7, 0.8]))
    apply_motor_failures(state, command := np.array([0.1, 0.9, 0.1, 0.1]))
    assert command[1] == 0.6


def test_the_schedule_starts_and_ends_a_failure_even_across_skipped_ticks():
    table = failure_table((ScheduledFailure("gps", "off", 1.0, 0.5),), tick_s=0.002)
    assert table.tolist() == [[SLOT_GPS, OFF, 500, 750]]
    state = new_failure_state()
    for tick, expected in ((499, 0), (503, OFF), (749, OFF), (760, 0)):  # ticks may be skipped
        schedule_failures(tick, table, state)
        assert state[SLOT_GPS, 0] == expected, tick
    glitch = ScheduledFailure("gps", "glitch", 20.0)
    assert glitch.end_s == 25.0 and math.isinf(ScheduledFailure("mag", "off", 1.0).end_s)


@pytest.mark.parametrize("text, message", [
    ("gps:off", "expected UNIT:TYPE@TIME"),
    ("lidar:off@1", "failure unit must be one of gyro, accel"),
    ("gps:bad@1", "failure type must be off, stuck or glitch"),
    ("mag:glitch@1", "a glitch failure is for the gps only"),
    ("gps:off@1+0", "failure duration must be > 0 s"),
])
def test_bad_failure_specs_say_what_is_wrong(text, message):
    with pytest.raises(ValueError, match=message):
        parse_failure(text)


def test_failure_specs_read_as_written():
    assert parse_failure("gps:glitch@20s+3s") == ScheduledFailure("gps", "glitch", 20.0, 3.0)
    assert parse_failure("motor2:off@10") == ScheduledFailure("motor2", "off", 10.0)


@pytest.mark.parametrize(("unit", "instance", "slots"), [
    (mavlink.FAILURE_UNIT_SENSOR_GPS, 0, (SLOT_GPS,)),
    (mavlink.FAILURE_UNIT_SENSOR_GPS, 1, (SLOT_GPS,)),
    (mavlink.FAILURE_UNIT_SENSOR_GPS, 2, ()),  # one GPS
    (mavlink.FAILURE_UNIT_SENSOR_GYRO, 0, (SLOT_GYRO,)),
    (mavlink.FAILURE_UNIT_SYSTEM_MOTOR, 0, (SLOT_MOTOR1, SLOT_MOTOR1 + 1, SLOT_MOTOR1 + 2,
                                            SLOT_MOTOR1 + 3)),
    (mavlink.FAILURE_UNIT_SYSTEM_MOTOR, 3, (SLOT_MOTOR1 + 2,)),
    (mavlink.FAILURE_UNIT_SYSTEM_MOTOR, 5, ()),
    (mavlink.FAILURE_UNIT_SENSOR_AIRSPEED, 0, ()),
])
def test_inject_failure_names_slots_as_px4_reads_unit_and_instance(unit, instance, slots):
    assert injection_slots(unit, instance) == slots
