"""The controller registry is the one place that lists controllers, and everything derived from it
agrees: kinds, gain files, packed gains, parameter names, default presets and the dispatch.

A toy controller cannot be registered from a test (the dispatch is compiled into the cached
``control_batch``), so these tests check every registered controller against its record and
that no other module of ``autopilot/`` names a controller.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import os
import re
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from autopilot.control.controllers import REGISTRY, call_law, control_batch, dispatch_source
from autopilot.control.gains import (CONTROLLERS, G_COUNT, G_EXTRA, INNER_LOOPS, KIND, POSITION_LOOPS,
                                     controller_spec, default_preset, gains_from_mapping,
                                     gains_mapping, load_gains, pack_gains, write_gains)
from autopilot.control.inner import loop_errors, measurement
from autopilot.control.layout import N_MEAS, O_COUNT, pack_model
from autopilot.control.mixer import mix, saturate
from autopilot.control.outer import PositionLoop
from autopilot.control.registration import Controller, extra_field, param_tag, tuned_fields
from autopilot.control.flight_controller import FlightController
from autopilot.gcs.parameters import Parameters, RunningController, gain_field
from link.config import ConfigError

ROOT = Path(__file__).resolve().parents[1]
AUTOPILOT = ROOT / "autopilot"
SPECS = [pytest.param(k, c, id=c.name) for k, c in enumerate(REGISTRY)]

# the parameter names of the gains before the registry; they must never change
LEGACY_GAIN_PARAMS = (
    [f"PD_{loop}_{g}" for loop in ("ALT", "ROLL", "PITCH", "YAW") for g in ("KP", "KD")]
    + [f"SMC_{loop}_{g}" for loop in ("ALT", "ROLL", "PITCH", "YAW") for g in ("K1", "K2", "BND")]
    + [f"BSC_{loop}_{g}" for loop in ("ALT", "ROLL", "PITCH", "YAW") for g in ("C1", "C2")]
    + [f"POS_{loop}_{g}" for loop in ("X", "Y") for g in ("KP", "KD")])
# added since: the position loops' integral gain
NEW_GAIN_PARAMS = ["POS_X_KI", "POS_Y_KI"]


def random_odometry(rng: np.random.Generator, n: int) -> np.ndarray:
    odom = np.zeros((n, 13))
    odom[:, :6] = rng.normal(0.0, 1.0, (n, 6))
    q = rng.normal(0.0, 1.0, (n, 4)) * np.array([4.0, 0.3, 0.3, 1.0])  # mostly upright
    odom[:, 6:10] = q / np.linalg.norm(q, axis=1, keepdims=True)
    odom[:, 10:13] = rng.normal(0.0, 0.5, (n, 3))
    return odom


# --- (a) every record agrees with what is derived from it ---------------------------------------

def test_registry_is_a_tuple_of_records_with_unique_names():
    assert isinstance(REGISTRY, tuple) and all(isinstance(c, Controller) for c in REGISTRY)
    assert CONTROLLERS == tuple(c.name for c in REGISTRY)
    assert len(set(CONTROLLERS)) == len(CONTROLLERS)
    assert default_preset() == REGISTRY[0].default_preset


@pytest.mark.parametrize("kind, spec", SPECS)
def test_kind_preset_and_gain_class_agree(kind, spec):
    assert KIND[spec.name] == kind and controller_spec(spec.name) is spec
    assert default_preset(spec.name) == spec.default_preset
    gains = load_gains(spec.default_preset)
    assert gains.controller == spec.name
    for loop in INNER_LOOPS:
        assert type(getattr(gains, loop)) is spec.loop
    for loop in POSITION_LOOPS:
        assert type(getattr(gains, loop)) is PositionLoop
    # the law lives in the module that defines the loop class and the record
    module = inspect.getmodule(spec.law.py_func)
    assert module is inspect.getmodule(spec.loop) and module.CONTROLLER is spec


@pytest.mark.parametrize("kind, spec", SPECS)
def test_gains_reject_loops_of_another_controller(kind, spec):
    gains = load_gains(spec.default_preset)
    other = REGISTRY[(kind + 1) % len(REGISTRY)]
    with pytest.raises(ValueError, match="roll"):
        dataclasses.replace(gains, roll=load_gains(other.default_preset).roll)
    with pytest.raises(ValueError, match="controller must be one of"):
        dataclasses.replace(gains, controller="nope")


@pytest.mark.parametrize("kind, spec", SPECS)
def test_packed_layout_follows_the_loop_class(kind, spec):
    gains = load_gains(spec.default_preset)
    packed = pack_gains(gains)
    assert packed.shape == (G_COUNT,)
    extra = extra_field(spec.loop)
    for i, name in enumerate(INNER_LOOPS + POSITION_LOOPS):
        loop = getattr(gains, name)
        assert [packed[2 * i], packed[2 * i + 1]] == [getattr(loop, f.name)
                                                      for f in tuned_fields(type(loop))]
    for i, name in enumerate(INNER_LOOPS):
        expected = 0.0 if extra is None else getattr(getattr(gains, name), extra.name)
        assert packed[G_EXTRA + i] == expected


@pytest.mark.parametrize("kind, spec", SPECS)
def test_gain_files_round_trip(tmp_path, kind, spec):
    gains = load_gains(spec.default_preset)
    assert list(gains_mapping(gains)) == ["controller", "source", "roll", "pitch", "yaw",
                                          "altitude", "x", "y", "options"]
    assert gains_from_mapping(gains_mapping(gains), "mapping") == gains
    assert load_gains(write_gains(gains, tmp_path / "gains.yaml", "header")) == gains


def test_gain_files_name_a_registered_controller():
    data = gains_mapping(load_gains(default_preset()))
    with pytest.raises(ConfigError, match=re.escape(
            f"key 'controller' must be one of {', '.join(CONTROLLERS)}; got 'nope'")):
        gains_from_mapping({**data, "controller": "nope"}, "mapping")


@pytest.mark.parametrize("kind, spec", SPECS)
def test_parameter_names_come_from_the_loop_fields(kind, spec):
    params = Parameters(load_gains(spec.default_preset))
    names = [s.name for s in params.specs]
    tags = [param_tag(f) for f in dataclasses.fields(spec.loop)]
    loop_tags = ("ALT", "ROLL", "PITCH", "YAW")  # INNER_LOOPS order
    mine = [n for n in names if n.startswith(f"{spec.prefix}_")]
    assert mine == [f"{spec.prefix}_{loop}_{tag}" for loop in loop_tags for tag in tags]
    for name in mine:
        owner, loop, field = gain_field(name)
        assert owner == spec.name and loop in INNER_LOOPS
        assert params.value(name) == getattr(getattr(params.banks[spec.name], loop), field)
    assert params.value("AP_CONTROLLER") == kind


def test_parameter_names_are_those_before_the_registry_and_the_position_integral():
    names = [s.name for s in Parameters(load_gains(default_preset())).specs]
    gain_names = [n for n in names if gain_field(n)]
    assert [n for n in gain_names if n not in NEW_GAIN_PARAMS] == LEGACY_GAIN_PARAMS
    assert sorted(set(gain_names) - set(LEGACY_GAIN_PARAMS)) == NEW_GAIN_PARAMS


def test_dispatch_source_is_an_if_chain_over_the_registry():
    source = dispatch_source(len(REGISTRY))
    for k in range(len(REGISTRY) - 1):
        assert f"kind == {k}:" in source
    assert source.count("law") == len(REGISTRY)
    ast.parse(source)
    ast.parse(dispatch_source(1))


@pytest.mark.parametrize("kind, spec", SPECS)
def test_control_batch_dispatches_to_the_registered_law(vehicle_model, kind, spec):
    """``control_batch`` with kind k = law k + saturate + mix, called one by one, bit for bit."""
    gains = load_gains(spec.default_preset)
    model = pack_model(vehicle_model, gains.options)
    rng = np.random.default_rng(100 + kind)
    n = 16
    odom = random_odometry(rng, n)
    ref = rng.normal(0.0, 0.3, (n, 18))
    matrix = pack_gains(gains) * rng.uniform(0.5, 1.5, (n, G_COUNT))
    u, cmd, sp = np.zeros((n, 4)), np.zeros((n, 4)), np.zeros((n, O_COUNT))
    control_batch(kind, odom, ref, matrix, model, False, False, sp, u, cmd)
    for i in range(n):
        meas, e, de, acc = np.empty(N_MEAS), np.empty(4), np.empty(4), np.empty(4)
        measurement(odom[i], meas)
        loop_errors(meas, ref[i], e, de, acc, 1.0)
        for law in (spec.law, lambda *a: call_law(kind, *a)):  # the kernel and the Python stub
            ui, ci = np.empty(4), np.empty(4)
            law(meas, e, de, acc, matrix[i], model, ui)
            saturate(ui, model)
            mix(ui, model, ci)
            assert np.array_equal(ui, u[i]) and np.array_equal(ci, cmd[i])
    # and the kinds really differ: another law gives other inputs
    if len(REGISTRY) > 1:
        u2 = np.zeros((n, 4))
        control_batch((kind + 1) % len(REGISTRY), odom, ref, matrix, model, False, False, sp, u2,
                      np.zeros((n, 4)))
        assert not np.array_equal(u, u2)


CACHE_PROBE = """
import warnings
warnings.simplefilter("error")  # a NumbaExperimentalFeatureWarning fails the probe
import numpy as np
from autopilot.control.controllers import control_batch
from autopilot.control.layout import G_COUNT, M_COUNT, N_REF, O_COUNT
n = 2
odom = np.zeros((n, 13)); odom[:, 6] = 1.0
control_batch(0, odom, np.zeros((n, N_REF)), np.zeros((n, G_COUNT)), np.ones(M_COUNT), True, True,
              np.zeros((n, O_COUNT)), np.zeros((n, 4)), np.zeros((n, 4)))
