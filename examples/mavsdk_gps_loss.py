"""Turn the GPS off in a hover with MAVSDK's Failure plugin and watch the vehicle land on what
it still knows.

    quadsitl sitl --speed 4 &             # flies its EKF on simulated sensors by default
    python examples/mavsdk_gps_loss.py

The vehicle refuses failure injection until SYS_FAILURE_EN is 1 (as PX4 does); the script shows
the refusal, sets the parameter, takes off to 5 m, turns the GPS off, waits for the vehicle to
report its local position invalid, and prints what it said (STATUSTEXT) and that it landed and
disarmed.
"""

from __future__ import annotations

import argparse
import asyncio

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.failure import FailureAsync, FailureError, FailureType, FailureUnit
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import LandedState, TelemetryAsync

from mavsdk_flight import take_off, wait_for


async def collect_texts(telemetry, texts: list[str]) -> None:
    """Append every STATUSTEXT the vehicle sends to ``texts``."""
    async for status in telemetry.subscribe_status_text():
        texts.append(status.text)


async def fly(port: int, altitude_m: float) -> None:
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await sdk.add_any_connection(f"udpin://0.0.0.0:{port}")
    system = await sdk.first_autopilot(30.0)
    telemetry, action, param = TelemetryAsync(system), ActionAsync(system), ParamAsync(system)
    texts: list[str] = []
    listener = asyncio.ensure_future(collect_texts(telemetry, texts))
    print("health all ok:", await wait_for(telemetry.health_all_ok, bool, 60.0))

    failure = FailureAsync(system)
    try:
        await failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
        print("refused while SYS_FAILURE_EN is 0: False")
    except FailureError as exc:
        print(f"refused while SYS_FAILURE_EN is 0: True ({exc.result.name})")
    await param.set_param_int("SYS_FAILURE_EN", 1)

    await take_off(action, telemetry, altitude_m)

    failure = FailureAsync(system)  # created after the parameter was set
    await failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
    health = await wait_for(telemetry.health, lambda h: not h.is_local_position_ok, 60.0)
    print(f"gps off: local position ok {health.is_local_position_ok}")

    armed = await wait_for(telemetry.armed, lambda armed: not armed, 120.0)
    state = await wait_for(telemetry.landed_state, lambda s: s == LandedState.ON_GROUND, 10.0)
    print(f"landed and disarmed: {not armed} | landed state: {getattr(state, 'name', state)}")
    loop = asyncio.get_running_loop()
    deadline = loop.time() + 10.0
    while not any(t.startswith("Disarmed") for t in texts) and loop.time() < deadline:
        await asyncio.sleep(0.05)  # the disarm's text, sent with the disarm
    listener.cancel()
    print("said:", " | ".join(texts))
    sdk.destroy()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=14540, help="UDP port MAVSDK listens on")
    parser.add_argument("--altitude", type=float, default=5.0, help="take-off altitude, m")
    args = parser.parse_args()
    asyncio.run(fly(args.port, args.altitude))


if __name__ == "__main__":
    main()
