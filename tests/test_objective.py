"""The per-loop objective of eq. (56) over a population flown as one batch."""

import dataclasses

import numpy as np
import pytest

from autopilot.gains import load_gains
from tuning.flight import simulate
from tuning.objective import DIVERGED_PENALTY, batch_objective, gain_matrix
from tuning.scenarios import load_scenario
from tuning.scoring import score


def test_batch_objective_equals_single_flights(airframe):
    base = load_gains("pd-ga")
    candidates = np.array([[100.0, 3.21], [60.0, 2.0], [20.0, 1.0]])
    batch = batch_objective(base, "roll", candidates, airframe)
    scenario = load_scenario("step-roll")
    for i, (kp, kd) in enumerate(candidates):
        gains = dataclasses.replace(base, roll=dataclasses.replace(base.roll, kp=kp, kd=kd))
        single = score(simulate(scenario, gains, airframe)).objective.per_loop["roll"]
        assert batch.objective[i] == pytest.approx(single, rel=1e-12)
    assert not batch.diverged.any()


def test_unstable_candidates_get_a_finite_penalty(airframe):
    base = load_gains("pd-ga")
    # a negative derivative gain destabilizes the roll loop
    evaluation = batch_objective(base, "roll", np.array([[100.0, 3.21], [100.0, -3.0]]), airframe)
    assert evaluation.diverged.tolist() == [False, True]
    assert evaluation.objective[1] == DIVERGED_PENALTY and np.isfinite(evaluation.objective).all()


def test_gain_matrix_replaces_only_the_loop_columns():
    base = load_gains("bsc-ga")
    matrix = gain_matrix(base, "yaw", np.array([[1.0, 2.0]]))
    from autopilot.gains import G_YAW, pack_gains
    expected = pack_gains(base)
    expected[G_YAW:G_YAW + 2] = (1.0, 2.0)
    np.testing.assert_array_equal(matrix[0], expected)
    with pytest.raises(ValueError, match="loop must be one of"):
        gain_matrix(base, "x", np.zeros((1, 2)))
