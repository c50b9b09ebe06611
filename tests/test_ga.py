"""Tests of the MATLAB-style genetic algorithm in tuning.search.ga (standard functions, semantics, checkpoints)."""

import copy
import itertools
import pickle

import numpy as np
import pytest

from tuning.search.ga import (
    GaOptions,
    GeneticAlgorithm,
    minimize,
    rank_scaling,
    stochastic_uniform,
)


def sphere(pop, shift=0.0):
    return np.sum((pop - shift) ** 2, axis=1)


def rastrigin(pop):
    return 10 * pop.shape[1] + np.sum(pop**2 - 10 * np.cos(2 * np.pi * pop), axis=1)


def rosenbrock(pop):
    return np.sum(100 * (pop[:, 1:] - pop[:, :-1] ** 2) ** 2 + (1 - pop[:, :-1]) ** 2, axis=1)


# ---------------------------------------------------------------- standard functions
@pytest.mark.parametrize("n", [4, 12])
@pytest.mark.parametrize("seed", [0, 1])
def test_sphere_converges_within_default_budget(n, seed):
    res = minimize(sphere, [-5.0] * n, [5.0] * n, GaOptions(), seed=seed)
    assert res.fun < 1e-3
    assert res.generations <= 100 * n
    assert res.evaluations == 50 * (res.generations + 1)


def test_shifted_sphere_finds_off_centre_optimum():
    shift = np.array([3.0, -2.0, 1.5, 4.0])
    res = minimize(lambda p: sphere(p, shift), [-5.0] * 4, [5.0] * 4, seed=3)
    assert res.fun < 1e-3
    np.testing.assert_allclose(res.x, shift, atol=0.05)


def test_rastrigin_4d_over_seeds():
    # measured (default options, 50 x up to 400 generations): seeds 0..29 give 0 (8x),
    # 0.995 (8x), 1.99 (6x), 2.98 (3x), 3.98 (3x), 4.97 (2x), median 0.995;
    # seeds 0..9 used here: 2.98 1.99 0 0 0.995 0.995 0.995 1.99 0 4.97, median 0.995
    values = [minimize(rastrigin, [-5.12] * 4, [5.12] * 4, seed=s).fun for s in range(10)]
    assert np.median(values) < 1.5
    assert max(values) < 6.0
    assert min(values) < 0.5  # the global optimum (0) is reached by some seeds


def test_rosenbrock_4d_over_seeds():
    # measured (default options, 400 generations): seeds 0..29 median 0.19, 28/30 below 0.39,
    # 2/30 in the local minimum near (-0.78, 0.61, 0.38, 0.15) with f = 3.70;
    # seeds 0..9 here: median 0.19, worst 0.38
    values = [minimize(rosenbrock, [-2.0] * 4, [2.0] * 4, seed=s).fun for s in range(10)]
    assert np.median(values) < 0.5
    assert max(values) < 1.0


# ---------------------------------------------------------------- semantics
def run_collecting(fun, lower, upper, options, seed=0):
    ga = GeneticAlgorithm(lower, upper, options, seed)
    pops, scores = [], []
    while not ga.done:
        pop = ga.ask()
        f = fun(pop)
        pops.append(pop)
        scores.append(f)
        ga.tell(f)
    return ga, pops, scores


@pytest.mark.parametrize("seed", range(5))
def test_children_always_within_bounds(seed):
    lower = np.array([-1.0, 0.0, 10.0, 2.0, -3.0])
    upper = np.array([1.0, 100.0, 10.5, 2.0, -2.9])  # one zero-width component
    # optimum at a corner outside the box pulls the population onto the bounds
    ga, pops, _ = run_collecting(
        lambda p: np.sum((p - np.array([5.0, -7.0, 20.0, 0.0, 0.0])) ** 2, axis=1),
        lower, upper, GaOptions(population_size=20, max_generations=100), seed=seed,
    )
    for pop in pops:
        assert np.all(pop >= lower) and np.all(pop <= upper)
    assert np.all(pops[-1][:, 3] == 2.0)
    np.testing.assert_allclose(ga.best_x, [1.0, 0.0, 10.5, 2.0, -2.9], atol=1e-2)


