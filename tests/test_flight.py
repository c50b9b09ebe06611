"""Closed-loop flights of the paper's scenarios with the paper's gain presets."""

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from autopilot.control.gains import load_gains, pack_gains
from tuning.analysis.scoring import score
from tuning.flights.inprocess import simulate
from tuning.flights.setup import FlightSetup
from tuning.scenarios import load_scenario

PRESETS = ["pd-ga", "pd-pso", "smc-ga", "smc-pso", "bsc-ga", "bsc-pso"]
STEP_SCENARIOS = ["step-roll", "step-pitch", "step-yaw", "step-altitude",
                  "updown-roll", "updown-pitch", "updown-yaw", "updown-altitude"]


@pytest.mark.parametrize("scenario_name", STEP_SCENARIOS)
@pytest.mark.parametrize("preset", PRESETS)
def test_every_preset_stabilizes_every_step_scenario(airframe, preset, scenario_name):
    scenario = load_scenario(scenario_name)
    log = simulate(FlightSetup.of(scenario, load_gains(preset), airframe))
    result = score(log)
    assert not result.diverged
    axis = scenario.reference.axes[0]
    step = abs(scenario.reference.level(np.array([0.0]))[0])
    # the final tenth of the flight sits on the last commanded level, within 2 % of a step
    final = slice(int(0.9 * log.t_s.size), None)
    from tuning.analysis.scoring import axis_signals
    ref, flown = axis_signals(log)[axis]
    assert np.abs(ref[final] - flown[final]).max() < 0.02 * step
    # and the attitude steps did not disturb the altitude loop by more than 5 cm
    odom = log.odometry[:, 0]
    if axis != "z":
        assert np.abs(odom[final, 2]).max() < 0.05


@pytest.mark.parametrize("scenario_name", ["helix", "triangle"])
@pytest.mark.parametrize("preset", ["pd-ga", "pd-pso", "smc-ga", "smc-pso"])
def test_trajectory_goodness_at_least_95_percent(airframe, preset, scenario_name):
    result = score(simulate(FlightSetup.of(load_scenario(scenario_name), load_gains(preset), airframe)))
    assert not result.diverged
    for axis in "xyz":
        assert result.metrics[axis].goodness_pct >= 95.0, (axis, result.metrics[axis])


def test_backstepping_tracks_the_helix(airframe):
    result = score(simulate(FlightSetup.of(load_scenario("helix"), load_gains("bsc-ga"), airframe)))
    assert min(result.metrics[a].goodness_pct for a in "xyz") >= 90.0


def test_same_seed_same_flight_and_other_seed_other_wind(airframe):
    scenario = dataclasses.replace(load_scenario("helix"), duration_s=5.0)
    gains = load_gains("pd-ga")
    a = simulate(FlightSetup.of(scenario, gains, airframe)).odometry
    b = simulate(FlightSetup.of(scenario, gains, airframe)).odometry
    other = dataclasses.replace(scenario, seed=scenario.seed + 1)
    c = simulate(FlightSetup.of(other, gains, airframe)).odometry
    assert np.array_equal(a, b)
    assert np.abs(a - c).max() > 1e-4


def test_batch_flight_equals_separate_flights(airframe):
    scenario = dataclasses.replace(load_scenario("helix"), duration_s=3.0)
    presets = [load_gains(p) for p in ("pd-ga", "pd-pso")]
    matrix = np.array([pack_gains(g) for g in presets] + [pack_gains(presets[0]) * 0.8])
    batch = simulate(FlightSetup.of(scenario, presets[0], airframe), n_vehicles=3, gain_matrix=matrix)
    for i in range(3):
        single = simulate(FlightSetup.of(scenario, presets[0], airframe), gain_matrix=matrix[i:i + 1])
        assert np.array_equal(batch.odometry[:, i], single.odometry[:, 0])


def test_rates_must_divide_the_physics_rate(airframe):
    from link.config import ConfigError
    gains = load_gains("pd-ga")
    gains = dataclasses.replace(gains, options=dataclasses.replace(gains.options, inner_rate_hz=300.0))
    with pytest.raises(ConfigError, match="inner_rate_hz: 300 Hz must be an integer divisor of 1000 Hz"):
        simulate(FlightSetup.of(load_scenario("step-roll"), gains, airframe))


def test_inner_and_outer_loops_run_at_their_own_rates(airframe):
    gains = load_gains("pd-ga")
    gains = dataclasses.replace(gains, options=dataclasses.replace(
        gains.options, inner_rate_hz=250.0, outer_rate_hz=50.0))
    helix = dataclasses.replace(load_scenario("helix"), duration_s=1.0)
    log = simulate(FlightSetup.of(helix, gains, airframe))
    assert np.allclose(np.diff(log.t_s), 1 / 250.0)
    roll_ref = log.attitude_ref[:, 0, 0]
    changes = np.flatnonzero(np.diff(roll_ref)) + 1
    assert np.all(changes % 5 == 0)  # the outer loop updates on every 5th inner tick
    assert changes.size > 10


def test_cli_fly_json_csv_plot(tmp_path):
    csv, png = tmp_path / "flight.csv", tmp_path / "flight.png"
    out = subprocess.run([sys.executable, "-m", "tuning.cli", "fly", "step-altitude",
                          "--controller", "bsc", "--json", "--csv", str(csv), "--plot", str(png)],
                         capture_output=True, text=True, check=True)
    (line,) = out.stdout.strip().splitlines()
    data = json.loads(line)
    assert {"scenario", "controller", "gains", "duration_s", "wall_s", "J", "metrics"} <= set(data)
    assert data["controller"] == "bsc" and data["gains"] == "bsc-ga"
    assert set(data["metrics"]) == {"z"}
    z = data["metrics"]["z"]
    for key in ("rise_time_s", "overshoot_pct", "settling_time_s", "itae", "mse",
                "nrmse_pct", "goodness_pct"):
        assert key in z
    assert 0.3 < z["rise_time_s"] < 1.5 and data["J"] > 0 and data["wall_s"] > 0
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert rows.shape[0] == round(5.0 * 500) and np.isclose(rows[-1, 3], -2.0, atol=0.02)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_esc_driven_helix_with_physical_limits(airframe):
    """The real actuator path: ESC PI, BLDC lag, PWM in [25, 65], airframe saturation."""
    log = simulate(FlightSetup.of(load_scenario("helix-esc"), load_gains("pd-esc"), airframe))
    result = score(log)
    assert min(result.metrics[a].goodness_pct for a in "xyz") >= 90.0
    speed = log.rotor_speed[:, 0]
    assert speed.min() >= airframe.motor.speed_min_rad_s * (1 - 1e-9)
    assert speed.max() <= airframe.motor.speed_max_rad_s
