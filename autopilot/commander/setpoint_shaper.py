"""The commanded point of the position loop: moved toward a target within speed and
acceleration limits, so every mode change and new target gives a smooth reference.

Horizontal and vertical motion are limited separately (NED m, m/s, m/s^2): the point's speed
is the one that can still stop at the target with the acceleration limit, capped at the speed
limit; the point never leaves a leash around the vehicle, so it cannot run away when the
vehicle cannot follow (e.g. sitting on the ground). The heading turns at most 60 deg/s.
"""

from __future__ import annotations

import math

import numpy as np

from link.frames import wrap_pi

YAW_RATE_MAX = math.radians(60.0)


def planar_norm(v: np.ndarray) -> float:
    """Length of a 2-vector (or the magnitude of a 1-vector)."""
    return math.hypot(v[0], v[1]) if v.shape[0] == 2 else abs(float(v[0]))


def _approach(error: np.ndarray, velocity: np.ndarray, v_max: float, acc: float, dt: float) -> None:
    """Change ``velocity`` (in place) toward the speed that stops at ``error`` with ``acc``."""
    dist = planar_norm(error)
    wanted = error * (min(v_max, math.sqrt(2.0 * acc * dist)) / dist) if dist > 1e-9 else 0.0 * error
    _accelerate(wanted, velocity, acc, dt)


def _accelerate(wanted: np.ndarray, velocity: np.ndarray, acc: float, dt: float) -> None:
    dv = wanted - velocity
    n = math.sqrt(float(dv @ dv))
    if n > acc * dt:
        dv *= acc * dt / n
    velocity += dv


class SetpointShaper:
    """The commanded point (NED m) and its velocity (m/s), moved toward a target within limits."""

    def __init__(self) -> None:
        self.p = np.zeros(3)
        self.v = np.zeros(3)
        self.yaw = 0.0

    def reset(self, position: np.ndarray, yaw: float) -> None:
        self.p[:] = position
        self.v[:] = 0.0
        self.yaw = yaw

    def stopping_point(self, acc: float) -> np.ndarray:
        """Where the point comes to rest braking at ``acc``."""
        return self.p + self.v * np.abs(self.v) / (2.0 * acc)

    def leash(self, position: np.ndarray, xy_m: float, z_m: float) -> None:
        """Keep the point within ``xy_m`` horizontally and ``z_m`` vertically of ``position``."""
        off = self.p[:2] - position[:2]
        dist = math.hypot(off[0], off[1])
        if dist > xy_m:
            self.p[:2] = position[:2] + off * (xy_m / dist)
        self.p[2] = min(max(self.p[2], position[2] - z_m), position[2] + z_m)

    def step(self, target: np.ndarray | None, velocity: np.ndarray | None, yaw: float, dt: float,
             xy_max: float, up_max: float, down_max: float, acc: float) -> None:
        """Advance by ``dt`` s toward ``target`` (or at ``velocity``), heading toward ``yaw``."""
        if target is not None:
            _approach(target[:2] - self.p[:2], self.v[:2], xy_max, acc, dt)
            dz = target[2:] - self.p[2:]
            _approach(dz, self.v[2:], down_max if dz[0] > 0 else up_max, acc, dt)
        else:
            wanted = np.array(velocity, dtype=float)
            speed = math.hypot(wanted[0], wanted[1])
            if speed > xy_max:
                wanted[:2] *= xy_max / speed
            wanted[2] = min(max(wanted[2], -up_max), down_max)
            _accelerate(wanted, self.v, acc, dt)
        self.p += self.v * dt
        if math.isfinite(yaw):
            self.yaw = wrap_pi(self.yaw + max(-YAW_RATE_MAX * dt,
                                              min(YAW_RATE_MAX * dt, wrap_pi(yaw - self.yaw))))
