"""``quadsitl latency-sweep``: any list of gains, rows in the order given, the same table on
threads of this process and on a Dask cluster, one JSON object with the bar on stderr."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from autopilot.control.gains import load_gains, with_derived_laws, write_gains
from link.config import ConfigError
from tuning.analysis import latency_sweep as ls
from tuning.cli import latency_sweep as cli
from tuning.scenarios import load_scenario

ROOT = Path(__file__).resolve().parents[1]
QUADSITL = [sys.executable, "-m", "tuning.cli"]


@pytest.fixture(scope="module")
def short_helix():
    """The helix cut to 1 s: a trajectory, so every point has goodness."""
    return dataclasses.replace(load_scenario("helix"), name="helix-1s", duration_s=1.0)


def test_durations_and_fractions_parse_with_units():
    assert ls.parse_durations("0,2,5ms") == pytest.approx([0.0, 0.002, 0.005])
    assert ls.parse_durations("0.01s,20ms") == pytest.approx([0.01, 0.02])
    assert ls.parse_fractions("0,5%") == pytest.approx([0.0, 0.05])
    with pytest.raises(ValueError, match=r"loss must be in \[0, 100\) %"):
        ls.parse_fractions("100%")


def _fake_point(scenario, name, gains, delay_s, jitter_s, loss, *_rest) -> ls.SweepPoint:
    return ls.SweepPoint(name, gains.controller, delay_s, loss, {"x": 99.0}, delay_s, False, 1.0)


def _reversed_map(fn, calls):
    """A PointMap that finishes the points last first, without flying them."""
    for i in reversed(range(len(calls))):
        yield i, _fake_point(*calls[i])


def test_points_come_back_in_grid_order_whatever_order_they_finish(short_helix, airframe,
                                                                    vehicle_model):
    gains = [("smc-ga", load_gains("smc-ga")), ("pd-ga", load_gains("pd-ga"))]
    seen = []
    points = ls.sweep(short_helix, gains, [0.0, 0.002], 0.0, [0.0, 0.05], airframe,
                      vehicle_model, map_points=_reversed_map, on_point=seen.append)
    assert [(p.gains, p.loss, p.delay_s) for p in points] == [
        (name, loss, delay) for name in ("smc-ga", "pd-ga") for loss in (0.0, 0.05)
        for delay in (0.0, 0.002)]
    assert len(seen) == 8 and seen[0] is points[-1]  # called as each one finished
    assert list(ls.largest_survived(points)) == ["smc-ga", "pd-ga"]
    with pytest.raises(ValueError, match="gains named twice: pd-ga"):
        ls.sweep(short_helix, gains + gains[1:], [0.0], 0.0, [0.0], airframe, vehicle_model,
                 map_points=_reversed_map)


@pytest.fixture
def smc_derived_file(tmp_path) -> str:
    """smc-ga's gains on the project's derived laws, as a gain file: the paper's reading of
    smc-ga does not fly 2 ms of delay (docs/paper-reproduction.md), these do."""
    return str(write_gains(with_derived_laws(load_gains("smc-ga")), tmp_path / "smc-derived.yaml"))


def test_a_real_sweep_labels_and_orders_rows_by_gains(short_helix, airframe, vehicle_model):
    gains = [("smc-ga", with_derived_laws(load_gains("smc-ga"))), ("pd-ga", load_gains("pd-ga"))]
    points = ls.sweep(short_helix, gains, [0.0, 0.002], 0.0, [0.0], airframe, vehicle_model,
                      jobs=2)
    assert [(p.gains, p.controller, p.delay_s) for p in points] == [
        ("smc-ga", "smc", 0.0), ("smc-ga", "smc", 0.002), ("pd-ga", "pd", 0.0),
        ("pd-ga", "pd", 0.002)]
    # 0 ms: answered within the tick; 2 ms each way: one sensor tick plus two physics steps
    assert [p.loop_latency_p50_s for p in points] == pytest.approx([0.0, 0.004, 0.0, 0.004],
                                                                  abs=1e-9)
    for p in points:
        assert not p.diverged and math.isfinite(p.objective)
        assert set(p.goodness_pct) == {"x", "y", "z"}
    assert points[0].goodness_pct["z"] > 90.0
    table = ls.format_sweep(points, 0.0).splitlines()
    assert table[0].split()[:2] == ["gains", "delay_ms"]
    assert [row.split()[0] for row in table[1:5]] == ["smc-ga", "smc-ga", "pd-ga", "pd-ga"]
    assert table[-2].startswith("  smc-ga: ") and table[-1].startswith("  pd-ga: ")


def test_controllers_still_choose_their_ga_presets():
    def gains(**given):
        args = argparse.Namespace(**{"gains": None, "controllers": None, **given})
        return [name for name, _ in cli._gains(args)]
    assert gains() == ["pd-ga", "smc-ga", "bsc-ga"]
    assert gains(controllers="bsc,pd") == ["bsc-ga", "pd-ga"]
    assert gains(gains="smc-pso,pd-ga") == ["smc-pso", "pd-ga"]
    with pytest.raises(ConfigError, match=r"--controllers: unknown lqr \(accepted: pd, smc, bsc\)"):
        gains(controllers="pd,lqr")


def _sweep(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(QUADSITL + ["latency-sweep", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=300)


def test_dask_local_gives_the_local_table(short_helix_file, smc_derived_file):
    common = [str(short_helix_file), "--gains", f"{smc_derived_file},pd-ga", "--delays", "2ms",
              "--json"]
    local = _sweep(*common, "--jobs", "2")  # with the progress bar
    dask = _sweep(*common, "--dask-local", "2", "--no-progress")
    assert local.returncode == 0, local.stderr
    assert dask.returncode == 0, dask.stderr
    (local_line,), (dask_line,) = local.stdout.splitlines(), dask.stdout.splitlines()
    local_data, dask_data = json.loads(local_line), json.loads(dask_line)
    assert local_data == dask_data
    assert local_data["gains"] == [smc_derived_file, "pd-ga"]
    assert [p["gains"] for p in local_data["points"]] == [smc_derived_file, "pd-ga"]
    assert all(p["J"] is not None and p["goodness_pct"]["z"] > 90.0 for p in local_data["points"])
    assert "2/2" in local.stderr and "2/2" not in dask.stderr  # the bar: stderr, or nothing


def test_the_inprocess_sweep_gives_the_lockstep_table(short_helix_file, smc_derived_file):
    """Same points, same numbers: goodness, J, divergence and the loop latency (from the same
    delay lines), with delay, jitter and loss, including a point that diverges."""
    common = [str(short_helix_file), "--gains", f"{smc_derived_file},pd-ga", "--delays", "0,4ms",
              "--jitter", "1ms", "--loss", "5%", "--seed", "3", "--json", "--no-progress"]
    lockstep, inprocess = _sweep(*common), _sweep(*common, "--inprocess")
    assert lockstep.returncode == 0 and inprocess.returncode == 0, inprocess.stderr
    ours, theirs = json.loads(inprocess.stdout), json.loads(lockstep.stdout)
    assert ours == theirs
    assert [p["diverged"] for p in ours["points"]] == [False, False, False, True]
    assert ours["points"][1]["loop_latency_p50_s"] > 0.008


@pytest.mark.parametrize("args, fragment", [
    (["--gains", "pd-ga,pd-ga"], "quadsitl: error: --gains: pd-ga given twice"),
    (["--gains", "pd-zz"], "quadsitl: error: --gains: unknown gain preset 'pd-zz' (presets: "),
    (["--gains", "pd-ga", "--controllers", "pd"], ("argument --controllers: not allowed with "
                                                   "argument --gains")),
    (["--dask-local", "0"], "quadsitl: error: --dask-local must be >= 1, got 0"),
    (["--loss", "0,120%"], ("quadsitl: error: latency-sweep: loss must be in [0, 100) %, "
                            "got '120%'")),
])
def test_bad_sweep_arguments_exit_2(args, fragment):
    run = _sweep("helix", *args)
    assert run.returncode == 2 and run.stdout == ""
    assert fragment in run.stderr
