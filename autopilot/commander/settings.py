"""What the commander reads its settings through: any object that answers a PX4 parameter name.

The vehicle passes its ``autopilot.gcs.parameters.Parameters`` (so a PARAM_SET takes effect on
the next read); the commander only needs ``value(name)``, so it does not import the ground-
station face.
"""

from __future__ import annotations

from typing import Protocol


class Settings(Protocol):
    """The commander's view of the parameters: the current value of a PX4-named setting."""

    def value(self, name: str) -> float:
        """The current value of parameter ``name`` (e.g. ``MPC_XY_VEL_MAX``, m/s)."""
        ...
