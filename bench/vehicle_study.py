"""The physical-vehicle study: PD, SMC and BSC tuned by GA and MPSO for the ESC-driven ST-450.

    python bench/vehicle_study.py [--trials 10] [--budget 90] [--population 20]
                                  [--workers N] [--out runs/vehicle] [--presets]

Every controller with both algorithms, all loops (roll, pitch, yaw, altitude, then position),
each candidate flown on the two trajectory starts (``helix-start-esc``, ``triangle-start-esc``:
from hover, through the ESCs and motors, in the paper's gusty wind) under 0 and 10 ms one way
with 1 ms jitter and 5 % loss each way, J the total of eq. (56) over all loops and the worst
of the four flights, with the batch evaluator. Each trial starts from the controller's base
gains (``bench/vehicle-base/``) and searches each gain within a factor of 4 of them; each
stage's best trial is the one whose gains fly the full ``helix-esc`` and ``triangle-esc``
best (the highest worst-axis goodness) under the same conditions, each on 3 link
realizations other than the tuning's (``--validate``, ``--validate-links``,
``--validate-objective nrmse``; docs/tuning.md says why each of these choices). The
defaults (10 trials of 90 evaluations, populations of 20) fit the study in 30 minutes on 2
cores. Prints the wall time of each tuning and of
the whole study, and first the batch evaluator's throughput on all workers against one worker,
measured in the same run. ``--presets`` copies each run's best gains to
``autopilot/presets/CONTROLLER-esc-{ga,pso}.yaml``; each file's header gives the
``quadsitl tune`` command that made it.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from link.config import build
from tuning.search.executors import LocalExecutor
from tuning.search.tuner import TuneConfig, TuningRun

ROOT = Path(__file__).resolve().parents[1]
CONTROLLERS = ("pd", "smc", "bsc")
ALGOS = {"ga": "ga", "mpso": "pso"}  # our algorithm name: the paper's, in preset names
BASE_DIR = Path("bench") / "vehicle-base"  # relative, so the commands in the presets are too
TRAJECTORY_STARTS = "helix-start-esc,triangle-start-esc"
ESC_SCENARIOS = tuple(f"{loop}={TRAJECTORY_STARTS}"
                      for loop in ("roll", "pitch", "yaw", "altitude", "position"))


VALIDATION = ("helix-esc", "triangle-esc")
VALIDATION_LINKS = 3  # link realizations of each validation flight


def study_config(controller: str, algo: str, trials: int, budget: int | None,
                 population: int | None) -> TuneConfig:
    """The tuning run of one controller and algorithm for the vehicle as built."""
    return build(TuneConfig, {
        "controller": controller, "loop": "all", "algo": algo, "trials": trials, "seed": 0,
        "budget": budget, "population": population, "evaluator": "batch",
        "gains": str(BASE_DIR / f"{controller}.yaml"), "scenarios": list(ESC_SCENARIOS),
        "delays_s": [0.0, 0.01], "jitter_s": 0.001, "losses": [0.05], "combine": "worst",
        "start_from_base": True, "search_span": 4.0, "objective": "total",
        "validate": list(VALIDATION), "validate_links": VALIDATION_LINKS,
        "validate_objective": "nrmse"},
        source="vehicle study")


def throughput(workers: int, chunk: int = 50) -> float:
    """Batch evaluations per second of roll populations of 2 x ``chunk`` candidates (each flies
    every case of the study). One worker flies the two chunks one after the other, two workers
    one each, so the ratio measures the cores, not a change of batch size."""
    config = study_config("pd", "ga", 1, None, None)
    run = TuningRun(Path(os.devnull), config, {"completed": [], "current": None, "history": []})
    problem = run.stage_problem(0)
    rng = np.random.default_rng(0)
    with LocalExecutor(workers) as executor:
        executor.evaluate(problem, rng.uniform(0.0, 10.0, (2, problem.n_vars)), "batch")  # warm
        t0, done = time.perf_counter(), 0
        for _ in range(2):
            population = rng.uniform(0.0, 10.0, (2 * chunk, problem.n_vars))
            for part in np.split(population, 2) if workers == 1 else [population]:
                executor.evaluate(problem, part, "batch")
            done += population.shape[0]
        return done / (time.perf_counter() - t0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--budget", type=int, default=90,
                        help="most evaluations per trial and loop (default 90)")
    parser.add_argument("--population", type=int, default=20,
                        help="GA population and MPSO swarm size (default 20)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, default=Path("runs/vehicle"))
    parser.add_argument("--presets", action="store_true",
                        help="copy the best gains to autopilot/presets/CONTROLLER-esc-ALGO.yaml")
    args = parser.parse_args()
    args.out = args.out.resolve()
    os.chdir(ROOT)  # the base gains and the commands written into the presets are relative
    one, many = throughput(1), throughput(args.workers)
    print(f"batch evaluator, roll loop, 2 trajectory starts x 2 link conditions, chunks of 50:\n"
          f"  1 worker: {one:7.0f} evaluations/s; {args.workers} workers: {many:7.0f} "
          f"evaluations/s; ratio {many / one:.2f}x", flush=True)
    began = time.perf_counter()
    with LocalExecutor(args.workers) as executor:
        for controller in CONTROLLERS:
            for algo, paper_algo in ALGOS.items():
                config = study_config(controller, algo, args.trials, args.budget,
                                      args.population)
                run_dir = args.out / f"{controller}-esc-{paper_algo}"
                run = (TuningRun.resume(run_dir) if (run_dir / "checkpoint.json").exists()
                       else TuningRun.create(run_dir, config))
                t0 = time.perf_counter()
                summary = run.run(executor, progress=False)
                evaluations = sum(s["mean_evaluations"] * args.trials for s in summary["stages"])
                print(f"{controller}-esc-{paper_algo}: {time.perf_counter() - t0:6.1f} s, "
                      f"{evaluations:.0f} evaluations; {config.command()}", flush=True)
                if args.presets:
                    preset = ROOT / "autopilot" / "presets" / f"{controller}-esc-{paper_algo}.yaml"
                    shutil.copyfile(run_dir / "best-gains.yaml", preset)
    print(f"whole study: {(time.perf_counter() - began) / 60:.1f} min on {args.workers} workers "
          f"({args.trials} trials per loop)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
