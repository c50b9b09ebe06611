"""The commanded point of the position loop: a jerk-limited trajectory toward the target, so
every mode change and new target gives a smooth position, velocity and acceleration reference
(PX4's jerk-limited flight-task trajectory, ``MPC_JERK_AUTO`` and friends).

Each tick the point moves along the time-optimal trajectory from its current position,
velocity and acceleration to the target at rest (or to a target velocity) within the
``MotionLimits``, computed by Ruckig (the standard online jerk-limited trajectory generator)
and sampled ``dt`` later. Horizontal motion is planned in a frame turned toward the target, so
a straight move uses the whole horizontal limits along its line (the limits are on the
horizontal norm, not per axis); with phase synchronization a move that starts at rest, or
moving along its line, stays on the straight line to the target in 3-D. Vertical limits are
asymmetric (NED: climbing is negative z): the ESC-driven vehicle brakes a climb at only
0.19 g. The point never leaves a leash around the vehicle, so it cannot run away when the
vehicle cannot follow (e.g. sitting on the ground). The heading turns at most 60 deg/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ruckig import (ControlInterface, InputParameter, Result, Ruckig, RuckigError, Synchronization,
                    Trajectory)

from link.frames import wrap_pi

YAW_RATE_MAX = math.radians(60.0)
ARRIVED_M = 1e-9  # closer than this, a target has no direction


@dataclass(frozen=True)
class MotionLimits:
    """Limits of the commanded point: horizontal, climb and descent speed (m/s); horizontal,
    upward and downward acceleration (m/s^2); jerk (m/s^3). All positive."""

    xy_speed_m_s: float
    up_speed_m_s: float
    down_speed_m_s: float
    xy_accel_m_s2: float
    up_accel_m_s2: float
    down_accel_m_s2: float
    jerk_m_s3: float


def planar_norm(v: np.ndarray) -> float:
    """Length of a 2-vector (or the magnitude of a 1-vector)."""
    return math.hypot(v[0], v[1]) if v.shape[0] == 2 else abs(float(v[0]))


def _frame(direction: np.ndarray) -> np.ndarray:
    """Rows: the horizontal unit vector along ``direction`` (xy), the one 90 deg right of it,
    and down; the rotation from NED into the planning frame."""
    along = direction / math.hypot(direction[0], direction[1])
    return np.array([[along[0], along[1], 0.0], [-along[1], along[0], 0.0], [0.0, 0.0, 1.0]])


class SetpointShaper:
    """The commanded point (NED m), its velocity (m/s) and acceleration (m/s^2), moved along a
    jerk-limited trajectory.

    A trajectory is planned when the goal (target or target velocity, limits) changes or the
    point was moved from outside (``reset``, ``leash``), and then followed; so a standing goal
    is flown exactly as planned, and the planner runs only when needed.
    """

    def __init__(self) -> None:
        self.p = np.zeros(3)
        self.v = np.zeros(3)
        self.a = np.zeros(3)
        self.yaw = 0.0
        self._heading = np.array([1.0, 0.0])  # the planning frame's direction when none is given
        self._ruckig = Ruckig(3)
        self._input = InputParameter(3)
        self._trajectory = Trajectory(3)
        self._goal: tuple | None = None  # what the current trajectory flies to
        self._origin = np.zeros(3)  # where it started (NED m)
        self._rotation = np.eye(3)  # from NED into its planning frame
        self._elapsed_s = 0.0

    def reset(self, position: np.ndarray, yaw: float) -> None:
        """Put the point at ``position``, at rest, heading ``yaw``."""
        self.p[:] = position
        self.v[:] = 0.0
        self.a[:] = 0.0
        self.yaw = yaw
        self._goal = None

    def stopping_point(self, limits: MotionLimits) -> np.ndarray:
        """Where the point comes to rest braking within ``limits`` (NED m)."""
        if not (self.v.any() or self.a.any()):
            return self.p.copy()
        trajectory = Trajectory(3)
        rotation = self._plan(trajectory, np.zeros(3), self.v, limits, np.zeros(3))
        if rotation is None:
            return self.p.copy()
        end, _, _ = trajectory.at_time(trajectory.duration)
        return self.p + rotation.T @ np.asarray(end)

    def leash(self, position: np.ndarray, xy_m: float, z_m: float) -> None:
        """Keep the point within ``xy_m`` horizontally and ``z_m`` vertically of ``position``."""
        off = self.p[:2] - position[:2]
        dist = math.hypot(off[0], off[1])
        z = min(max(self.p[2], position[2] - z_m), position[2] + z_m)
        if dist > xy_m or z != self.p[2]:
            if dist > xy_m:
                self.p[:2] = position[:2] + off * (xy_m / dist)
            self.p[2] = z
            self._goal = None  # moved from outside: plan again from here

    def step(self, target: np.ndarray | None, velocity: np.ndarray | None, yaw: float, dt: float,
             limits: MotionLimits) -> None:
        """Advance ``dt`` s toward ``target`` at rest (NED m), or toward ``velocity`` (m/s) when
        no target is given, heading toward ``yaw`` (rad, NaN: keep). Non-finite components of
        the target hold the point's own coordinate; of the velocity, mean 0."""
        if target is not None:
            goal = (True, *np.where(np.isfinite(target), target, self.p), limits)
        else:
            wanted = np.where(np.isfinite(velocity), velocity, 0.0)
            speed = math.hypot(wanted[0], wanted[1])
            if speed > limits.xy_speed_m_s:
                wanted[:2] *= limits.xy_speed_m_s / speed
            wanted[2] = min(max(wanted[2], -limits.up_speed_m_s), limits.down_speed_m_s)
            goal = (False, *wanted, limits)
        if goal != self._goal:
            self._replan(goal)
        if self._goal is not None and dt > 0.0:
            self._elapsed_s += dt
            # past its end the trajectory goes on at the goal's velocity
            moved, v, a = self._trajectory.at_time(self._elapsed_s)
            self.p[:] = self._origin + self._rotation.T @ np.asarray(moved)
            self.v[:] = self._rotation.T @ np.asarray(v)
            self.a[:] = self._rotation.T @ np.asarray(a)
        if math.isfinite(yaw):
            self.yaw = wrap_pi(self.yaw + max(-YAW_RATE_MAX * dt,
                                              min(YAW_RATE_MAX * dt, wrap_pi(yaw - self.yaw))))

    def _replan(self, goal: tuple) -> None:
        """Plan the trajectory to ``goal`` from the point's state; without one (the planner
        failed), keep the previous trajectory (or hold, if there is none)."""
        is_position, values, limits = goal[0], np.array(goal[1:4]), goal[4]
        if is_position:
            relative = values - self.p
            rotation = self._plan(self._trajectory, relative, relative, limits, None)
        else:
            rotation = self._plan(self._trajectory, np.zeros(3), values - self.v, limits, values)
        if rotation is not None:
            self._goal, self._origin, self._rotation = goal, self.p.copy(), rotation
            self._elapsed_s = 0.0
        elif self._goal is None:
            self.v[:] = 0.0
            self.a[:] = 0.0

    def _plan(self, trajectory: Trajectory, goal: np.ndarray, direction: np.ndarray,
              limits: MotionLimits, target_velocity: np.ndarray | None) -> np.ndarray | None:
        """Plan ``trajectory`` from the point's state to ``goal`` (relative, NED m) at rest,
        or, with a ``target_velocity`` (m/s), to that velocity; in the frame turned toward the
        horizontal ``direction`` (the point's velocity when that has none). Returns the
        rotation from NED into that frame, or None if the planner failed."""
        for candidate in (direction, self.v):
            if math.hypot(candidate[0], candidate[1]) > ARRIVED_M:
                self._heading = np.array(candidate[:2], dtype=float)
                break
        rotation = _frame(self._heading)
        inp = self._input
        inp.current_position = [0.0, 0.0, 0.0]
        inp.current_velocity = _clean(rotation @ self.v)
        inp.current_acceleration = _clean(rotation @ self.a)
        xy, j = limits.xy_speed_m_s, limits.jerk_m_s3
        inp.max_velocity = [xy, xy, limits.down_speed_m_s]
        inp.min_velocity = [-xy, -xy, -limits.up_speed_m_s]
        inp.max_acceleration = [limits.xy_accel_m_s2, limits.xy_accel_m_s2, limits.down_accel_m_s2]
        inp.min_acceleration = [-limits.xy_accel_m_s2, -limits.xy_accel_m_s2, -limits.up_accel_m_s2]
        inp.max_jerk = [j, j, j]
        inp.target_acceleration = [0.0, 0.0, 0.0]
        if target_velocity is None:
            inp.control_interface = ControlInterface.Position
            inp.target_position = _clean(rotation @ goal)
            inp.target_velocity = [0.0, 0.0, 0.0]
        else:
            inp.control_interface = ControlInterface.Velocity
            inp.target_velocity = _clean(rotation @ target_velocity)
        # straight lines where possible; a failed plan (rare numerical corner cases) is tried
        # again with looser synchronization before giving up
        for sync in (Synchronization.Phase, Synchronization.Time, Synchronization.No):
            inp.synchronization = sync
            try:
                if self._ruckig.calculate(inp, trajectory) in (Result.Working, Result.Finished):
                    return rotation
            except RuckigError:
                continue
        return None


def _clean(values: np.ndarray) -> list[float]:
    """``values`` with magnitudes below 1e-9 (far below anything physical) set to 0: the planner
    can fail on components of 1e-20."""
    return [0.0 if abs(x) < 1e-9 else float(x) for x in values]
