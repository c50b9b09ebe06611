"""Parameters with bounds, units and descriptions: the specs of every preset's vehicle, the
refusals and their reasons, a refused PARAM_SET over real UDP (unchanged PARAM_VALUE plus a
STATUSTEXT saying why), and the exported metadata (``--list-params``, ``docs/parameters.md``).
"""

import dataclasses
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import pytest
from gcs_helpers import Vehicle, connect, mavlink, recv  # first: it sets MAVLINK20 for pymavlink

from autopilot.__main__ import main as autopilot_main
from autopilot.control.controllers import REGISTRY
from autopilot.control.gains import default_preset, load_gains, with_acceleration_feedforward
from autopilot.control.registration import GAIN_MAX, GAIN_MIN
from autopilot.estimation.params import load_ekf_params
from autopilot.gcs.param_metadata import COLUMNS
from autopilot.gcs.parameters import REASON_CHARS, Parameters, gain_field
from tuning.search.problem import TuningProblem

ROOT = Path(__file__).resolve().parents[1]
PRESETS = sorted((ROOT / "autopilot" / "presets").glob("*.yaml")) + sorted(
    (ROOT / "bench" / "vehicle-base").glob("*.yaml"))
# gain parameters whose maximum a preset needs above the tuner's range: none today
GAIN_EXCEPTIONS: dict[str, float] = {}
NAN, INF = math.nan, math.inf


def preset_id(path: Path) -> str:
    return f"{path.parent.name}/{path.stem}"


# --- the specs -------------------------------------------------------------------------------

@pytest.mark.parametrize("path", PRESETS, ids=preset_id)
def test_every_spec_has_finite_bounds_holding_its_default_a_unit_and_a_description(path):
    params = Parameters(load_gains(path))
    assert len({s.name for s in params.specs}) == len(params.specs) > 50
    for spec in params.specs:
        assert math.isfinite(spec.minimum) and math.isfinite(spec.maximum), spec.name
        assert spec.minimum <= spec.default <= spec.maximum, spec.name
        assert isinstance(spec.unit, str) and spec.description.strip(), spec.name
        if not spec.integer:  # "" is for enums only; every real number has a unit
            assert spec.unit, spec.name
        if spec.read_only and not spec.integer:
            assert spec.minimum == spec.default == spec.maximum, spec.name
        if gain_field(spec.name) is not None:  # a gain: the tuner's search range exactly
            upper = GAIN_EXCEPTIONS.get(spec.name, GAIN_MAX)
            assert (spec.minimum, spec.maximum) == (GAIN_MIN, upper), spec.name


def test_gain_bounds_are_the_tuners_search_range():
    fields = {f.name: f.default for f in dataclasses.fields(TuningProblem)}
    assert (fields["lower"], fields["upper"]) == (GAIN_MIN, GAIN_MAX) == (0.0, 100.0)


@pytest.mark.parametrize("name, unit", [
    ("PD_ALT_KP", "N/m"), ("PD_ALT_KD", "N s/m"), ("PD_ROLL_KP", "N m/rad"),
    ("PD_YAW_KD", "N m s/rad"), ("SMC_ALT_K1", "1/s"), ("SMC_ALT_K2", "m/s^2"),
    ("SMC_ROLL_K2", "rad/s^2"), ("SMC_ALT_BND", "m/s"), ("SMC_YAW_BND", "rad/s"),
    ("BSC_PITCH_C1", "1/s"), ("BSC_ALT_C2", "1/s"), ("POS_X_KP", "1/s^2"), ("POS_Y_KD", "1/s"),
    ("POS_X_KI", "1/s^3"), ("AP_TILT_MAX_DEG", "deg"), ("COM_DL_LOSS_T", "s"),
    ("AP_CONTROLLER", ""), ("NAV_GCS_ACT", "")])
def test_units_follow_the_laws(name, unit):
    assert Parameters(load_gains(default_preset())).spec(name).unit == unit


