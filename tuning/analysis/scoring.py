"""Scores of a flown scenario: per-axis step, integral and tracking metrics, and the objective J.

Axes are ``x, y, z`` (NED, m) and ``roll, pitch, yaw`` (rad). A step scenario is scored on its
commanded axes: step metrics of the first step (over the window up to the next step, as the
reference's ``step`` gives it), error integrals and tracking metrics over the whole flight.
Trajectories are scored on x, y, z. J is ``tuning.analysis.objective.flight_objective`` with
eq. (56)'s weights as printed and U1 as the scenario's ``u1_convention`` says; a flight
``diverged`` when its state went non-finite or more than ``DIVERGED_ERROR_M`` off the reference
(the tuner penalizes the same flights).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass

import numpy as np

from link.frames import euler_from_quats
from tuning.analysis.metrics import error_integrals, step_metrics, tracking_metrics
from tuning.analysis.objective import PRINTED, Objective, flight_objective
from tuning.flights.log import FlightLog

ANGLE_AXES = ("roll", "pitch", "yaw")
DIVERGED_ERROR_M = 50.0


@dataclass(frozen=True)
class AxisMetrics:
    """Metrics of one axis; step metrics are None where the reference is not a step."""

    rise_time_s: float | None
    overshoot_pct: float | None
    settling_time_s: float | None
    ise: float
    iae: float
    itae: float
    mse: float
    nrmse_pct: float | None
    goodness_pct: float | None

    def as_dict(self) -> dict[str, float | None]:
        return {k: (None if v is None or not math.isfinite(v) else v)
                for k, v in asdict(self).items()}


@dataclass(frozen=True)
class FlightScore:
    """Per-axis metrics, the objective J of eq. (56), the U1 convention used, and divergence."""

    metrics: dict[str, AxisMetrics]
    objective: Objective
    u1_convention: str
    diverged: bool


def axis_signals(log: FlightLog, vehicle: int = 0) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(reference, flown) per axis in SI units; angles are the inner loop's references."""
    odom = log.odometry[:, vehicle]
    euler = euler_from_quats(odom[:, 6:10])
    out = {axis: (log.reference[:, i], odom[:, i]) for i, axis in enumerate("xyz")}
    for i, axis in enumerate(ANGLE_AXES):
        out[axis] = (log.attitude_ref[:, vehicle, i], euler[:, i])
    return out


def _error(axis: str, ref: np.ndarray, flown: np.ndarray) -> np.ndarray:
    e = ref - flown
    return (e + np.pi) % (2 * np.pi) - np.pi if axis == "yaw" else e


def diverged(log: FlightLog) -> np.ndarray:
    """(N,) True where a vehicle's state went non-finite or more than ``DIVERGED_ERROR_M`` off
    the reference position."""
    odom = log.odometry
    with np.errstate(invalid="ignore"):
        off = np.abs(odom[:, :, :3] - log.reference[:, None, :3]).max(axis=(0, 2))
    return ~np.isfinite(odom).all(axis=(0, 2)) | ~(off <= DIVERGED_ERROR_M)


def score(log: FlightLog, vehicle: int = 0) -> FlightScore:
    """Score vehicle ``vehicle`` of a flight log (J with the eq. (56) weights as printed and the
    scenario's U1 convention)."""
    reference = log.scenario.reference
    signals = axis_signals(log, vehicle)
    t = log.t_s
    lost = bool(diverged(log)[vehicle])
    metrics = {}
    for axis in reference.axes:
        ref, flown = signals[axis]
        e = _error(axis, ref, flown)
        integrals = error_integrals(t, e)
        tracking = tracking_metrics(ref, flown)
        step = (None, None, None)
        window_spec = reference.step(axis) if hasattr(reference, "step") and not lost else None
        if window_spec is not None:
            t0, t1, initial, target = window_spec
            window = (t >= t0) & (t < t1)
            if window.sum() >= 2:
                sm = step_metrics(t[window], flown[window], initial, target)
                step = (sm.rise_time_s, sm.overshoot_pct, sm.settling_time_s)
        metrics[axis] = AxisMetrics(*step, integrals.ise, integrals.iae, integrals.itae,
                                    tracking.mse, tracking.nrmse_pct, tracking.goodness_pct)
    convention = log.scenario.u1_convention
    weights = dataclasses.replace(PRINTED, u1=convention)
    per_loop = {loop: float(j[vehicle]) for loop, j in flight_objective(log, weights).items()}
    return FlightScore(metrics, Objective(per_loop, float(sum(per_loop.values()))), convention,
                       lost)
