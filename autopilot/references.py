"""Reference trajectories the autopilot can fly: pure functions of time with analytic derivatives.

Each reference returns the autopilot's 18-value reference (``autopilot.model``) for an array of
times:

* ``steps``: piecewise-constant reference of one axis (roll, pitch, yaw in degrees, altitude as
  height above the start in metres, so a climb is a positive value); the step and up-down-up
  tests of the paper's Figures 7-14. The attitude steps fly without the position loop.
* ``helix``: eq. (58), x = A sin(w t), y = A cos(w t), z = c t + b (NED).
* ``point``: a position step from one NED point to another (the outer loop's tuning step).
* ``triangle``: the curved triangle of eq. (57), x = A sin(w t), y = -A sin(w t) cos(w t),
  z = A cos(w t) + b (NED). The print's ``cos(omega t)`` has no omega defined; w is used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Union

import numpy as np

from autopilot.control.layout import N_REF, R_ACC, R_EUL, R_POS, R_VEL
from link.config import limits

STEP_AXES = ("roll", "pitch", "yaw", "altitude")
AXIS_OF_LOOP = {"roll": "roll", "pitch": "pitch", "yaw": "yaw", "altitude": "z"}


@dataclass(frozen=True)
class StepsReference:
    """Piecewise-constant reference on one axis: ``values[i]`` from ``times_s[i]`` on (0 before)."""

    axis: str = field(metadata=limits(choices=STEP_AXES))
    times_s: tuple[float, ...] = field(metadata=limits(ge=0))
    values: tuple[float, ...]
    kind: str = "steps"

    def __post_init__(self) -> None:
        if len(self.times_s) != len(self.values) or not self.times_s:
            raise ValueError("times_s and values must be non-empty lists of equal length")
        if any(b <= a for a, b in zip(self.times_s, self.times_s[1:])):
            raise ValueError("times_s must be strictly increasing")

    @property
    def axes(self) -> tuple[str, ...]:
        return (AXIS_OF_LOOP[self.axis],)

    @property
    def position_control(self) -> bool:
        return self.axis == "altitude"

    def start_position(self) -> np.ndarray:
        return np.zeros(3)

    def step(self, axis: str) -> tuple[float, float, float, float] | None:
        """(start time s, end time s, initial, target) of the first step, None off its axis.

        The window ends at the next step; values in SI (rad, NED z in m).
        """
        if axis != AXIS_OF_LOOP[self.axis]:
            return None
        t0 = self.times_s[0]
        t1 = self.times_s[1] if len(self.times_s) > 1 else math.inf
        initial = self.level(np.array([t0 - 1e-9]))[0] if t0 > 0 else 0.0
        return t0, t1, initial, self.level(np.array([t0]))[0]

    def level(self, t_s: np.ndarray) -> np.ndarray:
        """The commanded value in SI (rad, or NED z in m) at each time."""
        idx = np.searchsorted(np.asarray(self.times_s), t_s, side="right") - 1
        values = np.concatenate([[0.0], self.values])[idx + 1]
        return -values if self.axis == "altitude" else np.radians(values)

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        ref = np.zeros((t_s.size, N_REF))
        column = R_POS + 2 if self.axis == "altitude" else R_EUL + STEP_AXES.index(self.axis)
        ref[:, column] = self.level(t_s)
        return ref


@dataclass(frozen=True)
class HelixReference:
    """The helix of eq. (58): radius, angular rate, climb rate (NED, so negative climbs) and start z."""

    radius_m: float = field(default=8.0, metadata=limits(gt=0))
    rate_rad_s: float = field(default=0.1, metadata=limits(gt=0))
    climb_m_s: float = -0.2
    z0_m: float = -2.0
    kind: str = "helix"
    axes = ("x", "y", "z")
    position_control = True

    def start_position(self) -> np.ndarray:
        return self(np.zeros(1))[0, R_POS:R_POS + 3]

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        a, w = self.radius_m, self.rate_rad_s
        s, c = np.sin(w * t_s), np.cos(w * t_s)
        ref = np.zeros((t_s.size, N_REF))
        ref[:, R_POS:R_POS + 3] = np.column_stack([a * s, a * c, self.climb_m_s * t_s + self.z0_m])
        ref[:, R_VEL:R_VEL + 3] = np.column_stack([a * w * c, -a * w * s,
                                                   np.full(t_s.size, self.climb_m_s)])
        ref[:, R_ACC:R_ACC + 2] = np.column_stack([-a * w * w * s, -a * w * w * c])
        return ref


@dataclass(frozen=True)
class TriangleReference:
    """The curved triangle of eq. (57): amplitude, angular rate and z offset (NED)."""

    amplitude_m: float = field(default=6.0, metadata=limits(gt=0))
    rate_rad_s: float = field(default=0.033, metadata=limits(gt=0))
    z_offset_m: float = -8.0
    kind: str = "triangle"
    axes = ("x", "y", "z")
    position_control = True

    def start_position(self) -> np.ndarray:
        return self(np.zeros(1))[0, R_POS:R_POS + 3]

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        a, w = self.amplitude_m, self.rate_rad_s
        s, c = np.sin(w * t_s), np.cos(w * t_s)
        s2, c2 = np.sin(2 * w * t_s), np.cos(2 * w * t_s)
        ref = np.zeros((t_s.size, N_REF))
        ref[:, R_POS:R_POS + 3] = np.column_stack([a * s, -0.5 * a * s2, a * c + self.z_offset_m])
        ref[:, R_VEL:R_VEL + 3] = np.column_stack([a * w * c, -a * w * c2, -a * w * s])
        ref[:, R_ACC:R_ACC + 3] = np.column_stack([-a * w * w * s, 2 * a * w * w * s2,
                                                   -a * w * w * c])
        return ref


@dataclass(frozen=True)
class PointReference:
    """A position step: hold ``start_ned_m`` until ``time_s``, then ``target_ned_m`` (NED, m).

    The outer position loop is tuned on it (``step-position``); yaw is held at 0.
    """

    start_ned_m: tuple[float, float, float] = (0.0, 0.0, -2.0)
    target_ned_m: tuple[float, float, float] = (0.5, 0.5, -2.0)
    time_s: float = field(default=0.0, metadata=limits(ge=0))
    kind: str = "point"
    axes = ("x", "y", "z")
    position_control = True

    def start_position(self) -> np.ndarray:
        return np.array(self.start_ned_m, dtype=float)

    def step(self, axis: str) -> tuple[float, float, float, float] | None:
        """(start time s, end time s, initial, target) of ``axis``'s step, None if it holds."""
        i = "xyz".index(axis)
        a, b = self.start_ned_m[i], self.target_ned_m[i]
        return None if a == b else (self.time_s, math.inf, a, b)

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        ref = np.zeros((t_s.size, N_REF))
        after = (np.asarray(t_s) >= self.time_s)[:, None]
        ref[:, R_POS:R_POS + 3] = np.where(after, self.target_ned_m, self.start_ned_m)
        return ref


Reference = Union[StepsReference, HelixReference, TriangleReference, PointReference]

