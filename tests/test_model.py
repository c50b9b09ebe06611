"""The autopilot's own vehicle model: equal in value to the airframe, checked like every file,
and really the autopilot's belief (a heavier model flies with the offset a PD law predicts)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_config_errors import assert_rejected, bad_file, drop, put

from autopilot.control.gains import load_gains
from autopilot.model import DEFAULT_MODEL, load_model
from link.config import ConfigError
from tuning.flights.inprocess import simulate
from tuning.flights.pairs import fly_over_link
from tuning.flights.setup import FlightSetup
from tuning.scenarios import load_scenario

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ROOT / "examples" / "st450-heavy.yaml"


def airframe_limits(airframe) -> dict:
    """The limits a model designs against, derived from the airframe's motor and rotors."""
    lo, hi = airframe.motor.speed_min_rad_s, airframe.motor.speed_max_rad_s
    ct, cd, arm = airframe.thrust_coeff_n_s2, airframe.drag_coeff_nm_s2, airframe.arm_length_m
    span = hi ** 2 - lo ** 2
    return {"rotor_speed_min_rad_s": lo, "rotor_speed_max_rad_s": hi,
            "thrust_min_n": 4 * ct * lo ** 2, "thrust_max_n": 4 * ct * hi ** 2,
            "torque_max_nm": (arm * ct * span, arm * ct * span, 2 * cd * span)}


def test_the_default_model_equals_the_airframe_in_value(airframe, vehicle_model):
    shared = ("mass_kg", "gravity_m_s2", "arm_length_m", "inertia_kg_m2", "thrust_coeff_n_s2",
              "drag_coeff_nm_s2")
    for key in shared:
        assert getattr(vehicle_model, key) == getattr(airframe, key), key
    for key, value in airframe_limits(airframe).items():
        assert getattr(vehicle_model, key) == pytest.approx(value, rel=1e-15), key
    assert vehicle_model.hover_thrust_n == airframe.hover_thrust_n
    assert vehicle_model.hover_speed_rad_s == pytest.approx(airframe.hover_speed_rad_s, rel=1e-15)


def test_models_load_by_name_and_by_path():
    assert load_model("st450") == load_model(DEFAULT_MODEL) == load_model()
    with pytest.raises(ConfigError, match=r"unknown vehicle model 'st451' \(models: st450;"):
        load_model("st451")


MODEL_KEYS = ("arm_length_m, drag_coeff_nm_s2, gravity_m_s2, inertia_kg_m2, mass_kg, name, "
              "rotor_speed_max_rad_s, rotor_speed_min_rad_s, thrust_coeff_n_s2, thrust_max_n, "
              "thrust_min_n, torque_max_nm")


@pytest.mark.parametrize("mutate, fragments", [
    pytest.param(put("motor", {"pole_rad_s": 4.4}),
                 ["unknown key 'motor'", f"(accepted keys: {MODEL_KEYS})"], id="airframe-key"),
    pytest.param(drop("torque_max_nm"), ["missing key 'torque_max_nm'"], id="missing-limit"),
    pytest.param(put("mass_kg", -1.3), ["key 'mass_kg' must be > 0, got -1.3"], id="negative-mass"),
    pytest.param(put("torque_max_nm", [2.6, 2.6]),
                 ["key 'torque_max_nm' must be a list of 3 values, got 2"], id="two-torques"),
    pytest.param(put("rotor_speed_min_rad_s", -1.0),
                 ["key 'rotor_speed_min_rad_s' must be >= 0, got -1.0"], id="negative-speed"),
    pytest.param(put("rotor_speed_max_rad_s", 200.0),
                 ["rotor_speed_max_rad_s (200) must exceed rotor_speed_min_rad_s (296.244)"],
                 id="speed-range-empty"),
    pytest.param(put("thrust_max_n", 8.0),
                 ["thrust_max_n (8) must exceed thrust_min_n (8.03919)"], id="thrust-range-empty"),
    pytest.param(put("thrust_coeff_n_s2", float("nan")),
                 ["key 'thrust_coeff_n_s2' must be finite, got nan"], id="nan"),
])
def test_bad_model_files_name_the_file_key_and_range(tmp_path, mutate, fragments):
    assert_rejected(load_model, bad_file(tmp_path, DEFAULT_MODEL, mutate), fragments)


def test_the_cli_rejects_a_bad_model(tmp_path):
    path = bad_file(tmp_path, DEFAULT_MODEL, put("inertia_kg_m2", [0.0143, 0.0, 0.0246]))
    run = subprocess.run([sys.executable, "-m", "tuning.cli", "fly", "step-roll", "--model",
                          str(path)], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr == f"quadsitl: error: {path}: key 'inertia_kg_m2' must be > 0, got 0.0\n"


def test_the_heavy_example_believes_30_percent_more_mass(airframe, vehicle_model):
    heavy = load_model(HEAVY)
    assert heavy.mass_kg == pytest.approx(1.3 * airframe.mass_kg, rel=1e-12)
    assert dataclasses.replace(heavy, name=vehicle_model.name, mass_kg=vehicle_model.mass_kg) \
        == vehicle_model


def _hover_offset_m(log) -> float:
    """Mean height above the altitude reference over the last second, m."""
    last = log.t_s >= log.t_s[-1] - 1.0
    return float(np.mean(log.odometry[last, 0, 2] - log.reference[last, 2]) * -1.0)


@pytest.mark.parametrize("mass_factor", [1.3, 0.8])
def test_a_mismatched_mass_gives_the_pd_steady_state_offset(airframe, vehicle_model, mass_factor):
    """PD altitude with hover feed-forward m_hat g: at rest U1 = m g = m_hat g - kp e, so the
    vehicle settles e = (m_hat - m) g / kp above the reference (calm air, ideal actuator)."""
    gains = load_gains("pd-ga")
    believed = dataclasses.replace(vehicle_model, mass_kg=mass_factor * airframe.mass_kg)
    log = simulate(FlightSetup(load_scenario("step-altitude"), gains, airframe, believed))
    expected = (believed.mass_kg - airframe.mass_kg) * airframe.gravity_m_s2 / gains.altitude.kp
    assert _hover_offset_m(log) == pytest.approx(expected, rel=0.01)
    truth = simulate(FlightSetup(load_scenario("step-altitude"), gains, airframe, vehicle_model))
    assert abs(_hover_offset_m(truth)) < 1e-3 * abs(expected)


def test_the_model_reaches_the_autopilot_process(airframe):
    """The spawned autopilot reads the model it is given: the lockstep flight of the heavy
    model is the in-process one (float32 messages apart), not the flight of the true mass."""
    scenario = dataclasses.replace(load_scenario("step-altitude"), duration_s=2.0)
    setup = FlightSetup(scenario, load_gains("pd-ga"), airframe, load_model(HEAVY))
    lockstep, _ = fly_over_link(setup)
    inprocess = simulate(setup)
    truth = simulate(dataclasses.replace(setup, model=load_model()))
    z = lockstep.odometry[:, 0, 2]
    assert np.abs(z - inprocess.odometry[:, 0, 2]).max() < 1e-4
    assert np.abs(z - truth.odometry[:, 0, 2]).max() > 0.02
