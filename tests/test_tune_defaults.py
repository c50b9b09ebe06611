"""What ``quadsitl tune --actuator esc`` sets, the tied (symmetric) variables, the start and
the model cases of a tuning problem."""

from __future__ import annotations

import dataclasses
import shlex

import numpy as np
import pytest

from autopilot.control.gains import load_gains, pack_gains
from autopilot.model import load_model
from link.config import ConfigError, build
from link.shaping import Impairment
from plant.airframe import load_airframe
from tuning.cli import _parser
from tuning.cli.tune import _config
from tuning.search.bounds import design_point
from tuning.search.config import TuneConfig
from tuning.search.defaults import actuator_defaults
from tuning.search.evaluators import Evaluation
from tuning.search.tuner import TuningRun
from tuning.search.problem import DIVERGED_PENALTY
from tuning.search.validation import FLOOR_PENALTY, floored, validation_values

PLAIN = "tune --controller smc --loop all --algo mpso --actuator esc --evaluator batch --trials 1 --seed 5"


def plain(extra: str = "") -> TuneConfig:
    return _config(_parser().parse_args(shlex.split(PLAIN + " " + extra)))


def test_the_esc_actuator_sets_the_study_defaults_and_a_flag_wins():
    config = plain()
    for name, value in actuator_defaults("esc").items():
        got = getattr(config, name)
        assert (tuple(got) if isinstance(got, (list, tuple)) else got) == \
            (tuple(value) if isinstance(value, (list, tuple)) else value), name
    assert config.stages == ("roll", "yaw", "position", "altitude")
    assert plain("--combine mean --no-symmetric --budget 50").combine == "mean"
    assert plain("--no-symmetric").stages == ("roll", "pitch", "yaw", "altitude", "position")
    # the command written into a run's files is the plain one
    assert config.command() == ("quadsitl tune --controller smc --loop all --algo mpso "
                                "--trials 1 --seed 5 --evaluator batch --actuator esc")
    # the command names the perfect link beside 10 ms: it tunes on both
    both = plain("--delays 0,10ms --jitter 1ms")
    assert both.delays_s == (0.0, 0.01) and dataclasses.replace(both, delays_s=(0.01,)) == config
    ideal = _config(_parser().parse_args(shlex.split(
        "tune --controller pd --loop roll --algo ga")))
    assert (ideal.bounds, ideal.objective, ideal.combine) == ("paper", "loop", "mean")


@pytest.mark.parametrize("controller", ["pd", "smc", "bsc"])
def test_tied_variables_set_both_loops_with_the_same_poles(controller):
    config = build(TuneConfig, {"controller": controller, "loop": "all", "algo": "ga",
                                **actuator_defaults("esc"), "actuator": "esc"}, source="test")
    model = load_model()
    base = config.base_gains(model)
    assert base == design_point(base, model)  # the loops not tuned yet fly the design point
    roll = config.problem(base, "roll", load_airframe(), model)
    position = config.problem(base, "position", load_airframe(), model)
    assert roll.names[0].startswith("rp.") and position.names == ["xy.kp", "xy.kd", "xy.ki"]
    x = roll.base_candidate() * 1.3
    gains = roll.gains(x)
    scale = model.inertia_kg_m2[1] / model.inertia_kg_m2[0] if controller == "pd" else 1.0
    first, second = roll.names[0].split(".")[1], roll.names[1].split(".")[1]
    assert getattr(gains.pitch, first) == pytest.approx(getattr(gains.roll, first) * scale)
    assert getattr(gains.pitch, second) == pytest.approx(getattr(gains.roll, second) * scale)
    np.testing.assert_array_equal(roll.gain_matrix(x[None])[0], pack_gains(gains))
    y = position.base_candidate() * 0.8
    moved = position.gains(y)
    assert moved.x == moved.y and moved.x.ki == pytest.approx(y[2])
    np.testing.assert_array_equal(position.gain_matrix(y[None])[0], pack_gains(moved))
    lower, upper = position.bounds
    assert np.all(lower == 0) and np.all(position.base_candidate() <= upper)


