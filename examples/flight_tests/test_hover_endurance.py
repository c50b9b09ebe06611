"""The pack drains as its circuit and the hover power say: hovering from 20 % charge, the
time from 19 % to 2 % (SYS_STATUS's whole percent) is the energy the cells give over that
charge over the hover power, to 3 %."""

import numpy as np
import pytest
from scipy.integrate import quad

from plant.airframe import load_airframe
from plant.power.battery import drawn_power_w, open_circuit_voltage_v

AIRFRAME = load_airframe()
PACK = AIRFRAME.battery


def predicted_s(soc_from: float, soc_to: float) -> float:
    """Hover time between two charges: the cells' energy over the window (capacity times the
    open-circuit voltage's integral) over the hover's electrical power (rotors at the hover
    speed, eq. 1 of plant.power.battery); the resistance's heat (1 %) left out."""
    hover = drawn_power_w(PACK, AIRFRAME.drag_coeff_nm_s2,
                          np.full(4, AIRFRAME.hover_speed_rad_s), np.ones(4, bool))
    energy, _ = quad(lambda s: open_circuit_voltage_v(PACK, s), soc_to, soc_from, limit=200)
    return energy * 3600 * PACK.capacity_ah / hover


@pytest.mark.sitl(battery_start_pct=20, speed=None)
def test_hover_endurance_is_the_packs_energy_over_the_hover_power(sitl_vehicle):
    vehicle = sitl_vehicle
    with vehicle.params(SIM_BAT_MIN_PCT=0, COM_LOW_BAT_ACT=0):
        vehicle.wait_armable()
        vehicle.arm()
        vehicle.takeoff(3.0)
        vehicle.wait_altitude(2.8, 3.2, hold_s=2)
        start = vehicle.wait_until(lambda s: s.battery_pct <= 19, "the pack at 19 %",
                                   timeout_s=120)
        end = vehicle.wait_until(lambda s: s.battery_pct <= 2, "the pack at 2 %",
                                 timeout_s=900)
        assert vehicle.snapshot.armed and vehicle.snapshot.height_m > 2.5  # still hovering
    # whole percents: 19 from a charge below 19.5 %, 2 from below 2.5 %
    assert end.t_s - start.t_s == pytest.approx(predicted_s(0.195, 0.025), rel=0.03)
