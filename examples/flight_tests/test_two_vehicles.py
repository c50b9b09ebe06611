"""Two vehicles on one simulated clock, each on its own ports and system id."""

import pytest


@pytest.mark.sitl(count=2)
def test_two_vehicles_take_off_side_by_side(sitl_vehicles):
    first, second = sitl_vehicles
    assert first.config.system_id != second.config.system_id
    for vehicle, height in ((first, 3.0), (second, 6.0)):
        vehicle.wait_armable()
        vehicle.arm()
        vehicle.takeoff(height)
    second.wait_altitude(5.8, 6.2)  # the first flies on meanwhile
    assert 2.8 < first.snapshot.height_m < 3.2
