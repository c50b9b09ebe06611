"""PX4's flight modes as the commander flies them and the ground stations name them, and the
sub-phases of the auto modes."""

from __future__ import annotations

import math
from enum import Enum


class Mode(Enum):
    """PX4 flight modes as (main mode, sub mode); ``custom_mode`` is PX4's HEARTBEAT encoding."""

    ALTCTL = (2, 0)
    POSCTL = (3, 0)
    TAKEOFF = (4, 2)
    LOITER = (4, 3)
    MISSION = (4, 4)
    RTL = (4, 5)
    LAND = (4, 6)
    OFFBOARD = (6, 0)

    @property
    def custom_mode(self) -> int:
        """HEARTBEAT custom_mode: main mode in bits 16-23, sub mode in bits 24-31."""
        main, sub = self.value
        return main << 16 | sub << 24

    @classmethod
    def from_px4(cls, main: float, sub: float) -> Mode | None:
        """The mode of DO_SET_MODE's main and sub mode (AUTO without a sub mode is LOITER)."""
        main_i = int(main) if math.isfinite(main) else -1
        sub_i = int(sub) if math.isfinite(sub) else 0
        if main_i == 4 and sub_i == 0:
            return cls.LOITER
        if main_i in (2, 6):
            sub_i = 0
        return next((m for m in cls if m.value == (main_i, sub_i)), None)


HOLD_MODES = (Mode.POSCTL, Mode.ALTCTL, Mode.LOITER)


class Phase(Enum):
    """The sub-phase of an auto mode: none, climbing first, going at altitude, descending, and
    descending level without a position (PX4's Descend: the estimate has lost it)."""

    NONE = "none"
    CLIMB = "climb"
    GO = "go"
    DESCEND = "descend"
    BLIND_DESCEND = "blind descend"
