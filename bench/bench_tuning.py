"""Speed of the tuner: pair start cost, paper-budget SITL runs, a 10-trial batch study.

    python bench/bench_tuning.py [--skip-sitl] [--pairs 40]

Figures printed:
* start cost of one plant-autopilot pair forked from the warm template, against starting the
  two processes as fresh interpreters (``quadsitl fly``'s way), measured in the same run;
* one GA and one MPSO trial on the PD roll loop with Table 3's options (the paper's budget:
  stall and tolerance stops, at most 201 x 50 and 401 x 20 evaluations), every candidate flown
  by its own SITL pair on as many workers as cores, beside the paper's average computing times
  (Table 6: PD-GA 10.02 min, PD-PSO 1.93 min);
* a whole 10-trial GA study of the roll loop with the batch evaluator (goal: under 60 s).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from autopilot.control.gains import load_gains
from autopilot.model import load_model
from link.config import build
from plant.airframe import load_airframe
from tuning.flights.pairs import fly_over_link
from tuning.flights.template import warm_template
from tuning.search.evaluators import fly_candidate_sitl
from tuning.search.executors import LocalExecutor
from tuning.search.problem import TuningProblem
from tuning.search.tuner import TuneConfig, TuningRun

PAPER_MINUTES = {"ga": 10.02, "mpso": 1.93}  # Table 6, PD-GA and PD-PSO


def start_costs(pairs: int) -> dict:
    """Start cost per pair: forked from this (warmed) process, and two fresh interpreters."""
    warm_template()
    problem = TuningProblem.for_loop(load_gains("pd-ga"), "roll", load_airframe(), load_model())
    x = np.array([100.0, 3.21])
    fork = [fly_candidate_sitl(problem, x)[1]["start_s"] for _ in range(pairs)]
    spawn = [fly_over_link(problem.setup())[1]["start_s"]
             for _ in range(max(3, pairs // 10))]
    return {"fork_ms": np.array(fork) * 1e3, "spawn_ms": np.array(spawn) * 1e3}


def tuning_run(algo: str, evaluator: str, trials: int, workers: int | None) -> dict:
    config = build(TuneConfig, {"controller": "pd", "loop": "roll", "algo": algo,
                                "trials": trials, "evaluator": evaluator}, source="bench")
    with tempfile.TemporaryDirectory() as tmp, LocalExecutor(workers) as executor:
        t0 = time.perf_counter()
        summary = TuningRun.create(Path(tmp) / "run", config).run(executor, progress=False)
        wall = time.perf_counter() - t0
    stage = summary["stages"][0]
    evaluations = sum(t["evaluations"] for t in summary["trials"])
    return {"wall_s": wall, "evaluations": evaluations, "best_j": stage["best_j"],
            "gains": stage["best_gains"], "trial_min": stage["mean_time_min"],
            "start": stage["start_cost_s"], "stop": summary["trials"][0]["stop_reason"],
            "workers": executor.workers}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-sitl", action="store_true", help="only the batch study")
    parser.add_argument("--pairs", type=int, default=40, help="pairs for the start cost")
    parser.add_argument("--workers", type=int, help="local workers (default: cores)")
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores, Python {sys.version.split()[0]}")

    if not args.skip_sitl:
        cost = start_costs(args.pairs)
        fork, spawn = cost["fork_ms"], cost["spawn_ms"]
        print("\npair start cost (build both loops, start both processes):")
        print(f"  forked from the warm template: mean {fork.mean():.1f} ms, p50 "
              f"{np.median(fork):.1f} ms, max {fork.max():.1f} ms over {fork.size} pairs")
        print(f"  two fresh interpreters:        mean {spawn.mean():.0f} ms over {spawn.size} pairs"
              f"  (fork is {spawn.mean() / fork.mean():.0f}x faster)")
        print("\npaper-budget trials, PD roll loop, every candidate a SITL pair "
              "(Table 3 options):")
        for algo in ("ga", "mpso"):
            r = tuning_run(algo, "sitl", 1, args.workers)
            print(f"  {algo:4}: {r['wall_s'] / 60:5.2f} min for {r['evaluations']} evaluations "
                  f"({r['evaluations'] / r['wall_s']:.1f} pairs/s on {r['workers']} workers, "
                  f"stop: {r['stop']}); paper {PAPER_MINUTES[algo]:.2f} min -> "
                  f"{PAPER_MINUTES[algo] * 60 / r['wall_s']:.1f}x faster; best J {r['best_j']:.6g}, "
                  + ", ".join(f"{k} {v:.3f}" for k, v in r["gains"].items())
                  + f"; pair start mean {r['start']['mean'] * 1e3:.1f} ms, max "
                    f"{r['start']['max'] * 1e3:.1f} ms")

    r = tuning_run("ga", "batch", 10, args.workers)
    print(f"\n10-trial GA study, PD roll loop, batch evaluator: {r['wall_s']:.1f} s "
          f"({r['evaluations']} evaluations, {r['evaluations'] / r['wall_s']:.0f} per s; "
          f"goal < 60 s); best J {r['best_j']:.6g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
