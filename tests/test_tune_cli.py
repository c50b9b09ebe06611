"""``quadsitl tune`` end to end: run directories, resume after a kill, Dask, stops, errors."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from autopilot.control.gains import load_gains
from link.config import ConfigError, build
from tuning.search.evaluators import evaluate_batch
from tuning.search.executors import LocalExecutor
from tuning.search.tuner import TuneConfig, TuningRun

QUADSITL = [sys.executable, "-m", "tuning.cli"]


def _tune(*args, check=True, timeout=300) -> subprocess.CompletedProcess:
    result = subprocess.run(QUADSITL + ["tune", "--no-progress", *args], capture_output=True,
                            text=True, timeout=timeout)
    if check:
        assert result.returncode == 0, result.stderr
    return result


def _rows(path: Path, drop=("wall_s",)) -> list[dict]:
    with open(path) as f:
        return [{k: v for k, v in row.items() if k not in drop} for row in csv.DictReader(f)]


def _processes_mentioning(text: str) -> list[str]:
    """Live processes whose command line contains ``text`` (forked children keep the parent's)."""
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if text in cmdline and int(pid) != os.getpid():
            found.append(f"{pid}: {cmdline}")
    return found


def test_a_batch_tuning_run_dir_holds_gains_fly_can_use(tmp_path):
    out = tmp_path / "run"
    result = _tune("--controller", "pd", "--loop", "roll", "--algo", "ga", "--trials", "2",
                   "--evaluator", "batch", "--population", "12", "--max-generations", "6",
                   "--workers", "1", "--verify-top", "2", "--out", str(out), "--json")
    summary = json.loads(result.stdout)
    [stage] = summary["stages"]
    # the two best candidates re-flown on SITL pairs: the same J up to the float32 wire
    assert [row["status"] for row in stage["verify"]] == ["ok", "ok"]
    for row in stage["verify"]:
        assert row["j_sitl"] == pytest.approx(row["j_batch"], rel=1e-3)
    assert stage["verify"][0]["j_batch"] == stage["best_j"]
    assert stage["loop"] == "roll" and stage["trials"] == 2
    trials = _rows(out / "trials.csv")
    best_j = [float(t["best_j"]) for t in trials]
    assert stage["best_j"] == min(best_j) and stage["mean_j"] == pytest.approx(np.mean(best_j))
    assert stage["std_j"] == pytest.approx(np.std(best_j, ddof=1))
    # one history row per generation (0..6) of each trial, best J never increasing
    history = _rows(out / "history.csv")
    assert len(history) == 2 * 7
    for trial in ("0", "1"):
        values = [float(r["best_j"]) for r in history if r["trial"] == trial]
        assert values == sorted(values, reverse=True)
    gains = load_gains(out / "best-gains.yaml")
    assert (gains.roll.kp, gains.roll.kd) == tuple(stage["best_gains"].values())
    assert gains.yaw == load_gains("pd-ga").yaw  # the other loops keep the base gains
    assert (out / "convergence.png").stat().st_size > 10_000
    table = (out / "trials.md").read_text()
    for column in ("Best J", "Mean J", "Std J", "Avg computing time (min)", "Rise time (s)",
                   "Overshoot %", "Settling time (s)", "re-flown on SITL pairs"):
        assert column in table
    # the tuned gains fly as a gain file, with the step metrics the run reported
    fly = subprocess.run(QUADSITL + ["fly", "step-roll", "--gains", str(out / "best-gains.yaml"),
                                     "--inprocess", "--json"], capture_output=True, text=True)
    assert fly.returncode == 0, fly.stderr
    flown = json.loads(fly.stdout)["metrics"]["roll"]
    assert flown["rise_time_s"] == pytest.approx(stage["step"]["roll"]["rise_time_s"], rel=1e-9)
    report = subprocess.run(QUADSITL + ["report", "tuning", str(out)], capture_output=True,
                            text=True)
    assert report.returncode == 0 and "paper Table 6" in report.stdout
    assert "Table 10" in report.stdout


def test_resume_after_a_kill_ends_like_an_uninterrupted_run(tmp_path):
    args = ["--controller", "bsc", "--loop", "yaw", "--algo", "mpso", "--trials", "2",
            "--evaluator", "batch", "--population", "10", "--max-generations", "12",
            "--workers", "1", "--seed", "7"]
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    _tune(*args, "--out", str(whole))
    proc = subprocess.Popen(QUADSITL + ["tune", "--no-progress", *args, "--out", str(killed)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:  # kill in the middle of the second trial
        try:
            state = json.loads((killed / "checkpoint.json").read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            state = None
        if state and state["completed"] and state["current"] and len(state["current"]["history"]) >= 3:
            break
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    state = json.loads((killed / "checkpoint.json").read_text())
    assert len(state["completed"]) < 2, "the run finished before it could be killed"
    _tune("--resume", str(killed))
    assert _rows(killed / "trials.csv") == _rows(whole / "trials.csv")
    assert _rows(killed / "history.csv") == _rows(whole / "history.csv")
    assert (load_gains(killed / "best-gains.yaml").yaw == load_gains(whole / "best-gains.yaml").yaw)


def test_a_dask_local_cluster_gives_the_local_result(tmp_path):
    """Two SITL workers locally and on a two-worker Dask LocalCluster: the same tuning."""
    args = ["--controller", "pd", "--loop", "roll", "--algo", "ga", "--trials", "1",
            "--population", "6", "--max-generations", "2", "--seed", "3"]
    _tune(*args, "--workers", "2", "--out", str(tmp_path / "local"))
    _tune(*args, "--dask-local", "2", "--out", str(tmp_path / "dask"))
    assert _rows(tmp_path / "dask" / "history.csv") == _rows(tmp_path / "local" / "history.csv")
    assert _rows(tmp_path / "dask" / "trials.csv") == _rows(tmp_path / "local" / "trials.csv")
    summary = json.loads((tmp_path / "dask" / "summary.json").read_text())
    assert summary["stages"][0]["start_cost_s"]["pairs"] == 6 * 3


def test_a_dask_worker_killed_in_the_middle_of_a_run_changes_nothing(tmp_path):
    """A scheduler and two worker processes started as a user would, then --scheduler; one
    worker is SIGKILLed while it evaluates a candidate: the scheduler gives that task to
    another worker and the run ends with the result of an uninterrupted local run."""
    import re
    from distributed import Client
    log = tmp_path / "scheduler.log"
    with open(log, "w") as f:
        scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler",
                                      "--host", "127.0.0.1", "--port", "0", "--no-dashboard"],
                                     stderr=f)
    workers = tune = None
    args = ["--controller", "bsc", "--loop", "pitch", "--algo", "mpso", "--trials", "1",
            "--population", "4", "--max-generations", "1"]
    try:
        address = None
        deadline = time.monotonic() + 60
        while address is None and scheduler.poll() is None and time.monotonic() < deadline:
            found = re.search(r"Scheduler at:\s+(tcp://[\d.]+:\d+)", log.read_text())
            address = found.group(1) if found else None
            time.sleep(0.05)
        assert address, f"the scheduler did not print its address:\n{log.read_text()}"
        workers = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address,
                                    "--nworkers", "2", "--nthreads", "1", "--no-dashboard"],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
            tune = subprocess.Popen(QUADSITL + ["tune", "--no-progress", *args, "--scheduler",
                                                address, "--out", str(tmp_path / "cluster")],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            victim = None
            deadline = time.monotonic() + 120
            while victim is None and tune.poll() is None and time.monotonic() < deadline:
                busy = [w for w, keys in client.processing().items()
                        if any("evaluate" in str(k) for k in keys)]
                if busy:
                    victim = client.run(os.getpid, workers=busy[:1])[busy[0]]
                    os.kill(victim, signal.SIGKILL)
                time.sleep(0.005)
            assert victim is not None, "no worker was seen evaluating before the run ended"
            out, err = tune.communicate(timeout=300)
        assert tune.returncode == 0, err
        assert f"dask ({address}), 2 worker threads" in err
        assert "Remove worker" in log.read_text()  # the scheduler saw the worker die
    finally:
        for proc in (tune, workers, scheduler):
            if proc is not None and proc.poll() is None:
                proc.terminate()
                proc.wait(timeout=30)
    history = _rows(tmp_path / "cluster" / "history.csv")
    assert [r["evaluations"] for r in history] == ["4", "8"]
    local = _tune(*args, "--workers", "2", "--out", str(tmp_path / "local"))
    assert local.returncode == 0
    assert _rows(tmp_path / "local" / "history.csv") == history
    assert _rows(tmp_path / "local" / "trials.csv") == _rows(tmp_path / "cluster" / "trials.csv")


def test_loop_all_tunes_inner_loops_then_position_with_the_tuned_inner_gains(tmp_path):
    config = build(TuneConfig, {"controller": "smc", "loop": "all", "algo": "ga", "trials": 1,
                                "evaluator": "batch", "population": 6, "max_generations": 1,
                                "budget": 12}, source="test")
    with LocalExecutor(1) as executor:
        run = TuningRun.create(tmp_path / "all", config)
        summary = run.run(executor, progress=False)
    assert [s["loop"] for s in summary["stages"]] == ["roll", "pitch", "yaw", "altitude",
                                                      "position"]
    position = run.stage_problem(4)
    tuned = load_gains(tmp_path / "all" / "best-gains.yaml")
    for loop in ("roll", "pitch", "yaw", "altitude"):
        assert getattr(position.base, loop) == getattr(tuned, loop)
        assert getattr(tuned, loop) != getattr(load_gains("smc-ga"), loop)
    assert all(t["evaluations"] <= 12 for t in summary["trials"])


def test_validation_flights_pick_the_trial_of_a_stage(tmp_path):
    """Each trial's best flies the validation scenario (its J is what an independent batch
    evaluation of the validation problem gives); the stage's gains are those of the lowest
    validation J, here not the lowest tuning J's: gains tuned on the ideal actuator's roll
    step rank otherwise on the ESC vehicle's."""
    config = build(TuneConfig, {"controller": "pd", "loop": "roll", "algo": "ga", "trials": 3,
                                "seed": 1, "evaluator": "batch", "population": 4,
                                "max_generations": 1, "validate": ["step-roll-esc"]},
                   source="test")
    with LocalExecutor(1) as executor:
        run = TuningRun.create(tmp_path / "v", config)
        run.run(executor, progress=False)
    trials = run.trials_of(0)
    problem = config.validation_problem(run.base, "roll", run.airframe, run.model)
    for t in trials:
        [j] = evaluate_batch(problem, np.array([t["best_x"]])).objective
        assert t["validation_j"] == pytest.approx(j, rel=1e-12)
    assert run.best_trial(0) == min(trials, key=lambda t: t["validation_j"])
    assert run.best_trial(0) != min(trials, key=lambda t: t["best_j"])
    resumed = TuningRun.resume(tmp_path / "v")
    assert resumed.best_trial(0)["trial"] == run.best_trial(0)["trial"]


def test_the_budget_caps_evaluations_per_trial(tmp_path):
    config = build(TuneConfig, {"controller": "pd", "loop": "altitude", "algo": "mpso",
                                "trials": 1, "evaluator": "batch", "budget": 50},
                   source="test")
    with LocalExecutor(1) as executor:
        summary = TuningRun.create(tmp_path / "b", config).run(executor, progress=False)
    [trial] = summary["trials"]
    assert trial["evaluations"] == 40 and trial["stop_reason"] == "budget"  # swarm of 20


def test_sigint_stops_cleanly_keeps_the_checkpoint_and_leaves_no_process(tmp_path):
    out = tmp_path / "interrupted"
    proc = subprocess.Popen(QUADSITL + ["tune", "--no-progress", "--controller", "pd", "--loop",
                                        "roll", "--algo", "ga", "--population", "8", "--out",
                                        str(out)], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            if json.loads((out / "checkpoint.json").read_text())["current"]:
                break
        except (FileNotFoundError, json.JSONDecodeError):
            pass
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert f"quadsitl tune --resume {out}" in err
    assert json.loads((out / "checkpoint.json").read_text())["current"]["history"]
    deadline = time.monotonic() + 10.0  # the workers' exits are not instant under load
    while _processes_mentioning(str(out)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _processes_mentioning(str(out)) == []


WEDGED = """
import os, signal, threading
import tuning.search.executors as executors
executors.STOP_GRACE_S = 0.5
with executors._signals_deferred():  # a submit that never returns
    os.kill(os.getpid(), signal.SIGINT)
    threading.Event().wait()
"""


def test_a_stop_signal_ends_a_process_wedged_in_a_submit_within_the_grace_time():
    out = subprocess.run([sys.executable, "-c", WEDGED], capture_output=True, text=True,
                         timeout=60)  # without the grace time it would wait for ever
    assert out.returncode == 130, out.stderr
    assert "not stopped within 0.5 s of the stop signal; exiting" in out.stderr


@pytest.mark.parametrize("args, message", [
    (["--controller", "pd", "--loop", "roll", "--algo", "ga", "--trials", "0"],
     "key 'trials' must be >= 1, got 0"),
    (["--controller", "pd", "--loop", "roll"], "--algo required"),
    (["--resume", "/nonexistent/run"], "not a tuning run directory"),
    (["--controller", "pd", "--loop", "roll", "--algo", "ga", "--gains", "smc-ga"],
     "holds smc gains, but --controller is pd"),
])
def test_bad_input_names_what_is_wrong(args, message, tmp_path):
    result = _tune(*args, "--out", str(tmp_path / "r"), check=False)
    assert result.returncode == 2
    assert message in result.stderr


def test_a_run_dir_is_never_overwritten(tmp_path):
    config = build(TuneConfig, {"controller": "pd", "loop": "roll", "algo": "ga"}, source="t")
    TuningRun.create(tmp_path / "r", config)
    with pytest.raises(ConfigError, match="already holds a tuning run; continue it with"):
        TuningRun.create(tmp_path / "r", config)
    assert yaml.safe_load((tmp_path / "r" / "run.json").read_text())["loop"] == "roll"


def test_dask_workers_keep_freed_memory_where_the_c_library_allows():
    """The worker plugin's allocator setting (``keep_freed_memory``) takes on glibc."""
    import platform

    from tuning.search.dask_plugin import keep_freed_memory
    assert keep_freed_memory() == (platform.libc_ver()[0] == "glibc")