def test_start_file_seeds_every_trial_and_a_wrong_controller_is_refused(tmp_path):
    config = plain("--start smc-esc-pso --budget 2 --population 2")
    run = TuningRun(tmp_path, config, {"completed": [], "current": None, "history": []})
    problem = run.stage_problem(0)
    seeded = config.optimizer(*problem.bounds, 0, problem.candidate_of(run.start))
    np.testing.assert_allclose(seeded.ask()[0], problem.candidate_of(load_gains("smc-esc-pso")))
    assert run.base == load_gains("smc-esc-pso")  # without --gains the start is the base too
    with pytest.raises(ConfigError, match="--start pd-esc-ga holds pd gains, but --controller "
                                          "is smc"):
        plain("--start pd-esc-ga")


def test_model_cases_scale_the_believed_model_every_combination():
    config = plain("--mass 0.7,1.3 --inertia 0.7,1 --delays 0,10ms")
    assert config.model_scales == ((0.7, 0.7), (0.7, 1.0), (1.3, 0.7), (1.3, 1.0))
    model = load_model()
    problem = config.problem(config.base_gains(model), "yaw", load_airframe(), model)
    assert problem.n_cases == 2 * 4 * 2  # scenarios x models x link conditions
    believed = [problem.setup(case=c).model for c in range(problem.n_cases)]
    assert believed[2].mass_kg == pytest.approx(0.7 * model.mass_kg)  # scenario 0, model 1
    assert believed[2].inertia_kg_m2 == pytest.approx(model.inertia_kg_m2)
    assert believed[4].inertia_kg_m2 == pytest.approx(tuple(0.7 * i for i in model.inertia_kg_m2))
    assert problem.setup(case=9).scenario.name == "triangle-start-esc"
    with pytest.raises(ConfigError, match="--mass: 0 is out of range"):
        plain("--mass 0,1")
    with pytest.raises(ConfigError, match="--inertia: a value given twice"):
        plain("--inertia 1,1")


def test_validation_flies_the_nominal_model_and_the_perfect_link_too():
    config = plain()  # the defaults: the model corner only, one impaired link
    model = load_model()
    base = config.base_gains(model)
    tuning = config.problem(base, "roll", load_airframe(), model)
    assert tuning.model_scales == ((0.7, 0.7),) and Impairment() not in tuning.conditions
    problem = config.validation_problem(base, "roll", load_airframe(), model)
    assert problem.model_scales == ((1.0, 1.0),)
    assert problem.conditions == (Impairment(),) + tuning.conditions
    assert [s.name for s in problem.scenarios] == ["helix-esc", "triangle-esc"]


class _Recorder:
    """An executor that records what it is asked to fly and answers J = the link seed."""

    def __init__(self):
        self.asked = []

    def evaluate(self, problem, candidates, evaluator, timeout_s=None):
        self.asked.append((problem.link_seed, problem.conditions))
        n = len(candidates)
        return Evaluation(np.full(n, float(problem.link_seed)), ("ok",) * n,
                          np.full(n, np.nan), 0.0)


def test_validation_flies_the_perfect_link_once_and_each_impaired_link_on_every_seed():
    model = load_model()
    config = plain()
    problem = config.validation_problem(config.base_gains(model), "roll", load_airframe(), model)
    recorder = _Recorder()
    value, failed = validation_values(problem, np.zeros((2, 2)), 3, 5, recorder, "batch")
    impaired = tuple(c for c in problem.conditions if c != Impairment())
    assert recorder.asked == [(1005, problem.conditions), (1006, impaired), (1007, impaired)]
    np.testing.assert_array_equal(value, [1007.0, 1007.0])  # the worst of the three
    assert not failed.any()
    perfect = dataclasses.replace(problem, conditions=(Impairment(),))
    recorder = _Recorder()
    validation_values(perfect, np.zeros((1, 2)), 3, 5, recorder, "batch")
    assert recorder.asked == [(1005, (Impairment(),))]  # nothing to fly again


