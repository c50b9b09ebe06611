"""Fly the SITL vehicle from a MAVSDK-Python 4.x script: arm, take off, go to a point, land.

    quadsitl plant --pace 1 &
    quadsitl autopilot --plant 127.0.0.1:4560 --gains pd-esc &
    python examples/mavsdk_flight.py            # MAVSDK listens on udp 14540, like for PX4 SITL

Prints what the vehicle reports at each stage.
"""

from __future__ import annotations

import argparse
import asyncio

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync, PositionNedYaw
from mavsdk.asyncio.plugins.telemetry import LandedState, TelemetryAsync


async def wait_for(probe, condition, timeout_s: float):
    """Poll ``await probe()`` until ``condition`` holds (or the timeout); returns the value."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    while True:
        value = await probe()
        if condition(value) or loop.time() > deadline:
            return value
        await asyncio.sleep(0.1)


async def fly(port: int, altitude_m: float, north_m: float, east_m: float) -> None:
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
    system = await sdk.first_autopilot(15.0)
    telemetry, action, offboard = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)
    print("health all ok:", await wait_for(telemetry.health_all_ok, bool, 10.0))

    await action.set_takeoff_altitude(altitude_m)
    await action.arm()
    await action.takeoff()
    position = await wait_for(telemetry.position,
                              lambda p: p.relative_altitude_m > altitude_m - 0.1, 30.0)
    print(f"took off: relative altitude {position.relative_altitude_m:.2f} m")

    await offboard.set_position_ned(PositionNedYaw(north_m, east_m, -altitude_m, 0.0))
    await offboard.start()
    ned = await wait_for(telemetry.position_velocity_ned,
                         lambda pv: abs(pv.position.north_m - north_m) < 0.2
                         and abs(pv.position.east_m - east_m) < 0.2, 30.0)
    print(f"offboard: at north {ned.position.north_m:.2f} m, east {ned.position.east_m:.2f} m")
    await offboard.stop()

    await action.land()
    armed = await wait_for(telemetry.armed, lambda armed: not armed, 40.0)
    state = await wait_for(telemetry.landed_state, lambda s: s == LandedState.ON_GROUND, 5.0)
    print(f"landed and disarmed: {not armed} | landed state: {getattr(state, 'name', state)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=14540, help="UDP port MAVSDK listens on")
    parser.add_argument("--altitude", type=float, default=2.0, help="take-off altitude, m")
    parser.add_argument("--north", type=float, default=2.0, help="offboard target north, m")
    parser.add_argument("--east", type=float, default=-1.0, help="offboard target east, m")
    args = parser.parse_args()
    asyncio.run(fly(args.port, args.altitude, args.north, args.east))


if __name__ == "__main__":
    main()
