"""An offboard move: a setpoint streamed from the test, held within 10 cm."""

import numpy as np


def test_offboard_move_reaches_and_holds_its_setpoint(sitl_vehicle):
    vehicle = sitl_vehicle
    vehicle.wait_armable()
    vehicle.arm()
    vehicle.takeoff(3.0)
    vehicle.wait_altitude(2.9, 3.1, hold_s=1)
    vehicle.offboard(4.0, -2.0, -3.0)
    vehicle.wait_mode("OFFBOARD")
    vehicle.wait_position(4.0, -2.0, -3.0, radius_m=0.1, hold_s=3, timeout_s=20)
    error = np.linalg.norm(vehicle.truth().position_ned - [4.0, -2.0, -3.0])
    assert error < 0.15  # the truth too, not only what the vehicle believes
    vehicle.offboard_stop()
    vehicle.wait_mode("LOITER", timeout_s=5)  # setpoints lost: PX4's hold
