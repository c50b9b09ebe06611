"""The in-process (batch) flight under link impairments equals the lockstep SITL flight.

The batch loop flies the schedule the lockstep plant's delay lines give (same seeds, same
push/pop order and times), and with ``wire_float32`` the precision of the wire: ODOMETRY and
HIL_ACTUATOR_CONTROLS carry float32. Then nothing else differs, so the flights are equal bit
for bit (and J within any tolerance).
"""

import dataclasses

import numpy as np
import pytest

from autopilot.control.flight_controller import FlightController
from autopilot.control.gains import load_gains, pack_gains, with_derived_laws
from link.shaping import Impairment
from plant.vehicle import Plant
from tuning.analysis.objective import Weights, flight_objective
from tuning.analysis.scoring import diverged
from tuning.flights.inprocess import simulate
from tuning.flights.link_schedule import link_schedule
from tuning.flights.pairs import fly_over_link
from tuning.flights.setup import FlightSetup
from tuning.flights.template import warm_template
from tuning.scenarios import load_scenario

FIELDS = ("odometry", "attitude_ref", "u", "command", "rotor_speed")
#: Delay, jitter and loss both ways that the GA presets still fly through (pd-ga does not
#: survive 2 ms of delay each way on the ideal actuator).
FLYABLE = Impairment(delay_s=0.001, jitter_s=0.001, loss=0.05)
#: 20 ms of loop delay: every GA preset (as the paper reads it) diverges, in the batch flight
#: as over the link.
UNFLYABLE = Impairment(delay_s=0.01, jitter_s=0.001, loss=0.05)


def short(name: str, duration_s: float):
    return dataclasses.replace(load_scenario(name), duration_s=duration_s)


SCENARIOS = {"step-roll": 1.0, "helix": 2.0}


@pytest.fixture(scope="module", autouse=True)
def warm():
    warm_template()


def setup_of(scenario: str, preset: str, link: Impairment, seed: int,
             derived: bool = True) -> FlightSetup:
    # the paper's reading of smc-ga diverges under 1 ms of delay (its printed laws and b factors,
    # docs/paper-reproduction.md): its gains on the project's derived laws (``derived``) fly
    # FLYABLE
    gains = load_gains(preset)
    return FlightSetup.of(short(scenario, SCENARIOS[scenario]),
                          with_derived_laws(gains) if derived else gains,
                          sensor_link=link, actuator_link=link, link_seed=seed)


def total_j(log) -> np.ndarray:
    return sum(flight_objective(log, Weights()).values())


def assert_same_flight(a, b) -> None:
    for field in FIELDS:
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


@pytest.mark.parametrize("link", [FLYABLE, Impairment()], ids=["impaired", "perfect"])
@pytest.mark.parametrize("preset", ["smc-ga", "pd-ga"])
@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_batch_flight_equals_the_lockstep_flight(scenario, preset, link):
    setup = setup_of(scenario, preset, link, seed=4)
    lockstep, stats = fly_over_link(setup, fork=True)
    batch = simulate(setup, wire_float32=True)
    if not link.perfect:
        assert stats["sensor_lost"] > 0 and stats["actuator_lost"] > 0  # the link did act
        assert stats["loop_latency_p50_s"] > 0.002
    assert not diverged(lockstep)[0]
    j_lockstep, j_batch = total_j(lockstep), total_j(batch)
    assert j_batch == pytest.approx(j_lockstep, rel=1e-6, abs=0.0)
    # bit for bit: the float32 of the wire is the only precision the processes lose
    assert_same_flight(lockstep, batch)


@pytest.mark.parametrize("preset", ["smc-ga", "pd-ga"])
def test_a_link_that_destabilizes_diverges_in_both(preset):
    setup = setup_of("step-roll", preset, UNFLYABLE, seed=2, derived=False)
    lockstep, _ = fly_over_link(setup, fork=True)
    batch = simulate(setup, wire_float32=True, end_diverged=True)
    assert diverged(lockstep)[0] and diverged(batch)[0]
    assert total_j(batch) == pytest.approx(total_j(lockstep), rel=1e-6, abs=0.0)
    assert_same_flight(lockstep, batch)  # including where the plant ended the flight (NaN)


def test_population_equals_single_flights():
    setup = setup_of("helix", "smc-ga", FLYABLE, seed=9)
    base = pack_gains(setup.gains)
    matrix = np.stack([base, base * 1.1, base * 0.9])
    batch = simulate(setup, n_vehicles=3, gain_matrix=matrix, wire_float32=True)
    assert np.abs(batch.odometry[:, 0] - batch.odometry[:, 1]).max() > 0  # different vehicles
    for i in range(3):
        single = simulate(setup, gain_matrix=matrix[i:i + 1], wire_float32=True)
        for field in FIELDS:
            np.testing.assert_array_equal(getattr(batch, field)[:, i:i + 1],
                                          getattr(single, field), err_msg=field)