def test_the_floor_flies_the_first_validation_track_on_every_cell_of_the_model_grid():
    model = load_model()
    config = plain()
    validation = config.validation_problem(config.base_gains(model), "roll", load_airframe(),
                                           model)
    floor = config.floor_problem(validation)
    assert [s.name for s in floor.scenarios] == ["helix-esc"]
    assert floor.conditions == (Impairment(),) and floor.combine == "worst"
    assert floor.objective == "nrmse" and floor.n_cases == 9
    assert floor.model_scales[0] == (0.7, 0.7) and floor.model_scales[-1] == (1.3, 1.3)
    assert floor.base == validation.base and floor.box == validation.box
    narrow = plain("--validate-mass 1.3 --validate-inertia 0.7,1 --validate-floor 90")
    assert narrow.floor_problem(validation).model_scales == ((1.3, 0.7), (1.3, 1.0))
    assert narrow.validate_floor_pct == 90.0
    assert narrow.command().endswith("--validate-floor 90 --validate-mass 1.3 "
                                     "--validate-inertia 0.7,1")
    with pytest.raises(ConfigError, match="--validate-mass: 0 is out of range"):
        plain("--validate-mass 0,1")
    with pytest.raises(ConfigError, match="validate_floor_pct"):
        plain("--validate-floor 100")


@pytest.mark.parametrize("value, failed, worst_cell, expected", [
    (2.0, False, 4.9, 2.0),                             # keeps the floor: its own value
    (1.0, False, 5.1, FLOOR_PENALTY + 5.1),             # below it: ranked by the violation
    (1.0, False, np.nan, 2 * FLOOR_PENALTY),            # a cell without a figure: the worst
    (1.0, False, DIVERGED_PENALTY, 2 * FLOOR_PENALTY),  # a cell diverged
    (DIVERGED_PENALTY, True, 1.0, DIVERGED_PENALTY),    # the nominal flights diverged
])
def test_floored_is_debs_rule(value, failed, worst_cell, expected):
    [got] = floored(np.array([value]), np.array([failed]), np.array([worst_cell]), 95.0)
    assert got == pytest.approx(expected, rel=1e-15)


def test_floored_ranks_every_candidate_that_keeps_the_floor_first():
    value = np.array([1.0, 3.0, 2.0, 0.5])
    worst_cell = np.array([6.0, 4.0, 5.0, 30.0])
    order = np.argsort(floored(value, np.zeros(4, bool), worst_cell, 95.0))
    assert order.tolist() == [2, 1, 0, 3]  # kept by value, then the violations in order


def test_validation_offers_each_trials_best_distinct_candidates():
    from tuning.search.tuner import _offered
    trial = {"best_x": [1.0, 2.0], "archive": [[0.1, [1.0, 2.0]], [0.2, [1.0, 2.5]],
                                                [0.3, [1.0, 2.5]], [0.4, [3.0, 2.0]]]}
    assert _offered(trial, 1) == [(1.0, 2.0)]
    assert _offered(trial, 3) == [(1.0, 2.0), (1.0, 2.5), (3.0, 2.0)]
    assert dataclasses.replace(plain(), validate_top=2).validate_top == 2


def test_a_validation_cap_keeps_every_trials_best_then_takes_the_next_best_in_turn():
    from tuning.search.tuner import validated
    offered = [[(1.0,), (2.0,), (3.0,)], [(4.0,), (2.0,), (5.0,)], [(6.0,), (7.0,)]]
    assert validated(offered, 0) == offered
    # three bests, then the first trial's second best; the second trial's is the same one
    assert validated(offered, 4) == [[(1.0,), (2.0,)], [(4.0,), (2.0,)], [(6.0,)]]
    assert validated(offered, 1) == [[(1.0,)], [(4.0,)], [(6.0,)]]  # never a trial without
    assert validated([[(1.0,), (2.0,), (3.0,)]], 2) == [[(1.0,), (2.0,)]]
    assert plain().validate_max == 20 and plain("--validate-max 3").validate_max == 3


