"""Evaluators: J of a population of candidates, flown in-process or through SITL pairs.

* ``batch``: the whole population in one vectorized in-process flight (``tuning.flights.inprocess``), the
  same physics and control kernels the processes run.
* ``sitl``: every candidate in a fresh plant process and a fresh autopilot process, connected
  over UDP in lockstep, forked from the calling process (which should be warm:
  ``tuning.flights.template.warm_template``). A pair still flying after ``timeout_s`` is killed
  (``timeout``); a pair whose process fails is recorded as ``crashed``; neither stops the run,
  both get the finite ``DIVERGED_PENALTY``.

``evaluate`` is what executors send to their workers; it returns an ``Evaluation``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from link.launch import LaunchError
from tuning.analysis.scoring import score
from tuning.flights.inprocess import simulate
from tuning.flights.log import FlightLog
from tuning.flights.pairs import PairTimeout, fly_over_link
from tuning.search.problem import DIVERGED_PENALTY, TuningProblem

EVALUATORS = ("sitl", "batch")
STATUSES = ("ok", "diverged", "timeout", "crashed")


@dataclass(frozen=True)
class Evaluation:
    """Objective values (P,), a status per candidate (``STATUSES``), and per-pair start costs.

    ``start_s`` is the wall time to start each SITL pair (NaN for batch), ``wall_s`` the wall
    time the evaluation took where it ran, ``messages`` what went wrong with each candidate
    that timed out or crashed (empty otherwise).
    """

    objective: np.ndarray
    status: tuple[str, ...]
    start_s: np.ndarray
    wall_s: float
    messages: tuple[str, ...] = ()

    @property
    def failed(self) -> np.ndarray:
        return np.array([s != "ok" for s in self.status], dtype=bool)

    @staticmethod
    def concatenate(parts: list["Evaluation"], wall_s: float) -> "Evaluation":
        return Evaluation(np.concatenate([p.objective for p in parts]),
                          tuple(s for p in parts for s in p.status),
                          np.concatenate([p.start_s for p in parts]), wall_s,
                          tuple(m for p in parts for m in p.messages))


def default_timeout_s(problem: TuningProblem) -> float:
    """Timeout of one lockstep pair: 10 s plus the flight's duration (pairs run >= 10x real time)."""
    return 10.0 + max(s.duration_s for s in problem.scenarios)


def evaluate_batch(problem: TuningProblem, candidates: np.ndarray) -> Evaluation:
    """J of every candidate, flown together as one vectorized in-process flight per case
    (scenario, model and link condition; with the odometry and commands rounded to float32 as
    the wire does when a condition is impaired or the autopilot flies its filter, so that J is
    the one a SITL pair gives: ``TuningProblem.wire_float32``). A candidate that diverged in
    one case is not flown in the later ones: a divergence anywhere gives the penalty."""
    t0 = time.perf_counter()
    candidates = np.atleast_2d(candidates)
    matrix = problem.gain_matrix(candidates)
    wire = problem.wire_float32
    j = np.zeros((problem.n_cases, matrix.shape[0]))
    lost = np.zeros((problem.n_cases, matrix.shape[0]), dtype=bool)
    flying = np.arange(matrix.shape[0])
    for c in range(problem.n_cases):
        if flying.size:
            j[c, flying], lost[c, flying] = problem.cost(simulate(
                problem.setup(case=c), n_vehicles=flying.size, gain_matrix=matrix[flying],
                wire_float32=wire))
        flying = flying[~lost[c, flying]]
    total, diverged = problem.combined(j, lost)
    return Evaluation(total, tuple("diverged" if d else "ok" for d in diverged),
                      np.full(total.size, math.nan), time.perf_counter() - t0)


def fly_candidate_sitl(problem: TuningProblem, x: np.ndarray, timeout_s: float | None = None,
                       case: int = 0) -> tuple[FlightLog, dict]:
    """Fly one candidate through a forked plant-autopilot pair in case number ``case`` (see
    ``TuningProblem.setup``); (flight log, link statistics)."""
    return fly_over_link(problem.setup(problem.gains(x), case), fork=True,
                         timeout_s=timeout_s or default_timeout_s(problem))


def evaluate_sitl(problem: TuningProblem, candidates: np.ndarray,
                  timeout_s: float | None = None) -> Evaluation:
    """J of every candidate, each flown by its own forked SITL pair, one after the other."""
    t0 = time.perf_counter()
    candidates = np.atleast_2d(candidates)
    j = np.full(candidates.shape[0], DIVERGED_PENALTY)
    start = np.full(candidates.shape[0], math.nan)
    status, messages = [], []
    for i, x in enumerate(candidates):
        costs, failure = [], None
        for c in range(problem.n_cases):
            try:
                log, stats = fly_candidate_sitl(problem, x, timeout_s, c)
            except PairTimeout as exc:
                failure = ("timeout", f"{problem.names}={x.tolist()}: {exc}")
                break
            except (LaunchError, OSError, ValueError) as exc:
                failure = ("crashed", f"{problem.names}={x.tolist()}: {type(exc).__name__}: {exc}")
                break
            costs.append(problem.cost(log))
            start[i] = stats["start_s"] if c == 0 else start[i]
        if failure is not None:
            status.append(failure[0])
            messages.append(failure[1])
            continue
        cost, diverged = problem.combined([c[0] for c in costs], [c[1] for c in costs])
        j[i] = cost[0]
        status.append("diverged" if diverged[0] else "ok")
    return Evaluation(j, tuple(status), start, time.perf_counter() - t0, tuple(messages))


def evaluate(problem: TuningProblem, candidates: np.ndarray, evaluator: str,
             timeout_s: float | None = None) -> Evaluation:
    """J of ``candidates`` with the named evaluator (``EVALUATORS``)."""
    if evaluator == "batch":
        return evaluate_batch(problem, candidates)
    if evaluator == "sitl":
        return evaluate_sitl(problem, candidates, timeout_s)
    raise ValueError(f"evaluator must be one of {', '.join(EVALUATORS)}, got {evaluator!r}")


def fly_best(problem: TuningProblem, x: np.ndarray, evaluator: str,
             timeout_s: float | None = None) -> dict:
    """Step metrics of candidate ``x`` on the loop's axes, flown with ``evaluator`` under the
    first link condition.

    Returns ``{axis: {"rise_time_s", "overshoot_pct", "settling_time_s"}}`` for every axis the
    scenario steps (roll, pitch, yaw, z; x and y for the position loop).
    """
    if evaluator == "sitl":
        log, _ = fly_candidate_sitl(problem, x, timeout_s)
    else:
        log = simulate(problem.setup(problem.gains(x)))
    flown = score(log)
    keys = ("rise_time_s", "overshoot_pct", "settling_time_s")
    return {axis: {k: m.as_dict()[k] for k in keys} for axis, m in flown.metrics.items()
            if m.rise_time_s is not None}
