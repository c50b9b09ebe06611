"""A parameter changed for one move only: half the default speed (2 m/s), then restored."""

import numpy as np


def test_a_slower_speed_limit_holds_inside_its_block_only(sitl_vehicle):
    vehicle = sitl_vehicle
    vehicle.wait_armable()
    vehicle.arm()
    vehicle.takeoff(3.0)
    vehicle.wait_altitude(2.9, 3.1)
    with vehicle.params(MPC_XY_VEL_MAX=1.0) as before:
        vehicle.goto(10.0, 0.0, -3.0)
        # the commanded point keeps to 1 m/s; the vehicle tracks it within 20 %
        with vehicle.never(lambda s: np.hypot(*s.truth.velocity_ned[:2]) > 1.2, "above 1.2 m/s"):
            vehicle.wait_position(10.0, 0.0, -3.0, radius_m=0.3, timeout_s=30)
    assert vehicle.gcs.get_param("MPC_XY_VEL_MAX") == before["MPC_XY_VEL_MAX"]
