"""Flight scenarios: duration, reference, wind, actuator, seed and injected failures, read
from YAML files.

The built-in scenarios are the YAML files of this folder. The references themselves (steps,
helix, triangle, point) live in ``autopilot.references``, since the autopilot process flies
them too. May import ``autopilot``, ``plant`` and ``link``; nothing else of ``tuning``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from autopilot.failures import ScheduledFailure, parse_failure
from autopilot.references import Reference
from link.config import builtin_names, limits, load, resolve
from plant.wind import WindParams

SCENARIO_DIR = Path(__file__).parent


@dataclass(frozen=True)
class Scenario:
    """A flight to fly and score. The vehicle starts at rest, level, at the reference's start.

    ``failures``: failures injected at a simulated time, each written as ``quadsitl fly
    --fail`` takes it (``UNIT:TYPE@TIME[+DURATION]``, e.g. ``gps:glitch@20s``); the command's
    own ``--fail`` adds to them.
    """

    name: str
    duration_s: float = field(metadata=limits(gt=0))
    reference: Reference
    description: str = ""
    physics_rate_hz: float = field(default=1000.0, metadata=limits(gt=0))
    actuator: str = field(default="esc", metadata=limits(choices=("esc", "ideal")))
    seed: int = field(default=0, metadata=limits(ge=0))
    wind: WindParams = WindParams()
    u1_convention: str = field(default="absolute",
                               metadata=limits(choices=("absolute", "hover_relative")))
    failures: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        self.scheduled_failures()  # a bad one is refused with the file's name and its reason

    def scheduled_failures(self) -> tuple[ScheduledFailure, ...]:
        """The ``failures`` as the autopilot schedules them."""
        return tuple(parse_failure(text, "key 'failures'") for text in self.failures)

    def start_position(self) -> np.ndarray:
        """NED start position, m: the reference before its first step, or at t = 0."""
        return self.reference.start_position()


def scenario_names() -> list[str]:
    """Names of the built-in scenarios."""
    return builtin_names(SCENARIO_DIR)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by name (``helix``, ``step-roll``, ...) or a scenario file."""
    return load(Scenario, resolve(name_or_path, SCENARIO_DIR, "scenario", "scenarios"))
