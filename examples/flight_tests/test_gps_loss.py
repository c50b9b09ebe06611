"""GPS off in a hover: the filter loses its position and the vehicle lands on its height."""


def test_gps_loss_in_a_hover_lands_the_vehicle(sitl_vehicle):
    vehicle = sitl_vehicle
    vehicle.wait_armable()
    vehicle.arm()
    vehicle.takeoff(3.0)
    vehicle.wait_altitude(2.8, 3.2, hold_s=1)
    vehicle.inject("gps", "off")
    with vehicle.never(lambda s: s.truth.tilt_deg > 20, "tilt above 20 deg"):
        vehicle.wait_statustext("(?i)position")  # the vehicle says it lost its position
        vehicle.wait_landed(timeout_s=60)
    vehicle.wait_disarmed(timeout_s=10)
