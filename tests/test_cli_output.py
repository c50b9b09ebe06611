"""What the command line prints when things go badly: a diverged flight's table stays a table
(scientific notation where fixed point would run into the next column), a closed pipe ends the
command quietly, and the package metadata carries an SPDX license string (no deprecation
warning at install)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from autopilot.control.gains import load_gains
from tuning.analysis.scoring import score
from tuning.cli.fly import format_table
from tuning.flights.inprocess import simulate
from tuning.flights.setup import FlightSetup
from tuning.scenarios import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def test_a_diverged_flights_table_keeps_one_number_per_column(airframe):
    # the paper's gains through the ESCs: the helix diverges to millions of metres of error
    log = simulate(FlightSetup.of(load_scenario("helix-esc"), load_gains("pd-ga"), airframe))
    result = score(log)
    assert result.diverged
    lines = format_table(log, result).splitlines()
    assert lines[0].endswith("DIVERGED")
    header = lines[1].split()
    for line, axis in zip(lines[2:5], "xyz"):
        cells = line.split()
        assert cells[0] == axis and len(cells) == len(header), line
        values = [float(c) for c in cells[4:]]  # ITAE, MSE, NRMSE, goodness
        assert all(math.isfinite(v) for v in values), line
        assert math.isclose(values[0], result.metrics[axis].itae, rel_tol=5e-3), line


def test_a_closed_pipe_ends_the_command_quietly():
    proc = subprocess.Popen([sys.executable, "-m", "tuning.cli", "fly", "helix", "--inprocess",
                             "--csv", "/dev/stdout"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().startswith("t_s,")
    proc.stdout.close()  # the reader goes away, as ``| head -1`` does
    assert proc.wait(timeout=120) == 141
    assert proc.stderr.read() == ""


def test_the_license_is_an_spdx_string():
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == "MIT"
    assert not any(c.startswith("License ::") for c in project.get("classifiers", []))
