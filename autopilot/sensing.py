"""The autopilot's sensing tick: from the sensor messages of a control tick to the state the
controllers fly, for a batch of vehicles in one compiled call.

For each vehicle: the scheduled failures of the tick (``autopilot.failures``), the filter's
input row from the tick's wire row (``autopilot.estimation.inputs``), the injected sensor
failures applied to it; then one ``ekf_tick`` for all. The autopilot process calls it once per
computed tick, the in-process flight inside its compiled loop: the same code, and one call
from Python instead of four (each costs about a microsecond to enter).
"""

from __future__ import annotations

import numpy as np

from autopilot.estimation.ekf import ekf_tick, new_memory
from autopilot.estimation.inputs import inputs_from_wire
from autopilot.estimation.layout import I_COUNT, K_COUNT, ST_COUNT
from autopilot.failures import apply_sensor_failures, new_failure_state, schedule_failures
from link.hil_sensors import W_COUNT
from link.jit import kernel


@kernel
def sense_and_estimate(tick: int, time_s: float, wire: np.ndarray, origin: np.ndarray,
                       failure_table: np.ndarray, failures: np.ndarray, inputs: np.ndarray,
                       params: np.ndarray, memory: np.ndarray, estimate: np.ndarray,
                       status: np.ndarray | None) -> None:
    """One computed tick at autopilot time ``time_s`` (s) of control tick ``tick``: ``wire``
    (n, W_COUNT) the rows that arrived, ``failures`` (n, N_SLOTS, F_COUNT) each vehicle's
    failure state; writes ``inputs`` (n, I_COUNT), ``estimate`` (n, 13) and ``status`` (None:
    none, see ``ekf_tick``)."""
    for v in range(wire.shape[0]):
        state, row = failures[v], inputs[v]
        schedule_failures(tick, failure_table, state)
        inputs_from_wire(time_s, wire[v], origin, row)
        apply_sensor_failures(state, row)
    ekf_tick(inputs, params, memory, estimate, status)


def warm_sensing(failure_table: np.ndarray | None = None, params: np.ndarray | None = None) -> None:
    """Load (or compile: about 35 s cold) ``sense_and_estimate`` with the argument types the
    autopilot process and the in-process flight give it, on scratch arrays."""
    table = np.zeros((0, 4), dtype=np.int64) if failure_table is None else failure_table
    sense_and_estimate(0, 0.0, np.zeros((1, W_COUNT)), np.zeros(3), table,
                       new_failure_state()[None], np.zeros((1, I_COUNT)),
                       np.zeros(K_COUNT) if params is None else params, new_memory(1),
                       np.zeros((1, 13)), np.zeros((1, ST_COUNT)))
