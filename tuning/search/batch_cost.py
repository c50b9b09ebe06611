"""The tuner's terms of a batch flight, compiled: eq. (56) per loop, the rotors' time at a
speed limit, and whether the plant would call the flight lost.

One pass over the log per vehicle gives what ``tuning.analysis.objective.flight_objective``,
``tuning.search.problem.saturated_time_s`` and ``tuning.analysis.scoring.diverged`` give
(tested against them, ``tests/test_batch_cost.py``): the same integrands, the same trapezoid
(scipy's ``d * (f[k] + f[k+1]) / 2`` summed in time order, as numpy sums a column), the same
replacement of NaN by ``NON_FINITE``. Scoring a batch with those numpy functions cost about a
quarter of a tuning evaluation, in temporaries the size of the log (profiled on a Dask worker
of the vehicle study); this pass costs a few per cent.
"""

from __future__ import annotations

import math

import numpy as np

from link.jit import inlined_kernel, kernel
from tuning.analysis.objective import LOOPS, NON_FINITE, Weights
from tuning.analysis.scoring import DIVERGED_ERROR_M
from tuning.flights.log import FlightLog

#: Columns of ``cost_terms``: J_k of each loop in ``LOOPS`` order, then these.
C_SATURATED = len(LOOPS)
C_DIVERGED = len(LOOPS) + 1
C_COUNT = len(LOOPS) + 2
COLUMN = {loop: c for c, loop in enumerate(LOOPS)}
_ROLL, _PITCH, _YAW, _ALTITUDE, _POSITION = (LOOPS.index(k) for k in
                                             ("roll", "pitch", "yaw", "altitude", "position"))


@inlined_kernel
def _finite_or(value: float, replacement: float) -> float:
    """np.nan_to_num(value, nan=replacement): NaN replaced, +-inf to the largest floats."""
    if math.isnan(value):
        return replacement
    if math.isinf(value):
        return 1.7976931348623157e308 if value > 0 else -1.7976931348623157e308
    return value


@inlined_kernel
def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


@inlined_kernel
def _integrands(k: int, v: int, t: np.ndarray, reference: np.ndarray, odometry: np.ndarray,
                attitude_ref: np.ndarray, u: np.ndarray, command: np.ndarray, effort_w: float,
                hover_n: float, floor: float, out: np.ndarray) -> None:
    """The integrand of every column at sample k of vehicle v: t |e| + w U^2 per loop, the
    share of rotors at a limit."""
    tau = t[k] - t[0]
    o = odometry[k, v]
    w, x, y, z = o[6], o[7], o[8], o[9]
    euler = (math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)),
             math.asin(min(1.0, max(-1.0, 2.0 * (w * y - z * x)))),
             math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))
    for axis, column in ((0, _ROLL), (1, _PITCH), (2, _YAW)):
        error = _finite_or(abs(_wrap(attitude_ref[k, v, axis] - euler[axis])), NON_FINITE)
        effort = _finite_or(u[k, v, 1 + axis], NON_FINITE)
        out[column] = tau * error + effort_w * (effort * effort)
    error = _finite_or(abs(reference[k, 2] - o[2]), NON_FINITE)
    thrust = _finite_or(u[k, v, 0], NON_FINITE) - hover_n
    out[_ALTITUDE] = tau * error + effort_w * (thrust * thrust)
    error = _finite_or(abs(reference[k, 0] - o[0]) + abs(reference[k, 1] - o[1]), NON_FINITE)
    ux, uy = _finite_or(u[k, v, 1], NON_FINITE), _finite_or(u[k, v, 2], NON_FINITE)
    out[_POSITION] = tau * error + effort_w * (ux * ux + uy * uy)
    at_limit = 0.0
    for i in range(4):
        c = command[k, v, i]
        if math.isnan(c) or c <= floor + 1e-6 or c >= 1.0 - 1e-6:
            at_limit += 1.0
    out[C_SATURATED] = at_limit / 4.0


@kernel
def cost_terms(t: np.ndarray, reference: np.ndarray, odometry: np.ndarray,
               attitude_ref: np.ndarray, u: np.ndarray, command: np.ndarray, effort_w: float,
               hover_n: float, floor: float, diverged_error_m: float) -> np.ndarray:
    """(N, ``C_COUNT``) per vehicle: J_k of eq. (56) for each loop of ``LOOPS`` (trapezoid on
    ``t``), the time (s) with the rotors at a speed limit (share of the four), and 1.0 where
    the state went non-finite or more than ``diverged_error_m`` off the reference position
    (else 0.0). ``hover_n`` is subtracted from U1 (0 for eq. 56's absolute U1); ``floor`` is
    the lowest rotor command, as a share of the top speed."""
    n_vehicles = odometry.shape[1]
    out = np.zeros((n_vehicles, C_COUNT))
    before, now = np.empty((n_vehicles, C_COUNT)), np.empty(C_COUNT)
    for k in range(t.shape[0]):
        d = t[k] - t[k - 1] if k > 0 else 0.0
        for v in range(n_vehicles):
            _integrands(k, v, t, reference, odometry, attitude_ref, u, command, effort_w,
                        hover_n, floor, now)
            if k > 0:
                for c in range(C_DIVERGED):
                    out[v, c] += d * (now[c] + before[v, c]) / 2.0
            before[v] = now
            for j in range(odometry.shape[2]):
                if not math.isfinite(odometry[k, v, j]):
                    out[v, C_DIVERGED] = 1.0
            for j in range(3):
                if not abs(odometry[k, v, j] - reference[k, j]) <= diverged_error_m:
                    out[v, C_DIVERGED] = 1.0
    return out


def flight_terms(log: FlightLog, weights: Weights, floor: float) -> np.ndarray:
    """``cost_terms`` of ``log`` with the tuner's ``weights`` and the rotor floor ``floor``."""
    hover = log.hover_thrust_n if weights.u1 == "hover_relative" else 0.0
    return cost_terms(log.t_s, log.reference, log.odometry, log.attitude_ref, log.u, log.command,
                      weights.effort, float(hover), floor, DIVERGED_ERROR_M)
