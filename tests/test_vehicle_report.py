"""``quadsitl report vehicle``: its numbers are those of the flights it names."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from autopilot.control.gains import load_gains
from link.shaping import Impairment
from tuning.analysis.scoring import score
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
                        f"| 0 | {trial['validation_j']:.5g} |")
    for png in ("vehicle-delay.png", "vehicle-helix-esc.png", "vehicle-triangle-esc.png"):
        assert (tmp_path / "plots" / png).stat().st_size > 10_000