def test_elites_pass_unchanged_and_best_never_increases():
    opts = GaOptions(population_size=20, elite_count=2, max_generations=40)
    ga, pops, scores = run_collecting(rastrigin, [-5.12] * 3, [5.12] * 3, opts, seed=2)
    for g in range(len(pops) - 1):
        order = np.argsort(scores[g], kind="stable")
        np.testing.assert_array_equal(pops[g + 1][:2], pops[g][order[:2]])
    best = [h["best_f"] for h in ga.history]
    assert all(b1 <= b0 for b0, b1 in itertools.pairwise(best))
    assert best[-1] == ga.best_f == min(float(np.min(s)) for s in scores)


def test_child_counts_per_generation():
    assert GaOptions().counts() == (3, 38, 9)  # elite ceil(2.5)=3, round(0.8*47)=38
    assert GaOptions(population_size=20, elite_count=1, crossover_fraction=0.5).counts() == (1, 10, 9)
    assert GaOptions(population_size=10, elite_count=0, crossover_fraction=1.0).counts() == (0, 10, 0)
    assert GaOptions(population_size=10, elite_count=10).counts() == (10, 0, 0)
    # crossover children are made only of genes of the previous population (scattered crossover);
    # mutation children move off those values
    opts = GaOptions(population_size=30, elite_count=2, crossover_fraction=0.6, max_generations=5)
    n_elite, n_x, n_m = opts.counts()
    assert (n_elite, n_x, n_m) == (2, 17, 11)
    _, pops, _ = run_collecting(sphere, [-5.0] * 6, [5.0] * 6, opts, seed=4)
    for prev, nxt in itertools.pairwise(pops):
        assert nxt.shape == (30, 6)
        cross = nxt[n_elite : n_elite + n_x]
        for j in range(6):
            assert np.all(np.isin(cross[:, j], prev[:, j]))
        mut = nxt[n_elite + n_x :]
        assert np.mean(np.isin(mut, prev)) < 0.5


def test_rank_scaling_and_stochastic_uniform_selection():
    scores = np.array([5.0, 1.0, 3.0, 2.0, 4.0])
    e = rank_scaling(scores, 8)
    ranks = np.array([5, 1, 3, 2, 4])
    np.testing.assert_allclose(e, 8 * (1 / np.sqrt(ranks)) / np.sum(1 / np.sqrt(np.arange(1, 6))))
    rng = np.random.default_rng(0)
    for _ in range(50):
        idx = stochastic_uniform(e, 8, rng)
        counts = np.bincount(idx, minlength=5)
        assert counts.sum() == 8
        # stochastic universal sampling: each count is floor or ceil of the expectation
        assert np.all(counts >= np.floor(e) - 1e-12) and np.all(counts <= np.ceil(e) + 1e-12)


def test_non_finite_values_ranked_worst():
    def with_holes(pop):
        f = sphere(pop, np.array([-1.0, 0.0, 0.0]))
        f[pop[:, 0] > 0] = np.nan   # "diverged" region
        f[pop[:, 1] > 3] = np.inf   # "crashed" region
        f[pop[:, 2] < -4] = -np.inf  # non-finite either way: worst, never best
        return f

    ga, _, scores = run_collecting(with_holes, [-5.0] * 3, [5.0] * 3,
                                   GaOptions(population_size=20, max_generations=60), seed=1)
    assert sum(int(np.sum(~np.isfinite(s))) for s in scores) > 20  # holes were hit
    assert np.isfinite(ga.best_f) and ga.best_f < 1e-2
    assert all(np.isfinite(h["mean_f"]) for h in ga.history)


# ---------------------------------------------------------------- stopping
def test_stop_max_generations():
    res = minimize(sphere, [-5.0] * 4, [5.0] * 4, GaOptions(population_size=10, max_generations=7), seed=0)
    assert res.stop_reason == "max generations"
    assert res.generations == 7 and res.evaluations == 80 and len(res.history) == 8


def test_stop_stall_generations_on_flat_function():
    res = minimize(lambda p: np.ones(len(p)), [0.0] * 3, [1.0] * 3,
                   GaOptions(population_size=10, max_stall_generations=12), seed=0)
    assert res.stop_reason == "stall generations"
    assert res.generations == 12


def test_stop_function_tolerance():
    res = minimize(sphere, [-5.0] * 4, [5.0] * 4,
                   GaOptions(population_size=20, function_tolerance=1e-3, max_stall_generations=10), seed=0)
    assert res.stop_reason == "function tolerance"
    b = [h["best_f"] for h in res.history]
    g, w = res.generations, 10
    assert b[g - w] != b[g] and abs(b[g - w] - b[g]) / (w * max(1.0, abs(b[g]))) <= 1e-3


