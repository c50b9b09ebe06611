"""``quadsitl robustness``: gains flown by an autopilot believing the wrong mass and inertia.

At 0 % the point is the plain flight of the gains, to the bit; a +30 % mass belief moves the PD
hover by the offset its law predicts; the command line takes ``-30%,0,+30%`` as written and
rejects what is out of range with exit 2.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from autopilot.control.gains import load_gains, preset_names
from tuning.analysis import robustness as rb
from tuning.analysis.scoring import score
from tuning.flights.inprocess import simulate
from tuning.flights.setup import FlightSetup
from tuning.scenarios import load_scenario

ROOT = Path(__file__).resolve().parents[1]
QUADSITL = [sys.executable, "-m", "tuning.cli"]
PRESETS = ("pd-ga", "smc-ga", "bsc-ga")


def test_errors_parse_as_signed_fractions():
    assert rb.parse_errors("-30%,0,+30%", "--mass") == pytest.approx([-0.3, 0.0, 0.3])
    assert rb.parse_errors("-0.5,0.25", "--inertia") == pytest.approx([-0.5, 0.25])
    with pytest.raises(ValueError, match=r"--mass: -100% is out of range \(accepted: > -100 %"):
        rb.parse_errors("0,-100%", "--mass")
    with pytest.raises(ValueError, match=r"--inertia: not a percentage: 'x' \(use e.g."):
        rb.parse_errors("0,x", "--inertia")
    with pytest.raises(ValueError, match="--mass: a value given twice"):
        rb.parse_errors("0,0%", "--mass")


def test_the_believed_model_scales_mass_and_each_inertia(vehicle_model):
    assert rb.believed_model(vehicle_model, 0.0, 0.0) is vehicle_model
    scaled = rb.believed_model(vehicle_model, 0.3, -0.3)
    assert scaled.mass_kg == pytest.approx(1.3 * vehicle_model.mass_kg, rel=1e-15)
    assert scaled.inertia_kg_m2 == pytest.approx([0.7 * j for j in vehicle_model.inertia_kg_m2],
                                                 rel=1e-15)
    assert dataclasses.replace(scaled, name=vehicle_model.name, mass_kg=vehicle_model.mass_kg,
                               inertia_kg_m2=vehicle_model.inertia_kg_m2) == vehicle_model
    assert scaled.name == "ST-450, mass x1.3, inertia x0.7"


def test_zero_error_is_the_plain_flight_exactly(airframe, vehicle_model):
    helix = load_scenario("helix")
    gains = [(name, load_gains(name)) for name in PRESETS]
    points = rb.robustness(helix, gains, airframe, vehicle_model, [0.0], [0.0])
    assert [p.gains for p in points] == list(PRESETS)
    for point, (name, g) in zip(points, gains):
        plain = score(simulate(FlightSetup(helix, g, airframe, vehicle_model, gains_name=name)))
        assert point.objective == plain.objective.total
        assert point.goodness_pct == {a: m.goodness_pct for a, m in plain.metrics.items()}
        assert point.diverged is plain.diverged is False


def _hover_offset_m(log) -> float:
    """Mean height above the altitude reference over the last second, m."""
    last = log.t_s >= log.t_s[-1] - 1.0
    return float(-np.mean(log.odometry[last, 0, 2] - log.reference[last, 2]))


@pytest.mark.parametrize("inertia_error", [0.0, 0.3])
def test_a_30_percent_heavier_belief_gives_the_pd_hover_offset(airframe, vehicle_model,
                                                               inertia_error):
    """PD altitude with hover feed-forward m_hat g settles e = (m_hat - m) g / kp above the
    reference (calm air); PD's torques do not use the inertias, so they change nothing."""
    gains = load_gains("pd-ga")
    setup = rb.setup_of(load_scenario("step-altitude"), "pd-ga", gains, airframe, vehicle_model,
                        0.3, inertia_error)
    assert setup.airframe == airframe  # the truth stays the truth
    expected = ((setup.model.mass_kg - airframe.mass_kg) * airframe.gravity_m_s2
                / gains.altitude.kp)
    assert expected == pytest.approx(0.3 * airframe.mass_kg * 9.81 / 100.0, rel=1e-12)
    assert _hover_offset_m(rb.fly(setup)) == pytest.approx(expected, rel=0.02)


