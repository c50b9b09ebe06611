"""A LiPo pack as data: what ``plant.power.battery`` discharges, read from the airframe file.

Pure data, like ``plant.airframe`` (which holds the vehicle's pack as its ``battery`` key).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from link.config import limits


@dataclass(frozen=True)
class BatteryPack:
    """A pack of ``cells`` LiPo cells in series as an equivalent circuit: an open-circuit
    voltage against the state of charge (per cell, ``cell_ocv_v`` at the charges
    ``cell_ocv_soc``, linear in between) behind the pack's ``internal_resistance_ohm``.

    ``drive_efficiency``: shaft power over electrical power of a motor and its ESC.
    ``avionics_power_w``: what the rest of the vehicle draws (flight controller, GPS, radio).
    ``motor_identified_voltage_v``: the supply at which the motor of eq. (10) was identified;
    the motors' gain scales with the pack's voltage against it.
    """

    name: str
    cells: int = field(metadata=limits(ge=1, le=14))
    capacity_ah: float = field(metadata=limits(gt=0))
    internal_resistance_ohm: float = field(metadata=limits(ge=0))
    cell_ocv_soc: tuple[float, ...] = field(metadata=limits(ge=0, le=1))
    cell_ocv_v: tuple[float, ...] = field(metadata=limits(gt=0))
    drive_efficiency: float = field(metadata=limits(gt=0, le=1))
    avionics_power_w: float = field(metadata=limits(ge=0))
    motor_identified_voltage_v: float = field(metadata=limits(gt=0))
    mass_kg: float = field(default=0.0, metadata=limits(ge=0))

    def __post_init__(self) -> None:
        soc, volts = self.cell_ocv_soc, self.cell_ocv_v
        if len(soc) != len(volts) or len(soc) < 2:
            raise ValueError(f"cell_ocv_soc and cell_ocv_v need the same number of points, at "
                             f"least 2 (got {len(soc)} and {len(volts)})")
        if soc[0] != 0.0 or soc[-1] != 1.0 or any(b <= a for a, b in zip(soc, soc[1:])):
            raise ValueError("cell_ocv_soc must rise strictly from 0 to 1")
        if any(b < a for a, b in zip(volts, volts[1:])):
            raise ValueError("cell_ocv_v must not fall as the charge rises")

    @property
    def full_voltage_v(self) -> float:
        """Open-circuit voltage of the full pack, V."""
        return self.cells * self.cell_ocv_v[-1]

    @property
    def energy_j(self) -> float:
        """The open-circuit energy of the full pack, J: capacity times the mean open-circuit
        voltage over the charge (the integral of the OCV curve, exact for a linear one)."""
        soc, volts = self.cell_ocv_soc, self.cell_ocv_v
        area = sum((b - a) * (u + v) / 2 for a, b, u, v in zip(soc, soc[1:], volts, volts[1:]))
        return self.capacity_ah * 3600.0 * self.cells * area
