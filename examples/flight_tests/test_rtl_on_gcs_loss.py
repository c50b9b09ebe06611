"""Ground-station loss in the air: the vehicle returns home and lands (NAV_GCS_ACT 3)."""


def test_losing_the_ground_station_returns_home(sitl_vehicle):
    vehicle = sitl_vehicle
    with vehicle.params(NAV_GCS_ACT=3, COM_DL_LOSS_T=1.0):
        vehicle.wait_armable()
        vehicle.arm()
        vehicle.takeoff(3.0)
        vehicle.wait_altitude(2.8, 3.2)
        vehicle.goto(5.0, 0.0, -3.0)
        vehicle.wait_position(5.0, 0.0, -3.0, radius_m=0.5)
        with vehicle.silent():  # no more HEARTBEATs from the test's ground station
            vehicle.wait_mode("RTL", timeout_s=120)
            vehicle.wait_landed(timeout_s=60)
    assert abs(vehicle.truth().position_ned[:2]).max() < 1.0  # landed at home
