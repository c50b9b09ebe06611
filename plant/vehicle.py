"""The plant as an object: state, clock and wind around the compiled integrator.

Time is an integer count of physics steps; ``time_s`` is derived from it, never accumulated.
"""

from __future__ import annotations

import math

import numpy as np

from plant.airframe import Airframe, pack
from plant.integrator import step_batch
from plant.motors import trim_integral
from plant.state import N_STATE, initial_state
from plant.wind import Wind

ACTUATORS = ("esc", "ideal")


class Plant:
    """One vehicle or a batch (leading axis) of ST-450s flown by normalized motor commands.

    ``actuator``: ``esc`` - ESC speed loop and BLDC lag; ``ideal`` - rotor speeds equal their
    setpoints ``command * speed_max`` at once, without limits: commands above 1 spin faster
    than the motor can, negative ones spin the rotor backwards (reverse thrust).
    ``wind``: one stream shared by all vehicles, or None for calm air. The default state hovers
    at the origin, rotors and ESC integrators trimmed. ``ground_z_m``: NED height of a flat
    ground (``integrator.ground_contact``), None for free air.
    """

    def __init__(self, airframe: Airframe, physics_rate_hz: float, *, actuator: str = "esc",
                 wind: Wind | None = None, state: np.ndarray | None = None,
                 ground_z_m: float | None = None) -> None:
        if actuator not in ACTUATORS:
            raise ValueError(f"actuator must be one of {', '.join(ACTUATORS)}, got {actuator!r}")
        self.airframe = airframe
        self.params = pack(airframe)
        self.dt_s = 1.0 / physics_rate_hz
        self.ideal = actuator == "ideal"
        self.wind = wind
        if state is None:
            hover = airframe.hover_speed_rad_s
            state = initial_state(rotor_speed_rad_s=hover, esc_integral=trim_integral(hover, airframe))
        self.state = np.array(np.atleast_2d(state), dtype=float)
        if self.state.shape[1] != N_STATE:
            raise ValueError(f"state must have {N_STATE} columns, got {self.state.shape[1]}")
        self.ground_z_m = math.inf if ground_z_m is None else ground_z_m
        self.steps = 0
        self.last_wind = np.zeros(6)
        self._calm = np.zeros((64, 6))

    @property
    def time_s(self) -> float:
        return self.steps * self.dt_s

    def step(self, command: np.ndarray, n_steps: int) -> None:
        """Hold ``command`` ((4,) or (n_vehicles, 4)) for ``n_steps`` physics steps."""
        command = np.asarray(command, dtype=float)
        if command.shape != (self.state.shape[0], 4):
            if command.shape == (4,) and self.state.shape[0] == 1:
                command = command.reshape(1, 4)  # a view, no copy: the common case
            else:
                command = np.ascontiguousarray(np.broadcast_to(command, (self.state.shape[0], 4)))
        if self.wind is not None:
            wind = self.wind.next(n_steps)
        elif n_steps <= self._calm.shape[0]:
            wind = self._calm[:n_steps]
        else:
            wind = np.zeros((n_steps, 6))
        self.last_wind = wind[-1]
        step_batch(self.state, command, wind, self.params, self.dt_s, self.ideal, self.ground_z_m)
        self.steps += n_steps
