"""Low battery on a mission, as PX4's COM_LOW_BAT_ACT 3: return at the critical level, land
at the emergency level, and the pack never flat.

SIM_BAT_DRAIN 60 empties the simulated pack in 60 s of armed flight (PX4's battery
simulator); the levels are raised from PX4's defaults (15, 7, 5 %) so that the landing from
the emergency level has 18 s of charge left, where 5 % would leave 3 s.
"""

SQUARE = [(20.0, 0.0, 3.0), (20.0, 20.0, 3.0), (0.0, 20.0, 3.0), (0.0, 0.0, 3.0)]


def test_low_battery_returns_at_critical_and_lands_at_emergency(sitl_vehicle):
    vehicle = sitl_vehicle
    with vehicle.params(SIM_BAT_DRAIN=60, SIM_BAT_MIN_PCT=0, COM_LOW_BAT_ACT=3,
                        BAT_LOW_THR=0.5, BAT_CRIT_THR=0.4, BAT_EMERGEN_THR=0.3):
        vehicle.upload_mission(SQUARE)
        vehicle.wait_armable()
        vehicle.arm()
        vehicle.start_mission()
        with vehicle.never(lambda s: s.battery_pct <= 0, "the pack flat"):
            vehicle.wait_statustext("Low battery level", timeout_s=40)
            vehicle.wait_statustext("Critical battery level", timeout_s=10)
            returning = vehicle.wait_mode("RTL", timeout_s=0.5)
            assert 38 <= returning.battery_pct <= 41
            vehicle.wait_statustext("Emergency battery level", timeout_s=10)
            landing = vehicle.wait_mode("LAND", timeout_s=0.5)
            assert 28 <= landing.battery_pct <= 31
            done = vehicle.wait_landed(timeout_s=18)
    assert done.battery_pct > 0
    vehicle.wait_disarmed(timeout_s=5)
