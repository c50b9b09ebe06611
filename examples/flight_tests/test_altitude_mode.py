"""ALTCTL by sticks: the pitch stick tilts the vehicle (MPC_MAN_TILT_MAX at full stick) and
it accelerates without a position hold, the centred throttle holds the height; and the
plugin's battery fault: a pack set low mid-flight is said at once."""

import numpy as np


def test_altitude_mode_flies_the_tilt_and_holds_the_height(sitl_vehicle):
    vehicle = sitl_vehicle
    vehicle.wait_armable()
    vehicle.arm()
    vehicle.takeoff(3.0)
    vehicle.wait_altitude(2.8, 3.2, hold_s=1)
    vehicle.sticks()
    vehicle.set_mode("ALTCTL")
    vehicle.run_for(1.0)
    vehicle.sticks(pitch=0.5)            # half stick forward
    with vehicle.never(lambda s: abs(s.true_height_m - 3.0) > 0.5, "the height lost"):
        tilted = vehicle.run_for(3.0)
    w, x, y, z = tilted.truth.quaternion
    pitch = np.degrees(np.arcsin(2.0 * (w * y - z * x)))  # ZYX Euler, FRD: nose down < 0
    # deadzone 0.1, expo 0.6: (0.5 - 0.1) / 0.9 = 0.444 -> 0.4 * 0.444 + 0.6 * 0.0878 = 0.2305
    assert abs(pitch - (-0.2305 * 20.0)) < 1.0
    assert tilted.truth.velocity_ned[0] > 1.0  # accelerating north, no position hold
    vehicle.set_battery(charge_pct=10.0)
    vehicle.wait_statustext("Low battery level", timeout_s=1)
    vehicle.sticks()
    vehicle.set_mode("POSCTL")
    vehicle.land()
    vehicle.wait_landed(timeout_s=40)
