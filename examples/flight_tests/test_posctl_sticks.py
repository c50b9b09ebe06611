"""Flying by sticks in POSCTL (MANUAL_CONTROL, PX4's stick mapping): a square flown with the
pitch and roll sticks comes back to within 1 m of its start; centred sticks hold; sticks
that stop (a remote lost) run NAV_RCL_ACT after COM_RC_LOSS_T."""

import numpy as np

LEG_S = 6.0  # at full stick MPC_VEL_MANUAL (2 m/s): a square of about 10 m sides


def test_a_square_by_sticks_comes_back_and_a_lost_remote_returns(sitl_vehicle):
    vehicle = sitl_vehicle
    with vehicle.params(NAV_RCL_ACT=2, COM_RC_LOSS_T=0.5):
        vehicle.wait_armable()
        vehicle.arm()
        vehicle.takeoff(3.0)
        vehicle.wait_altitude(2.8, 3.2, hold_s=1)
        vehicle.sticks()                       # centred: POSCTL holds
        vehicle.set_mode("POSCTL")
        start = vehicle.run_for(2.0).truth.position_ned.copy()
        corners = []
        for pitch, roll in ((1, 0), (0, 1), (-1, 0), (0, -1)):  # north, east, south, west
            vehicle.sticks(pitch=pitch, roll=roll)
            vehicle.run_for(LEG_S)
            vehicle.sticks()
            corners.append(vehicle.wait_until(
                lambda s: np.hypot(*s.truth.velocity_ned[:2]) < 0.05, "stopped",
                timeout_s=10).truth.position_ned.copy())
        moved = np.array(corners) - start
        assert moved[0][0] > 8.0 and moved[1][1] > 8.0  # the sticks flew the legs
        assert np.hypot(*moved[3][:2]) < 1.0             # and the square closed
        assert abs(moved[3][2]) < 0.3                   # at the height it started
        held = vehicle.run_for(3.0).truth.position_ned
        assert np.hypot(*(held - corners[3])[:2]) < 0.1  # centred sticks hold
        vehicle.sticks_off()
        lost_at = vehicle.t_s
        vehicle.wait_statustext("Manual control lost", timeout_s=2)
        returning = vehicle.wait_mode("RTL", timeout_s=0.2)
        assert 0.5 <= returning.t_s - lost_at <= 0.5 + 0.2
        vehicle.wait_landed(timeout_s=60)
    assert np.hypot(*vehicle.truth().position_ned[:2]) < 1.0  # home
