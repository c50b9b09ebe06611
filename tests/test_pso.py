"""MPSO (tuning.search.pso): convergence on standard functions, bounds, adaptation rule, stops, checkpoints."""

import json

import numpy as np
import pytest

from tuning.search.pso import ParticleSwarm, PsoOptions, minimize


def sphere(x):
    return (x ** 2).sum(axis=1)


SHIFT = np.array([1.5, -2.0, 0.7, 3.1])


def shifted_sphere(x):
    return ((x - SHIFT) ** 2).sum(axis=1)


def rastrigin(x):
    return 10.0 * x.shape[1] + (x ** 2 - 10.0 * np.cos(2.0 * np.pi * x)).sum(axis=1)


def rosenbrock(x):
    return (100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1.0 - x[:, :-1]) ** 2).sum(axis=1)


def box(n, half):
    return np.full(n, -half), np.full(n, half)


# measured (seeds 0-9, default options): sphere 4-D worst 2.2e-9, 12-D worst 3.4e-8
@pytest.mark.parametrize("n", [4, 12])
def test_sphere_converges(n):
    for seed in range(3):
        res = minimize(sphere, *box(n, 5.0), seed=seed)
        assert res.fun < 1e-6, (n, seed, res.fun)
        assert res.stop_reason == "stall iterations"
        assert np.abs(res.x).max() < 1e-2


def test_shifted_sphere_finds_the_shift():
    # measured (seeds 0-9): worst 8.1e-9
    for seed in range(3):
        res = minimize(shifted_sphere, *box(4, 5.0), seed=seed)
        assert res.fun < 1e-6
        np.testing.assert_allclose(res.x, SHIFT, atol=1e-2)


def test_rastrigin_4d():
    # measured (seeds 0-19): best values 0 .. 2.98, median 0.995 (integer multiples of ~0.995)
    values = np.array([minimize(rastrigin, *box(4, 5.12), seed=s).fun for s in range(10)])
    assert np.median(values) < 2.0
    assert values.max() < 4.0
    assert values.min() < 1e-6


def test_rosenbrock_4d():
    # measured (seeds 0-19): 18 of 20 below 0.008, two at the local minimum 3.70; median 0.004
    values = np.array([minimize(rosenbrock, *box(4, 2.0), seed=s).fun for s in range(10)])
    assert np.median(values) < 0.05
    assert (values < 0.05).sum() >= 7
    assert values.max() < 4.0


def test_positions_stay_in_bounds_and_clipped_components_have_zero_velocity():
    lower, upper = np.array([0.0, -1.0, 10.0]), np.array([100.0, 1.0, 11.0])
    swarm = ParticleSwarm(lower, upper, PsoOptions(max_iterations=60), seed=3)
    # an objective pulling towards a corner outside the box makes clipping frequent
    target = np.array([150.0, -3.0, 20.0])
    clipped_seen = 0
    while not swarm.done:
        x = swarm.ask()
        assert (x >= lower).all() and (x <= upper).all()
        on_bound = (x == lower) | (x == upper)
        if swarm.iteration >= 0:  # after the first move, bound components were clipped
            assert (swarm.velocities[on_bound] == 0.0).all()
            clipped_seen += on_bound.sum()
        swarm.tell(((x - target) ** 2).sum(axis=1))
    assert clipped_seen > 0
    np.testing.assert_allclose(swarm.best_x, [100.0, -1.0, 11.0])


def test_initial_swarm_uniform_in_bounds_and_velocity_range():
    lower, upper = np.zeros(4), np.full(4, 100.0)
    swarm = ParticleSwarm(lower, upper, PsoOptions(swarm_size=2000), seed=0)
    x, v = swarm.ask(), swarm.velocities
    assert (x >= 0).all() and (x <= 100).all()
    assert abs(x.mean() - 50.0) < 2.0
    assert (np.abs(v) <= 100.0).all() and np.abs(v).max() > 95.0  # r = ub - lb (span 2000 unused)
    small_span = ParticleSwarm(lower, upper, PsoOptions(swarm_size=2000, initial_swarm_span=10.0), seed=0)
    assert np.abs(small_span.velocities).max() <= 10.0  # r = min(ub - lb, span)
    unbounded = ParticleSwarm(np.full(2, -np.inf), np.array([np.inf, 5.0]),
                              PsoOptions(swarm_size=500), seed=0)
    p = unbounded.ask()
    assert (np.abs(p[:, 0]) <= 1000.0).all() and ((p[:, 1] >= -1995.0) & (p[:, 1] <= 5.0)).all()


