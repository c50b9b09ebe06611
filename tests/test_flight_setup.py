"""The one flight builder: a FlightSetup's plant is the same whether it is flown in process,
forked, or started from the command line ``plant.__main__.arguments`` writes."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from autopilot.control.gains import load_gains
from link.config import dump, load
from link.shaping import Impairment
from plant.__main__ import arguments, config_from_args, parser
from plant.airframe import DEFAULT_AIRFRAME, Airframe, load_airframe
from plant.sitl import PlantConfig, PlantProcess
from plant.wind import WindParams
from tuning.flights.setup import FlightSetup
from tuning.scenarios import load_scenario, scenario_names


def round_trip(config: PlantConfig, airframe_path) -> PlantConfig:
    return config_from_args(parser().parse_args(arguments(config, airframe_path)))


@pytest.mark.parametrize("changes", [
    {},
    {"control_rate_hz": 250.0, "actuator": "ideal", "start_ned_m": (0.1, 1 / 3, -2.0),
     "start_hovering": True, "ground": False, "duration_s": 62.8, "seed": 7},
    {"wind": WindParams(mean_force_n=(0.3, -0.1, 0.0), gust_force_std_n=0.25,
                        gust_moment_std_nm=0.01, correlation_time_s=0.7),
     "sensor_link": Impairment(0.01, 0.001, 0.05), "actuator_link": Impairment(0.002, 0.0, 0.1),
     "link_seed": 11, "spin_s": 0.0, "realtime": True, "log_path": Path("/tmp/plant.npz")},
    {"pace": 1.0, "physics_rate_hz": 2000.0},
])
def test_the_plant_command_line_gives_back_the_config(airframe, changes):
    config = dataclasses.replace(PlantConfig(airframe=airframe), **changes)
    assert round_trip(config, DEFAULT_AIRFRAME) == config


def test_settings_without_a_flag_are_refused(airframe):
    with pytest.raises(ValueError, match="resend_s cannot be set from the command line"):
        arguments(PlantConfig(airframe=airframe, resend_s=0.05), DEFAULT_AIRFRAME)


def test_a_dumped_airframe_reads_back_equal(tmp_path, airframe):
    odd = dataclasses.replace(airframe, mass_kg=1 / 3, inertia_kg_m2=(0.1, 1e-5, 2 ** -20))
    assert load(Airframe, dump(odd, tmp_path / "a.yaml", "a header\nof two lines")) == odd
    assert (tmp_path / "a.yaml").read_text().startswith("# a header\n# of two lines\n")


@pytest.mark.parametrize("name", scenario_names())
def test_every_scenario_starts_the_plant_hovering_at_its_reference(airframe, vehicle_model, name):
    scenario = load_scenario(name)
    setup = FlightSetup(scenario, load_gains("pd-ga"), airframe, vehicle_model)
    config = setup.plant_config()
    x = config.initial_state()
    np.testing.assert_array_equal(x[:3], scenario.start_position())
    assert x[13:17] == pytest.approx(airframe.hover_speed_rad_s)
    assert (config.duration_s, config.physics_rate_hz, config.actuator, config.wind, config.seed) \
        == (scenario.duration_s, scenario.physics_rate_hz, scenario.actuator, scenario.wind,
            scenario.seed)
    assert setup.n_ticks == round(scenario.duration_s * 500)
    assert round_trip(config, DEFAULT_AIRFRAME) == config


def test_the_plant_process_starts_from_the_setup_state(airframe, vehicle_model):
    from link.mavlink import UdpEndpoint
    setup = FlightSetup(load_scenario("helix"), load_gains("pd-ga"), airframe, vehicle_model)
    endpoint = UdpEndpoint(("127.0.0.1", 0))
    try:
        process = PlantProcess(setup.plant_config(), endpoint)
        np.testing.assert_array_equal(process.plant.state[0], setup.plant_config().initial_state())
        first = process.plant.wind.next(5)
    finally:
        endpoint.close()
    np.testing.assert_array_equal(first, setup.plant_config().wind_model().next(5))


def test_setup_defaults_are_the_st450(airframe, vehicle_model):
    setup = FlightSetup.of(load_scenario("step-roll"), load_gains("smc-ga"))
    assert setup.airframe == load_airframe() and setup.model == vehicle_model
    assert setup.gains_name == load_gains("smc-ga").source
