"""Both optimizers follow the ask/tell protocol of tuning.search.optimizer, read through it alone."""

import json

import numpy as np
import pytest

from tuning.search.ga import GaOptions, GeneticAlgorithm
from tuning.search.optimizer import Optimizer
from tuning.search.pso import ParticleSwarm, PsoOptions

LOWER, UPPER = np.full(3, -5.0), np.full(3, 5.0)


def sphere(x: np.ndarray) -> np.ndarray:
    return np.sum(np.asarray(x) ** 2, axis=1)


def make_ga(seed: int) -> Optimizer:
    return GeneticAlgorithm(LOWER, UPPER, GaOptions(population_size=20, max_generations=30), seed)


def make_pso(seed: int) -> Optimizer:
    return ParticleSwarm(LOWER, UPPER, PsoOptions(max_iterations=30), seed)


OPTIMIZERS = [pytest.param(make_ga, id="ga"), pytest.param(make_pso, id="pso")]


def drive(opt: Optimizer, restore_at: int | None = None) -> tuple[Optimizer, list[int]]:
    """Run ``opt`` to the end through protocol members only; optionally restore it from a JSON
    round trip of its state at iteration ``restore_at``. Returns it and the batch sizes."""
    sizes = []
    while not opt.done:
        if opt.iteration == restore_at:
            state = json.loads(json.dumps(opt.state(), default=lambda a: a.tolist()))
            opt = type(opt).from_state(state)
        x = opt.ask()
        sizes.append(x.shape[0])
        assert np.all((x >= LOWER) & (x <= UPPER))
        opt.tell(sphere(x))
    return opt, sizes


@pytest.mark.parametrize("cls", [GeneticAlgorithm, ParticleSwarm])
def test_classes_satisfy_the_protocol(cls):
    assert isinstance(cls(LOWER, UPPER, seed=0), Optimizer)
    assert callable(getattr(cls, "from_state"))


@pytest.mark.parametrize("make", OPTIMIZERS)
def test_ask_tell_loop_on_the_sphere(make):
    opt = make(0)
    assert (opt.iteration, opt.evaluations, opt.done, opt.stop_reason) == (-1, 0, False, None)
    opt, sizes = drive(opt)
    assert opt.done and isinstance(opt.stop_reason, str) and opt.stop_reason
    assert opt.iteration <= opt.max_iterations == 30
    assert len(sizes) == opt.iteration + 1  # iteration 0 is the initial population
    assert opt.evaluations == sum(sizes)
    assert opt.best_f == pytest.approx(float(sphere(opt.best_x[None])[0]))
    assert opt.best_f < 1e-2


@pytest.mark.parametrize("make", OPTIMIZERS)
def test_state_round_trip_continues_bit_for_bit(make):
    full, _ = drive(make(3))
    resumed, _ = drive(make(3), restore_at=5)
    assert resumed.best_f == full.best_f and np.array_equal(resumed.best_x, full.best_x)
    assert (resumed.iteration, resumed.evaluations, resumed.stop_reason) == (
        full.iteration, full.evaluations, full.stop_reason)


@pytest.mark.parametrize("make", OPTIMIZERS)
def test_a_caller_may_stop_a_run(make):
    """The tuner's budget: ``done`` and ``stop_reason`` are set by the caller."""
    opt = make(1)
    opt.tell(sphere(opt.ask()))
    opt.done, opt.stop_reason = True, "budget"
    assert opt.done and opt.stop_reason == "budget" and opt.evaluations > 0


@pytest.mark.parametrize("cls, options", [(GeneticAlgorithm, GaOptions(population_size=20)),
                                          (ParticleSwarm, PsoOptions())])
def test_initial_rows_lead_the_first_population_and_leave_the_rest_unchanged(cls, options):
    start = np.array([[0.5, -0.25, 1.0], [2.0, 2.0, -2.0]])
    plain, seeded = cls(LOWER, UPPER, options, 4), cls(LOWER, UPPER, options, 4, initial=start)
    first, first_plain = seeded.ask(), plain.ask()
    np.testing.assert_array_equal(first[:2], start)
    np.testing.assert_array_equal(first[2:], first_plain[2:])


def test_a_run_started_at_the_optimum_never_loses_it():
    """The GA keeps its elite: with the minimum among its first population its best is exact."""
    ga = GeneticAlgorithm(LOWER, UPPER, GaOptions(population_size=20, max_generations=5), 1,
                          initial=np.zeros(3))
    opt, _ = drive(ga)
    assert opt.best_f == 0.0 and np.array_equal(opt.best_x, np.zeros(3))


@pytest.mark.parametrize("initial, message", [
    (np.zeros(2), "at most 20 rows of 3 values"),
    (np.zeros((21, 3)), "at most 20 rows of 3 values"),
    (np.array([0.0, 9.0, 0.0]), "finite and within the bounds"),
    (np.array([0.0, np.nan, 0.0]), "finite and within the bounds"),
])
def test_bad_initial_rows_are_refused(initial, message):
    with pytest.raises(ValueError, match=message):
        GeneticAlgorithm(LOWER, UPPER, GaOptions(population_size=20), 0, initial=initial)
