"""The pack of a plant process on the plant link (``plant.power`` behind a socket).

At each multiple of ``plant.lockstep.RUN_TICKS`` control ticks (0.1 s at 500 Hz, where the
compiled loop hands the tick back) the pack is discharged over the ticks since the last one
at the rotors' speeds and commands of that moment, and its reading is sent to the autopilot as
BATTERY_STATUS (``link.hil_battery``). The autopilot forwards PX4's simulator parameters to
the plant as PARAM_SET: SIM_BAT_DRAIN (s to drain the full pack while armed; 0: the physical
drain) and SIM_BAT_MIN_PCT (the charge it never falls below, %). A PARAM_SET of another name,
or of a value that is not finite or outside the parameter's range, changes nothing and is
named on stderr.
"""

from __future__ import annotations

import math
import sys
from types import MappingProxyType

import numpy as np

from link.hil_battery import battery_status
from plant.airframe import Airframe
from plant.power.pack import BatteryPack
from plant.power.supply import PowerSupply

#: name: (default, min, max) of the simulator parameters the plant takes (the autopilot's
#: parameters of the same names have the same defaults and bounds: PX4's bounds; the defaults
#: differ, SIM_BAT_DRAIN 0 being the physical drain and SIM_BAT_MIN_PCT 0 letting it drain:
#: PX4's 60 s and 50 % keep its fast simulated drain from ever reaching a failsafe)
SIM_PARAMETERS = MappingProxyType({"SIM_BAT_DRAIN": (0.0, 0.0, 86400.0),
                                   "SIM_BAT_MIN_PCT": (0.0, 0.0, 100.0)})


class OnboardBattery:
    """``pack`` at charge ``start_soc`` feeding the motors of ``params`` (a plant's packed
    airframe, changed in place), reported every ``RUN_TICKS`` ticks of ``tick_s``."""

    def __init__(self, pack: BatteryPack, params: np.ndarray, drag_coeff_nm_s2: float,
                 tick_s: float, start_soc: float = 1.0, drain_s: float = 0.0,
                 min_soc: float = 0.0) -> None:
        self.supply = PowerSupply(pack, params, drag_coeff_nm_s2, start_soc, drain_s, min_soc)
        self.tick_s = tick_s
        self.updated_tick = 0
        self.reported_tick = -1

    def at_tick(self, tick: int, rotor_speed_rad_s: np.ndarray, command: np.ndarray,
                link) -> None:
        """Discharge up to ``tick`` and send the reading (once per tick)."""
        if tick > self.updated_tick:
            self.supply.update(rotor_speed_rad_s, command, (tick - self.updated_tick) * self.tick_s)
            self.updated_tick = tick
        if tick != self.reported_tick:
            s = self.supply.state
            link.send(battery_status(link.mav, self.supply.pack.cells, s.voltage_v, s.current_a,
                                     s.consumed_ah, s.consumed_j, s.soc))
            self.reported_tick = tick

    def handle(self, msg) -> bool:
        """Apply a PARAM_SET of a SIM_BAT_* parameter; True when ``msg`` was one for us."""
        if msg.get_type() != "PARAM_SET":
            return False
        name = msg.param_id.rstrip("\x00") if isinstance(msg.param_id, str) else ""
        bounds = SIM_PARAMETERS.get(name)
        value = float(msg.param_value)
        if bounds is None or not math.isfinite(value) or not bounds[1] <= value <= bounds[2]:
            print(f"plant: PARAM_SET {name or '?'} = {value!r} refused (takes "
                  + ", ".join(f"{k} {lo:g}..{hi:g}" for k, (_, lo, hi) in SIM_PARAMETERS.items())
                  + ")", file=sys.stderr, flush=True)
            return True
        if name == "SIM_BAT_DRAIN":
            self.supply.drain_s = value
        else:
            self.supply.min_soc = value / 100.0
        return True

    def set_charge(self, soc: float) -> None:
        """A test's fault: the pack at charge ``soc`` (0..1) from now on (reported again at
        the next report's tick)."""
        self.supply.set_charge(soc)
        self.reported_tick = -1


def onboard_battery(airframe: Airframe, battery: str, start_soc: float, params: np.ndarray,
                    tick_s: float) -> OnboardBattery | None:
    """``battery`` ``pack``: the airframe's pack at charge ``start_soc`` feeding the motors of
    ``params``; ``ideal``: None (the paper's supply, the motors as identified)."""
    if battery not in ("ideal", "pack") or not 0.0 <= start_soc <= 1.0:
        raise ValueError(f"battery must be ideal or pack, its start charge in 0..1 (got "
                         f"{battery!r} at {start_soc!r})")
    if battery == "ideal":
        return None
    if airframe.battery is None:
        raise ValueError(f"battery pack: the airframe {airframe.name!r} names no battery")
    return OnboardBattery(airframe.battery, params, airframe.drag_coeff_nm_s2, tick_s, start_soc,
                          SIM_PARAMETERS["SIM_BAT_DRAIN"][0],
                          SIM_PARAMETERS["SIM_BAT_MIN_PCT"][0] / 100.0)