def _constructed_swarm(inertia_update="every_iteration"):
    return ParticleSwarm(np.zeros(2), np.ones(2),
                         PsoOptions(swarm_size=20, inertia_update=inertia_update), seed=0)


def test_adaptation_rule_on_constructed_sequence():
    swarm = _constructed_swarm()
    assert swarm.min_neighborhood_size == 5  # max(2, floor(20 * 0.25))
    assert (swarm.neighborhood_size, swarm.inertia, swarm.stall_counter) == (5, 1.1, 0)
    # 8 non-improving iterations: c = 1..8, N grows by 5 up to 19 (= swarm - 1),
    # W stays 1.1 while c <= 5 (c < 2 doubles, clipped) and halves for c = 6, 7, 8
    expected_n = [10, 15, 19, 19, 19, 19, 19, 19]
    expected_w = [1.1, 1.1, 1.1, 1.1, 1.1, 0.55, 0.275, 0.1375]
    for k in range(8):
        swarm._adapt(False)
        assert swarm.stall_counter == k + 1
        assert swarm.neighborhood_size == expected_n[k]
        assert swarm.inertia == pytest.approx(expected_w[k])
    # further halving is clipped at min(inertia_range) = 0.1
    swarm._adapt(False)
    assert swarm.inertia == pytest.approx(0.1)
    # improvement: c = 8, N back to the minimum, W halves again (c > 5) -> clipped 0.1
    swarm._adapt(True)
    assert (swarm.stall_counter, swarm.neighborhood_size) == (8, 5)
    assert swarm.inertia == pytest.approx(0.1)
    for c in (7, 6, 5, 4, 3, 2):  # c in [2, 5]: W unchanged
        swarm._adapt(True)
        assert swarm.stall_counter == c
    assert swarm.inertia == pytest.approx(0.1)
    swarm._adapt(True)  # c = 1 < 2: W doubles
    assert (swarm.stall_counter, swarm.inertia) == (1, pytest.approx(0.2))
    swarm._adapt(True)  # c = 0: doubles again
    swarm._adapt(True)  # c stays 0: doubles, 0.8
    swarm._adapt(True)  # 1.6 -> clipped at 1.1
    assert (swarm.stall_counter, swarm.inertia) == (0, pytest.approx(1.1))


def test_adaptation_rule_on_improvement_only_variant():
    swarm = _constructed_swarm("on_improvement")
    for _ in range(8):
        swarm._adapt(False)
    assert swarm.inertia == pytest.approx(1.1) and swarm.stall_counter == 8
    swarm._adapt(True)  # c = 7 > 5: halves
    assert (swarm.stall_counter, swarm.neighborhood_size, swarm.inertia) == (7, 5, pytest.approx(0.55))


def test_tell_applies_the_rule_with_real_improvements():
    swarm = _constructed_swarm()
    swarm.tell(np.arange(20.0) + 10.0)  # iteration 0, best 10
    assert swarm.best_f == 10.0 and swarm.stall_counter == 0
    swarm.tell(np.full(20, 50.0))  # no improvement
    assert (swarm.stall_counter, swarm.neighborhood_size) == (1, 10)
    values = np.full(20, 50.0)
    values[3] = 1.0
    swarm.tell(values)  # improvement
    assert (swarm.stall_counter, swarm.neighborhood_size, swarm.best_f) == (0, 5, 1.0)
    np.testing.assert_array_equal(swarm.best_x, swarm.personal_best_x[3])
    swarm.tell(np.full(20, np.nan))  # non-finite values are the worst: no improvement
    assert swarm.stall_counter == 1 and swarm.best_f == 1.0
    assert swarm.history[-1]["n_nonfinite"] == 20


def test_neighbourhood_excludes_self_and_picks_best_personal_best():
    swarm = _constructed_swarm()
    swarm.personal_best_f = np.arange(20.0)
    swarm.neighborhood_size = 19  # everyone else
    g = swarm._best_neighbors()
    assert g[0] == 1 and (g[1:] == 0).all()


