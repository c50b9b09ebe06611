"""The tuning objective: J of eq. (56) for one loop, over the scenario that loop is tuned on.

Following the paper's procedure the inner loops are tuned one at a time on their step
scenarios (``step-roll``, ``step-pitch``, ``step-yaw``, ``step-altitude``), each candidate
giving that loop's two gains while the others keep the base gains. ``batch_objective`` flies a
whole population in one vectorized in-process flight (the same physics and control kernels as
the processes); a candidate that diverges gets the finite ``DIVERGED_PENALTY`` and is flagged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.gains import G_ALT, G_PITCH, G_ROLL, G_YAW, Gains, pack_gains
from plant.airframe import Airframe
from tuning.flight import simulate
from tuning.scenarios import Scenario, load_scenario
from tuning.scoring import score

LOOP_SCENARIOS = {"roll": "step-roll", "pitch": "step-pitch", "yaw": "step-yaw",
                  "altitude": "step-altitude"}
LOOP_COLUMNS = {"roll": (G_ROLL, G_ROLL + 1), "pitch": (G_PITCH, G_PITCH + 1),
                "yaw": (G_YAW, G_YAW + 1), "altitude": (G_ALT, G_ALT + 1)}
DIVERGED_PENALTY = 1e9


@dataclass(frozen=True)
class Evaluation:
    """Objective values of a population (P,), and which candidates diverged."""

    objective: np.ndarray
    diverged: np.ndarray


def gain_matrix(base: Gains, loop: str, candidates: np.ndarray) -> np.ndarray:
    """Packed gains (P, 16): the base gains with ``loop``'s two gains taken from ``candidates``."""
    if loop not in LOOP_COLUMNS:
        raise ValueError(f"loop must be one of {', '.join(LOOP_COLUMNS)}, got {loop!r}")
    candidates = np.atleast_2d(np.asarray(candidates, dtype=float))
    if candidates.shape[1] != 2:
        raise ValueError(f"candidates must have 2 columns (the loop's gains), got {candidates.shape[1]}")
    matrix = np.tile(pack_gains(base), (candidates.shape[0], 1))
    matrix[:, list(LOOP_COLUMNS[loop])] = candidates
    return matrix


def batch_objective(base: Gains, loop: str, candidates: np.ndarray, airframe: Airframe,
                    scenario: Scenario | None = None) -> Evaluation:
    """J of ``loop`` for every candidate, flown together in one batch flight."""
    scenario = scenario or load_scenario(LOOP_SCENARIOS[loop])
    matrix = gain_matrix(base, loop, candidates)
    log = simulate(scenario, base, airframe, n_vehicles=matrix.shape[0], gain_matrix=matrix)
    values, diverged = np.empty(matrix.shape[0]), np.zeros(matrix.shape[0], dtype=bool)
    for i in range(matrix.shape[0]):
        with np.errstate(over="ignore", invalid="ignore"):  # diverged candidates overflow
            result = score(log, i)
        j = result.objective.per_loop[loop]
        diverged[i] = result.diverged or not math.isfinite(j)
        values[i] = DIVERGED_PENALTY if diverged[i] else min(j, DIVERGED_PENALTY)
    return Evaluation(values, diverged)
