"""The pack on board a plant process: discharged every ``PERIOD_S`` of simulated time from the
power the rotors draw, its voltage setting the motors' gain (``plant.power.battery``).

The only mutable piece of the power model; the physics is ``battery``'s pure functions.
"""

from __future__ import annotations

import numpy as np

from plant.airframe import P_MOTOR_GAIN
from plant.power.battery import (BatteryState, discharge, drawn_power_w, motor_gain_scale,
                                 working_point)
from plant.power.pack import BatteryPack


class PowerSupply:
    """``pack`` at charge ``start_soc`` feeding a plant whose packed airframe is ``params``
    (its motor gain, identified at ``pack.motor_identified_voltage_v``, is scaled in place
    by each update's voltage). ``drain_s``, ``min_soc``: PX4's SIM_BAT_DRAIN (0: the
    physical drain) and SIM_BAT_MIN_PCT / 100."""

    def __init__(self, pack: BatteryPack, params: np.ndarray, drag_coeff_nm_s2: float,
                 start_soc: float = 1.0, drain_s: float = 0.0, min_soc: float = 0.0) -> None:
        self.pack = pack
        self.params = params
        self.identified_gain = float(params[P_MOTOR_GAIN])
        self.drag_coeff = drag_coeff_nm_s2
        self.drain_s, self.min_soc = drain_s, min_soc
        self.power_w = pack.avionics_power_w  # the latest load: the motors are off at first
        self.state = BatteryState(soc=start_soc)
        self.set_charge(start_soc)

    def _apply(self, voltage_v: float) -> None:
        self.params[P_MOTOR_GAIN] = self.identified_gain * motor_gain_scale(self.pack, voltage_v)

    def update(self, rotor_speed_rad_s: np.ndarray, command: np.ndarray,
               dt_s: float) -> BatteryState:
        """Discharge over the ``dt_s`` s just flown at the rotors' present speeds (each one
        driven while its command is above 0; armed while any is)."""
        driven = np.asarray(command) > 0.0
        self.power_w = drawn_power_w(self.pack, self.drag_coeff, rotor_speed_rad_s, driven)
        self.state = discharge(self.pack, self.state, self.power_w, dt_s, drain_s=self.drain_s,
                               min_soc=self.min_soc, armed=bool(driven.any()))
        self._apply(self.state.voltage_v)
        return self.state

    def set_charge(self, soc: float) -> None:
        """Put the pack at charge ``soc`` under the latest load (the start, or a test's
        fault: what it has given is kept)."""
        voltage, current = working_point(self.pack, soc, self.power_w)
        self.state = BatteryState(soc, self.state.consumed_ah, self.state.consumed_j, voltage,
                                  current)
        self._apply(voltage)
