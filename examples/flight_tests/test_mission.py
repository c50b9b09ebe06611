"""A mission: a 5 m square at 3 m, every corner reached, back home and landed."""

SQUARE = [(5.0, 0.0, 3.0), (5.0, 5.0, 3.0), (0.0, 5.0, 3.0), (0.0, 0.0, 3.0)]


def test_flies_a_square_mission_and_lands_at_home(sitl_vehicle):
    vehicle = sitl_vehicle
    vehicle.upload_mission(SQUARE)
    vehicle.wait_armable()
    vehicle.arm()
    vehicle.start_mission()
    for seq, (north, east, height) in enumerate(SQUARE):
        vehicle.wait_reached(seq, timeout_s=40)
        vehicle.wait_position(north, east, -height, radius_m=1.0)
    vehicle.land()
    vehicle.wait_landed(timeout_s=30)
    assert abs(vehicle.truth().position_ned[:2]).max() < 1.0
