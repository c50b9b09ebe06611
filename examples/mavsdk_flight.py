"""Fly the SITL vehicle from a MAVSDK-Python 4.x script: arm, take off, an offboard move, a
mission, land.

    quadsitl sitl &                      # one vehicle; MAVSDK on udp 14540, like PX4 SITL
    python examples/mavsdk_flight.py

Prints what the vehicle reports at each stage: the offboard move's overshoot past the target
and how closely it then holds it, the mission's progress, the landing.
"""

from __future__ import annotations

import argparse
import asyncio
import math

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.offboard import OffboardAsync, PositionNedYaw
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import LandedState, TelemetryAsync

EARTH_RADIUS_M = 6_371_000.0


async def wait_for(probe, condition, timeout_s: float):
    """Poll ``await probe()`` until ``condition`` holds (or the timeout); returns the value."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    while True:
        value = await probe()
        if condition(value) or loop.time() > deadline:
            return value
        await asyncio.sleep(0.05)


async def watch_arrival(telemetry, start, target, hold_s: float, timeout_s: float):
    """Follow the vehicle toward ``target`` (north, east, down m) from ``start`` (north, east):
    (overshoot past the target along the line from ``start``, m; the largest distance from it
    from 1 s after first coming within 0.1 m until ``hold_s`` after that, m; the time to come
    within 0.1 m, s; NaN if it never did)."""
    line = (target[0] - start[0], target[1] - start[1])
    length = math.hypot(*line)
    loop = asyncio.get_running_loop()
    began = loop.time()
    overshoot, arrived, held = -length, None, 0.0
    while loop.time() - began < timeout_s and (arrived is None or loop.time() - arrived < hold_s):
        p = (await telemetry.position_velocity_ned()).position
        along = ((p.north_m - start[0]) * line[0] + (p.east_m - start[1]) * line[1]) / length
        overshoot = max(overshoot, along - length)
        error = math.dist((p.north_m, p.east_m, p.down_m), target)
        if arrived is None and error <= 0.1:
            arrived = loop.time()
        if arrived is not None and loop.time() - arrived >= 1.0:
            held = max(held, error)
        await asyncio.sleep(0.05)
    return overshoot, held, (math.nan if arrived is None else arrived - began)


async def take_off(action, telemetry, altitude_m: float) -> None:
    """Arm and take off to ``altitude_m`` above home; returns once in the air there."""
    await action.set_takeoff_altitude(altitude_m)
    await action.arm()
    await action.takeoff()
    position = await wait_for(telemetry.position,
                              lambda p: p.relative_altitude_m > altitude_m - 0.1, 60.0)
    print(f"took off: relative altitude {position.relative_altitude_m:.2f} m")
    await wait_for(telemetry.landed_state, lambda s: s == LandedState.IN_AIR, 10.0)


def waypoint(home, north_m: float, east_m: float, height_m: float) -> MissionItem:
    """A mission item at ``north_m``, ``east_m`` of home, ``height_m`` above it."""
    lat = home.latitude_deg + math.degrees(north_m / EARTH_RADIUS_M)
    lon = home.longitude_deg + math.degrees(
        east_m / (EARTH_RADIUS_M * math.cos(math.radians(home.latitude_deg))))
    return MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=height_m,
                       speed_m_s=2.0, is_fly_through=False, acceptance_radius_m=0.2,
                       vehicle_action=MissionItem.VehicleAction.NONE)


async def fly(port: int, altitude_m: float, north_m: float, east_m: float, hold_s: float,
              controller: int | None) -> None:
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await sdk.add_any_connection(f"udpin://0.0.0.0:{port}")
    system = await sdk.first_autopilot(30.0)
    telemetry, action = TelemetryAsync(system), ActionAsync(system)
    offboard, mission = OffboardAsync(system), MissionAsync(system)
    print("health all ok:", await wait_for(telemetry.health_all_ok, bool, 20.0))
    home = await telemetry.home()
    print(f"home: latitude {home.latitude_deg:.7f} deg, longitude {home.longitude_deg:.7f} deg")
    param = ParamAsync(system)
    if controller is not None:  # the parameter that swaps the inner loops (0 PD, 1 SMC, 2 BSC)
        await param.set_param_int("AP_CONTROLLER", controller)
    print(f"controller: AP_CONTROLLER {await param.get_param_int('AP_CONTROLLER')}")

    await take_off(action, telemetry, altitude_m)

    start = (await telemetry.position_velocity_ned()).position
    await offboard.set_position_ned(PositionNedYaw(north_m, east_m, -altitude_m, 0.0))
    await offboard.start()
    overshoot, held, arrival = await watch_arrival(
        telemetry, (start.north_m, start.east_m), (north_m, east_m, -altitude_m), hold_s, 60.0)
    await offboard.stop()
    print(f"offboard to north {north_m:g} m, east {east_m:g} m: within 0.1 m after "
          f"{arrival:.1f} s, overshoot {overshoot:.3f} m, then held within {held:.3f} m")

    # over home, then 2 m south and 2 m east of it, 1 m higher; the last leg is watched
    await mission.upload_mission(MissionPlan([waypoint(home, 0.0, 0.0, altitude_m),
                                              waypoint(home, -2.0, 2.0, altitude_m + 1.0)]))
    await mission.start_mission()
    await wait_for(mission.mission_progress, lambda p: p.current >= 1, 60.0)
    overshoot, held, _ = await watch_arrival(telemetry, (0.0, 0.0), (-2.0, 2.0, -altitude_m - 1.0),
                                             hold_s, 60.0)
    finished = await wait_for(mission.is_mission_finished, bool, 10.0)
    progress = await mission.mission_progress()
    print(f"mission finished: {finished} ({progress.current} of {progress.total} items); last "
          f"waypoint: overshoot {overshoot:.3f} m, then held within {held:.3f} m")

    await action.land()
    armed = await wait_for(telemetry.armed, lambda armed: not armed, 60.0)
    state = await wait_for(telemetry.landed_state, lambda s: s == LandedState.ON_GROUND, 10.0)
    print(f"landed and disarmed: {not armed} | landed state: {getattr(state, 'name', state)}")
    sdk.destroy()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=14540, help="UDP port MAVSDK listens on")
    parser.add_argument("--altitude", type=float, default=2.0, help="take-off altitude, m")
    parser.add_argument("--north", type=float, default=5.0, help="offboard target north, m")
    parser.add_argument("--east", type=float, default=3.0, help="offboard target east, m")
    parser.add_argument("--hold-s", type=float, default=3.0,
                        help="how long to watch the hold after each arrival (wall clock, > 1 s)")
    parser.add_argument("--controller", type=int, choices=(0, 1, 2),
                        help="set AP_CONTROLLER first: 0 PD, 1 SMC, 2 BSC (default: keep)")
    args = parser.parse_args()
    asyncio.run(fly(args.port, args.altitude, args.north, args.east, args.hold_s,
                    args.controller))


if __name__ == "__main__":
    main()