def test_the_archive_keeps_each_candidate_once():
    from tuning.search.tuner import _distinct_best
    archive = [[0.5, [1.0, 2.0]], [0.5, [1.0, 2.0]], [0.7, [2.0, 2.0]], [0.4, [3.0, 1.0]],
               [0.5, [1.0, 2.0]]]
    assert _distinct_best(archive, 2) == [[0.4, [3.0, 1.0]], [0.5, [1.0, 2.0]]]
    assert len(_distinct_best(archive, 5)) == 3


class _Scored:
    """An executor whose every candidate scores its distance to ``best`` (no flights): the
    validation's bookkeeping alone."""

    workers = 1

    def __init__(self, best):
        self.best = np.asarray(best, dtype=float)

    def evaluate(self, problem, candidates, evaluator, timeout_s=None):
        from tuning.search.evaluators import Evaluation
        j = np.linalg.norm(np.atleast_2d(candidates) - self.best, axis=1)
        return Evaluation(j, ("ok",) * j.size, np.full(j.size, np.nan), 0.0)


@pytest.mark.parametrize("incoming_wins", [True, False])
def test_a_stage_keeps_its_incoming_gains_when_no_trial_validates_better(tmp_path,
                                                                       incoming_wins):
    config = plain("--trials 2 --loop yaw")
    run = TuningRun(tmp_path, config, {"completed": [], "current": None, "history": []})
    problem = run.stage_problem(0)
    incoming = problem.base_candidate()
    tried = [incoming * 1.5, incoming * 0.4]
    run.state["completed"] = [
        {"stage": 0, "loop": "yaw", "trial": k, "best_j": 1.0 + k, "best_x": x.tolist(),
         "archive": [[1.0 + k, x.tolist()]], "names": problem.names} for k, x in enumerate(tried)]
    run._validate(0, _Scored(incoming if incoming_wins else tried[1]))
    if incoming_wins:
        assert run.state["kept"]["0"]["x"] == pytest.approx(incoming.tolist())
        np.testing.assert_allclose(run.stage_x(0), incoming)
    else:
        assert "kept" not in run.state
        np.testing.assert_allclose(run.stage_x(0), tried[1])


class _Floored(_Scored):
    """``_Scored``, but on the floor's model grid every candidate far from ``robust`` loses
    the vehicle (20 % NRMSE)."""

    def __init__(self, best, robust):
        super().__init__(best)
        self.robust = np.asarray(robust, dtype=float)
        self.grids = 0

    def evaluate(self, problem, candidates, evaluator, timeout_s=None):
        evaluation = super().evaluate(problem, candidates, evaluator, timeout_s)
        if len(problem.model_scales) == 1:
            return evaluation
        self.grids += 1
        near = np.linalg.norm(np.atleast_2d(candidates) - self.robust, axis=1) < 1e-9
        return dataclasses.replace(evaluation, objective=np.where(near, 4.0, 20.0))


def test_the_stage_gives_the_best_candidate_that_keeps_the_floor(tmp_path):
    config = plain("--trials 2 --loop yaw")
    run = TuningRun(tmp_path, config, {"completed": [], "current": None, "history": []})
    problem = run.stage_problem(0)
    tried = [problem.base_candidate() * 1.5, problem.base_candidate() * 0.4]
    run.state["completed"] = [
        {"stage": 0, "loop": "yaw", "trial": k, "best_j": 1.0 + k, "best_x": x.tolist(),
         "archive": [[1.0 + k, x.tolist()]], "names": problem.names} for k, x in enumerate(tried)]
    executor = _Floored(best=tried[0], robust=tried[1])  # the nominal's best is not robust
    run._validate(0, executor)
    assert executor.grids == 1  # one batch of floor flights for every candidate
    np.testing.assert_allclose(run.stage_x(0), tried[1])
    first, second = run.trials_of(0)
    assert first["validation_floor_goodness_pct"] == pytest.approx(80.0)
    assert second["validation_floor_goodness_pct"] == pytest.approx(96.0)
    assert first["validation_j"] > FLOOR_PENALTY > second["validation_j"]
