"""Touchdown and liftoff, from the commanded point and the odometry (PX4's land detector).

The vehicle counts as in the air once it is more than ``LIFTOFF_M`` above home. During a
descent it has touched down when the commanded point has run ahead, more than ``LIFTOFF_M``
below the vehicle, while the vehicle stopped descending (down speed under ``STALLED_VZ_M_S``),
for ``TOUCHDOWN_S`` without a break. Pure: the caller feeds the plant's time and the numbers.
"""

from __future__ import annotations

LIFTOFF_M = 0.3        # height above home at which the vehicle counts as in the air
TOUCHDOWN_S = 1.0      # how long the vehicle must stop descending while the point runs ahead
STALLED_VZ_M_S = 0.1   # a down speed below this is "not descending"


class LandDetector:
    """Whether the vehicle is on the ground, and the clock of a stalled descent."""

    def __init__(self) -> None:
        self.landed = True
        self.stalled_since_s: float | None = None

    def on_ground(self) -> None:
        """The vehicle is on the ground (armed there, or disarmed): forget any descent."""
        self.landed = True
        self.stalled_since_s = None

    def start_descent(self) -> None:
        """A new descent begins: a stall must last ``TOUCHDOWN_S`` from now on."""
        self.stalled_since_s = None

    def check_liftoff(self, height_above_home_m: float) -> bool:
        """Leave the ground once higher than ``LIFTOFF_M`` above home; True when in the air."""
        if self.landed and height_above_home_m > LIFTOFF_M:
            self.landed = False
        return not self.landed

    def check_touchdown(self, t_s: float, point_below_m: float, down_speed_m_s: float) -> bool:
        """One tick of a descent at plant time ``t_s``; True when touchdown is detected.

        ``point_below_m``: how far the commanded point is below the vehicle (m, down positive);
        ``down_speed_m_s``: the vehicle's NED down speed.
        """
        if not (point_below_m > LIFTOFF_M and down_speed_m_s < STALLED_VZ_M_S):
            self.stalled_since_s = None
            return False
        if self.stalled_since_s is None:
            self.stalled_since_s = t_s
            return False
        if t_s - self.stalled_since_s >= TOUCHDOWN_S:
            self.landed = True
            return True
        return False
