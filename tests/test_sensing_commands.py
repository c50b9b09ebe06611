"""``--sensors``, ``--sensor-seed``, ``--estimator`` and ``--ekf`` on ``quadsitl tune``,
``latency-sweep``, ``robustness`` and ``report``: the sensing travels with every flight (to
forked and spawned pairs, and pickled to worker processes), the batch tuner still gives the
SITL pair's J, and the defaults leave every flight what it was."""

from __future__ import annotations

import dataclasses
import json
import pickle
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from autopilot.control.gains import load_gains
from link.config import ConfigError, build
from tuning.analysis import latency_sweep as ls
from tuning.analysis import robustness as rb
from tuning.analysis.scoring import score
from tuning.cli import _parser
from tuning.cli import report as report_cli
from tuning.cli.tune import _config
from tuning.flights.inprocess import simulate
from tuning.flights.setup import FlightSetup, Sensing
from tuning.scenarios import load_scenario
from tuning.search.config import TuneConfig
from tuning.search.evaluators import evaluate_batch, fly_candidate_sitl
from tuning.search.executors import LocalExecutor
from tuning.search.problem import TuningProblem

ROOT = Path(__file__).resolve().parents[1]
QUADSITL = [sys.executable, "-m", "tuning.cli"]
EKF_SITL = Sensing.load("sitl", 0, "ekf")


@pytest.fixture(scope="module")
def short_roll():
    return dataclasses.replace(load_scenario("step-roll"), duration_s=1.0)


@pytest.fixture(scope="module")
def short_helix():
    return dataclasses.replace(load_scenario("helix"), name="helix-1s", duration_s=1.0)


def test_the_default_sensing_is_the_flight_before_sensors_existed(short_roll, airframe,
                                                                   vehicle_model):
    plain = FlightSetup(short_roll, load_gains("pd-ga"), airframe, vehicle_model)
    assert Sensing().default and Sensing().apply(plain) == plain
    problem = TuningProblem.for_loop(load_gains("pd-ga"), "roll", airframe, vehicle_model,
                                     scenario=short_roll)
    assert problem.setup() == dataclasses.replace(plain, gains_name=plain.gains.source)
    assert not problem.wire_float32  # the truth on a perfect link: the float64 batch as before
    sensed = dataclasses.replace(problem, sensing=EKF_SITL).setup()
    assert (sensed.sensors.name, sensed.estimator, sensed.sensor_seed) == ("sitl", "ekf", 0)
    assert not EKF_SITL.default


def test_a_tuning_evaluation_on_the_filter_costs_the_same_in_batch_as_on_sitl_pairs(
        short_roll, airframe, vehicle_model):
    """Each candidate is pickled to a spawned worker process, which forks its plant-autopilot
    pair: the pair's flight is the batch flight to the bit, so is J but for the summation over
    a population (the last digit), and it is not the truth's J."""
    truth = TuningProblem.for_loop(load_gains("pd-ga"), "roll", airframe, vehicle_model,
                                   scenario=short_roll)
    problem = dataclasses.replace(truth, sensing=EKF_SITL)
    assert pickle.loads(pickle.dumps(problem)) == problem
    candidates = np.array([[100.0, 3.21], [40.0, 1.5]])
    with LocalExecutor(2) as executor:
        sitl = executor.evaluate(problem, candidates, "sitl")
    batch = evaluate_batch(problem, candidates)
    assert sitl.status == batch.status == ("ok", "ok")
    np.testing.assert_allclose(sitl.objective, batch.objective, rtol=1e-12)
    pair, _ = fly_candidate_sitl(problem, candidates[1])
    alone = simulate(problem.setup(problem.gains(candidates[1])), wire_float32=True)
    for field in ("odometry", "estimate", "u", "command"):
        np.testing.assert_array_equal(getattr(pair, field), getattr(alone, field), err_msg=field)
    on_truth = evaluate_batch(truth, candidates).objective
    assert (np.abs(batch.objective - on_truth) > 1e-9 * on_truth).all()