def test_pd_tilt_units_follow_the_attitude_input_reading():
    gains = load_gains("pd-ga")
    forces = dataclasses.replace(gains, options=dataclasses.replace(
        gains.options, attitude_input="force_times_arm"))
    torque, force = Parameters(gains), Parameters(forces)
    assert [torque.spec(n).unit for n in ("PD_ROLL_KP", "PD_PITCH_KD", "PD_YAW_KP")] == \
        ["N m/rad", "N m s/rad", "N m/rad"]
    assert [force.spec(n).unit for n in ("PD_ROLL_KP", "PD_PITCH_KD", "PD_YAW_KP")] == \
        ["N/rad", "N s/rad", "N m/rad"]  # yaw's U4 is a torque either way
    for params in (torque, force):
        assert "torque: N m/rad; force_times_arm: N/rad" in params.spec("PD_ROLL_KP").description


def test_a_gain_file_above_the_range_widens_that_parameters_maximum():
    gains = load_gains("pd-ga")
    hot = dataclasses.replace(gains, roll=dataclasses.replace(gains.roll, kp=150.0))
    params = Parameters(hot)
    spec = params.spec("PD_ROLL_KP")
    assert (spec.minimum, spec.default, spec.maximum) == (0.0, 150.0, 150.0)
    assert "widened" in spec.description
    assert params.spec("PD_PITCH_KP").maximum == GAIN_MAX
    assert params.set("PD_ROLL_KP", 120.0) == ["PD_ROLL_KP"] and params.refusal("PD_ROLL_KP", 151.0)


# --- refusals --------------------------------------------------------------------------------

REFUSALS = [
    ("PD_ROLL_KP", 1e30, "PD_ROLL_KP 1e+30 out of range 0..100 N m/rad"),
    ("POS_X_KP", 1e6, "POS_X_KP 1e+06 out of range 0..100 1/s^2"),
    ("PD_ROLL_KP", -1.0, "PD_ROLL_KP -1 out of range 0..100 N m/rad"),
    ("SMC_ROLL_BND", -0.5, "SMC_ROLL_BND -0.5 out of range 0..100 rad/s"),
    ("MIS_TAKEOFF_ALT", 0.1, "MIS_TAKEOFF_ALT 0.1 out of range 0.5..100 m"),
    ("PD_ROLL_KP", NAN, "PD_ROLL_KP: value not finite"),
    ("BSC_YAW_C2", INF, "BSC_YAW_C2: value not finite"),
    ("POS_Y_KD", -INF, "POS_Y_KD: value not finite"),
    ("NAV_GCS_ACT", 1.5, "NAV_GCS_ACT 1.5 not a whole number"),
    ("AP_CONTROLLER", 3.0, "AP_CONTROLLER 3 out of range 0..2"),
    ("AP_INNER_HZ", 250.0, "AP_INNER_HZ is read-only"),
    ("AP_MIXER", 1.0, "AP_MIXER is read-only"),
]


@pytest.mark.parametrize("name, value, reason", REFUSALS, ids=lambda v: str(v))
def test_refused_values_leave_the_parameter_and_the_controller_unchanged(name, value, reason):
    applied = []
    params = Parameters(load_gains(default_preset()), applied.append)
    before, gains = params.value(name), params.gains
    assert params.refusal(name, value) == reason
    assert name in reason and len(reason) <= REASON_CHARS
    assert params.set(name, value) == []
    assert params.value(name) == before and params.gains == gains and applied == []


def test_every_refusal_fits_a_statustext():
    params = Parameters(load_gains(default_preset()))
    for spec in params.specs:
        for value in (-1.23456789e30, 9.87654321e30, NAN, 0.5 + spec.maximum):
            reason = params.refusal(spec.name, value)
            assert reason and spec.name in reason, (spec.name, value)
            assert len(reason) <= REASON_CHARS, reason


@pytest.mark.parametrize("name, value", [("PD_ROLL_KP", 0.0), ("PD_ALT_KD", 100.0),
                                         ("POS_X_KP", 55.5), ("MIS_TAKEOFF_ALT", 0.5),
                                         ("NAV_GCS_ACT", 3.0), ("AP_CONTROLLER", 2.0)])
def test_values_within_the_bounds_are_taken(name, value):
    applied = []
    params = Parameters(load_gains(default_preset()), applied.append)
    assert params.refusal(name, value) == ""
    assert name in params.set(name, value) and params.value(name) == value
    assert params.refusal(name, value) == "" and params.set(name, value) == []  # unchanged: no news


