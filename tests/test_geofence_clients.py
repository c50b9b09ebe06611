"""A geofence uploaded and read back by the real clients (MAVSDK-Python's Geofence plugin,
pymavlink), through the vehicle's mission protocol over UDP; and the same fence seen alike."""

import asyncio

import pytest

try:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.geofence import (Circle, FenceType, GeofenceAsync, GeofenceData,
                                                 Point, Polygon)
except ImportError as exc:
    pytest.skip(f"MAVSDK-Python 4.x is not importable ({exc})", allow_module_level=True)

from gcs_helpers import Vehicle, connect, mavlink, position, recv
from link.geo import Home, ned_to_geodetic

pytestmark = pytest.mark.timeout(120)
CORNERS = [(14.0, 14.0), (26.0, 14.0), (26.0, 26.0), (14.0, 26.0)]


def geodetic(north, east):
    lat, lon, _ = ned_to_geodetic(north, east, 0.0, Home())
    return lat, lon


async def mavsdk_round_trip(port: int):
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await sdk.first_autopilot(15.0)
        fence = GeofenceAsync(system)
        polygon = Polygon([Point(*geodetic(*c)) for c in CORNERS], FenceType.EXCLUSION)
        circle = Circle(Point(*geodetic(5.0, 0.0)), 60.0, FenceType.INCLUSION)
        await fence.upload_geofence(GeofenceData([polygon], [circle]))
        return await fence.download_geofence()
    finally:
        del sdk


def test_mavsdk_uploads_a_fence_and_reads_the_same_back():
    with Vehicle(pace=3.0) as vehicle:
        back = asyncio.run(asyncio.wait_for(mavsdk_round_trip(vehicle.api_port), 60.0))
        [polygon], [circle] = back.polygons, back.circles
        assert polygon.fence_type == FenceType.EXCLUSION and circle.fence_type == FenceType.INCLUSION
        for point, corner in zip(polygon.points, CORNERS):
            lat, lon = geodetic(*corner)
            assert point.latitude_deg == pytest.approx(lat, abs=1e-7)
            assert point.longitude_deg == pytest.approx(lon, abs=1e-7)
        assert circle.radius == pytest.approx(60.0)
        # a second client reads the vehicle's fence: five items, the polygon's four first
        conn = connect(vehicle.gcs_port, vehicle)
        try:
            assert position(conn, 10.0) is not None, vehicle.output()
            conn.mav.mission_request_list_send(conn.target_system, conn.target_component,
                                               mavlink.MAV_MISSION_TYPE_FENCE)
            count = recv(conn, "MISSION_COUNT", 3.0,
                         lambda m: m.mission_type == mavlink.MAV_MISSION_TYPE_FENCE)
            assert count.count == 5
            commands = []
            for seq in range(5):
                conn.mav.mission_request_int_send(conn.target_system, conn.target_component, seq,
                                                  mavlink.MAV_MISSION_TYPE_FENCE)
                commands.append(recv(conn, "MISSION_ITEM_INT", 3.0,
                                     lambda m, s=seq: m.seq == s).command)
            assert commands == [mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION] * 4 + [
                mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION]
            status = recv(conn, "SYS_STATUS", 3.0)
            assert status.onboard_control_sensors_present & mavlink.MAV_SYS_STATUS_GEOFENCE
            assert status.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_GEOFENCE
        finally:
            conn.close()
