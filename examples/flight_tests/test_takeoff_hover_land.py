"""Take off, hover, land: the first flight test (pytest examples/flight_tests)."""


def test_takes_off_hovers_and_lands(sitl_vehicle):
    vehicle = sitl_vehicle
    vehicle.wait_armable()
    vehicle.arm()
    vehicle.takeoff(3.0)
    with vehicle.never(lambda s: s.truth.tilt_deg > 35, "tilt above 35 deg"):
        vehicle.wait_altitude(2.8, 3.2, hold_s=2)
        vehicle.land()
        vehicle.wait_landed(timeout_s=30)
    vehicle.wait_disarmed(timeout_s=5)
    assert abs(vehicle.truth().position_ned[:2]).max() < 0.5  # landed where it took off
