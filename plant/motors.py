"""BLDC motors and their ESC rotor-speed loops (paper §2.2.3, Figure 2).

The autopilot commands each motor with a normalized value u; ``u * speed_max`` is the ESC's
rotor-speed setpoint (rad/s), and u <= 0 switches the ESC off (PWM 0: the rotor coasts down).
While running, the ESC is a PI loop on the speed error, ``PWM = kp e + ki int(e)``, saturated
to [pwm_min, pwm_max]; the integrator stops while the output is saturated in the direction of
the error (conditional anti-windup). With ki = a kp the PI zero cancels the motor pole and the
unsaturated loop is exactly first order, Omega / Omega_sp = 1 / (tau s + 1), tau = 1 / (K kp).
A vehicle starting at a trimmed rotor speed starts with the integrator at ``trim_integral``.

The motor is the identified lag of eq. (10), ``dOmega/dt = -a Omega + K PWM`` (K converted from
rpm to rad/s). With PWM held over a step h it is solved exactly:
``Omega(t + h) = Omega_ss + (Omega(t) - Omega_ss) exp(-a h)``, ``Omega_ss = K PWM / a``.
"""

from __future__ import annotations

import math

import numpy as np
from link.jit import kernel

from plant.airframe import (Airframe, P_ESC_KI, P_ESC_KP, P_MOTOR_GAIN, P_MOTOR_POLE, P_PWM_MAX,
                            P_PWM_MIN, P_SPEED_MAX)


@kernel
def esc_pwm(command: float, speed: float, integral: float, p: np.ndarray,
            dt: float) -> tuple[float, float]:
    """One ESC sample: (PWM output, updated integrator) for normalized command and rotor speed."""
    if command <= 0.0:
        return 0.0, 0.0
    error = command * p[P_SPEED_MAX] - speed
    raw = p[P_ESC_KP] * error + p[P_ESC_KI] * integral
    lo, hi = p[P_PWM_MIN], p[P_PWM_MAX]
    pwm = min(hi, max(lo, raw))
    if (lo < raw < hi) or (raw >= hi and error < 0.0) or (raw <= lo and error > 0.0):
        integral += error * dt
    return pwm, integral


@kernel
def motor_speed(speed0: float, pwm: float, p: np.ndarray, h: float) -> float:
    """Exact rotor speed (rad/s) after h seconds of constant PWM from speed0 (eq. 10)."""
    pole = p[P_MOTOR_POLE]
    steady = p[P_MOTOR_GAIN] * pwm / pole
    return steady + (speed0 - steady) * math.exp(-pole * h)


def trim_integral(speed_rad_s: float, airframe: Airframe) -> float:
    """ESC integrator state (rad) that holds a steady ``speed_rad_s`` with zero error."""
    if airframe.esc.ki_pwm_per_rad == 0.0 or speed_rad_s <= 0.0:
        return 0.0
    return speed_rad_s / airframe.motor.dc_gain_rad_s_per_pwm / airframe.esc.ki_pwm_per_rad
