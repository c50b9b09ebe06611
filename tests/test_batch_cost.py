"""The compiled batch cost against the numpy definitions it replaces in the tuner."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from autopilot.control.gains import load_gains
from tuning.analysis.objective import LOOPS, PRINTED, Weights, flight_objective
from tuning.analysis.scoring import diverged
from tuning.flights.inprocess import simulate
from tuning.scenarios import load_scenario
from tuning.search.batch_cost import C_DIVERGED, C_SATURATED, COLUMN, flight_terms
from tuning.search.problem import TuningProblem, saturated_time_s


def _batch(airframe, vehicle_model, scenario: str, seconds: float, candidates) -> tuple:
    flight = dataclasses.replace(load_scenario(scenario), duration_s=seconds)
    problem = TuningProblem(load_gains("pd-esc"), "position", flight, airframe, vehicle_model)
    candidates = np.array(candidates)
    log = simulate(problem.setup(), n_vehicles=len(candidates),
                   gain_matrix=problem.gain_matrix(candidates))
    return problem, log


@pytest.mark.parametrize("weights", [Weights(), PRINTED], ids=["tuner", "printed"])
def test_the_terms_are_eq56_the_time_at_the_limits_and_the_divergence_of_each_vehicle(
        airframe, vehicle_model, weights):
    """Three position loops on the helix start: a good one, a soft one, one that rides its
    limits; each column equals its numpy definition to rounding."""
    _, log = _batch(airframe, vehicle_model, "helix-start-esc", 4.0,
                    [[6.0, 3.5, 6.0, 3.5], [1.0, 1.0, 1.0, 1.0], [30.0, 0.5, 30.0, 0.5]])
    floor = vehicle_model.rotor_speed_min_rad_s / vehicle_model.rotor_speed_max_rad_s
    terms = flight_terms(log, weights, floor)
    for loop, expected in flight_objective(log, weights, LOOPS).items():
        np.testing.assert_allclose(terms[:, COLUMN[loop]], expected, rtol=1e-12)
    np.testing.assert_allclose(terms[:, C_SATURATED], saturated_time_s(log, vehicle_model),
                               rtol=1e-12, atol=1e-15)
    assert terms[:, C_SATURATED].max() > 0.1  # the limits were reached: the column is tested
    np.testing.assert_array_equal(terms[:, C_DIVERGED] > 0, diverged(log))


def test_non_finite_and_far_off_states_are_lost_and_their_terms_those_of_numpy(
        airframe, vehicle_model):
    """NaN odometry, inputs and commands count as numpy's functions count them (NaN errors
    and efforts as NON_FINITE, a NaN command at a limit); 51 m off the reference is lost."""
    _, log = _batch(airframe, vehicle_model, "helix-start-esc", 1.0,
                    [[6.0, 3.5, 6.0, 3.5]] * 3)
    odometry, u, command = log.odometry.copy(), log.u.copy(), log.command.copy()
    odometry[200:, 0, 0] = np.nan
    odometry[300, 1, 1] += 51.0
    u[100:150, 2, 0] = np.nan
    command[100:150, 2, 3] = np.nan
    broken = dataclasses.replace(log, odometry=odometry, u=u, command=command)
    floor = vehicle_model.rotor_speed_min_rad_s / vehicle_model.rotor_speed_max_rad_s
    terms = flight_terms(broken, Weights(), floor)
    np.testing.assert_array_equal(terms[:, C_DIVERGED], [1.0, 1.0, 0.0])
    for loop, expected in flight_objective(broken, Weights(), LOOPS).items():
        np.testing.assert_allclose(terms[:, COLUMN[loop]], expected, rtol=1e-12)
    np.testing.assert_allclose(terms[:, C_SATURATED], saturated_time_s(broken, vehicle_model),
                               rtol=1e-12)
