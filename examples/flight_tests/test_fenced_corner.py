"""A 20 m square mission through a fence that forbids one corner: the vehicle holds at the
fence (GF_ACTION 2) and never goes more than 1 m into the forbidden zone."""

import numpy as np

SQUARE = [(20.0, 0.0, 3.0), (20.0, 20.0, 3.0), (0.0, 20.0, 3.0), (0.0, 0.0, 3.0)]
CORNER = [(14.0, 14.0), (26.0, 14.0), (26.0, 26.0), (14.0, 26.0)]  # around (20, 20)


def depth_into_corner_m(north: float, east: float) -> float:
    """How far (m) a point lies inside the forbidden square (0 outside it)."""
    return max(0.0, min(north - 14.0, 26.0 - north, east - 14.0, 26.0 - east))


def test_a_fenced_corner_stops_the_mission_at_the_fence(sitl_vehicle):
    vehicle = sitl_vehicle
    vehicle.upload_fence(polygons=[(False, CORNER)])
    vehicle.upload_mission(SQUARE)
    with vehicle.params(GF_ACTION=2):
        vehicle.wait_armable()
        vehicle.arm()
        vehicle.start_mission()
        vehicle.wait_reached(0, timeout_s=40)
        with vehicle.never(lambda s: depth_into_corner_m(*s.truth.position_ned[:2]) > 1.0,
                           "more than 1 m into the fenced corner"):
            vehicle.wait_statustext("Geofence breached: inside an exclusion fence", timeout_s=30)
            held = vehicle.wait_mode("LOITER", timeout_s=0.1)
            stopped = vehicle.wait_until(lambda s: np.hypot(*s.truth.velocity_ned[:2]) < 0.1,
                                         "stopped", timeout_s=15)
            vehicle.run_for(5.0)
    # it was flying the second leg, north 20 m, east toward the corner
    assert abs(held.truth.position_ned[0] - 20.0) < 1.0 and held.truth.position_ned[1] < 14.0
    assert 12.0 < stopped.truth.position_ned[1] < 15.0
