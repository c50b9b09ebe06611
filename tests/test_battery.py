"""The pack's equivalent circuit (``plant.power``) against closed forms, scipy's solve_ivp and
its own energy balance; the motors' top speed against the voltage."""

from __future__ import annotations

import dataclasses
import numpy as np
import pytest
from scipy.integrate import solve_ivp, trapezoid

from link.config import ConfigError, build
from plant.airframe import P_MOTOR_GAIN, load_airframe, pack
from plant.power.battery import (BatteryState, discharge, drawn_power_w, open_circuit_voltage_v,
                                 working_point)
from plant.power.pack import BatteryPack
from plant.power.supply import PowerSupply
from plant.vehicle import Plant

AIRFRAME = load_airframe()
PACK = AIRFRAME.battery
HOVER_W = drawn_power_w(PACK, AIRFRAME.drag_coeff_nm_s2, np.full(4, AIRFRAME.hover_speed_rad_s),
                        np.ones(4, bool))


def fly_down(pack: BatteryPack, power_w: float, dt_s: float, until_soc: float) -> tuple[float, list]:
    """Discharge at constant power by ``discharge`` steps until the charge is ``until_soc``;
    (time, states)."""
    state, t, states = BatteryState(soc=1.0), 0.0, []
    while state.soc > until_soc:
        state = discharge(pack, state, power_w, dt_s)
        t += dt_s
        states.append(state)
    return t, states


@pytest.mark.parametrize("soc, power_w", [(1.0, 40.0), (0.5, 40.0), (0.05, 300.0), (0.8, 0.0)])
def test_the_working_point_is_the_circuits(soc, power_w):
    v, i = working_point(PACK, soc, power_w)
    e = open_circuit_voltage_v(PACK, soc)
    assert v * i == pytest.approx(power_w, rel=1e-12, abs=1e-12)
    assert v == pytest.approx(e - PACK.internal_resistance_ohm * i, rel=1e-12)
    assert v >= e / 2  # the higher root: the pack's working point, not the short circuit


def test_a_demand_beyond_the_packs_most_power_gets_that_most():
    e = open_circuit_voltage_v(PACK, 0.5)
    most = e * e / (4 * PACK.internal_resistance_ohm)
    v, i = working_point(PACK, 0.5, 2 * most)
    assert v == pytest.approx(e / 2) and v * i == pytest.approx(most)
    ideal = dataclasses.replace(PACK, internal_resistance_ohm=0.0)
    assert working_point(ideal, 0.5, 40.0) == pytest.approx((e, 40.0 / e))


def test_the_open_circuit_voltage_is_the_cells_curve():
    assert open_circuit_voltage_v(PACK, 1.0) == pytest.approx(12.6)
    assert open_circuit_voltage_v(PACK, 0.0) == pytest.approx(3 * 3.27)
    assert open_circuit_voltage_v(PACK, 0.525) == pytest.approx(3 * (3.84 + 3.85) / 2)


def test_a_linear_pack_without_resistance_drains_as_the_closed_form():
    """E = a + b soc, R = 0, constant P: a (1 - s) + b / 2 (1 - s^2) = P t / (3600 C)."""
    linear = dataclasses.replace(PACK, internal_resistance_ohm=0.0, cell_ocv_soc=(0.0, 1.0),
                                 cell_ocv_v=(3.3, 4.2))
    a, b = 3 * 3.3, 3 * 0.9
    t, states = fly_down(linear, 60.0, 0.1, 0.2)
    for k in (100, 5000, len(states) - 1):
        s = states[k].soc
        expected = (a * (1 - s) + b / 2 * (1 - s * s)) * 3600 * linear.capacity_ah / 60.0
        assert (k + 1) * 0.1 == pytest.approx(expected, rel=2e-5)


def test_the_discharge_follows_solve_ivp_on_the_airframes_pack():
    """Eq. (3) at hover power, 10 Hz explicit steps against RK45 at rtol 1e-10: the time to
    each charge agrees to one step."""
    def rate(_t, y):
        return [-working_point(PACK, y[0], HOVER_W)[1] / (3600 * PACK.capacity_ah)]

    marks = [0.9, 0.5, 0.2, 0.05]
    events = []
    for mark in marks:
        event = (lambda m: lambda t, y: y[0] - m)(mark)
        event.terminal = mark == marks[-1]
        events.append(event)
    ref = solve_ivp(rate, (0, 1e5), [1.0], rtol=1e-10, atol=1e-12, events=events,
                    max_step=5.0)
    t, states = fly_down(PACK, HOVER_W, 0.1, marks[-1])
    soc = np.array([s.soc for s in states])
    for mark, hit in zip(marks, ref.t_events):
        crossed = 0.1 * (1 + np.argmax(soc <= mark))
        assert crossed == pytest.approx(hit[0], abs=0.2)