def test_the_seed_sets_the_flight():
    a = simulate(setup_of("step-roll", "smc-ga", FLYABLE, seed=3))
    b = simulate(setup_of("step-roll", "smc-ga", FLYABLE, seed=3))
    c = simulate(setup_of("step-roll", "smc-ga", FLYABLE, seed=4))
    assert_same_flight(a, b)
    assert np.abs(a.odometry - c.odometry).max() > 0


def todays_flight(setup: FlightSetup):
    """The unimpaired in-process flight as it was flown before the link was modelled: control
    on each tick's own state, the command held over the tick's physics steps."""
    scenario, config = setup.scenario, setup.plant_config()
    controller = FlightController(setup.gains, setup.model, scenario.physics_rate_hz)
    plant = Plant(setup.airframe, scenario.physics_rate_hz, actuator=scenario.actuator,
                  wind=config.wind_model(), state=config.initial_state(1))
    _, reference = setup.reference_table()
    odometry, u, command = [], [], []
    for k in range(reference.shape[0]):
        odometry.append(plant.state[:, :13].copy())
        controller.update(k, np.ascontiguousarray(plant.state[:, :13]), reference[k],
                          scenario.reference.position_control)
        u.append(controller.u.copy())
        command.append(controller.command.copy())
        plant.step(controller.command, controller.substeps)
    return np.array(odometry), np.array(u), np.array(command)


@pytest.mark.parametrize("scenario,preset", [("helix", "pd-ga"), ("step-roll", "smc-ga")])
def test_a_perfect_link_without_wire_precision_is_the_flight_of_before(scenario, preset):
    setup = setup_of(scenario, preset, Impairment(), seed=5)
    log = simulate(setup)
    odometry, u, command = todays_flight(setup)
    np.testing.assert_array_equal(log.odometry, odometry)
    np.testing.assert_array_equal(log.u, u)
    np.testing.assert_array_equal(log.command, command)
    assert_same_flight(log, simulate(dataclasses.replace(setup, link_seed=11)))  # seed unused


def test_a_pure_delay_schedules_whole_ticks_and_physics_steps():
    # 500 Hz control, 1 kHz physics; 2 ms each way: the sample of tick j arrives at tick j + 1,
    # its answer (stamped j + 1) takes effect 2 ms later, at the first step of tick j + 2
    setup = setup_of("step-roll", "smc-ga", Impairment(delay_s=0.002), seed=0)
    schedule = link_schedule(setup.plant_config(), setup.n_ticks)
    n = setup.n_ticks
    np.testing.assert_array_equal(schedule.sample_tick, np.arange(n) - 1)
    expected = np.full(2 * n, -1)
    expected[4::2] = np.arange(1, n - 1)
    np.testing.assert_array_equal(schedule.applied_tick, expected)
    assert schedule.answer_lag_ticks == 1 and schedule.first_answer_tick == 1
    half = Impairment(delay_s=0.003)  # an answer's delay ends mid-tick: at the second step
    schedule = link_schedule(dataclasses.replace(setup, actuator_link=half).plant_config(), n)
    assert (np.flatnonzero(schedule.applied_tick >= 0) % 2 == 1).all()


@pytest.mark.parametrize(("tick", "last", "runs"), [
    (0, -1, True), (1, 0, False), (4, 0, False), (5, 0, True),   # every tick computed
    (7, 0, True), (9, 7, False), (10, 7, True),                  # ticks 5, 6 lost
    (3, -1, True), (12, 3, True), (0, 12, True),                 # a restart runs at once
])
def test_the_outer_loop_runs_once_per_period_at_its_first_computed_tick(tick, last, runs):
    from autopilot.control.flight_controller import outer_runs
    assert outer_runs(tick, last, 5) is runs


@pytest.mark.parametrize("preset", ["pd-esc-pso", "smc-esc-pso", "bsc-esc-pso"])
def test_jitter_beyond_a_tick_keeps_the_position_loop_on_time(preset):
    """5 ms of jitter (order kept) with 20 % loss each way: samples come in bursts and many
    ticks compute nothing. Running the outer loop only at ticks that are multiples of its
    divisor lost whole outer periods, its fixed-step limiters fell behind the reference and
    the ESC vehicles swung 10-15 m along the helix; once per period they track as on a
    perfect link, to 0.15 m (the largest error of the climb onto the track: 0.27-0.64 m on a
    perfect link, 0.31-0.58 m on this one)."""
    errors = []
    for link in (Impairment(), Impairment(delay_s=0.0, jitter_s=0.005, loss=0.2)):
        setup = FlightSetup.of(short("helix-esc", 12.0), load_gains(preset), sensor_link=link,
                               actuator_link=link, link_seed=1)
        log = simulate(setup)
        errors.append(np.abs(log.odometry[:, 0, :3] - log.reference[:, :3]).max())
    perfect, bad = errors
    assert bad < perfect + 0.15 and bad < 1.0
