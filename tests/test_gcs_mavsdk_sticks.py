"""MAVSDK-Python's ManualControl plugin flies an 8 m square by sticks in POSCTL, as a pilot
would: toward each corner along one axis, full stick until 3 m short, then easing off to a
creep, centred (a brake and hold) within 0.15 m of the corner; it comes back to within 1 m
of its start. Then the sticks stop and the vehicle
runs NAV_RCL_ACT (return) after COM_RC_LOSS_T. Real processes over UDP, MAVSDK's own timing."""

import asyncio
import math
import time

import pytest

try:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.manual_control import ManualControlAsync
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync
except ImportError as exc:
    pytest.skip(f"MAVSDK-Python 4.x is not importable ({exc})", allow_module_level=True)

from gcs_helpers import Vehicle

PACE = 3.0
pytestmark = pytest.mark.timeout(150)


async def fly_square(port: int) -> dict:
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    out = {}
    try:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await sdk.first_autopilot(15.0)
        tel, action = TelemetryAsync(system), ActionAsync(system)
        manual, param = ManualControlAsync(system), ParamAsync(system)
        await param.set_param_int("NAV_RCL_ACT", 2)
        sticks = [0.0, 0.0, 0.5, 0.0]
        streaming = True
        sent = [0, 0.0]  # how many, and when the last one went (wall s)

        async def stream():  # a remote: 20 Hz while it is on
            while streaming:
                await manual.set_manual_control_input(*sticks)
                sent[0], sent[1] = sent[0] + 1, time.monotonic()
                await asyncio.sleep(0.05)

        async def ned():
            return (await tel.position_velocity_ned()).position

        async def speed():
            v = (await tel.position_velocity_ned()).velocity
            return math.hypot(v.north_m_s, v.east_m_s)

        while not await tel.health_all_ok():
            await asyncio.sleep(0.1)
        await action.set_takeoff_altitude(3.0)
        await action.arm()
        await action.takeoff()
        while (await tel.position()).relative_altitude_m < 2.9:
            await asyncio.sleep(0.05)
        remote = asyncio.create_task(stream())
        while sent[0] < 3:  # MAVSDK starts POSCTL only with the sticks already streaming
            await asyncio.sleep(0.01)
        await manual.start_position_control()
        while await tel.flight_mode() != FlightMode.POSCTL:
            await asyncio.sleep(0.05)
        while await speed() > 0.05:
            await asyncio.sleep(0.05)
        start = await ned()
        # a pilot's square: to each corner along one axis, the stick easing off as the corner
        # nears (full beyond 3 m), so the remote's latency costs little where it stops
        for axis, corner in ((0, 8.0), (1, 8.0), (0, 0.0), (1, 0.0)):  # north, east, back
            while True:
                p = await ned()
                remaining = corner - (p.north_m - start.north_m, p.east_m - start.east_m)[axis]
                if abs(remaining) < 0.15:
                    break
                # beyond the 0.1 deadzone to the end: a creep of 4.5 cm/s at 0.15
                stick = math.copysign(max(0.15, min(1.0, abs(remaining) / 3.0)), remaining)
                sticks[:2] = [stick, 0.0] if axis == 0 else [0.0, stick]
                await asyncio.sleep(0.02)
            sticks[:2] = [0.0, 0.0]
            while await speed() > 0.05:
                await asyncio.sleep(0.05)
        end = await ned()
        out["closure_m"] = math.hypot(end.north_m - start.north_m, end.east_m - start.east_m)
        out["height_change_m"] = abs(end.down_m - start.down_m)
        streaming = False
        await remote
        while await tel.flight_mode() != FlightMode.RETURN_TO_LAUNCH:
            await asyncio.sleep(0.02)
        out["rc_loss_wall_s"] = time.monotonic() - sent[1]  # from the last input
        return out
    finally:
        del sdk


def test_mavsdk_flies_a_square_by_sticks_and_a_lost_remote_returns():
    with Vehicle(pace=PACE) as vehicle:
        try:
            out = asyncio.run(asyncio.wait_for(fly_square(vehicle.api_port), 120.0))
        except Exception as exc:
            raise AssertionError(f"{exc!r}\n{vehicle.output()}") from exc
    assert out["closure_m"] < 1.0, out
    assert out["height_change_m"] < 0.3, out
    # COM_RC_LOSS_T (0.5 s) counts the lesser of the two clocks, at 3x the wall's: not before
    # 0.5 s after the last input (less the datagram's way to the vehicle)
    assert out["rc_loss_wall_s"] >= 0.5 - 0.01, out
