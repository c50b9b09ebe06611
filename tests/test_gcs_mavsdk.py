"""The autopilot flown by MAVSDK-Python 4.x (the native binding from PyPI), unchanged.

Real processes over real UDP: a plant (paced lockstep) and an autopilot in ground-station mode;
MAVSDK listens on the API/offboard port like it listens on 14540 for PX4 SITL. One flight:
connect, health all ok, the plant's pack in MAVSDK's battery telemetry, a gain parameter read
and written, arm, take off to 2 m
(``set_takeoff_altitude`` writes MIS_TAKEOFF_ALT), offboard go-to a local NED point, a small
mission uploaded and flown, land, disarmed and on the ground.
"""

import asyncio
import math
import time

import pytest

try:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
    from mavsdk.asyncio.plugins.offboard import OffboardAsync, PositionNedYaw
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.asyncio.plugins.telemetry import FlightMode, LandedState, TelemetryAsync
except ImportError as exc:  # the skip says exactly why
    pytest.skip(f"MAVSDK-Python 4.x is not importable ({exc}); install it with "
                "'pip install \"mavsdk>=4.0\"'", allow_module_level=True)

from gcs_helpers import Vehicle
from link.geo import Home, ned_to_geodetic
from plant.airframe import load_airframe
from plant.power.battery import working_point

PACE = 3.0
pytestmark = pytest.mark.timeout(120)


async def until(probe, condition, timeout_s: float, every_s: float = 0.05):
    """Poll ``await probe()`` until ``condition(value)``; returns the last value (asserts in time)."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = await probe()
        if condition(value) or time.monotonic() > deadline:
            return value
        await asyncio.sleep(every_s)


async def fly(vehicle: Vehicle) -> dict:
    """The whole MAVSDK flight; returns what was measured along the way."""
    out = {}
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{vehicle.api_port}")
        system = await sdk.first_autopilot(15.0)
        assert system is not None, "MAVSDK found no autopilot"
        tel, action = TelemetryAsync(system), ActionAsync(system)
        offboard, param, mission = OffboardAsync(system), ParamAsync(system), MissionAsync(system)

        out["health_all_ok"] = await until(tel.health_all_ok, bool, 10.0)
        out["battery"] = await until(tel.battery, lambda b: b.remaining_percent > 0, 5.0)
        out["landed_before"] = await until(tel.landed_state, lambda s: s == LandedState.ON_GROUND, 3.0)

        out["kp_read"] = await param.get_param_float("PD_ROLL_KP")
        await param.set_param_float("PD_ROLL_KP", 95.5)
        out["kp_written"] = await param.get_param_float("PD_ROLL_KP")
        await param.set_param_float("PD_ROLL_KP", 100.0)
        out["controller"] = await param.get_param_int("AP_CONTROLLER")

        await action.set_takeoff_altitude(2.0)
        out["takeoff_alt_param"] = await param.get_param_float("MIS_TAKEOFF_ALT")
        await action.arm()
        out["armed"] = await until(tel.armed, bool, 3.0)
        await action.takeoff()
        await until(tel.position, lambda p: p.relative_altitude_m > 1.95, 15.0)
        await asyncio.sleep(1.5 / PACE)
        out["hover_alt"] = (await tel.position()).relative_altitude_m
        out["in_air"] = await until(tel.in_air, bool, 3.0)
        out["hold_mode"] = await until(tel.flight_mode, lambda m: m == FlightMode.HOLD, 3.0)

        target = (2.0, -1.5, -2.5)
        await offboard.set_position_ned(PositionNedYaw(*target, 0.0))
        await offboard.start()
        out["offboard_mode"] = await until(tel.flight_mode, lambda m: m == FlightMode.OFFBOARD, 3.0)

        def near(pv):
            p = pv.position
            return math.dist((p.north_m, p.east_m, p.down_m), target) < 0.15
        pv = await until(tel.position_velocity_ned, near, 15.0)
        out["offboard_error"] = math.dist((pv.position.north_m, pv.position.east_m, pv.position.down_m), target)
        await offboard.stop()
        out["after_offboard"] = await until(tel.flight_mode, lambda m: m == FlightMode.HOLD, 3.0)

        home = Home()
        points = [(0.0, 2.5, 2.0), (-1.0, 0.0, 2.5)]  # north, east, height above home (m)
        items = []
        for n, e, h in points:
            lat, lon, _ = ned_to_geodetic(n, e, 0.0, home)
            items.append(MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=h,
                                     speed_m_s=2.0, is_fly_through=False, acceptance_radius_m=0.3,
                                     vehicle_action=MissionItem.VehicleAction.NONE))
        await mission.upload_mission(MissionPlan(items))
        await mission.start_mission()
        out["mission_mode"] = await until(tel.flight_mode, lambda m: m == FlightMode.MISSION, 3.0)
        out["mission_finished"] = await until(mission.is_mission_finished, bool, 20.0)
        out["mission_progress"] = await mission.mission_progress()
        pv = await tel.position_velocity_ned()
        out["mission_end_error"] = math.dist((pv.position.north_m, pv.position.east_m, pv.position.down_m),
                                             (points[-1][0], points[-1][1], -points[-1][2]))

        await action.land()
        out["disarmed"] = not await until(tel.armed, lambda a: not a, 20.0)
        out["landed_after"] = await until(tel.landed_state, lambda s: s == LandedState.ON_GROUND, 3.0)
        out["in_air_after"] = await tel.in_air()
        out["final_alt"] = (await tel.position()).relative_altitude_m
    finally:
        sdk.destroy()
    return out


def test_mavsdk_flies_the_vehicle():
    with Vehicle(pace=PACE, plant_args=["--battery", "pack", "--battery-start-pct", "80"]) as vehicle:
        try:
            out = asyncio.run(asyncio.wait_for(fly(vehicle), 90.0))
        except Exception as exc:
            raise AssertionError(f"{exc!r}\n{vehicle.output()}") from exc
    assert out["health_all_ok"] is True
    # the plant's pack through BATTERY_STATUS: 80 % and its voltage under the avionics' load
    volts, _ = working_point(load_airframe().battery, 0.8, load_airframe().battery.avionics_power_w)
    assert out["battery"].remaining_percent == pytest.approx(80.0, abs=0.5)
    assert out["battery"].voltage_v == pytest.approx(volts, abs=0.01)
    assert out["landed_before"] == LandedState.ON_GROUND
    assert out["kp_read"] == pytest.approx(100.0)
    assert out["kp_written"] == pytest.approx(95.5)
    assert out["controller"] == 0
    assert out["takeoff_alt_param"] == pytest.approx(2.0)
    assert out["armed"] is True
    assert abs(out["hover_alt"] - 2.0) < 0.2, out
    assert out["in_air"] is True
    assert out["hold_mode"] == FlightMode.HOLD
    assert out["offboard_mode"] == FlightMode.OFFBOARD
    assert out["offboard_error"] < 0.15
    assert out["after_offboard"] == FlightMode.HOLD
    assert out["mission_mode"] == FlightMode.MISSION
    assert out["mission_finished"] is True
    assert (out["mission_progress"].current, out["mission_progress"].total) == (2, 2)
    assert out["mission_end_error"] < 0.5
    assert out["disarmed"] is True
    assert out["landed_after"] == LandedState.ON_GROUND and out["in_air_after"] is False
    assert abs(out["final_alt"]) < 0.1
