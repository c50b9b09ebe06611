"""The objective J of eq. (56), the one the reports print and the tuner minimizes.

Eq. (56) of the paper, split per loop k with the effort weighted by w::

    J   = sum_k J_k,
    J_k = integral( t |e_k(t)| + w U_k(t)^2 ) dt        (altitude, roll, pitch, yaw)
    J_position = integral( t (|e_x| + |e_y|) + w (U_2^2 + U_3^2) ) dt

in SI units (m, rad, N, N m), ``t`` from the first sample, trapezoidal rule on the sample grid.
Attitude errors are taken against the references the inner loop was given (from the outer
loop on trajectories) and wrapped to [-pi, pi). J adds terms of different units (m s^2 or
rad s^2 for the errors, N^2 s and (N m)^2 s for the efforts): it is a scalar cost for comparing
gain sets, not a physical quantity.

The paper says "suitable weights were chosen" without giving them; ``Weights`` makes them
explicit. ``PRINTED`` is eq. (56) as printed (w = 1, U1 absolute), what ``quadsitl fly`` and
``quadsitl report paper`` show; ``Weights()`` is the tuner's default (w = 1e-4, U1 relative
to hover: docs/tuning.md has the scan).

U1 convention: printed literally, eq. (56) penalises the *absolute* collective thrust U1. In
hover U1 is about m g, so U1^2 contributes about (m g)^2 [N^2] per second whatever the
controller does. ``hover_relative`` penalises U1 - m g instead. For U1 = h + d(t) the two
differ by integral(h^2 + 2 h d) dt, exactly h^2 T when d averages to zero over the horizon T.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import trapezoid

from link.config import limits
from link.frames import euler_from_quats
from tuning.analysis.metrics import check_time_grid
from tuning.flights.log import FlightLog

#: Accepted values of ``Weights.u1`` and of ``effort_u1``'s ``convention`` (immutable).
U1_CONVENTIONS: tuple[str, ...] = ("absolute", "hover_relative")
#: The loops of eq. (56) (inner loops) and the outer position loop the tuner adds.
INNER_LOOPS: tuple[str, ...] = ("altitude", "roll", "pitch", "yaw")
LOOPS: tuple[str, ...] = INNER_LOOPS + ("position",)
#: What a non-finite sample counts as (a diverged flight's J stays finite and huge).
NON_FINITE = 1e6


@dataclass(frozen=True)
class Weights:
    """Weight ``effort`` of the squared inputs against the time-weighted errors, and how U1
    enters (``u1``: ``absolute`` or ``hover_relative``). The defaults are the tuner's.
    ``saturation``: J per second of all four rotors at a speed limit, and ``tracking``: J per
    percent of NRMSE (eq. 60) of x, y and z summed, which only the tuner's ``vehicle`` objective
    adds (``tuning.search.problem``)."""

    effort: float = field(default=1e-4, metadata=limits(ge=0))
    u1: str = field(default="hover_relative", metadata=limits(choices=U1_CONVENTIONS))
    saturation: float = field(default=1.0, metadata=limits(ge=0))
    tracking: float = field(default=4.0, metadata=limits(ge=0))


#: Eq. (56) as printed: unit effort weight, U1 absolute.
PRINTED = Weights(effort=1.0, u1="absolute")


@dataclass(frozen=True)
class Objective:
    """J of eq. (56): ``per_loop`` J_k by loop key (in the order given) and their ``total``."""

    per_loop: dict[str, float]
    total: float


def _integral(t: NDArray[np.float64], abs_error: np.ndarray, effort_sq: np.ndarray,
              weight: float) -> np.ndarray:
    """integral( (t - t0) |e| + w U^2 ) dt over the first axis: the one formula of J."""
    tau = (t - t[0]).reshape((-1,) + (1,) * (abs_error.ndim - 1))
    return trapezoid(tau * abs_error + weight * effort_sq, t, axis=0)


def _samples(x: ArrayLike, n: int, name: str) -> NDArray[np.float64]:
    a = np.asarray(x, dtype=float)
    if a.ndim == 0 or a.shape[0] != n:
        got = a.shape[0] if a.ndim else 0
        raise ValueError(f"{name} must have the same length as t_s along its first axis: "
                         f"len({name})={got}, len(t_s)={n}")
    return a


def loop_objective(t_s: ArrayLike, error: ArrayLike, effort: ArrayLike,
                   weight: float = 1.0) -> float | NDArray[np.float64]:
    """One loop's J_k = integral( t |e_k| + w U_k^2 ) dt of eq. (56).

    ``error`` e_k [m or rad] and ``effort`` U_k [N or N m] have one sample per time of ``t_s``
    (1-D, strictly increasing, at least 2 samples) along their first axis; further axes (a
    batch of vehicles) give one J_k each. For the altitude loop see ``effort_u1``. Returns a
    float for 1-D signals, else an array of the trailing shape.
    """
    t = check_time_grid(t_s)
    e = _samples(error, t.size, "error")
    u = _samples(effort, t.size, "effort")
    j = _integral(t, np.abs(e), u * u, weight)
    return float(j) if np.ndim(j) == 0 else j


def objective(t_s: ArrayLike, errors: Mapping[str, ArrayLike], efforts: Mapping[str, ArrayLike],
              weight: float = 1.0) -> Objective:
    """J of eq. (56) per loop and in total, from the errors and efforts of each loop key.

    ``errors`` and ``efforts`` must have the same keys; each entry as in ``loop_objective``.
    Raises ValueError naming the keys that differ, or the loop whose signals are invalid.
    """
    t = check_time_grid(t_s)
    if set(errors) != set(efforts):
        only_err = sorted(set(errors) - set(efforts), key=str)
        only_eff = sorted(set(efforts) - set(errors), key=str)
        raise ValueError("errors and efforts must have the same loop keys; in errors but not "
                         f"efforts: {only_err}, in efforts but not errors: {only_eff}")
    if not errors:
        raise ValueError("errors and efforts must contain at least one loop")
    per_loop = {}
    for key in errors:
        try:
            per_loop[key] = loop_objective(t, errors[key], efforts[key], weight)
        except ValueError as exc:
            raise ValueError(f"loop {key!r}: {exc}") from exc
    return Objective(per_loop=per_loop, total=float(sum(per_loop.values())))


def effort_u1(u1_n: ArrayLike, hover_thrust_n: ArrayLike, convention: str) -> NDArray[np.float64]:
    """The thrust effort U1 [N] entering J: unchanged (``absolute``, eq. 56 as printed) or
    ``hover_relative`` (U1 - m g). Returns a new array; the input is never modified."""
    if convention not in U1_CONVENTIONS:
        raise ValueError(f"unknown convention {convention!r}; accepted values: "
                         + ", ".join(repr(c) for c in U1_CONVENTIONS))
    u1 = np.array(u1_n, dtype=float)  # copy
    return u1 if convention == "absolute" else u1 - np.asarray(hover_thrust_n, dtype=float)


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2 * np.pi) - np.pi


def flight_objective(log: FlightLog, weights: Weights,
                     loops: tuple[str, ...] = INNER_LOOPS) -> dict[str, NDArray[np.float64]]:
    """J_k of every vehicle of a flight log, for each of ``loops`` (``LOOPS``): {loop: (N,)}.

    Non-finite samples (a diverged flight) count as ``NON_FINITE``, so J stays finite.
    """
    t = log.t_s
    odom = log.odometry

    def u(i: int) -> np.ndarray:
        return np.nan_to_num(log.u[:, :, i], nan=NON_FINITE)

    euler = euler_from_quats(odom[:, :, 6:10]) if set(loops) & {"roll", "pitch", "yaw"} else None
    out = {}
    with np.errstate(over="ignore", invalid="ignore"):
        for loop in loops:
            if loop == "position":
                error = np.abs(log.reference[:, None, 0:2] - odom[:, :, 0:2]).sum(axis=2)
                effort_sq = u(1) ** 2 + u(2) ** 2
            elif loop == "altitude":
                error = np.abs(log.reference[:, None, 2] - odom[:, :, 2])
                effort_sq = effort_u1(u(0), log.hover_thrust_n, weights.u1) ** 2
            elif loop in ("roll", "pitch", "yaw"):
                axis = ("roll", "pitch", "yaw").index(loop)
                error = np.abs(_wrap(log.attitude_ref[:, :, axis] - euler[:, :, axis]))
                effort_sq = u(1 + axis) ** 2
            else:
                raise ValueError(f"loop must be one of {', '.join(LOOPS)}, got {loop!r}")
            np.nan_to_num(error, copy=False, nan=NON_FINITE)
            out[loop] = _integral(t, error, effort_sq, weights.effort)
    return out
