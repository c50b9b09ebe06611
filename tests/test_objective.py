"""The tuning problem: which gains a loop varies, and J of eq. (56) over a batch flight."""

import dataclasses

import numpy as np
import pytest

from autopilot.control.gains import G_ROLL, G_X, G_Y, G_YAW, load_gains, pack_gains
from autopilot.model import load_model
from link.frames import euler_from_quats
from tuning.analysis.objective import Weights, loop_objective
from tuning.flights.inprocess import simulate
from tuning.flights.setup import FlightSetup
from tuning.search.problem import DIVERGED_PENALTY, LOOPS, TuningProblem


def _problem(airframe, loop="roll", preset="pd-ga", effort=1e-4):
    return TuningProblem.for_loop(load_gains(preset), loop, airframe, load_model(), Weights(effort))


def test_batch_cost_equals_single_flights_scored_independently(airframe):
    """J of each vehicle of a batch equals eq. (56) of its own flight, integrated by metrics."""
    problem = _problem(airframe, effort=1e-3)
    candidates = np.array([[100.0, 3.21], [60.0, 2.0], [20.0, 1.0]])
    batch = simulate(problem.setup(), n_vehicles=3, gain_matrix=problem.gain_matrix(candidates))
    j, diverged = problem.cost(batch)
    assert not diverged.any()
    for i, x in enumerate(candidates):
        single = simulate(FlightSetup.of(problem.scenario, problem.gains(x), airframe))
        roll = euler_from_quats(single.odometry[:, 0, 6:10])[:, 0]
        error = single.attitude_ref[:, 0, 0] - roll
        # J = int t|e| + w U^2 = loop_objective with the effort scaled by sqrt(w)
        expected = loop_objective(single.t_s, error, np.sqrt(1e-3) * single.u[:, 0, 1])
        assert j[i] == pytest.approx(expected, rel=1e-9)
    # the effort weight trades speed for effort: J grows with w for the same flight
    heavier = dataclasses.replace(problem, weights=Weights(1.0)).cost(batch)[0]
    assert (heavier > j).all()


def test_altitude_effort_is_relative_to_hover(airframe):
    problem = _problem(airframe, "altitude", effort=1.0)
    log = simulate(FlightSetup.of(problem.scenario, problem.base, airframe))
    j, _ = problem.cost(log)
    t = log.t_s
    ez = log.reference[:, 2] - log.odometry[:, 0, 2]
    expected = loop_objective(t, ez, log.u[:, 0, 0] - log.hover_thrust_n)
    assert j[0] == pytest.approx(expected, rel=1e-9)
    # a hover-thrust term would add about (m g)^2 per second of flight
    assert j[0] < 0.5 * log.hover_thrust_n ** 2 * problem.scenario.duration_s


def test_position_cost_sums_north_and_east(airframe):
    problem = _problem(airframe, "position", effort=0.0)
    log = simulate(FlightSetup.of(problem.scenario, problem.base, airframe))
    j, _ = problem.cost(log)
    t = log.t_s
    parts = [loop_objective(t, log.reference[:, i] - log.odometry[:, 0, i], np.zeros(t.size))
             for i in (0, 1)]
    assert j[0] == pytest.approx(sum(parts), rel=1e-9)


def test_unstable_candidates_get_a_finite_penalty(airframe):
    problem = _problem(airframe)
    log = simulate(problem.setup(), n_vehicles=2,
                   gain_matrix=problem.gain_matrix(np.array([[100.0, 3.21], [100.0, -3.0]])))
    j, diverged = problem.cost(log)  # a negative derivative gain destabilizes the roll loop
    assert diverged.tolist() == [False, True]
    assert j[1] == DIVERGED_PENALTY and np.isfinite(j).all()


@pytest.mark.parametrize("loop, columns, names", [
    ("yaw", [G_YAW, G_YAW + 1], ["yaw.k1", "yaw.k2"]),
    ("position", [G_X, G_X + 1, G_Y, G_Y + 1], ["x.kp", "x.kd", "y.kp", "y.kd"]),
])
def test_gain_matrix_replaces_only_the_loop_columns(airframe, loop, columns, names):
    problem = _problem(airframe, loop, preset="smc-ga")
    x = np.arange(1.0, 1.0 + problem.n_vars)
    expected = pack_gains(problem.base)
    expected[columns] = x
    np.testing.assert_array_equal(problem.gain_matrix(x[None])[0], expected)
    np.testing.assert_array_equal(pack_gains(problem.gains(x)), expected)
    assert problem.names == names
    assert problem.gains(x).roll.boundary == problem.base.roll.boundary  # kept


def test_problem_errors_name_the_loop_and_shape(airframe):
    with pytest.raises(ValueError, match="loop must be one of roll, pitch, yaw, altitude, position"):
        _problem(airframe, "x")
    with pytest.raises(ValueError, match="a roll candidate has 2 gains"):
        _problem(airframe).gains(np.zeros(3))
    assert set(LOOPS) == {"roll", "pitch", "yaw", "altitude", "position"}
    assert _problem(airframe).gain_matrix(np.zeros((1, 2)))[0, G_ROLL] == 0.0
