"""Ideal sensors of the plant: accelerometer (specific force), gyro, magnetometer, barometer.

Noise-free by design: the autopilot runs full-state feedback on the true state (ODOMETRY); the
IMU and baro readings fill HIL_SENSOR so ground stations and estimators see consistent data.
"""

from __future__ import annotations


import numpy as np

from link.frames import quat_to_rotation
from plant.airframe import P_G
from plant.rigid_body import body_derivative

EARTH_FIELD_NED_GAUSS = np.array([0.21, 0.015, 0.43])  # roughly central Europe


def specific_force_body(x: np.ndarray, wind: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Accelerometer reading (m/s^2, body FRD): R^T (dv/dt - g e3), zero in free fall."""
    dx = np.empty(13)
    body_derivative(x, x[13:17], wind, p, dx)
    accel = dx[3:6].copy()
    accel[2] -= p[P_G]
    return quat_to_rotation(x[6:10]).T @ accel


def magnetometer_body(x: np.ndarray) -> np.ndarray:
    """Magnetometer reading (gauss, body FRD) of the earth field."""
    return quat_to_rotation(x[6:10]).T @ EARTH_FIELD_NED_GAUSS


def barometer(altitude_m: float) -> tuple[float, float]:
    """(static pressure in hPa, temperature in deg C) of the ISA troposphere at an altitude."""
    pressure = 1013.25 * (1.0 - 2.25577e-5 * altitude_m) ** 5.25588
    return pressure, 15.0 - 6.5e-3 * altitude_m
