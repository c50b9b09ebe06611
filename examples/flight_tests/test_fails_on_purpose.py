"""A flight test that fails on purpose, to show what a failure leaves behind: run it with
``pytest -m fails_on_purpose examples/flight_tests`` and read the report's "sitl artifacts"."""

import pytest


@pytest.mark.fails_on_purpose
def test_waits_for_a_height_the_takeoff_never_reaches(sitl_vehicle):
    vehicle = sitl_vehicle
    vehicle.wait_armable()
    vehicle.arm()
    vehicle.takeoff(3.0)
    vehicle.wait_altitude(9.0, 10.0, timeout_s=10)  # expires: the tlog, CSV and plot are kept
