"""``quadsitl fly`` on the estimate: ``--sensors``, ``--sensor-seed``, ``--estimator``, ``--ekf``
and ``--fail`` reach the flight, the estimate is reported and written, bad values exit 2."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from tuning.cli import main


@pytest.mark.parametrize("args, gains", [
    (("hover-esc",), "pd-esc-pso"),  # the issue's own command: pd-ga cannot fly the ESCs
    (("hover-esc", "--controller", "smc"), "smc-esc-pso"),
    (("step-roll", "--controller", "bsc"), "bsc-ga"),  # the paper's vehicle: the paper's gains
    (("step-roll", "--actuator", "esc"), "pd-esc-pso"),
])
def test_the_default_gains_are_the_presets_of_the_scenarios_actuator(capsys, args, gains):
    flown = fly_json(capsys, *args, "--inprocess")
    assert flown["gains"] == gains and not flown["diverged"]


def fly_json(capsys, *args: str) -> dict:
    assert main(["fly", *args, "--json"]) == 0
    (line,) = capsys.readouterr().out.splitlines()
    return json.loads(line)


def test_a_gps_glitch_is_refused_and_the_hover_holds(capsys, tmp_path):
    """hover-esc on ekf + sitl with a 50 m GPS jump at 20 s (for 5 s): the truth stays within
    0.5 m of the point, tilted at most 2 deg more than without it; the estimate is in the CSV."""
    path = tmp_path / "glitch.csv"
    common = ("hover-esc", "--gains", "pd-esc-pso", "--inprocess", "--estimator", "ekf",
              "--sensors", "sitl", "--sensor-seed", "2")
    glitch = fly_json(capsys, *common, "--fail", "gps:glitch@20s", "--csv", str(path))
    clean = fly_json(capsys, *common)
    assert glitch["estimation"]["sensors"] == "sitl" and glitch["estimation"]["sensor_seed"] == 2
    assert glitch["estimation"]["horizontal_m"] < 0.05
    assert glitch["metrics"]["x"]["mse"] != clean["metrics"]["x"]["mse"]  # the glitch flew
    with path.open() as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["t_s"]) for r in rows])
    truth = np.array([[float(r[k]) for k in ("x_m", "y_m", "z_m")] for r in rows])
    est = np.array([[float(r[f"est_{k}"]) for k in ("x_m", "y_m", "z_m")] for r in rows])
    tilt = np.degrees(np.hypot([float(r["roll_rad"]) for r in rows],
                               [float(r["pitch_rad"]) for r in rows]))
    during = (t >= 20.0) & (t < 26.0)
    assert np.abs(truth[during] - (0.0, 0.0, -2.0)).max() < 0.5
    assert np.abs(est[during] - truth[during]).max() < 0.5
    assert tilt[during].max() < 2.0 + tilt[(t >= 5.0) & (t < 20.0)].max()


def test_a_scenario_files_failures_fly_as_the_fail_flag(capsys, tmp_path):
    """``failures:`` in a scenario file schedules what ``--fail`` does: the same flight."""
    import yaml

    from tuning.scenarios import SCENARIO_DIR
    data = yaml.safe_load((SCENARIO_DIR / "hover-esc.yaml").read_text())
    path = tmp_path / "hover-glitch.yaml"
    path.write_text(yaml.safe_dump({**data, "duration_s": 25.0, "failures": ["gps:glitch@20s"]}))
    common = ("--gains", "pd-esc-pso", "--inprocess", "--estimator", "ekf", "--sensors", "sitl")
    from_file = fly_json(capsys, str(path), *common)
    plain = dict(data, duration_s=25.0)
    plain_path = tmp_path / "hover.yaml"
    plain_path.write_text(yaml.safe_dump(plain))
    from_flag = fly_json(capsys, str(plain_path), *common, "--fail", "gps:glitch@20s")
    clean = fly_json(capsys, str(plain_path), *common)
    for out in (from_file, from_flag, clean):
        out.pop("wall_s"), out.pop("scenario")
    assert from_file == from_flag and from_file["metrics"] != clean["metrics"]
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**data, "failures": ["gps:melt@2s"]}))
    assert main(["fly", str(bad), "--inprocess"]) == 2
    assert "key 'failures' gps:melt@2s: failure type must be off, stuck or glitch" in \
        capsys.readouterr().err


def test_the_truth_flight_has_no_estimate(capsys):
    out = fly_json(capsys, "step-roll", "--inprocess")
    assert "estimation" not in out


@pytest.mark.parametrize("args, message", [
    (("--fail", "gps:off"), "expected UNIT:TYPE@TIME"),
    (("--fail", "mag:glitch@1"), "a glitch failure is for the gps only"),
    (("--sensors", "perfect"), "unknown sensor profile 'perfect'"),
    (("--ekf", "nope"), "unknown estimator tuning 'nope'"),
    (("--sensor-seed", "-1"), "--sensor-seed must be >= 0"),
])
def test_bad_sensing_values_exit_2_and_say_why(capsys, args, message):
    assert main(["fly", "step-roll", "--inprocess", *args]) == 2
    assert message in capsys.readouterr().err