def test_an_unknown_name_is_refused_by_name():
    params = Parameters(load_gains(default_preset()))
    assert params.refusal("NO_SUCH_PARAM", 1.0) == "NO_SUCH_PARAM: no such parameter"
    assert params.set("NO_SUCH_PARAM", 1.0) == []


# --- over real UDP ---------------------------------------------------------------------------

def set_param(conn, name: str, value: float, timeout_s: float = 3.0):
    """PARAM_SET of a REAL32 ``name`` and the PARAM_VALUE that answers it (None at timeout)."""
    conn.mav.param_set_send(conn.target_system, conn.target_component, name.encode(), value,
                            mavlink.MAV_PARAM_TYPE_REAL32)
    return recv(conn, "PARAM_VALUE", timeout_s, lambda m: m.param_id == name)


def status_with(conn, statuses: list, fragment: str, timeout_s: float = 3.0):
    """The first (severity, text) STATUSTEXT whose text holds ``fragment``, waiting for it."""
    deadline = time.monotonic() + timeout_s
    while True:
        found = [s for s in statuses if fragment in s[1]]
        if found or time.monotonic() > deadline:
            return found[0] if found else None
        conn.recv_match(type="STATUSTEXT", blocking=True, timeout=0.05)  # hooks collect it


@pytest.mark.timeout(120)
def test_a_refused_param_set_answers_the_unchanged_value_and_says_why():
    with Vehicle() as vehicle:
        conn = connect(vehicle.gcs_port, vehicle)
        statuses = []
        conn.message_hooks.append(lambda c, m: m.get_type() == "STATUSTEXT"
                                  and statuses.append((m.severity, m.text)))
        try:
            # the loop runs (its kernels compiled, a cold cache takes a while) before it is asked
            assert recv(conn, "LOCAL_POSITION_NED", 60.0) is not None, vehicle.output()
            echo = set_param(conn, "PD_ROLL_KP", 1e30)
            assert echo is not None and echo.param_value == 100.0, vehicle.output()
            assert status_with(conn, statuses, "PD_ROLL_KP 1e+30") == (
                mavlink.MAV_SEVERITY_WARNING, "PD_ROLL_KP 1e+30 out of range 0..100 N m/rad")
            assert set_param(conn, "PD_ROLL_KP", NAN).param_value == 100.0
            assert status_with(conn, statuses, "not finite") == (
                mavlink.MAV_SEVERITY_WARNING, "PD_ROLL_KP: value not finite")
            # valid values are taken without a word, an unchanged one echoed without one too
            assert set_param(conn, "PD_ROLL_KP", 80.5).param_value == 80.5
            assert set_param(conn, "PD_ROLL_KP", 80.5).param_value == 80.5
            # a last refusal is the barrier: a text of the valid sets would have come before it
            assert set_param(conn, "POS_X_KP", 1e6).param_value == pytest.approx(10.12, rel=1e-6)
            assert status_with(conn, statuses, "POS_X_KP") is not None
            about_roll = [text for _, text in statuses if "PD_ROLL_KP" in text]
            assert about_roll == ["PD_ROLL_KP 1e+30 out of range 0..100 N m/rad",
                                  "PD_ROLL_KP: value not finite"], statuses
            conn.mav.param_request_read_send(conn.target_system, conn.target_component,
                                             b"PD_ROLL_KP", -1)
            read = recv(conn, "PARAM_VALUE", 3.0, lambda m: m.param_id == "PD_ROLL_KP")
            assert read.param_value == 80.5
        finally:
            conn.close()


# --- exported metadata -----------------------------------------------------------------------

def listed(capsys, *args: str) -> str:
    """What ``python -m autopilot --list-params ARGS`` prints (run in process; exit 0)."""
    assert autopilot_main(["--list-params", *args]) == 0
    return capsys.readouterr().out


def default_vehicle() -> Parameters:
    """The parameters of ``python -m autopilot`` without flags: the ESC plant's tuned preset,
    flown as a ground-station vehicle."""
    return Parameters(with_acceleration_feedforward(load_gains(default_preset(actuator="esc"))),
                      actuator="esc", ekf=load_ekf_params("sitl"))