def test_the_energy_balances():
    """What the cells' EMF gave (capacity times the OCV's integral over the charge used)
    equals the load's energy plus the resistance's heat, to the step's order."""
    t, states = fly_down(PACK, HOVER_W, 0.1, 0.3)
    heat = sum(s.current_a ** 2 * PACK.internal_resistance_ohm * 0.1 for s in states)
    assert states[-1].consumed_j == pytest.approx(HOVER_W * t, rel=1e-12)
    grid = np.linspace(states[-1].soc, 1.0, 20001)
    emf = 3600 * PACK.capacity_ah * trapezoid(
        [open_circuit_voltage_v(PACK, s) for s in grid], grid)
    assert emf == pytest.approx(HOVER_W * t + heat, rel=1e-4)
    assert states[-1].consumed_ah == pytest.approx(PACK.capacity_ah * (1 - states[-1].soc),
                                                   rel=1e-9)


def test_sim_bat_drain_falls_linearly_while_armed_and_stops_at_the_minimum():
    state = BatteryState(soc=1.0)
    for _ in range(100):
        state = discharge(PACK, state, HOVER_W, 0.1, drain_s=60.0, min_soc=0.5)
    assert state.soc == pytest.approx(1.0 - 10.0 / 60.0, rel=1e-12)
    assert discharge(PACK, state, 2.5, 10.0, drain_s=60.0, armed=False).soc == state.soc
    for _ in range(1000):
        state = discharge(PACK, state, HOVER_W, 0.1, drain_s=60.0, min_soc=0.5)
    assert state.soc == 0.5


def test_the_rotors_top_speed_falls_with_the_voltage():
    """At full command the ESC saturates at pwm_max: the steady speed is K V / V_id pwm_max / a
    (eq. 10 at the pack's voltage), below the identified top speed on a flat pack."""
    plant = Plant(AIRFRAME, 1000.0, ground_z_m=0.0)
    supply = PowerSupply(PACK, plant.params, AIRFRAME.drag_coeff_nm_s2, start_soc=0.45)
    for _ in range(50):  # 5 s: the lag's 0.23 s time constant many times over
        plant.step(np.ones(4), 100)
        state = supply.update(plant.state[0, 13:17], np.ones(4), 0.1)
    motor = AIRFRAME.motor
    expected = (motor.gain_rad_s_per_pwm_s * state.voltage_v / PACK.motor_identified_voltage_v
                * motor.pwm_max / motor.pole_rad_s)
    speed = plant.state[0, 13:17]
    assert speed == pytest.approx(np.full(4, expected), rel=1e-3)  # the 10 Hz voltage update
    assert state.voltage_v < 10.8  # sagging under 30 A, far below the identified 12.6 V
    assert expected < motor.speed_max_rad_s
    assert plant.params[P_MOTOR_GAIN] == pytest.approx(
        pack(AIRFRAME)[P_MOTOR_GAIN] * state.voltage_v / PACK.motor_identified_voltage_v)


def test_a_coasting_rotor_draws_nothing():
    speeds = np.full(4, 300.0)
    assert drawn_power_w(PACK, 1e-7, speeds, np.zeros(4, bool)) == PACK.avionics_power_w
    one = drawn_power_w(PACK, 1e-7, speeds, np.array([True, False, False, False]))
    assert one == pytest.approx(1e-7 * 300.0 ** 3 / PACK.drive_efficiency + 2.5)


@pytest.mark.parametrize("change, message", [
    ({"cell_ocv_soc": [0.0, 0.6, 0.5, 1.0], "cell_ocv_v": [3.3, 3.7, 3.8, 4.2]},
     "cell_ocv_soc must rise strictly from 0 to 1"),
    ({"cell_ocv_v": [3.3, 4.2]}, "the same number of points"),
    ({"drive_efficiency": 1.5}, "battery.drive_efficiency"),
    ({"cells": 0}, "battery.cells"),
])
def test_a_bad_pack_is_refused_naming_the_key(change, message):
    data = {**dataclasses.asdict(PACK), **change}
    with pytest.raises(ConfigError, match=message):
        build(BatteryPack, data, source="st450.yaml", prefix="battery.")


