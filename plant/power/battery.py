"""The pack's discharge as an equivalent circuit, and what its voltage does to the motors.

The pack (``plant.power.pack.BatteryPack``) is an open-circuit voltage E(soc) behind a
resistance R. It feeds the power the vehicle draws: each driven rotor's shaft power (its
reaction torque C_D Omega^2 times its speed) over the drive's efficiency eta, plus the
avionics,

    P = sum_i C_D Omega_i^3 / eta + P_avionics                                  (1)

At the terminals V I = P and V = E - R I, so the working point is the higher root

    V = (E + sqrt(E^2 - 4 R P)) / 2,   I = P / V                                (2)

and a demand beyond E^2 / (4 R), the most the pack can give, gets that (V = E / 2). The charge
falls as the current drains the capacity C (A h),

    d soc / dt = -I / (3600 C)                                                  (3)

or, with PX4's SIM_BAT_DRAIN (``drain_s`` > 0), by dt / drain_s while armed, whatever the
load (its battery simulator's rule); never below ``min_soc`` (SIM_BAT_MIN_PCT).

The motors: eq. (10)'s gain K was identified at a supply V_id; at the same PWM a motor fed V
turns K V / V_id (a DC motor's speed is proportional to its voltage), so the rotors' top
speed, K V / V_id * pwm_max / a, falls with the pack. The rotor inertia's share of the power
(J_r Omega dOmega/dt) is left out: it averages to nothing over a flight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plant.power.pack import BatteryPack

SECONDS_PER_HOUR = 3600.0


@dataclass(frozen=True)
class BatteryState:
    """The pack at one moment: charge (0..1), what it has given since the start (A h, J), and
    its working point (terminal voltage V, current A) at the latest load."""

    soc: float
    consumed_ah: float = 0.0
    consumed_j: float = 0.0
    voltage_v: float = math.nan
    current_a: float = 0.0


def open_circuit_voltage_v(pack: BatteryPack, soc: float) -> float:
    """E(soc) of the pack, V: the cells' curve, linear between its points, times the cells."""
    return pack.cells * float(np.interp(soc, pack.cell_ocv_soc, pack.cell_ocv_v))


def drawn_power_w(pack: BatteryPack, drag_coeff_nm_s2: float, rotor_speed_rad_s: np.ndarray,
                  driven: np.ndarray) -> float:
    """Eq. (1): the electrical power the vehicle draws, W; a rotor whose ESC is off
    (``driven`` false) coasts and draws nothing."""
    speed = np.abs(np.asarray(rotor_speed_rad_s, dtype=float))
    shaft = float(np.sum(np.where(driven, drag_coeff_nm_s2 * speed ** 3, 0.0)))
    return shaft / pack.drive_efficiency + pack.avionics_power_w


def working_point(pack: BatteryPack, soc: float, power_w: float) -> tuple[float, float]:
    """Eq. (2): (terminal voltage V, current A) of the pack at charge ``soc`` giving
    ``power_w``; beyond the pack's most power, that most (V = E / 2)."""
    e = open_circuit_voltage_v(pack, soc)
    r = pack.internal_resistance_ohm
    if r == 0.0:
        return e, power_w / e
    disc = e * e - 4.0 * r * power_w
    v = 0.5 * (e + math.sqrt(disc)) if disc > 0.0 else 0.5 * e
    return v, (e - v) / r


def discharge(pack: BatteryPack, state: BatteryState, power_w: float, dt_s: float, *,
              drain_s: float = 0.0, min_soc: float = 0.0, armed: bool = True) -> BatteryState:
    """The pack after ``dt_s`` s giving ``power_w`` (held over the step): eq. (3) by one
    explicit step at the working point of the step's start, or the SIM_BAT_DRAIN rule when
    ``drain_s`` > 0 (only ``armed``); the charge never below ``min_soc``. The explicit step's
    error is O(dt^2 dI/dsoc I / C): at 10 Hz, parts in 1e9 of the charge per step."""
    v, i = working_point(pack, state.soc, power_w)
    if drain_s > 0.0:
        fallen = dt_s / drain_s if armed else 0.0
    else:
        fallen = i * dt_s / (SECONDS_PER_HOUR * pack.capacity_ah)
    soc = max(min_soc, state.soc - fallen)
    v_end, i_end = working_point(pack, soc, power_w)
    return BatteryState(soc=soc, consumed_ah=state.consumed_ah + i * dt_s / SECONDS_PER_HOUR,
                        consumed_j=state.consumed_j + power_w * dt_s, voltage_v=v_end,
                        current_a=i_end)


def motor_gain_scale(pack: BatteryPack, voltage_v: float) -> float:
    """The factor on eq. (10)'s gain at terminal voltage ``voltage_v``: V / V_id."""
    return voltage_v / pack.motor_identified_voltage_v
