"""``quadsitl report vehicle``: its numbers are those of the flights it names."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from autopilot.control.gains import load_gains
from autopilot.estimation.params import tuning_names
from link.shaping import Impairment
from tuning.analysis import vehicle_report as vr
from tuning.analysis.estimation import EstimationErrors
from tuning.analysis.objective import Objective
from tuning.analysis.scoring import AxisMetrics, FlightScore, score
from tuning.analysis.vehicle_report import LINK, TUNED, vehicle_report
from tuning.flights.inprocess import simulate
from tuning.flights.setup import FlightSetup
from tuning.scenarios import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def _goodness_cell(scenario: str, link: Impairment, airframe, vehicle_model) -> str:
    setup = FlightSetup(load_scenario(scenario), load_gains("pd-esc"), airframe, vehicle_model,
                        sensor_link=link, actuator_link=link, link_seed=1)
    result = score(simulate(setup, wire_float32=not link.perfect))
    return " / ".join(f"{result.metrics[a].goodness_pct:.2f}" for a in "xyz")


def test_the_headline_row_is_the_flights_goodness_and_the_study_table_its_runs(
        tmp_path, airframe, vehicle_model):
    study = tmp_path / "study"
    subprocess.run([sys.executable, "-m", "tuning.cli", "tune", "--controller", "pd", "--loop",
                    "roll", "--algo", "ga", "--trials", "1", "--budget", "20", "--evaluator",
                    "batch", "--gains", "pd-esc", "--scenario", "roll=step-roll-esc",
                    "--validate", "step-roll-esc", "--out", str(study / TUNED[0]), "--no-progress"], check=True, cwd=ROOT,
                   capture_output=True, timeout=300)
    text = vehicle_report(airframe, vehicle_model, study, tmp_path / "plots",
                          presets=[("pd-esc", load_gains("pd-esc"))])
    row = next(line for line in text.splitlines() if line.startswith("| pd-esc | ")
               and "ms" not in line.split("|")[2] and line.count("|") == 8)
    cells = [c.strip() for c in row.split("|")[1:-1]]
    assert cells[1] == _goodness_cell("helix-esc", Impairment(), airframe, vehicle_model)
    assert cells[2] == _goodness_cell("helix-esc", LINK, airframe, vehicle_model)
    assert cells[3] == _goodness_cell("triangle-esc", Impairment(), airframe, vehicle_model)
    stats = [line for line in text.splitlines() if line.startswith(f"| {TUNED[0]} | roll |")]
    summary = json.loads((study / TUNED[0] / "summary.json").read_text())
    stage, [trial] = summary["stages"][0], summary["trials"]
    assert len(stats) == 1
    assert stats[0] == (f"| {TUNED[0]} | roll | 1 | {stage['best_j']:.4g} | {stage['mean_j']:.4g} "
                        f"| 0 | {stage['mean_time_min']:.2f} | {stage['mean_evaluations']:.0f} "
                        f"| 0 | {trial['validation_j']:.5g}"
                        + (f"; kept the incoming gains ({stage['kept']['validation_j']:.5g})"
                           if stage.get("kept") else "") + " |")
    for png in ("vehicle-delay.png", "vehicle-helix-esc.png", "vehicle-triangle-esc.png"):
        assert (tmp_path / "plots" / png).stat().st_size > 10_000


def _track_score(goodness: tuple[float, float, float], diverged: bool = False) -> FlightScore:
    """A score with only what the tables read: goodness of x, y, z (%) and divergence."""
    nan = float("nan")
    metrics = {a: AxisMetrics(None, None, None, nan, nan, nan, nan, 100.0 - g, g)
               for a, g in zip("xyz", goodness)}
    return FlightScore(metrics, Objective({}, nan), "hover", diverged)


def test_the_filter_tables_hold_a_row_per_preset_and_a_cell_per_track_and_profile():
    truth, sitl, realistic = (99.5, 99.0, 98.0), (99.25, 98.5, 98.0), (97.0, 98.99, 95.75)
    scores = {"pd-esc-ga": {**{(t, "truth"): _track_score(truth) for t in vr.ESTIMATION_TRACKS},
                            **{(t, "sitl"): _track_score(sitl) for t in vr.ESTIMATION_TRACKS},
                            ("helix-esc", "realistic"): _track_score(realistic),
                            ("triangle-esc", "realistic"): _track_score(realistic, True)},
              "smc-esc-ga": {(t, c): _track_score(truth) for t in vr.ESTIMATION_TRACKS
                             for c in ("truth", "sitl", "realistic")}}
    lines = vr.sensed_goodness_table(scores).splitlines()
    assert lines[0] == ("| Preset | helix-esc, truth | helix-esc, sitl | helix-esc, realistic | "
                        "triangle-esc, truth | triangle-esc, sitl | triangle-esc, realistic | "
                        "Largest drop, sitl / realistic (points) |")
    assert lines[1] == "|---" * 8 + "|"
    assert lines[2] == ("| pd-esc-ga | 99.50 / 99.00 / 98.00 | 99.25 / 98.50 / 98.00 | "
                        "97.00 / 98.99 / 95.75 | 99.50 / 99.00 / 98.00 | 99.25 / 98.50 / 98.00 "
                        "| diverged | 0.50 / diverged |")
    assert lines[3].endswith("| 0.00 / 0.00 |") and len(lines) == 4
    errors = {"pd-esc-ga": {("helix-esc", "sitl"): EstimationErrors(5.0, 0.0123, 0.0456, 0.0321,
                                                                    0.123, 1.5),
                            ("helix-esc", "realistic"): EstimationErrors(5.0, 1.23456, 0.5, 0.2,
                                                                         0.5, 12.346)}}
    assert vr.estimation_table(errors).splitlines() == [
        ("| Preset | Track | Sensors | Horizontal (m) | Vertical (m) | Velocity (m/s) | "
         "Tilt (deg) | Yaw (deg) |"), "|---|---|---|---|---|---|---|---|",
        "| pd-esc-ga | helix-esc | sitl | 0.012 | 0.046 | 0.032 | 0.12 | 1.50 |",
        "| pd-esc-ga | helix-esc | realistic | 1.235 | 0.500 | 0.200 | 0.50 | 12.35 |"]


def test_the_realistic_columns_fly_the_realistic_tuning_once_it_exists():
    assert dict(vr.ESTIMATION_RUNS) == {"sitl": "sitl", "realistic": vr.REALISTIC_EKF}
    assert vr.REALISTIC_EKF == ("realistic" if "realistic" in tuning_names() else "sitl")
    assert vr.SENSOR_SEED == 0


@pytest.mark.parametrize("stage, cell", [
    ({"validation_j": None}, "-"),
    ({"validation_j": 1.23456, "validation_status": "ok"}, "1.2346"),
    ({"validation_j": 1e9, "validation_status": "failed"}, "failed"),
    ({"validation_j": 18.367, "validation_status": "ok", "kept": {"validation_j": 1.587}},
     "18.367; kept the incoming gains (1.587)"),
])
def test_the_study_table_says_when_a_stage_kept_its_incoming_gains(stage, cell):
    assert vr._validation(stage) == cell
