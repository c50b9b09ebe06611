"""Arming: the pre-arm checks, the armed/disarmed state machine and home, set where it armed.

Arming is refused without position data, while the estimator has not aligned or has no valid
position (``estimator_problem``, from the commander), when the vehicle is tilted more than
``COM_ARM_MAX_TILT`` (deg) or moving faster than ``ARM_MAX_SPEED_M_S``; the force magic skips
the tilt, speed and estimator checks but never the position one. Disarming is refused in the air unless
forced. Home is the first position until the vehicle arms, then where it armed.
"""

from __future__ import annotations

import math
from enum import Enum

import numpy as np

from autopilot.commander.events import ACCEPTED, DENIED, Verdict
from autopilot.commander.settings import Settings

ARM_MAX_SPEED_M_S = 0.5


class ArmingState(Enum):
    """The two states of the arming state machine (PX4's STANDBY and ARMED)."""

    DISARMED = "disarmed"
    ARMED = "armed"


class HomePosition:
    """Home in local NED (m), None before the first position; ``version`` counts its changes."""

    def __init__(self) -> None:
        self.position_ned: np.ndarray | None = None
        self.version = 0

    def set(self, position_ned: np.ndarray) -> None:
        """Move home to ``position_ned`` (NED m)."""
        self.position_ned = np.array(position_ned, dtype=float)
        self.version += 1


def tilt_deg(euler: tuple[float, float, float]) -> float:
    """The angle between the body's down axis and the vertical (deg) for ZYX Euler angles (rad)."""
    roll, pitch, _ = euler
    return math.degrees(math.acos(min(1.0, math.cos(roll) * math.cos(pitch))))


class Arming:
    """The arming state machine: DISARMED <-> ARMED through ``arm`` and ``disarm``."""

    def __init__(self, settings: Settings, home: HomePosition) -> None:
        self.settings = settings
        self.home = home
        self.state = ArmingState.DISARMED

    @property
    def armed(self) -> bool:
        """True in ARMED."""
        return self.state is ArmingState.ARMED

    def problem(self, odometry: np.ndarray | None, euler: tuple[float, float, float],
                estimator_problem: str = "") -> str:
        """Why arming would be refused now ('' when the checks pass)."""
        if odometry is None:
            return "no position data yet"
        if estimator_problem:
            return estimator_problem
        if tilt_deg(euler) > self.settings.value("COM_ARM_MAX_TILT"):
            return "vehicle not level"
        if math.hypot(*odometry[3:6]) > ARM_MAX_SPEED_M_S:
            return "vehicle moving"
        return ""

    def arm(self, odometry: np.ndarray | None, euler: tuple[float, float, float],
            force: bool = False, estimator_problem: str = "") -> Verdict:
        """Arm after the checks (``force`` skips all but the position one); home is set here.

        Accepted and nothing changes when already armed.
        """
        if self.armed:
            return Verdict(ACCEPTED)
        problem = self.problem(odometry, euler, estimator_problem)
        if problem and (not force or odometry is None):
            return Verdict(DENIED, f"Arming denied: {problem}")
        self.state = ArmingState.ARMED
        self.home.set(odometry[:3])
        return Verdict(ACCEPTED)

    def disarm(self, landed: bool, force: bool = False) -> Verdict:
        """Disarm when ``landed`` (or forced: the motors stop wherever the vehicle is)."""
        if not self.armed:
            return Verdict(ACCEPTED)
        if not landed and not force:
            return Verdict(DENIED, "Disarming denied: not landed")
        self.state = ArmingState.DISARMED
        return Verdict(ACCEPTED)

    def disarm_after_landing(self) -> None:
        """Touchdown detected: disarm without the checks."""
        self.state = ArmingState.DISARMED