def _config_of(**changes) -> TuneConfig:
    return build(TuneConfig, {"controller": "pd", "loop": "roll", "algo": "ga", **changes},
                 source="test")


def test_a_tune_runs_sensing_reaches_its_problems_and_its_command_line(airframe,
                                                                        vehicle_model):
    made = _config_of(sensors="realistic", sensor_seed=3, estimator="ekf", ekf="default")
    problem = made.problem(made.base_gains(), "roll", airframe, vehicle_model)
    assert problem.sensing == Sensing.load("realistic", 3, "ekf", "default")
    assert problem.wire_float32
    words = shlex.split(made.command())
    assert words[words.index("--sensors"):][:8] == ["--sensors", "realistic", "--sensor-seed",
                                                    "3", "--estimator", "ekf", "--ekf", "default"]
    assert _config(_parser().parse_args(words[1:])) == made
    assert "--sensors" not in _config_of().command()
    assert _config_of().problem(made.base_gains(), "roll", airframe,
                                vehicle_model).sensing == Sensing()


@pytest.mark.parametrize(("changes", "message"), [
    ({"sensor_seed": -1}, "sensor_seed"),
    ({"estimator": "kalman"}, "estimator"),
    ({"sensors": "no-such-profile"}, "sensor profile"),
    ({"ekf": "no-such-tuning"}, "estimator tuning"),
])
def test_a_bad_sensing_setting_of_a_tune_run_is_refused_by_name(changes, message):
    with pytest.raises(ConfigError, match=message):
        _config_of(**changes)


def test_a_sweep_point_on_the_filter_flies_the_same_in_process_as_on_a_spawned_pair(
        short_helix, airframe, vehicle_model):
    """The sensing reaches the spawned plant and autopilot (as files) and the compiled loop
    alike: the same goodness to the bit, and not the truth's."""
    gains = [("pd-ga", load_gains("pd-ga"))]
    args = (short_helix, gains, [0.002], 0.0, [0.0], airframe, vehicle_model, 4)
    [pair] = ls.sweep(*args, jobs=1, sensing=EKF_SITL)
    [inproc] = ls.sweep(*args, inprocess=True, sensing=EKF_SITL)
    [truth] = ls.sweep(*args, inprocess=True)
    assert pair.goodness_pct == inproc.goodness_pct and pair.objective == inproc.objective
    assert pair.goodness_pct["x"] != truth.goodness_pct["x"]


def test_robustness_flies_its_points_on_the_sensing_given(short_helix_file, airframe,
                                                           vehicle_model):
    helix = load_scenario(str(short_helix_file))
    [point] = rb.robustness(helix, [("pd-ga", load_gains("pd-ga"))], airframe, vehicle_model,
                            [0.0], [0.0], sensing=EKF_SITL)
    flown = score(simulate(EKF_SITL.apply(FlightSetup(helix, load_gains("pd-ga"), airframe,
                                                      vehicle_model, gains_name="pd-ga"))))
    assert point.objective == flown.objective.total
    run = subprocess.run(QUADSITL + ["robustness", str(short_helix_file), "--gains", "pd-ga",
                                     "--mass", "0", "--inertia", "0", "--sensors", "sitl",
                                     "--estimator", "ekf", "--json"],
                         capture_output=True, text=True, cwd=ROOT, timeout=300, check=True)
    data = json.loads(run.stdout)
    assert (data["sensors"], data["sensor_seed"], data["estimator"]) == ("sitl", 0, "ekf")
    assert data["points"][0]["J"] == pytest.approx(point.objective, rel=1e-12)


def test_report_paper_refuses_the_sensing_flags_of_report_vehicle():
    args = _parser().parse_args(["report", "paper", "--estimator", "ekf"])
    with pytest.raises(ConfigError, match="report paper: --sensors, --sensor-seed, --estimator "
                                          "and --ekf apply to report vehicle only"):
        report_cli.run(args)
