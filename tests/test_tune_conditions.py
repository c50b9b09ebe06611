"""Tuning for the vehicle as built: actuator and scenario choices, link conditions in J, and the
command line a run reproduces itself from."""

from __future__ import annotations

import dataclasses
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from autopilot.control.gains import load_gains, with_derived_laws
from autopilot.model import load_model
from link.config import ConfigError, build
from link.shaping import Impairment
from plant.airframe import load_airframe
from tuning.cli import _parser
from tuning.cli.tune import _config
from tuning.flights.template import warm_template
from tuning.search.evaluators import evaluate_batch, evaluate_sitl
from tuning.analysis.objective import flight_objective
from tuning.analysis.metrics import tracking_metrics
from tuning.analysis.scoring import score
from tuning.flights.inprocess import simulate
from tuning.search.defaults import actuator_defaults
from tuning.search.problem import (DIVERGED_PENALTY, LOOPS, TuningProblem, axis_nrmse_pct,
                                   saturated_time_s, summed_nrmse_pct, worst_nrmse_pct)
from tuning.search.tuner import TuneConfig
from tuning.scenarios import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def config(**changes) -> TuneConfig:
    return build(TuneConfig, {"controller": "smc", "loop": "roll", "algo": "mpso", **changes},
                 source="test")


def test_conditions_are_every_delay_with_every_loss():
    c = config(delays_s=[0.0, 0.005, 0.01], jitter_s=0.001, losses=[0.0, 0.05])
    assert c.conditions == tuple(Impairment(d, 0.001, loss) for loss in (0.0, 0.05)
                                 for d in (0.0, 0.005, 0.01))
    assert config().conditions == (Impairment(),)


def test_scenario_and_actuator_choices_reach_the_problem(airframe, vehicle_model):
    c = config(loop="all", actuator="esc", scenarios=["roll=step-roll-esc", "position=helix"])
    base = c.base_gains()
    roll = c.problem(base, "roll", airframe, vehicle_model)
    assert roll.scenario == load_scenario("step-roll-esc")
    pitch = c.problem(base, "pitch", airframe, vehicle_model)
    assert pitch.scenario.name == "step-pitch" and pitch.scenario.actuator == "esc"
    assert load_scenario("step-pitch").actuator == "ideal"
    assert c.problem(base, "position", airframe, vehicle_model).scenario.name == "helix"
    kept = config().problem(base, "pitch", airframe, vehicle_model)
    assert kept.scenario == load_scenario("step-pitch") and kept.link_seed == 0


def test_a_loop_tuned_on_several_scenarios_flies_each_under_each_condition(airframe,
                                                                           vehicle_model):
    """Cases are scenario-major; J combines all of them, exactly as the one-scenario problems'
    J of each case would (mean or worst)."""
    short = {name: dataclasses.replace(load_scenario(name), duration_s=1.0)
             for name in ("step-roll-esc", "step-roll")}
    conditions = (Impairment(0.002), Impairment(0.004, 0.001, 0.05))  # both on the float32 wire
    both = TuningProblem(load_gains("pd-esc"), "roll", short["step-roll-esc"], airframe,
                         vehicle_model, conditions=conditions, link_seed=3,
                         more_scenarios=(short["step-roll"],))
    assert both.n_cases == 4
    assert [(both.setup(case=k).scenario.name, both.setup(case=k).sensor_link)
            for k in range(4)] == [(n, c) for n in short for c in conditions]
    candidates = np.array([[2.0, 0.3], [1.0, 0.2], [60.0, 0.0]])
    singles = [dataclasses.replace(both, scenario=short[n], more_scenarios=(), conditions=(c,))
               for n in short for c in conditions]
    each = np.array([evaluate_batch(p, candidates).objective for p in singles])
    np.testing.assert_allclose(evaluate_batch(both, candidates).objective,
                               np.where(each.max(axis=0) >= DIVERGED_PENALTY, DIVERGED_PENALTY,
                                        each.mean(axis=0)), rtol=1e-12)
    worst = dataclasses.replace(both, combine="worst")
    np.testing.assert_allclose(evaluate_batch(worst, candidates).objective, each.max(axis=0),
                               rtol=1e-12)


def test_several_scenarios_of_a_loop_reach_its_problem(airframe, vehicle_model):
    c = config(loop="all", scenarios=["position=helix-esc,triangle-esc"])
    problem = c.problem(c.base_gains(), "position", airframe, vehicle_model)
    assert [s.name for s in problem.scenarios] == ["helix-esc", "triangle-esc"]


@pytest.mark.parametrize("entry", ["rol=step-roll-esc", "roll", "roll=", "roll=no-such-scenario",
                                   "roll=step-roll-esc,", "roll=,step-roll-esc"])
