"""Frame and attitude conversions shared by the plant, the autopilot and the message mapping.

Conventions: NED earth frame, FRD body frame, unit quaternion q = (w, x, y, z) rotating body
vectors into the earth frame, ZYX Euler angles (roll phi, pitch theta, yaw psi) in radians.
All functions are compiled with numba and take 1-D float64 arrays.
"""

from __future__ import annotations

import math

import numpy as np
from link.jit import kernel


@kernel
def quat_to_euler(q: np.ndarray) -> tuple[float, float, float]:
    """ZYX Euler angles (roll, pitch, yaw) in rad of the unit quaternion q = (w, x, y, z)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    pitch = math.asin(min(1.0, max(-1.0, s)))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


@kernel
def euler_rates(roll: float, pitch: float, p: float, q: float, r: float) -> tuple[float, float, float]:
    """Euler-angle rates (rad/s) from FRD body rates (p, q, r): the inverse of the paper's eq. (2).

    Singular at pitch = +-90 deg, where ZYX angles are undefined anyway.
    """
    sr, cr = math.sin(roll), math.cos(roll)
    tp, cp = math.tan(pitch), math.cos(pitch)
    roll_rate = p + (q * sr + r * cr) * tp
    pitch_rate = q * cr - r * sr
    yaw_rate = (q * sr + r * cr) / cp
    return roll_rate, pitch_rate, yaw_rate


@kernel
def wrap_pi(angle: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def euler_from_quats(q: np.ndarray) -> np.ndarray:
    """ZYX Euler angles (..., 3) in rad of quaternions (..., 4) (vectorized ``quat_to_euler``)."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)
