"""The autopilot's fixed-rate nested loops for one vehicle or a batch, without I/O or clocks.

The caller calls ``update`` once per inner-loop tick it computes, with the tick number; the
outer loop runs once per outer period of ``outer_every`` ticks, at the first tick computed in it
(``outer_runs``). The same object serves the in-process flight, the autopilot process and the
batch evaluator.
"""

from __future__ import annotations

import numpy as np

from autopilot.control.controllers import control_batch
from autopilot.control.gains import KIND, Gains, pack_gains, rate_divisors
from autopilot.control.layout import O_COUNT, pack_model
from autopilot.model import VehicleModel
from link.jit import kernel


@kernel
def outer_runs(tick: int, last_outer_tick: int, outer_every: int) -> bool:
    """Whether the outer loop runs at inner tick ``tick``, the last one it ran at being
    ``last_outer_tick`` (-1: never): at the first tick computed in each period of
    ``outer_every`` ticks. With every tick computed that is every ``outer_every``-th tick; when
    the link loses or delays samples (ticks at which nothing is computed) the position loop
    still runs once per period, so its fixed-step setpoint limiters and integrators keep the
    clock's pace instead of slowing down with the losses.
    """
    return tick // outer_every != last_outer_tick // outer_every


class FlightController:
    """Nested-loop controller for ``n_vehicles`` sharing a controller kind and options.

    ``gain_matrix`` (n_vehicles, 18) overrides the packed gains per vehicle (the tuner's
    population); by default every vehicle flies ``gains``.
    """

    def __init__(self, gains: Gains, model: VehicleModel, physics_rate_hz: float,
                 n_vehicles: int = 1, gain_matrix: np.ndarray | None = None) -> None:
        self.gains = gains
        self.kind = KIND[gains.controller]
        self.model = pack_model(model, gains.options)
        self.substeps, self.outer_every = rate_divisors(gains.options, physics_rate_hz)
        packed = pack_gains(gains)
        self.gain_matrix = (np.tile(packed, (n_vehicles, 1)) if gain_matrix is None
                            else np.ascontiguousarray(gain_matrix, dtype=float))
        if self.gain_matrix.shape != (n_vehicles, packed.size):
            raise ValueError(f"gain_matrix must have shape ({n_vehicles}, {packed.size}), "
                             f"got {self.gain_matrix.shape}")
        self.outer_state = np.zeros((n_vehicles, O_COUNT))
        self.last_outer = np.full(1, -1, dtype=np.int64)  # the tick the outer loop last ran at
        self.u = np.zeros((n_vehicles, 4))
        self.command = np.zeros((n_vehicles, 4))

    def update(self, tick: int, odometry: np.ndarray, reference: np.ndarray,
               position_control: bool) -> np.ndarray:
        """Motor commands (n_vehicles, 4) for odometry (n, 13) and reference (18,) or (n, 18)."""
        if reference.ndim == 1 and self.u.shape[0] == 1:  # one vehicle: a view, no copy
            ref = np.ascontiguousarray(reference.reshape(1, -1))
        else:
            ref = np.ascontiguousarray(np.broadcast_to(reference, (self.u.shape[0], reference.shape[-1])))
        outer = outer_runs(tick, self.last_outer[0], self.outer_every)
        if outer:
            self.last_outer[0] = tick
        control_batch(self.kind, odometry, ref, self.gain_matrix, self.model, outer,
                      position_control, self.outer_state, self.u, self.command)
        return self.command