def test_stop_reasons():
    res = minimize(sphere, *box(2, 5.0), PsoOptions(max_iterations=5), seed=0)
    assert (res.stop_reason, res.iterations, res.func_count) == ("max iterations", 5, 6 * 20)
    flat = minimize(lambda x: np.zeros(len(x)), *box(2, 5.0), PsoOptions(max_stall_iterations=4), seed=0)
    assert (flat.stop_reason, flat.iterations) == ("stall iterations", 4)
    swarm = ParticleSwarm(*box(2, 5.0), PsoOptions(max_iterations=1), seed=0)
    swarm.tell(sphere(swarm.ask()))
    swarm.tell(sphere(swarm.ask()))
    assert swarm.done and (swarm.iteration, swarm.evaluations) == (1, 2 * 20)
    with pytest.raises(RuntimeError):
        swarm.ask()
    with pytest.raises(RuntimeError):
        swarm.tell(np.zeros(20))


def test_default_sizes_follow_matlab_and_table_3():
    assert ParticleSwarm(*box(4, 1.0)).swarm_size == 40  # 10 * nvars
    assert ParticleSwarm(*box(4, 1.0)).max_iterations == 800  # 200 * nvars
    assert ParticleSwarm(*box(12, 1.0)).swarm_size == 100  # MATLAB min(100, 10 * nvars)
    assert ParticleSwarm(*box(12, 1.0), PsoOptions(swarm_size=120)).swarm_size == 120


def test_determinism():
    a = minimize(rastrigin, *box(4, 5.12), seed=7)
    b = minimize(rastrigin, *box(4, 5.12), seed=7)
    c = minimize(rastrigin, *box(4, 5.12), seed=8)
    assert a.fun == b.fun and np.array_equal(a.x, b.x) and a.history == b.history
    assert a.history != c.history


def test_checkpoint_resume_is_bit_for_bit():
    options = PsoOptions(max_iterations=80)
    reference = ParticleSwarm(*box(4, 5.12), options, seed=11)
    while not reference.done:
        reference.tell(rastrigin(reference.ask()))

    swarm = ParticleSwarm(*box(4, 5.12), options, seed=11)
    resumed_times = 0
    while not swarm.done:
        if swarm.iteration in (-1, 0, 13, 40):  # "kill" and restore through JSON
            swarm = ParticleSwarm.from_state(json.loads(json.dumps(swarm.state())))
            resumed_times += 1
        swarm.tell(rastrigin(swarm.ask()))
    assert resumed_times == 4
    assert swarm.best_f == reference.best_f
    assert np.array_equal(swarm.best_x, reference.best_x)
    assert np.array_equal(swarm.positions, reference.positions)
    assert np.array_equal(swarm.velocities, reference.velocities)
    assert swarm.history == reference.history
    assert swarm.stop_reason == reference.stop_reason
    assert (swarm.iteration, swarm.evaluations) == (reference.iteration, reference.evaluations)
    assert swarm.rng.bit_generator.state == reference.rng.bit_generator.state


@pytest.mark.parametrize("kwargs", [
    {"swarm_size": 1}, {"swarm_size": 2.5}, {"swarm_size": True},
    {"max_iterations": 0}, {"min_neighbors_fraction": 1.5}, {"min_neighbors_fraction": -0.1},
    {"inertia_range": (1.1, 0.1)}, {"inertia_range": (-0.5, 0.5)}, {"inertia_range": (0.1,)},
    {"inertia_range": (0.1, float("inf"))}, {"self_adjustment_weight": -1.0},
    {"social_adjustment_weight": float("nan")}, {"function_tolerance": -1e-6},
    {"max_stall_iterations": 0}, {"initial_swarm_span": 0.0}, {"inertia_update": "sometimes"},
])
def test_option_validation(kwargs):
    with pytest.raises(ValueError):
        PsoOptions(**kwargs)


def test_bound_and_tell_validation():
    with pytest.raises(ValueError):
        ParticleSwarm([0.0, 1.0], [1.0])
    with pytest.raises(ValueError):
        ParticleSwarm([2.0], [1.0])
    with pytest.raises(ValueError):
        ParticleSwarm([np.nan], [1.0])
    with pytest.raises(ValueError):
        ParticleSwarm([0.0], [1.0], options={"swarm_size": 10})
    swarm = ParticleSwarm([0.0], [1.0], PsoOptions(swarm_size=5))
    with pytest.raises(ValueError):
        swarm.tell(np.zeros(4))
