"""BLDC motors and their ESC rotor-speed loops (paper §2.2.3, Figure 2).

The autopilot commands each motor with a normalized value u; ``u * speed_max`` is the ESC's
rotor-speed setpoint (rad/s), and u <= 0 switches the ESC off (PWM 0: the rotor coasts down).
While running, the ESC is a PI loop on the speed error with a steady-state feed-forward,
``PWM = Omega_sp / K_dc + kp e + ki int(e)``, saturated to [pwm_min, pwm_max]; the integrator
stops while the output is saturated in the direction of the error (conditional anti-windup).

The motor is the identified lag of eq. (10), ``dOmega/dt = -a Omega + K PWM`` (K converted from
rpm to rad/s). With PWM held over a step h it is solved exactly:
``Omega(t + h) = Omega_ss + (Omega(t) - Omega_ss) exp(-a h)``, ``Omega_ss = K PWM / a``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from plant.airframe import (P_ESC_KI, P_ESC_KP, P_MOTOR_GAIN, P_MOTOR_POLE, P_PWM_MAX,
                            P_PWM_MIN, P_SPEED_MAX)


@njit(cache=True)
def esc_pwm(command: float, speed: float, integral: float, p: np.ndarray,
            dt: float) -> tuple[float, float]:
    """One ESC sample: (PWM output, updated integrator) for normalized command and rotor speed."""
    if command <= 0.0:
        return 0.0, 0.0
    gain, pole = p[P_MOTOR_GAIN], p[P_MOTOR_POLE]
    setpoint = command * p[P_SPEED_MAX]
    error = setpoint - speed
    raw = setpoint * pole / gain + p[P_ESC_KP] * error + p[P_ESC_KI] * integral
    lo, hi = p[P_PWM_MIN], p[P_PWM_MAX]
    pwm = min(hi, max(lo, raw))
    if (lo < raw < hi) or (raw >= hi and error < 0.0) or (raw <= lo and error > 0.0):
        integral += error * dt
    return pwm, integral


@njit(cache=True)
def motor_speed(speed0: float, pwm: float, p: np.ndarray, h: float) -> float:
    """Exact rotor speed (rad/s) after h seconds of constant PWM from speed0 (eq. 10)."""
    pole = p[P_MOTOR_POLE]
    steady = p[P_MOTOR_GAIN] * pwm / pole
    return steady + (speed0 - steady) * math.exp(-pole * h)


def command_to_speed(command, speed_max_rad_s: float):
    """Rotor-speed setpoint (rad/s) of a normalized motor command; 0 for commands <= 0."""
    return np.maximum(np.asarray(command, dtype=float), 0.0) * speed_max_rad_s


def speed_to_command(speed_rad_s, speed_max_rad_s: float):
    """Normalized motor command of a rotor-speed setpoint (inverse of ``command_to_speed``)."""
    return np.asarray(speed_rad_s, dtype=float) / speed_max_rad_s