def test_a_bad_scenario_entry_is_refused_with_its_name(entry):
    with pytest.raises(ConfigError, match="roll"):
        config(scenarios=[entry])


def test_bad_link_flags_exit_2_with_the_flag_named(tmp_path):
    run = subprocess.run([sys.executable, "-m", "tuning.cli", "tune", "--controller", "pd",
                          "--loop", "roll", "--algo", "ga", "--loss", "120%",
                          "--out", str(tmp_path / "run")], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert run.returncode == 2
    assert "loss must be in [0, 100) %, got '120%'" in run.stderr
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("changes", [
    {},
    {"loop": "all", "evaluator": "batch", "seed": 7, "trials": 3, "budget": 200,
     "actuator": "esc", "scenarios": ["roll=step-roll-esc", "position=helix-esc,triangle-esc"],
     "delays_s": [0.0, 0.01], "jitter_s": 0.001, "losses": [0.05], "combine": "worst",
     "weights": {"effort": 0.002}, "population": 12, "max_generations": 5, "verify_top": 2,
     "options": ["saturation=airframe", "mixer=airmode", "tilt_limit_deg=30"],
     "start": "smc-esc-ga", "search_span": 4.0, "objective": "total",
     "validate": ["helix-esc", "triangle-esc"], "validate_links": 3,
     "validate_objective": "nrmse", "mass_scales": [0.7, 1.3], "inertia_scales": [0.7, 1.0]},
    {"actuator": "esc", "loop": "all", "evaluator": "batch", "seed": 5, "trials": 1,
     **actuator_defaults("esc")},
    {"actuator": "esc", "loop": "all", **actuator_defaults("esc"), "integral": False,
     "bounds": "paper", "scenarios": ["roll=hover-esc"], "losses": [0.0]},
])
def test_the_command_of_a_run_makes_the_same_run(changes):
    made = config(**changes)
    args = _parser().parse_args(shlex.split(made.command())[1:])
    assert _config(args) == made


def test_combining_conditions_mean_worst_and_divergence(airframe, vehicle_model):
    problem = TuningProblem.for_loop(load_gains("pd-ga"), "roll", airframe, vehicle_model)
    j = np.array([[1.0, 2.0, 3.0], [3.0, 4.0, DIVERGED_PENALTY]])
    lost = np.array([[False, False, False], [False, False, True]])
    mean, lost_mean = problem.combined(j, lost)
    np.testing.assert_array_equal(mean, [2.0, 3.0, DIVERGED_PENALTY])
    np.testing.assert_array_equal(lost_mean, [False, False, True])
    worst = TuningProblem(**{**problem.__dict__, "combine": "worst"}).combined(j, lost)[0]
    np.testing.assert_array_equal(worst, [3.0, 4.0, DIVERGED_PENALTY])
    with pytest.raises(ValueError, match="combine must be one of mean, worst"):
        TuningProblem(**{**problem.__dict__, "combine": "median"})


def test_a_sitl_candidate_flies_every_condition_and_j_is_their_mean():
    warm_template()
    """Two conditions: the combined J of a SITL evaluation is the mean of the two J that each
    condition gives alone, each the lockstep flight of that condition and seed."""
    scenario = load_scenario("step-roll")
    conditions = (Impairment(0.002), Impairment(0.004, 0.001, 0.05))  # both on the float32 wire
    both = TuningProblem(with_derived_laws(load_gains("smc-ga")), "roll", scenario,
                         load_airframe(), load_model(),
                         conditions=conditions, link_seed=3)
    x = np.array([[92.59, 72.72]])
    alone = [evaluate_sitl(TuningProblem(**{**both.__dict__, "conditions": (c,)}), x).objective[0]
             for c in conditions]
    combined = evaluate_sitl(both, x)
    assert combined.status == ("ok",)
    assert alone[0] != alone[1]
    assert combined.objective[0] == pytest.approx(np.mean(alone), rel=1e-12)


def test_the_batch_evaluator_gives_the_sitl_j_under_link_conditions():
    """Latency-aware tuning at batch speed: with delay, jitter and loss both ways, the batch J
    of every candidate is the J of its own lockstep pair (float32 wire rounding modelled)."""
    warm_template()
    conditions = (Impairment(), Impairment(0.001, 0.001, 0.05))
    problem = TuningProblem(with_derived_laws(load_gains("smc-ga")), "roll",
                            dataclasses.replace(load_scenario("step-roll"), duration_s=1.0),
                            load_airframe(), load_model(), conditions=conditions, link_seed=5)
    x = np.array([[92.59, 72.72], [60.0, 40.0], [120.0, 90.0]])
    batch, sitl = evaluate_batch(problem, x), evaluate_sitl(problem, x)
    assert batch.status == sitl.status == ("ok", "ok", "ok")
    np.testing.assert_allclose(batch.objective, sitl.objective, rtol=1e-6)


def test_options_replace_the_base_gains_options_and_are_checked():
    base = config(options=["saturation=airframe", "mixer=airmode", "tilt_limit_deg=30"]).base_gains()
    smc = load_gains("smc-ga")
    assert (base.options.saturation, base.options.mixer, base.options.tilt_limit_deg) \
        == ("airframe", "airmode", 30.0)
    assert base.roll == smc.roll and smc.options.saturation == "thrust"
    with pytest.raises(ConfigError, match="--option: key 'mixer' must be one of priority, airmode"):
        config(options=["mixer=air"]).base_gains()
    with pytest.raises(ConfigError, match="must be KEY=VALUE"):
        config(options=["airmode"]).base_gains()


def test_a_search_span_bounds_each_gain_around_its_base(airframe, vehicle_model):
    problem = TuningProblem.for_loop(load_gains("pd-esc"), "position", airframe, vehicle_model)
    spanned = dataclasses.replace(problem, span=4.0)
    lower, upper = spanned.bounds
    base = np.array([2.0, 2.5, 2.0, 2.5])  # pd-esc's x and y kp, kd
    np.testing.assert_allclose(lower, base / 4.0)
    np.testing.assert_allclose(upper, base * 4.0)
    np.testing.assert_array_equal(problem.bounds[1], np.full(4, 100.0))
    zero = dataclasses.replace(spanned, base=dataclasses.replace(
        spanned.base, x=dataclasses.replace(spanned.base.x, kd=0.0)))
    assert zero.bounds[0][1] == 0.0 and zero.bounds[1][1] == 100.0
    with pytest.raises(ValueError, match="span must be above 1"):
        dataclasses.replace(problem, span=1.0)


def test_a_candidate_lost_in_one_case_is_not_flown_again_and_j_is_unchanged(airframe,
                                                                          vehicle_model):
    """The batch evaluator skips a diverged candidate's later cases; J and the statuses are
    those of flying every candidate in every case (computed here case by case)."""
    problem = TuningProblem(load_gains("pd-esc"), "roll", load_scenario("helix-start-esc"),
                            airframe, vehicle_model,
                            conditions=(Impairment(), Impairment(0.01, 0.001, 0.05)),
                            model_scales=((1.0, 1.0), (1.0, 0.7)), objective="total")
    # the second diverges in the first case, the fourth only under the delay (second case)
    candidates = np.array([[1.5, 0.25], [8.0, 0.02], [1.0, 0.2], [0.25, 1.2]])
    every = [problem.cost(simulate(problem.setup(case=c), n_vehicles=4,
                                   gain_matrix=problem.gain_matrix(candidates),
                                   wire_float32=problem.wire_float32))
             for c in range(problem.n_cases)]
    j, lost = problem.combined(np.array([e[0] for e in every]), np.array([e[1] for e in every]))
    assert lost.tolist() == [False, True, False, True]  # both kinds, so the skip is exercised
    evaluation = evaluate_batch(problem, candidates)
    np.testing.assert_array_equal(evaluation.objective, j)
    assert evaluation.status == tuple("diverged" if x else "ok" for x in lost)


def test_the_total_objective_is_the_sum_of_every_loops_term(airframe, vehicle_model):
    scenario = dataclasses.replace(load_scenario("helix-start-esc"), duration_s=2.0)
    problem = TuningProblem(load_gains("pd-esc"), "roll", scenario, airframe, vehicle_model)
    total = dataclasses.replace(problem, objective="total")
    candidates = np.array([[2.0, 0.3], [1.0, 0.2]])
    log = simulate(problem.setup(), n_vehicles=2, gain_matrix=problem.gain_matrix(candidates))
    terms = flight_objective(log, problem.weights, LOOPS)
    np.testing.assert_allclose(evaluate_batch(total, candidates).objective,
                               sum(terms.values()), rtol=1e-12)
    np.testing.assert_allclose(evaluate_batch(problem, candidates).objective, terms["roll"],
                               rtol=1e-12)
    with pytest.raises(ValueError, match="objective must be one of loop, total, vehicle, nrmse"):
        dataclasses.replace(problem, objective="sum")


def test_the_vehicle_objective_adds_the_rotors_time_at_their_limits_and_the_summed_nrmse(
        airframe, vehicle_model):
    """J of ``vehicle`` = the total + weights.saturation x the time at a speed limit +
    weights.tracking x the NRMSE of x, y and z summed; the time counted here rotor by rotor and tick by
    tick (a rectangle rule, against the problem's trapezoid: equal to within one tick), the
    NRMSE as eq. (60) prints it, ||e|| / ||x_d - mean(x_d)||; a log held at the floor counts
    its whole duration."""
    scenario = dataclasses.replace(load_scenario("helix-start-esc"), duration_s=2.0)
    problem = TuningProblem(load_gains("pd-esc"), "roll", scenario, airframe, vehicle_model,
                            objective="vehicle")
    candidates = np.array([[6.0, 0.02], [1.0, 0.2]])
    log = simulate(problem.setup(), n_vehicles=2, gain_matrix=problem.gain_matrix(candidates))
    total = sum(flight_objective(log, problem.weights, LOOPS).values())
    floor = vehicle_model.rotor_speed_min_rad_s / vehicle_model.rotor_speed_max_rad_s
    dt = log.t_s[1] - log.t_s[0]
    counted = np.zeros(2)
    for k in range(log.t_s.size - 1):
        for v in range(2):
            counted[v] += dt * sum(c <= floor + 1e-6 or c >= 1 - 1e-6
                                   for c in log.command[k, v]) / 4
    ref = log.reference[:, :3]
    nrmse = np.array([sum(100 * np.sqrt(np.sum((ref[:, i] - log.odometry[:, v, i]) ** 2)
                                        / np.sum((ref[:, i] - ref[:, i].mean()) ** 2))
                          for i in range(3)) for v in range(2)])
    j = evaluate_batch(problem, candidates).objective
    weights = problem.weights
    np.testing.assert_allclose(j - total - weights.tracking * nrmse,
                               weights.saturation * counted, atol=weights.saturation * dt)
    assert counted[0] > counted[1] + 0.3  # the swinging candidate rides its limits longer
    held = dataclasses.replace(log, command=np.full_like(log.command, floor))
    np.testing.assert_allclose(saturated_time_s(held, vehicle_model),
                               log.t_s[-1] - log.t_s[0], rtol=1e-12)


def test_the_nrmse_objective_is_100_less_the_worst_axis_goodness(airframe, vehicle_model):
    """The reports' figure (eq. 60-61 through ``score``), per candidate of a batch: two
    position loops on the first 3 s of the helix."""
    scenario = dataclasses.replace(load_scenario("helix-start-esc"), duration_s=3.0)
    problem = TuningProblem(load_gains("pd-esc"), "position", scenario, airframe, vehicle_model,
                            objective="nrmse")
    candidates = np.array([[6.0, 3.5, 6.0, 3.5], [1.0, 1.0, 1.0, 1.0]])
    j = evaluate_batch(problem, candidates).objective
    for row, x in zip(j, candidates):
        flown = score(simulate(problem.setup(problem.gains(x))))
        assert row == pytest.approx(100 - min(flown.metrics[a].goodness_pct for a in "xyz"),
                                    rel=1e-9)
    assert j[0] != j[1]  # two flights, two figures: not one value broadcast


def test_the_batched_nrmse_gives_tracking_metrics_digits_and_marks_what_has_none(
        airframe, vehicle_model):
    """``axis_nrmse_pct`` flies every vehicle at once; its figures are those of the reports'
    ``tracking_metrics`` to the last digit (a tuner's pick must not depend on the batch), a
    constant reference gives none (NaN, skipped by the worst and the sum), a non-finite state
    inf on every axis."""
    scenario = dataclasses.replace(load_scenario("helix-start-esc"), duration_s=2.0)
    problem = TuningProblem(load_gains("pd-esc"), "position", scenario, airframe, vehicle_model)
    candidates = np.array([[6.0, 3.5, 6.0, 3.5], [1.0, 1.0, 1.0, 1.0], [3.0, 2.0, 3.0, 2.0]])
    log = simulate(problem.setup(), n_vehicles=3, gain_matrix=problem.gain_matrix(candidates))
    got = axis_nrmse_pct(log)
    for v in range(3):
        for i in range(3):
            assert got[v, i] == tracking_metrics(log.reference[:, i],
                                                 log.odometry[:, v, i]).nrmse_pct
    flat = log.reference.copy()
    flat[:, 2] = flat[0, 2]
    odometry = log.odometry.copy()
    odometry[-1, 1, 0] = np.nan
    broken = dataclasses.replace(log, reference=flat, odometry=odometry)
    marked = axis_nrmse_pct(broken)
    assert np.isnan(marked[[0, 2], 2]).all() and np.isinf(marked[1]).all()
    np.testing.assert_array_equal(worst_nrmse_pct(broken)[[0, 2]], got[[0, 2], :2].max(axis=1))
    np.testing.assert_array_equal(summed_nrmse_pct(broken)[[0, 2]], got[[0, 2], :2].sum(axis=1))