"""


def test_control_batch_loads_from_the_numba_cache_in_a_new_process():
    env = {**os.environ, "NUMBA_DEBUG_CACHE": "1"}
    runs = [subprocess.run([sys.executable, "-c", CACHE_PROBE], capture_output=True, text=True,
                           cwd=ROOT, env=env, timeout=300) for _ in range(2)]
    for run in runs:
        assert run.returncode == 0, run.stderr
        assert "NumbaExperimentalFeatureWarning" not in run.stdout + run.stderr
    lines = runs[1].stdout.splitlines()
    assert any("data loaded from" in line and "controllers.control_batch" in line
               for line in lines), runs[1].stdout


# --- (b) no other place lists controllers -------------------------------------------------------

def _docstrings(tree: ast.AST) -> set[int]:
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                ids.add(id(body[0].value))
    return ids


def _names_a_controller(text: str) -> bool:
    words = set(re.split(r"[^a-z0-9]+", text.lower()))
    return bool(words & set(CONTROLLERS))


def test_no_module_outside_the_law_modules_and_registry_names_a_controller():
    """String literals (docstrings excepted) of ``autopilot/`` never name a controller
    (``"pd"``, ``"smc-ga"``, ``"SMC"``...) outside the law modules and the registry module."""
    # by module name: the package may be installed elsewhere than this checkout (CI)
    allowed = {c.law.py_func.__module__ for c in REGISTRY} | {control_batch.py_func.__module__}
    offenders = []
    for path in sorted(AUTOPILOT.rglob("*.py")):
        if ".".join(path.relative_to(ROOT).with_suffix("").parts) in allowed:
            continue
        tree = ast.parse(path.read_text(), filename=str(path))
        docs = _docstrings(tree)
        for node in ast.walk(tree):
            if (isinstance(node, ast.Constant) and isinstance(node.value, str)
                    and id(node) not in docs and _names_a_controller(node.value)):
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}: {node.value!r}")
    assert not offenders, "\n".join(offenders)


def test_the_registry_module_names_controllers_only_through_their_records():
    path = Path(inspect.getfile(control_batch.py_func))
    tree = ast.parse(path.read_text())
    docs = _docstrings(tree)
    literals = [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
                and isinstance(n.value, str) and id(n) not in docs]
    assert not [s for s in literals if _names_a_controller(s)]


def test_every_controller_has_its_default_preset():
    presets = {p.stem for p in (AUTOPILOT / "presets").glob("*.yaml")}
    assert {c.default_preset for c in REGISTRY} <= presets


@pytest.mark.parametrize("name, option, value", [("AP_TILT_MAX_DEG", "tilt_limit_deg", 20.0),
                                                 ("AP_TILT_RATE", "tilt_rate_limit_deg_s", 90.0),
                                                 ("AP_Z_VEL_UP", "climb_rate_max_m_s", 1.0),
                                                 ("AP_Z_ACC_MAX", "vertical_accel_max_m_s2", 1.5),
                                                 ("POS_X_KI", None, 1.5)])
def test_position_loop_parameters_reach_the_running_controller(vehicle_model, name, option, value):
    """PARAM_SET of a tilt option or the position integral rewrites the running controller's
    packed model and gains in place, as packing the changed gain file would."""
    gains = load_gains(default_preset())
    host = types.SimpleNamespace(controller=FlightController(gains, vehicle_model, 1000.0))
    params = Parameters(gains, RunningController(host, vehicle_model, 1000.0))
    params.set(name, value)
    changed = (dataclasses.replace(gains, options=dataclasses.replace(gains.options,
                                                                      **{option: value}))
               if option else dataclasses.replace(gains, x=dataclasses.replace(gains.x, ki=value)))
    assert np.array_equal(host.controller.model, pack_model(vehicle_model, changed.options))
    assert np.array_equal(host.controller.gain_matrix[0], pack_gains(changed))