def test_ask_tell_after_done_raise():
    ga = GeneticAlgorithm([0.0], [1.0], GaOptions(population_size=4, max_generations=1), seed=0)
    ga.tell(sphere(ga.ask()))
    ga.tell(sphere(ga.ask()))
    assert ga.done
    with pytest.raises(RuntimeError):
        ga.ask()
    with pytest.raises(ValueError, match="one value per individual"):
        GeneticAlgorithm([0.0], [1.0], GaOptions(population_size=4)).tell(np.zeros(3))


# ---------------------------------------------------------------- determinism and checkpoints
def test_same_seed_same_result_different_seed_different():
    opts = GaOptions(population_size=20, max_generations=30)
    a = minimize(rastrigin, [-5.12] * 4, [5.12] * 4, opts, seed=11)
    b = minimize(rastrigin, [-5.12] * 4, [5.12] * 4, opts, seed=11)
    c = minimize(rastrigin, [-5.12] * 4, [5.12] * 4, opts, seed=12)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.fun == b.fun and a.history == b.history
    assert not np.array_equal(a.x, c.x)


@pytest.mark.parametrize("k", [0, 3, 17])
def test_checkpoint_resume_is_bit_for_bit(k):
    opts = GaOptions(population_size=16, max_generations=40)
    lower, upper = [-2.0] * 4, [2.0] * 4
    full, full_pops, _ = run_collecting(rosenbrock, lower, upper, opts, seed=7)

    ga = GeneticAlgorithm(lower, upper, opts, seed=7)
    for _ in range(k + 1):
        ga.tell(rosenbrock(ga.ask()))
    assert ga.iteration == k and ga.evaluations == 16 * (k + 1)
    saved = pickle.loads(pickle.dumps(copy.deepcopy(ga.state())))
    for key, value in saved.items():
        assert isinstance(value, (np.ndarray, int, float, str, dict, type(None), bool)), key
    del ga
    resumed = GeneticAlgorithm.from_state(saved)
    pops = []
    while not resumed.done:
        pop = resumed.ask()
        pops.append(pop)
        resumed.tell(rosenbrock(pop))
    for p_full, p_res in zip(full_pops[k + 1 :], pops):
        np.testing.assert_array_equal(p_full, p_res)
    assert len(pops) == len(full_pops) - (k + 1)
    np.testing.assert_array_equal(resumed.best_x, full.best_x)
    assert resumed.best_f == full.best_f
    assert resumed.history == full.history
    assert resumed.stop_reason == full.stop_reason and resumed.evaluations == full.evaluations


# ---------------------------------------------------------------- options
def test_defaults_follow_table3_and_matlab():
    o = GaOptions()
    assert (o.population_size, o.crossover_fraction, o.function_tolerance) == (50, 0.8, 1e-6)
    assert (o.migration_fraction, o.migration_interval, o.max_stall_generations) == (0.2, 20, 50)
    assert o.resolved_max_generations(6) == 600
    assert o.resolved_elite_count() == 3  # Table 3's 2.5 = 0.05 * 50, rounded up as MATLAB
    ga = GeneticAlgorithm([0.0] * 6, [100.0] * 6)
    assert ga.max_iterations == 600 and ga.ask().shape == (50, 6)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"population_size": 1}, "population_size"),
        ({"population_size": 10.0}, "population_size"),
        ({"max_generations": 0}, "max_generations"),
        ({"elite_count": 2.5}, "elite_count"),
        ({"elite_count": 51}, "elite_count"),
        ({"elite_count": -1}, "elite_count"),
        ({"crossover_fraction": 1.2}, "crossover_fraction"),
        ({"function_tolerance": -1e-6}, "function_tolerance"),
        ({"function_tolerance": float("nan")}, "function_tolerance"),
        ({"max_stall_generations": 0}, "max_stall_generations"),
        ({"migration_fraction": -0.1}, "migration_fraction"),
        ({"migration_interval": 0}, "migration_interval"),
        ({"max_stall_generations": True}, "max_stall_generations"),
    ],
)
def test_option_validation_names_option(kwargs, name):
    with pytest.raises(ValueError, match=name):
        GaOptions(**kwargs)


def test_bounds_validation():
    with pytest.raises(ValueError, match="bounds_lower must be <="):
        GeneticAlgorithm([1.0, 0.0], [0.0, 1.0])
    with pytest.raises(ValueError, match="same non-zero length"):
        GeneticAlgorithm([0.0, 0.0], [1.0])
    with pytest.raises(ValueError, match="finite"):
        GeneticAlgorithm([0.0], [np.inf])