def test_hover_endurance_is_the_packs_energy_over_the_hover_power():
    """The figure the issue names: full to empty at hover power, against E / P."""
    t, states = fly_down(PACK, HOVER_W, 1.0, 0.0)
    predicted = PACK.energy_j / HOVER_W
    assert t == pytest.approx(predicted, rel=0.02)  # the resistance's heat: 1 %


def _battery_message(**change):
    from pymavlink.dialects.v20 import common as mavlink
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    fields = {"id": 0, "battery_function": mavlink.MAV_BATTERY_FUNCTION_ALL,
              "type": mavlink.MAV_BATTERY_TYPE_LIPO, "temperature": 32767,
              "voltages": [4100, 4100, 4100] + [65535] * 7, "current_battery": 350,
              "current_consumed": 120, "energy_consumed": 50, "battery_remaining": 80}
    fields.update(change)
    packet = mav.battery_status_encode(**fields).pack(mav)
    return mavlink.MAVLink(None).parse_buffer(packet)[0]


@pytest.mark.parametrize("change, expected", [
    ({}, "valid"),
    ({"current_battery": -1, "current_consumed": -1, "battery_remaining": -1}, "valid"),
    ({"voltages": [5000, 0, 4200] + [65535] * 7}, "valid"),          # the bounds themselves
    ({"voltages": [65535] * 10}, "a value out of range"),            # no cell at all
    ({"voltages": [5001, 4100, 4100] + [65535] * 7}, "a value out of range"),
    ({"current_battery": 30_001}, "a value out of range"),
    ({"current_battery": -2}, "a value out of range"),
    ({"current_battery": 30_000}, "valid"),
    ({"battery_remaining": 101}, "a value out of range"),
    ({"current_consumed": -2}, "a value out of range"),
    ({"type": 200}, "enum value out of range"),
    ({"battery_function": 9}, "enum value out of range"),
])
def test_a_battery_status_is_checked_before_use(change, expected):
    from link.hil import PROBLEMS, problem
    assert PROBLEMS[problem(_battery_message(**change))] == expected


def test_the_plants_battery_status_reads_back_in_si_units():
    from pymavlink.dialects.v20 import common as mavlink
    from link.hil import VALID, problem
    from link.hil_battery import battery_status, power_reading
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    packet = battery_status(mav, 3, 11.61, 3.456, 0.5432, 81234.0, 0.634).pack(mav)
    msg = mavlink.MAVLink(None).parse_buffer(packet)[0]
    assert problem(msg) == VALID
    reading = power_reading(msg)
    assert reading.voltage_v == pytest.approx(11.61, abs=0.002) and reading.cells == 3
    assert reading.current_a == pytest.approx(3.46) and reading.remaining == pytest.approx(0.63)
    assert reading.consumed_ah == pytest.approx(0.543) and reading.consumed_j == pytest.approx(81200)


def test_the_plant_and_the_autopilot_agree_on_the_simulator_parameters():
    """The autopilot forwards SIM_BAT_* only when they change: both sides start alike."""
    from autopilot.gcs.parameters import SETTINGS, SIMULATOR_PARAMETERS
    from plant.battery_link import SIM_PARAMETERS
    specs = {s.name: s for s in SETTINGS}
    assert set(SIMULATOR_PARAMETERS) == set(SIM_PARAMETERS)
    for name, (default, lo, hi) in SIM_PARAMETERS.items():
        assert (specs[name].default, specs[name].minimum, specs[name].maximum) == (default, lo, hi)


def test_a_full_pack_leaves_the_vehicle_able_to_descend_and_an_empty_one_to_climb():
    """The motors' idle speed (PWM at its minimum) at a full pack's voltage carries less than
    the weight, and their top speed at an empty pack's under the hover load more than twice it."""
    motor, weight = AIRFRAME.motor, AIRFRAME.mass_kg * AIRFRAME.gravity_m_s2
    full, _ = working_point(PACK, 1.0, PACK.avionics_power_w)
    empty, _ = working_point(PACK, 0.0, HOVER_W)
    idle = motor.speed_min_rad_s * full / PACK.motor_identified_voltage_v
    top = motor.speed_max_rad_s * empty / PACK.motor_identified_voltage_v
    assert 4 * AIRFRAME.thrust_coeff_n_s2 * idle ** 2 < weight
    assert 4 * AIRFRAME.thrust_coeff_n_s2 * top ** 2 > 2 * weight
