"""The physical-vehicle study: PD, SMC and BSC tuned by GA and MPSO for the ESC-driven ST-450.

    python bench/vehicle_study.py [--trials 10] [--seed 0] [--out runs/vehicle]
                                  [--workers N | --scheduler tcp://HOST:PORT] [--presets]
                                  [-- EXTRA quadsitl tune FLAGS]

A thin loop over the plain command, once per controller and algorithm:

    quadsitl tune --controller C --loop all --algo A --actuator esc --evaluator batch
                  --trials N --seed S --out OUT/C-esc-{ga,pso} [EXTRA]

whose defaults for ``--actuator esc`` are the study (``tuning.search.defaults``): from the
bounds, latency- and model-aware, each stage's trial picked on the full tracks. All six runs
share one pool of workers (``--workers``, default one per core) or a Dask cluster
(``--scheduler``, as ``quadsitl tune``). Prints first the batch evaluator's throughput on all
workers against one (one local worker, or one worker of the same Dask cluster), measured in
the same run, then the wall time of each tuning and of the
whole study. A run directory that holds a checkpoint is resumed. ``--presets`` copies each
run's best gains to ``autopilot/presets/C-esc-{ga,pso}.yaml``; each file's header gives the
command that made it.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from tuning.cli import _parser
from tuning.cli.tune import _config, _executor
from tuning.search.config import TuneConfig
from tuning.search.tuner import TuningRun

ROOT = Path(__file__).resolve().parents[1]
CONTROLLERS = ("pd", "smc", "bsc")
ALGOS = {"ga": "ga", "mpso": "pso"}  # our algorithm name: the paper's, in preset names


def study_config(controller: str, algo: str, trials: int, seed: int,
                 extra: list[str] = ()) -> TuneConfig:
    """The configuration of the plain ``quadsitl tune`` command of one controller and algorithm."""
    argv = ["tune", "--controller", controller, "--loop", "all", "--algo", algo,
            "--actuator", "esc", "--evaluator", "batch", "--trials", str(trials),
            "--seed", str(seed), *extra]
    return _config(_parser().parse_args(argv))


def throughput(executor, chunks: int) -> float:
    """Batch evaluations per second of roll populations of ``chunks`` x 50 candidates drawn in
    the study's bounds (each flies every case of the study), in tasks of 50: one worker flies
    them one after the other, ``chunks`` workers at once, so the ratio measures the workers,
    not a change of batch size."""
    config = study_config("pd", "ga", 1, 0)
    run = TuningRun(Path(os.devnull), config, {"completed": [], "current": None, "history": []})
    problem = run.stage_problem(0)
    rng = np.random.default_rng(0)
    lower, upper = problem.bounds

    def draw(n: int) -> np.ndarray:
        return rng.uniform(lower, upper, (n, problem.n_vars))
    executor.evaluate(problem, draw(2 * executor.workers), "batch")  # warm every worker
    t0, done = time.perf_counter(), 0
    for _ in range(2):
        population = draw(50 * chunks)
        for part in np.split(population, chunks) if executor.workers == 1 else [population]:
            executor.evaluate(problem, part, "batch")
        done += population.shape[0]
    return done / (time.perf_counter() - t0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/vehicle"))
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="local worker processes (default: cores)")
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on a Dask cluster")
    parser.add_argument("--no-throughput", action="store_true",
                        help="skip the throughput measurement")
    parser.add_argument("--presets", action="store_true",
                        help="copy the best gains to autopilot/presets/CONTROLLER-esc-ALGO.yaml")
    parser.add_argument("extra", nargs="*", help="further quadsitl tune flags, after --")
    args = parser.parse_args()
    args.out = args.out.resolve()
    os.chdir(ROOT)  # scenario and gain names in the commands are relative to the checkout
    executor = _executor(argparse.Namespace(scheduler=args.scheduler, workers=args.workers,
                                            dask_local=None))
    try:
        if not args.no_throughput and executor.workers > 1:
            if args.scheduler:  # one worker of the same cluster against all of them
                one = executor.restricted(1)
            else:
                from tuning.search.executors import LocalExecutor
                one = LocalExecutor(1)
            alone = throughput(one, executor.workers)
            one.close()
            many = throughput(executor, executor.workers)
            print(f"batch evaluator, roll stage of the study, {executor.workers} tasks of 50:\n"
                  f"  {one.description}: {alone:6.1f} evaluations/s; {executor.description}: "
                  f"{many:6.1f} evaluations/s; ratio {many / alone:.2f}x", flush=True)
        began = time.perf_counter()
        for controller in CONTROLLERS:
            for algo, paper_algo in ALGOS.items():
                config = study_config(controller, algo, args.trials, args.seed, args.extra)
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
        print(f"whole study: {(time.perf_counter() - began) / 60:.1f} min on "
              f"{executor.description} ({args.trials} trials per loop)")
    finally:
        executor.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
