"""The plant's pack as a ground station sees it (pymavlink, real processes over UDP):
SYS_STATUS and BATTERY_STATUS from the plant's equivalent circuit, SIM_BAT_* forwarded to the
plant, arming refused at the critical level, and no battery reported on an ideal supply."""

import struct

import pytest

from gcs_helpers import Vehicle, command_long, connect, mavlink, position, recv
from plant.airframe import load_airframe
from plant.power.battery import working_point

pytestmark = pytest.mark.timeout(120)
PACK = load_airframe().battery


def set_param(conn, name: str, value: float, integer: bool = False):
    raw = struct.unpack("<f", struct.pack("<i", int(value)))[0] if integer else value
    ptype = mavlink.MAV_PARAM_TYPE_INT32 if integer else mavlink.MAV_PARAM_TYPE_REAL32
    conn.mav.param_set_send(conn.target_system, conn.target_component, name.encode(), raw, ptype)
    return recv(conn, "PARAM_VALUE", 2.0, lambda m: m.param_id == name)


def test_the_pack_is_reported_and_refuses_arming_when_critical():
    with Vehicle(pace=3.0, actuator="esc",
                 plant_args=["--battery", "pack", "--battery-start-pct", "40"]) as vehicle:
        conn = connect(vehicle.gcs_port, vehicle)
        try:
            assert position(conn, 10.0) is not None, vehicle.output()
            status = recv(conn, "SYS_STATUS", 3.0, lambda m: m.battery_remaining >= 0)
            battery = mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
            assert status.onboard_control_sensors_present & battery
            assert status.onboard_control_sensors_health & battery
            # on the ground the avionics alone load the pack: 40 % and its sag, to the mV
            volts, amps = working_point(PACK, 0.4, PACK.avionics_power_w)
            assert status.battery_remaining == 40
            assert status.voltage_battery == pytest.approx(volts * 1000, abs=3)
            assert status.current_battery == pytest.approx(amps * 100, abs=1)
            report = recv(conn, "BATTERY_STATUS", 3.0)
            assert report.voltages[:3] == [round(volts / 3 * 1000)] * 3
            assert report.voltages[3] == 65535 and report.battery_remaining == 40
            assert report.charge_state == mavlink.MAV_BATTERY_CHARGE_STATE_OK
            # the critical level above the charge: reported, and arming refused
            set_param(conn, "BAT_LOW_THR", 0.5)
            assert set_param(conn, "BAT_CRIT_THR", 0.5).param_value == 0.5
            text = recv(conn, "STATUSTEXT", 5.0, lambda m: "Critical battery" in m.text)
            assert text.severity == mavlink.MAV_SEVERITY_CRITICAL
            ack = command_long(conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            assert ack.result == mavlink.MAV_RESULT_DENIED
            refusal = recv(conn, "STATUSTEXT", 3.0, lambda m: "Arming denied" in m.text)
            assert "battery level critical" in refusal.text
            assert recv(conn, "BATTERY_STATUS", 3.0, lambda m: m.charge_state
                        == mavlink.MAV_BATTERY_CHARGE_STATE_CRITICAL) is not None
            # SIM_BAT_MIN_PCT reaches the plant: the pack is put at least at that charge
            set_param(conn, "SIM_BAT_MIN_PCT", 70.0)
            assert recv(conn, "SYS_STATUS", 5.0, lambda m: m.battery_remaining == 70) is not None
        finally:
            conn.close()


def test_an_ideal_supply_reports_no_battery():
    with Vehicle(pace=3.0, actuator="esc") as vehicle:
        conn = connect(vehicle.gcs_port, vehicle)
        try:
            assert position(conn, 10.0) is not None, vehicle.output()
            status = recv(conn, "SYS_STATUS", 3.0)
            assert not status.onboard_control_sensors_present & mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
            assert (status.voltage_battery, status.current_battery,
                    status.battery_remaining) == (65535, -1, -1)
            # BATTERY_STATUS streams at 1 Hz where there is a pack: none in 3 s of the vehicle's
            assert recv(conn, "BATTERY_STATUS", 3.0, vehicle_clock=True) is None
        finally:
            conn.close()
