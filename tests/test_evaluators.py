"""SITL evaluation: candidates flown by plant-autopilot pairs forked from a warm template.

Every pair is two real processes exchanging MAVLink over loopback UDP in lockstep.
"""

import dataclasses
import os

import numpy as np
import pytest

from autopilot.control.gains import load_gains
from autopilot.model import load_model
from link.shaping import Impairment
from tuning.flights.pairs import fly_over_link
from tuning.flights.setup import FlightSetup
from tuning.flights.template import warm_template
from tuning.scenarios import load_scenario
from tuning.search.evaluators import evaluate, evaluate_batch, evaluate_sitl
from tuning.search.executors import LocalExecutor, split_population
from tuning.search.problem import DIVERGED_PENALTY, TuningProblem


def _children() -> list[str]:
    """Command lines of this process's children, except multiprocessing's resource tracker
    (one per interpreter once a spawn pool ran, gone when the interpreter exits)."""
    pid = os.getpid()
    with open(f"/proc/{pid}/task/{pid}/children") as f:
        pids = f.read().split()
    lines = []
    for child in pids:
        try:
            with open(f"/proc/{child}/cmdline") as f:
                lines.append(f.read().replace("\0", " ").strip())
        except FileNotFoundError:  # exited meanwhile
            continue
    return [line for line in lines if "resource_tracker" not in line]


@pytest.fixture(scope="module")
def warm():
    warm_template()


@pytest.fixture(scope="module")
def problem(airframe):
    return TuningProblem.for_loop(load_gains("pd-ga"), "roll", airframe, load_model())


def test_forked_pair_flies_bit_for_bit_like_two_fresh_interpreters(warm):
    """The template builds the loops itself; the flight equals the command-line processes'."""
    scenario = dataclasses.replace(load_scenario("helix"), duration_s=1.0)
    impaired = Impairment(delay_s=0.002, jitter_s=0.001, loss=0.02)
    setup = FlightSetup.of(scenario, load_gains("smc-ga"), sensor_link=impaired, link_seed=3)
    forked, fstats = fly_over_link(setup, fork=True)
    spawned, sstats = fly_over_link(setup)
    np.testing.assert_array_equal(forked.odometry, spawned.odometry)
    np.testing.assert_array_equal(forked.u, spawned.u)
    assert fstats["sensor_lost"] == sstats["sensor_lost"] > 0
    assert 0 < fstats["start_s"] < sstats["start_s"]
    assert _children() == []


def test_sitl_objective_matches_the_batch_flight(warm, problem):
    """Same physics and control code: only the float32 wire format separates the two."""
    candidates = np.array([[100.0, 3.21], [40.0, 1.5], [100.0, 0.2]])
    sitl = evaluate_sitl(problem, candidates)
    batch = evaluate_batch(problem, candidates)
    assert sitl.status == batch.status
    np.testing.assert_allclose(sitl.objective, batch.objective, rtol=1e-3)
    assert np.isfinite(sitl.start_s).all() and np.isnan(batch.start_s).all()


def test_a_hanging_pair_is_killed_at_the_timeout(warm, problem):
    # an hour of flight: minutes of wall time on any machine, never done within the timeout
    hour = dataclasses.replace(problem, scenario=dataclasses.replace(problem.scenario,
                                                                     duration_s=3600.0))
    evaluation = evaluate(hour, np.array([[100.0, 3.21], [50.0, 2.0]]), "sitl", timeout_s=0.5)
    assert evaluation.status == ("timeout", "timeout")
    assert (evaluation.objective == DIVERGED_PENALTY).all()
    assert _children() == []


def test_a_crashing_pair_is_recorded_and_the_next_one_flies(warm, problem, airframe):
    # 300 Hz does not divide the 1 kHz physics rate: both processes refuse to start
    bad = dataclasses.replace(problem.base, options=dataclasses.replace(problem.base.options,
                                                                        inner_rate_hz=300.0))
    crashing = dataclasses.replace(problem, base=bad)
    evaluation = evaluate(crashing, np.array([[100.0, 3.21]]), "sitl")
    assert evaluation.status == ("crashed",) and evaluation.objective[0] == DIVERGED_PENALTY
    assert evaluate(problem, np.array([[100.0, 3.21]]), "sitl").status == ("ok",)
    assert _children() == []


def test_local_workers_return_results_in_candidate_order(problem):
    candidates = np.array([[100.0, 3.21], [40.0, 1.5], [100.0, -3.0], [70.0, 2.0]])
    with LocalExecutor(2) as executor:
        parallel = executor.evaluate(problem, candidates, "sitl")
    sequential = evaluate_sitl(problem, candidates)
    np.testing.assert_array_equal(parallel.objective, sequential.objective)
    assert parallel.status == sequential.status
    assert parallel.status[2] == "diverged"
    assert _children() == []


@pytest.mark.parametrize("evaluator, workers, sizes", [
    ("sitl", 2, [1, 1, 1, 1, 1]), ("batch", 2, [3, 2]), ("batch", 1, [5]), ("batch", 4, [2, 2, 1]),
])
def test_populations_are_split_the_same_way_on_every_executor(evaluator, workers, sizes):
    tasks = split_population(np.zeros((5, 2)), evaluator, workers)
    assert [len(t) for t in tasks] == sizes
