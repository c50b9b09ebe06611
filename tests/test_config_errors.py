"""Bad airframe, gain and scenario files: each is rejected with a ConfigError that names the file,
the dotted key and what is accepted.

Every bad file is the good default (``plant/airframes/st450.yaml``, a gain preset, a built-in
scenario) read with ``yaml.safe_load``, changed in exactly one place, and dumped to ``tmp_path``;
so each case tests one mistake and nothing else.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Any, Callable

import pytest
import yaml

from autopilot.control.gains import PRESET_DIR, load_gains, preset_names, rate_divisors
from link.config import ConfigError
from plant.airframe import DEFAULT_AIRFRAME, load_airframe
from tuning.scenarios import SCENARIO_DIR, load_scenario, scenario_names

ROOT = Path(__file__).resolve().parents[1]
Mutation = Callable[[dict], None]


# --- building the bad files -------------------------------------------------------------------

def _parent(data: dict, dotted: str) -> tuple[dict, str]:
    *path, last = dotted.split(".")
    for part in path:
        data = data[part]
    return data, last


def put(dotted: str, value: Any) -> Mutation:
    """Set (or add) the key ``a.b.c`` to ``value``."""
    def mutate(data: dict) -> None:
        parent, last = _parent(data, dotted)
        parent[last] = value
    return mutate


def drop(dotted: str) -> Mutation:
    """Remove the key ``a.b.c``."""
    def mutate(data: dict) -> None:
        parent, last = _parent(data, dotted)
        del parent[last]
    return mutate


def bad_file(tmp_path: Path, good: Path, mutate: Mutation) -> Path:
    data = yaml.safe_load(good.read_text())
    mutate(data)
    path = tmp_path / f"bad-{good.name}"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def assert_rejected(load: Callable[[Path], Any], path: Path, fragments: list[str]) -> str:
    """``load(path)`` raises ConfigError; its message starts with the path and holds each fragment."""
    with pytest.raises(ConfigError, match="^" + re.escape(f"{path}: ")) as info:
        load(path)
    message = str(info.value)
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return message


PD_GA = PRESET_DIR / "pd-ga.yaml"
SMC_GA = PRESET_DIR / "smc-ga.yaml"
STEP_ROLL = SCENARIO_DIR / "step-roll.yaml"
HELIX = SCENARIO_DIR / "helix.yaml"

AIRFRAME_KEYS = ("arm_length_m, battery, drag_coeff_nm_s2, esc, gravity_m_s2, inertia_kg_m2, "
                 "linear_drag_n_s_m, mass_kg, motor, name, rotor_inertia_kg_m2, thrust_coeff_n_s2")


# --- airframe -----------------------------------------------------------------------------------

AIRFRAME_CASES = [
    # unknown keys: the dotted key and every accepted key of that mapping
    pytest.param(put("foo", 1), ["unknown key 'foo'", f"(accepted keys: {AIRFRAME_KEYS})"],
                 id="unknown-top-level"),
    pytest.param(put("motor.foo", 1),
                 ["unknown key 'motor.foo'",
                  "(accepted keys: gain_rpm_per_pwm_s, pole_rad_s, pwm_max, pwm_min)"],
                 id="unknown-nested"),
    pytest.param(put("esc.kd_pwm", 0.1),
                 ["unknown key 'esc.kd_pwm'", "(accepted keys: ki_pwm_per_rad, kp_pwm_s_per_rad)"],
                 id="unknown-nested-esc"),
    # YAML turns `1:` into an int key; mixed with string keys this used to crash sorted()
    pytest.param(lambda d: d.update({1: 2, "zz": 3}), ["unknown key '1'", "accepted keys: "],
                 id="unknown-non-string-key"),
    # the pack: its keys and ranges named with the battery's prefix
    pytest.param(put("battery.cells", 0), ["battery.cells", ">= 1"], id="battery-no-cells"),
    pytest.param(put("battery.cell_ocv_v", [4.2, 3.3] + [3.8] * 19),
                 ["battery: cell_ocv_v must not fall as the charge rises"],
                 id="battery-falling-curve"),
    pytest.param(drop("battery.capacity_ah"), ["missing key 'battery.capacity_ah'"],
                 id="battery-missing-capacity"),
    # missing keys
    pytest.param(drop("mass_kg"), ["missing key 'mass_kg'"], id="missing-top-level"),
    pytest.param(drop("esc.kp_pwm_s_per_rad"), ["missing key 'esc.kp_pwm_s_per_rad'"],
                 id="missing-nested"),
    pytest.param(drop("motor"), ["missing key 'motor'"], id="missing-section"),
    # wrong types
    pytest.param(put("mass_kg", "heavy"), ["key 'mass_kg' must be a number, got 'heavy'"],
                 id="string-for-number"),
    pytest.param(put("arm_length_m", True), ["key 'arm_length_m' must be a number, got True"],
                 id="bool-for-number"),
    pytest.param(put("inertia_kg_m2", 0.01), ["key 'inertia_kg_m2' must be a list, got 0.01"],
                 id="scalar-for-list"),
    pytest.param(put("inertia_kg_m2", [0.0143, 0.0148]),
                 ["key 'inertia_kg_m2' must be a list of 3 values, got 2"], id="list-too-short"),
    pytest.param(put("inertia_kg_m2", [0.0143, 0.0148, 0.0246, 0.01]),
                 ["key 'inertia_kg_m2' must be a list of 3 values, got 4"], id="list-too-long"),
    pytest.param(put("inertia_kg_m2", [0.0143, "big", 0.0246]),
                 ["key 'inertia_kg_m2[1]' must be a number, got 'big'"], id="list-item-type"),
    pytest.param(put("motor", 3), ["key 'motor' must be a mapping"], id="scalar-for-section"),
    pytest.param(put("name", 450), ["key 'name' must be a string, got 450"], id="number-for-string"),
    # non-physical values: the violated range
    pytest.param(put("mass_kg", 0.0), ["key 'mass_kg' must be > 0, got 0.0"], id="zero-mass"),
    pytest.param(put("mass_kg", -1.006), ["key 'mass_kg' must be > 0, got -1.006"],
                 id="negative-mass"),
    pytest.param(put("inertia_kg_m2", [0.0143, -0.0148, 0.0246]),
                 ["key 'inertia_kg_m2' must be > 0, got -0.0148"], id="negative-inertia"),
    pytest.param(put("arm_length_m", 0), ["key 'arm_length_m' must be > 0, got 0.0"],
                 id="zero-arm"),
    pytest.param(put("gravity_m_s2", -9.81), ["key 'gravity_m_s2' must be > 0, got -9.81"],
                 id="negative-gravity"),
    pytest.param(put("rotor_inertia_kg_m2", -6.6e-5),
                 ["key 'rotor_inertia_kg_m2' must be >= 0, got -6.6e-05"],
                 id="negative-rotor-inertia"),
    pytest.param(put("linear_drag_n_s_m", -0.1), ["key 'linear_drag_n_s_m' must be >= 0, got -0.1"],
                 id="negative-optional-drag"),
    pytest.param(put("motor.pole_rad_s", 0.0), ["key 'motor.pole_rad_s' must be > 0, got 0.0"],
                 id="zero-motor-pole"),
    pytest.param(put("esc.ki_pwm_per_rad", -4.2), ["key 'esc.ki_pwm_per_rad' must be >= 0, got -4.2"],
                 id="negative-esc-gain"),
    pytest.param(put("motor.pwm_max", 20.0),
                 ["motor: ", "motor.pwm_max (20.0) must exceed motor.pwm_min (25.0)"],
                 id="pwm-max-below-min"),
    pytest.param(put("motor.pwm_max", 25.0),
                 ["motor: ", "motor.pwm_max (25.0) must exceed motor.pwm_min (25.0)"],
                 id="pwm-max-equals-min"),
    pytest.param(put("mass_kg", math.nan), ["key 'mass_kg' must be finite, got nan"], id="nan"),
    pytest.param(put("thrust_coeff_n_s2", math.inf),
                 ["key 'thrust_coeff_n_s2' must be finite, got inf"], id="inf"),
    pytest.param(put("inertia_kg_m2", [0.0143, 0.0148, -math.inf]),
                 ["key 'inertia_kg_m2[2]' must be finite, got -inf"], id="inf-in-list"),
]


@pytest.mark.parametrize("mutate, fragments", AIRFRAME_CASES)
def test_bad_airframe(tmp_path, mutate, fragments):
    assert_rejected(load_airframe, bad_file(tmp_path, DEFAULT_AIRFRAME, mutate), fragments)


@pytest.mark.parametrize("text, fragments", [
    pytest.param("- 1.006\n- 9.81\n", ["top level must be a mapping"], id="list"),
    pytest.param("1.006\n", ["top level must be a mapping"], id="scalar"),
    pytest.param("", ["top level must be a mapping"], id="empty"),
    pytest.param("mass_kg: [1.006\n", ["not valid YAML", "line"], id="unclosed-list"),
    pytest.param("mass_kg: 1.006\n  arm_length_m: 0.225\n", ["not valid YAML"], id="bad-indent"),
])
def test_bad_airframe_file(tmp_path, text, fragments):
    path = tmp_path / "airframe.yaml"
    path.write_text(text)
    assert_rejected(load_airframe, path, fragments)


def test_missing_airframe_file(tmp_path):
    assert_rejected(load_airframe, tmp_path / "no-such.yaml",
                    ["cannot read file", "No such file or directory"])


def test_good_defaults_load():
    """The untouched defaults the bad files start from are themselves valid."""
    assert load_airframe().mass_kg == pytest.approx(1.006)
    assert load_gains(PD_GA).controller == "pd"
    assert load_gains(SMC_GA).controller == "smc"
    assert load_scenario(STEP_ROLL).reference.axis == "roll"
    assert load_scenario(HELIX).wind.gust_force_std_n == pytest.approx(0.5)


# --- gains --------------------------------------------------------------------------------------

TILT = "key 'options.tilt_limit_deg' must be > 0 and < 90"

GAIN_CASES = [
    pytest.param(PD_GA, put("controller", "lqr"),
                 ["key 'controller' must be one of pd, smc, bsc; got 'lqr'"], id="unknown-controller"),
    pytest.param(PD_GA, drop("controller"),
                 ["key 'controller' must be one of pd, smc, bsc; got None"], id="missing-controller"),
    pytest.param(PD_GA, put("roll", {"k1": 92.59, "k2": 72.72}),
                 ["unknown key 'roll.k1' (accepted keys: kd, kp)"], id="smc-key-in-pd-file"),
    pytest.param(SMC_GA, put("pitch", {"kp": 100.0, "kd": 3.21}),
                 ["unknown key 'pitch.kd' (accepted keys: boundary, k1, k2)"], id="pd-key-in-smc-file"),
    pytest.param(SMC_GA, put("controller", "bsc"),
                 ["unknown key 'roll.boundary' (accepted keys: c1, c2)"],
                 id="smc-file-labelled-bsc"),
    pytest.param(PD_GA, put("options.foo", 1), ["unknown key 'options.foo'", "accepted keys: ",
                                                "inner_rate_hz", "tilt_limit_deg"],
                 id="unknown-option"),
    pytest.param(PD_GA, drop("yaw"), ["missing key 'yaw'"], id="missing-loop"),
    pytest.param(PD_GA, drop("x.kd"), ["missing key 'x.kd'"], id="missing-gain"),
    pytest.param(PD_GA, put("roll.kp", -100.0), ["key 'roll.kp' must be >= 0, got -100.0"],
                 id="negative-gain"),
    pytest.param(SMC_GA, put("yaw.boundary", -0.1), ["key 'yaw.boundary' must be >= 0, got -0.1"],
                 id="negative-boundary"),
    pytest.param(PD_GA, put("altitude.kd", "soft"), ["key 'altitude.kd' must be a number, got 'soft'"],
                 id="string-gain"),
    pytest.param(PD_GA, put("options.saturation", "maybe"),
                 ["key 'options.saturation' must be one of airframe, thrust; got 'maybe'"],
                 id="bad-saturation"),
    pytest.param(PD_GA, put("options.attitude_input", "force"),
                 ["key 'options.attitude_input' must be one of torque, force_times_arm; got 'force'"],
                 id="bad-attitude-input"),
    pytest.param(PD_GA, put("options.tilt_limit_deg", 90), [f"{TILT}, got 90.0"], id="tilt-90"),
    pytest.param(PD_GA, put("options.tilt_limit_deg", 120.0), [f"{TILT}, got 120.0"], id="tilt-120"),
    pytest.param(PD_GA, put("options.tilt_limit_deg", 0), [f"{TILT}, got 0.0"], id="tilt-0"),
    pytest.param(PD_GA, put("options.tilt_limit_deg", -5.0), [f"{TILT}, got -5.0"], id="tilt-neg"),
    pytest.param(PD_GA, put("options.max_thrust_to_weight", 1.0),
                 ["key 'options.max_thrust_to_weight' must be > 1, got 1.0"], id="thrust-to-weight"),
    pytest.param(PD_GA, put("options.inner_rate_hz", 0),
                 ["key 'options.inner_rate_hz' must be > 0, got 0.0"], id="zero-rate"),
    pytest.param(PD_GA, put("options", "fast"), ["key 'options' must be a mapping"],
                 id="options-not-mapping"),
]


@pytest.mark.parametrize("good, mutate, fragments", GAIN_CASES)
def test_bad_gains(tmp_path, good, mutate, fragments):
    assert_rejected(load_gains, bad_file(tmp_path, good, mutate), fragments)


def test_controller_given_as_list(tmp_path):
    assert_rejected(load_gains, bad_file(tmp_path, PD_GA, put("controller", ["pd"])),
                    ["key 'controller' must be one of pd, smc, bsc"])


def test_unknown_gain_preset():
    with pytest.raises(ConfigError, match=re.escape("unknown gain preset 'pd-nope'")) as info:
        load_gains("pd-nope")
    message = str(info.value)
    assert f"(presets: {', '.join(preset_names())}; or give a file path)" in message
    for name in ("pd-ga", "pd-pso", "smc-ga", "smc-pso", "bsc-ga", "bsc-pso"):
        assert name in message


def test_missing_gain_file(tmp_path):
    assert_rejected(load_gains, tmp_path / "gains.yaml", ["cannot read file"])


@pytest.mark.parametrize("options, message", [
    pytest.param({"inner_rate_hz": 300.0},
                 "options.inner_rate_hz: 300 Hz must be an integer divisor of 1000 Hz", id="inner-300"),
    pytest.param({"inner_rate_hz": 500.0, "outer_rate_hz": 70.0},
                 "options.outer_rate_hz: 70 Hz must be an integer divisor of 500 Hz", id="outer-70"),
    pytest.param({"inner_rate_hz": 500.0, "outer_rate_hz": 1000.0},
                 "options.outer_rate_hz: 1000 Hz must be an integer divisor of 500 Hz",
                 id="outer-faster-than-inner"),
    pytest.param({"inner_rate_hz": 2000.0},
                 "options.inner_rate_hz: 2000 Hz must be an integer divisor of 1000 Hz",
                 id="inner-faster-than-physics"),
])
def test_rates_not_integer_divisors(tmp_path, options, message):
    """The file loads (rates are checked against the scenario's physics rate when flown)."""
    gains = load_gains(bad_file(tmp_path, PD_GA, lambda d: d["options"].update(options)))
    with pytest.raises(ConfigError, match="^" + re.escape(message) + "$"):
        rate_divisors(gains.options, 1000.0)


def test_default_rates_divide():
    assert rate_divisors(load_gains(PD_GA).options, 1000.0) == (2, 5)


# --- scenarios ----------------------------------------------------------------------------------

KINDS = "key 'reference.kind' must be one of steps, helix, triangle, point"
HELIX_KEYS = "(accepted keys: climb_m_s, kind, radius_m, rate_rad_s, z0_m)"

SCENARIO_CASES = [
    pytest.param(STEP_ROLL, put("reference.kind", "spiral"), [f"{KINDS}; got 'spiral'"],
                 id="unknown-kind"),
    pytest.param(STEP_ROLL, drop("reference.kind"), [f"{KINDS}; got None"], id="missing-kind"),
    # a list is unhashable: this used to raise TypeError from the dict lookup
    pytest.param(STEP_ROLL, put("reference.kind", ["steps"]), [f"{KINDS}; got ['steps']"],
                 id="list-kind"),
    pytest.param(STEP_ROLL, put("reference", "steps"), [f"{KINDS}; got None"],
                 id="reference-not-mapping"),
    pytest.param(STEP_ROLL, put("reference.times_s", [0.0, 1.0]),
                 ["reference: ", "times_s and values must be non-empty lists of equal length"],
                 id="steps-length-mismatch"),
    pytest.param(STEP_ROLL, lambda d: d["reference"].update(times_s=[], values=[]),
                 ["reference: ", "times_s and values must be non-empty lists of equal length"],
                 id="steps-empty"),
    pytest.param(STEP_ROLL, lambda d: d["reference"].update(times_s=[0.0, 1.0, 1.0],
                                                            values=[5.0, -5.0, 5.0]),
                 ["reference: ", "times_s must be strictly increasing"], id="steps-repeated-time"),
    pytest.param(STEP_ROLL, lambda d: d["reference"].update(times_s=[2.0, 1.0], values=[5.0, -5.0]),
                 ["reference: ", "times_s must be strictly increasing"], id="steps-decreasing"),
    pytest.param(STEP_ROLL, put("reference.times_s", [-1.0]),
                 ["key 'reference.times_s' must be >= 0, got -1.0"], id="steps-negative-time"),
    pytest.param(STEP_ROLL, put("reference.values", 5.0),
                 ["key 'reference.values' must be a list, got 5.0"], id="steps-values-scalar"),
    pytest.param(STEP_ROLL, put("reference.axis", "thrust"),
                 ["key 'reference.axis' must be one of roll, pitch, yaw, altitude; got 'thrust'"],
                 id="unknown-axis"),
    pytest.param(STEP_ROLL, put("reference.radius_m", 8.0),
                 ["unknown key 'reference.radius_m' (accepted keys: axis, kind, times_s, values)"],
                 id="helix-key-in-steps"),
    pytest.param(HELIX, put("reference.axis", "roll"), [f"unknown key 'reference.axis' {HELIX_KEYS}"],
                 id="steps-key-in-helix"),
    pytest.param(HELIX, put("reference.radius_m", 0.0),
                 ["key 'reference.radius_m' must be > 0, got 0.0"], id="helix-zero-radius"),
    pytest.param(STEP_ROLL, put("duration_s", -2.0), ["key 'duration_s' must be > 0, got -2.0"],
                 id="negative-duration"),
    pytest.param(STEP_ROLL, put("duration_s", 0), ["key 'duration_s' must be > 0, got 0.0"],
                 id="zero-duration"),
    pytest.param(STEP_ROLL, drop("duration_s"), ["missing key 'duration_s'"], id="missing-duration"),
    pytest.param(STEP_ROLL, put("physics_rate_hz", 0), ["key 'physics_rate_hz' must be > 0, got 0.0"],
                 id="zero-physics-rate"),
    pytest.param(STEP_ROLL, put("actuator", "servo"),
                 ["key 'actuator' must be one of esc, ideal; got 'servo'"], id="bad-actuator"),
    pytest.param(STEP_ROLL, put("u1_convention", "relative"),
                 ["key 'u1_convention' must be one of absolute, hover_relative; got 'relative'"],
                 id="bad-u1-convention"),
    pytest.param(STEP_ROLL, put("seed", 1.5), ["key 'seed' must be an integer, got 1.5"],
                 id="float-seed"),
    pytest.param(STEP_ROLL, put("seed", -1), ["key 'seed' must be >= 0, got -1"], id="negative-seed"),
    pytest.param(HELIX, put("wind.gust_force_std_n", -0.5),
                 ["key 'wind.gust_force_std_n' must be >= 0, got -0.5"], id="negative-gust"),
    pytest.param(HELIX, put("wind.correlation_time_s", 0.0),
                 ["key 'wind.correlation_time_s' must be > 0, got 0.0"], id="zero-correlation-time"),
    pytest.param(HELIX, put("wind.mean_force_n", [0.3, 0.2]),
                 ["key 'wind.mean_force_n' must be a list of 3 values, got 2"], id="wind-mean-short"),
    pytest.param(HELIX, put("wind.gust_speed_m_s", 3.0),
                 ["unknown key 'wind.gust_speed_m_s'", "(accepted keys: correlation_time_s, "
                  "gust_force_std_n, gust_moment_std_nm, mean_force_n, mean_moment_nm)"],
                 id="unknown-wind-key"),
]


@pytest.mark.parametrize("good, mutate, fragments", SCENARIO_CASES)
def test_bad_scenario(tmp_path, good, mutate, fragments):
    assert_rejected(load_scenario, bad_file(tmp_path, good, mutate), fragments)


def test_unknown_scenario_name():
    with pytest.raises(ConfigError, match=re.escape("unknown scenario 'step-thrust'")) as info:
        load_scenario("step-thrust")
    message = str(info.value)
    assert f"(scenarios: {', '.join(scenario_names())}; or give a file path)" in message
    assert "step-roll" in message and "helix" in message


# --- end to end through the CLI -----------------------------------------------------------------

def test_cli_rejects_bad_airframe(tmp_path):
    path = bad_file(tmp_path, DEFAULT_AIRFRAME, put("inertia_kg_m2", [0.0143, -0.0148, 0.0246]))
    run = subprocess.run([sys.executable, "-m", "tuning.cli", "fly", "step-roll",
                          "--airframe", str(path)],
                         capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert run.returncode == 2, run.stderr
    assert run.stdout == ""
    assert run.stderr.startswith("quadsitl: error: ")
    assert run.stderr == (f"quadsitl: error: {path}: key 'inertia_kg_m2' must be > 0, "
                          f"got -0.0148\n")