def test_lockstep_points_match_the_in_process_ones(airframe, vehicle_model):
    scenario = dataclasses.replace(load_scenario("helix"), duration_s=1.0)
    gains = [("smc-ga", load_gains("smc-ga"))]
    kwargs = {"mass_errors": [0.3], "inertia_errors": [-0.3]}
    (inprocess,) = rb.robustness(scenario, gains, airframe, vehicle_model, **kwargs)
    (lockstep,) = rb.robustness(scenario, gains, airframe, vehicle_model, lockstep=True, **kwargs)
    assert lockstep.objective == pytest.approx(inprocess.objective, rel=1e-4)  # float32 wire
    for axis, goodness in inprocess.goodness_pct.items():
        assert lockstep.goodness_pct[axis] == pytest.approx(goodness, abs=1e-3)


def _robustness(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(QUADSITL + ["robustness", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=300)


def test_the_cli_takes_signed_percentages_and_prints_one_json_object(short_helix_file):
    run = _robustness(str(short_helix_file), "--gains", "smc-ga,pd-ga", "--mass", "-30%,0,+30%",
                      "--inertia", "0", "--json")
    assert run.returncode == 0, run.stderr
    (line,) = run.stdout.splitlines()
    data = json.loads(line)
    assert data["mode"] == "inprocess" and data["scenario"] == "helix-1s"
    rows = [(p["gains"], p["mass_pct"], p["inertia_pct"]) for p in data["points"]]
    assert rows == [(g, m, 0.0) for g in ("smc-ga", "pd-ga") for m in (-30.0, 0.0, 30.0)]
    for p in data["points"]:
        assert not p["diverged"] and p["J"] > 0 and set(p["goodness_pct"]) == {"x", "y", "z"}


def test_the_cli_table_has_a_row_per_combination(short_helix_file):
    run = _robustness(str(short_helix_file), "--gains", "bsc-ga", "--mass", "-30%,+30%",
                      "--inertia", "-30%,+30%")
    assert run.returncode == 0, run.stderr
    header, columns, *rows = run.stdout.splitlines()
    assert "the plant the true airframe" in header
    assert columns.split() == ["gains", "mass_%", "inertia_%", "good_x_%", "good_y_%",
                               "good_z_%", "J", "diverged"]
    assert [r.split()[:3] for r in rows] == [["bsc-ga", m, i] for m in ("-30", "+30")
                                             for i in ("-30", "+30")]


@pytest.mark.parametrize("command", ["robustness", "latency-sweep", "fly"])
def test_help_prints(command):
    run = subprocess.run(QUADSITL + [command, "--help"], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert run.returncode == 0 and run.stderr == "", run.stderr
    assert "--gains" in run.stdout and "usage: quadsitl " + command in run.stdout


@pytest.mark.parametrize("args, message", [
    (["--mass", "-100%"], ("quadsitl: error: --mass: -100% is out of range (accepted: > -100 %, "
                           "finite)")),
    (["--inertia", "0,30x"], ("quadsitl: error: --inertia: not a percentage: '30x' (use e.g. "
                              "-30%,0,+30%)")),
    (["--gains", "pd-ga,nope"], ("quadsitl: error: --gains: unknown gain preset 'nope' (presets: "
                                 f"{', '.join(preset_names())}; or give a file path)")),
    (["--seed", "-2"], "quadsitl: error: --seed must be >= 0, got -2"),
])
def test_bad_arguments_exit_2_naming_the_flag_and_range(args, message):
    run = _robustness("helix", *args)
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr == message + "\n"
