"""Layout of the plant's flat state vector (one row per vehicle in batch arrays).

    [0:3]   position, NED earth frame, m
    [3:6]   velocity, NED earth frame, m/s
    [6:10]  attitude quaternion (w, x, y, z), body FRD -> earth NED
    [10:13] body rates p, q, r, FRD, rad/s
    [13:17] rotor speeds Omega_1..4, rad/s (rotor order of the paper's eq. 6-8)
    [17:21] ESC integrator states, integral of the speed error, rad
"""

from __future__ import annotations

import numpy as np

POS = slice(0, 3)
VEL = slice(3, 6)
QUAT = slice(6, 10)
RATE = slice(10, 13)
ROTOR = slice(13, 17)
ESC_INT = slice(17, 21)
N_BODY = 13
N_STATE = 21


def initial_state(position_ned_m=(0.0, 0.0, 0.0), rotor_speed_rad_s: float = 0.0,
                  n_vehicles: int | None = None, esc_integral: float = 0.0) -> np.ndarray:
    """State at rest, level, heading north; ``n_vehicles`` adds a leading batch axis.

    ``esc_integral`` presets the ESC integrators, ``plant.motors.trim_integral`` of the rotor
    speed for a vehicle that starts trimmed.
    """
    x = np.zeros(N_STATE)
    x[POS] = position_ned_m
    x[6] = 1.0
    x[ROTOR] = rotor_speed_rad_s
    x[ESC_INT] = esc_integral
    return x if n_vehicles is None else np.tile(x, (n_vehicles, 1))
