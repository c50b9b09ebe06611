"""The pytest plugin as a user meets it: a test file with no conftest, run by pytest in a fresh
process (``pytester.runpytest_subprocess``), the plugin found through its entry point."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import pytest

from link.jit import cache_dir
from link.tlog import read_tlog

ROOT = Path(__file__).resolve().parents[1]

PASSING = """
import pytest

@pytest.mark.sitl(sensors="ideal", estimator="truth")
def test_hovers(sitl_vehicle):
    assert sitl_vehicle.config.sensors == "ideal"
    sitl_vehicle.wait_armable()
    sitl_vehicle.arm()
    sitl_vehicle.takeoff(1.0)
    sitl_vehicle.wait_altitude(0.9, 1.1)

def test_two_from_the_factory(sitl):
    first, second = sitl(count=2, seed=7)
    assert (first.config.seed, second.config.seed) == (7, 8)
    assert first.processes.links["gcs"] != second.processes.links["gcs"]

def test_a_misspelt_setting_is_named(sitl):
    with pytest.raises(TypeError, match="unknown SITL setting.*sensor.*accepted ones are count"):
        sitl(sensor="ideal")
"""

FAILING = """
def test_expects_too_much(sitl_vehicle):
    sitl_vehicle.wait_armable()
    sitl_vehicle.arm()
    sitl_vehicle.takeoff(1.0)
    sitl_vehicle.wait_altitude(5.0, 6.0, timeout_s=4)
"""


@pytest.fixture(autouse=True)
def compiled_kernels_found(monkeypatch):
    """The run imports this checkout (as the suite does: an installed copy is another file
    to numba's cache) and finds its compiled kernels although pytester gives it a fresh HOME;
    else its vehicles would compile them all again (a minute and more)."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache_dir().parent))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(ROOT),
                                                                    os.environ.get("PYTHONPATH")])))


def run(pytester, *args):
    return pytester.runpytest_subprocess("-p", "no:cacheprovider", "-p", "no:xdist", *args,
                                         timeout=600)


def test_fixtures_marker_factory_header_and_the_artifacts_of_a_failed_flight(pytester):
    """One run (one zygote) of three passing tests and a failing one: the header, the fixtures,
    the marker, the factory, and only the failed test's artifacts kept, named in the report."""
    pytester.makepyfile(test_flight=PASSING, test_fails=FAILING)
    result = run(pytester, "--sitl-speed", "max", "--sitl-seed", "5", "--sitl-artifacts", "kept")
    result.assert_outcomes(passed=3, failed=1)
    result.stdout.fnmatch_lines(["quadsitl *: SITL vehicles at speed max, seed 5; artifacts of "
                                 "failed tests in kept"])
    assert [p.name for p in (pytester.path / "kept").iterdir()] == [
        "test_fails.py_test_expects_too_much"]  # the passing tests kept nothing
    folder = pytester.path / "kept" / "test_fails.py_test_expects_too_much" / "vehicle-0"
    result.stdout.fnmatch_lines([f"kept in {folder.parent}:",
                                 "  vehicle-0/: flight.tlog, plant.log, autopilot.log, "
                                 "truth-estimate.csv, track.png, last-lines.txt, repro.txt",
                                 "repro: pytest 'test_fails.py::test_expects_too_much' "
                                 "--sitl-seed 5 --sitl-speed max"])
    records = list(read_tlog(folder / "flight.tlog"))
    assert len(records) > 100  # the ground-station links, both ways
    with open(folder / "truth-estimate.csv") as f:
        rows = list(csv.DictReader(f))
    assert float(rows[-1]["t_s"]) >= 4.0 and 0.9 < float(rows[-1]["height_m"]) < 1.1
    assert (folder / "track.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "autopilot (exit code 0)" in (folder / "last-lines.txt").read_text()
    assert "--sitl-seed 5 --sitl-speed max" in (folder / "repro.txt").read_text()


@pytest.mark.parametrize(("args", "said"), [
    (("--sitl-speed", "0"), "--sitl-speed must be a factor > 0 or 'max', got '0'"),
    (("--sitl-keep", "some"), "invalid choice: 'some'"),
])
def test_bad_options_are_refused_by_name(pytester, args, said):
    pytester.makepyfile(test_nothing="def test_nothing():\n    pass\n")
    result = run(pytester, *args)
    assert result.ret != 0
    assert said in result.stderr.str() + result.stdout.str()


def test_the_marker_is_registered(pytester):
    result = run(pytester, "--markers")
    result.stdout.fnmatch_lines(["@pytest.mark.sitl(**settings): settings of the test's SITL*"])