def test_list_params_json_has_every_parameter_with_its_metadata(capsys):
    rows = json.loads(listed(capsys, "--format", "json"))
    params = default_vehicle()
    assert [r["name"] for r in rows] == [s.name for s in params.specs]
    assert [r["index"] for r in rows] == list(range(len(params)))
    for r, spec in zip(rows, params.specs):
        assert tuple(r) == COLUMNS
        assert r["type"] == ("INT32" if spec.integer else "REAL32")
        assert [r["default"], r["minimum"], r["maximum"]] == [spec.default, spec.minimum,
                                                              spec.maximum]
        assert all(isinstance(r[k], int if spec.integer else float)
                   for k in ("default", "minimum", "maximum"))
        assert (r["unit"], r["read_only"], r["description"]) == (spec.unit, spec.read_only,
                                                                 spec.description)


def listed_json(capsys, *args: str) -> dict:
    """The JSON rows of ``--list-params ARGS --format json``, by parameter name."""
    return {r["name"]: r for r in json.loads(listed(capsys, *args, "--format", "json"))}


def test_list_params_follows_the_controller_and_gains_flags(capsys):
    rows = listed_json(capsys, "--controller", "bsc")
    assert rows["AP_CONTROLLER"]["default"] == [c.name for c in REGISTRY].index("bsc")
    assert rows["POS_X_KP"]["default"] == load_gains("bsc-esc-pso").x.kp
    assert rows["AP_ACC_FF"]["default"] == 1.0  # a ground-station vehicle feeds forward
    rows = listed_json(capsys, "--controller", "bsc", "--actuator", "ideal")
    assert rows["POS_X_KP"]["default"] == load_gains("bsc-ga").x.kp
    rows = listed_json(capsys, "--gains", "pd-esc-ga")
    assert rows["POS_X_KI"]["default"] == load_gains("pd-esc-ga").x.ki > 0
    assert rows["AP_SATURATION"]["default"] == 0  # airframe limits


def test_list_params_table_prints_aligned_columns(capsys):
    lines = listed(capsys).splitlines()
    params = default_vehicle()
    assert lines[0].split() == list(COLUMNS) and len(lines) == 1 + len(params)
    start = lines[0].index("description")
    for line, spec in zip(lines[1:], params.specs):
        assert line.split()[:3] == [str(params.index[spec.name]), spec.name, spec.type_name]
        assert line[start:] == spec.description  # every column padded to the same width


def test_list_params_needs_no_plant_but_a_run_does(capsys):
    with pytest.raises(SystemExit) as stop:
        autopilot_main([])
    assert stop.value.code == 2
    assert "required: --plant" in capsys.readouterr().err


def test_the_command_line_lists_the_parameters():
    out = subprocess.run([sys.executable, "-m", "autopilot", "--list-params", "--format", "json"],
                         capture_output=True, text=True, timeout=120, check=True).stdout
    rows = json.loads(out)
    assert len(rows) == len(default_vehicle())
    assert all(math.isfinite(r["minimum"]) and math.isfinite(r["maximum"]) for r in rows)


def test_docs_parameters_md_is_the_generated_table(capsys):
    committed = (ROOT / "docs" / "parameters.md").read_text()
    assert committed == listed(capsys, "--format", "markdown"), (
        "docs/parameters.md is stale: quadsitl autopilot --list-params --format markdown "
        "> docs/parameters.md")


@pytest.mark.parametrize(("value", "param_type"), [
    (0, mavlink.MAV_PARAM_TYPE_INT32), (3, mavlink.MAV_PARAM_TYPE_UINT8),
    (-7, mavlink.MAV_PARAM_TYPE_INT16), (2**24 + 1, mavlink.MAV_PARAM_TYPE_INT32),
    (2**31 - 1, mavlink.MAV_PARAM_TYPE_INT32), (0.1, mavlink.MAV_PARAM_TYPE_REAL32),
    (-81.015, mavlink.MAV_PARAM_TYPE_REAL32)])
def test_a_parameter_value_travels_bytewise_for_integers_and_as_itself_for_reals(value,
                                                                                param_type):
    import numpy as np

    from link.param_encoding import param_from_wire, param_to_wire
    wire = param_to_wire(value, param_type)
    if param_type == mavlink.MAV_PARAM_TYPE_REAL32:
        assert wire == value
    else:  # the float's four bytes are the integer's (numpy's view, not struct)
        assert np.float32(wire).view(np.int32) == value
    assert param_from_wire(float(np.float32(wire)), param_type) == pytest.approx(value, rel=1e-7)
