"""Fixed-step RK4 integration of the plant, with the motors solved exactly inside each step.

One physics step of length dt: the ESCs sample the rotor speeds and compute PWM (held over the
step); the motor lag then has a closed-form solution, so the RK4 stages of the rigid body see
the exact rotor speed at t, t + dt/2 and t + dt. With the ideal actuator the rotor speeds jump to
their setpoints at the start of the step; a negative setpoint spins the rotor backwards. Wind (force, moment) is held constant over a step.

``step_batch`` is the entry point: arrays with a leading batch axis, many vehicles at once.
"""

from __future__ import annotations

import math

import numpy as np
from link.jit import kernel

from plant.airframe import P_SPEED_MAX
from plant.motors import esc_pwm, motor_speed
from plant.rigid_body import body_derivative


@kernel
def physics_step(x: np.ndarray, command: np.ndarray, wind: np.ndarray, p: np.ndarray,
                 dt: float, ideal: bool, scratch: np.ndarray) -> None:
    """Advance one vehicle's state ``x`` (layout ``plant.state``) by dt seconds, in place.

    ``command``: 4 normalized motor commands; ``scratch``: work array of shape (6, 13).
    """
    k1, k2, k3, k4, tmp = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4]
    s0, s_half, s_end = scratch[5, 0:4], scratch[5, 4:8], scratch[5, 8:12]
    if ideal:
        for i in range(4):
            s = command[i] * p[P_SPEED_MAX]
            s0[i] = s
            s_half[i] = s
            s_end[i] = s
            x[17 + i] = 0.0
    else:
        for i in range(4):
            pwm, x[17 + i] = esc_pwm(command[i], x[13 + i], x[17 + i], p, dt)
            s0[i] = x[13 + i]
            s_half[i] = motor_speed(x[13 + i], pwm, p, 0.5 * dt)
            s_end[i] = motor_speed(x[13 + i], pwm, p, dt)

    body_derivative(x, s0, wind, p, k1)
    for j in range(13):
        tmp[j] = x[j] + 0.5 * dt * k1[j]
    body_derivative(tmp, s_half, wind, p, k2)
    for j in range(13):
        tmp[j] = x[j] + 0.5 * dt * k2[j]
    body_derivative(tmp, s_half, wind, p, k3)
    for j in range(13):
        tmp[j] = x[j] + dt * k3[j]
    body_derivative(tmp, s_end, wind, p, k4)
    for j in range(13):
        x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])

    norm = math.sqrt(x[6] ** 2 + x[7] ** 2 + x[8] ** 2 + x[9] ** 2)
    for j in range(6, 10):
        x[j] /= norm
    for i in range(4):
        x[13 + i] = s_end[i]


@kernel
def ground_contact(x: np.ndarray, ground_z: float) -> None:
    """Flat, sticky ground at NED height ``ground_z``: the vehicle cannot sink below it.

    On contact while moving down, the vehicle stops, sits level (keeping its yaw) and stops
    rotating; it lifts off as soon as the thrust exceeds its weight.
    """
    if x[2] < ground_z:
        return
    x[2] = ground_z
    if x[5] >= 0.0:
        x[3] = x[4] = x[5] = 0.0
        yaw = math.atan2(2.0 * (x[6] * x[9] + x[7] * x[8]), 1.0 - 2.0 * (x[8] ** 2 + x[9] ** 2))
        x[6], x[7], x[8], x[9] = math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)
        x[10] = x[11] = x[12] = 0.0


@kernel
def step_batch(x: np.ndarray, command: np.ndarray, wind: np.ndarray, p: np.ndarray,
               dt: float, ideal: bool, ground_z: float = math.inf) -> None:
    """Advance every vehicle by ``wind.shape[0]`` physics steps of dt, commands held (ZOH).

    Shapes: x (N, 21), command (N, 4), wind (n_steps, 6), one wind for all vehicles; the
    state is updated in place. ``ground_z`` (NED m) adds the ground; infinite means none.
    """
    scratch = np.empty((6, 13))
    for n in range(x.shape[0]):
        for k in range(wind.shape[0]):
            physics_step(x[n], command[n], wind[k], p, dt, ideal, scratch)
            if ground_z < math.inf:
                ground_contact(x[n], ground_z)
