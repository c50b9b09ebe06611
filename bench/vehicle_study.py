"""The physical-vehicle study: PD, SMC and BSC tuned by GA and MPSO for the ESC-driven ST-450.

    python bench/vehicle_study.py [--trials 10] [--seed 0] [--out runs/vehicle]
                                  [--workers N | --scheduler tcp://HOST:PORT] [--presets]
                                  [--markdown docs/tuning-study.md] [-- EXTRA quadsitl tune FLAGS]

A thin loop over the plain command, once per controller and algorithm:

    quadsitl tune --controller C --loop all --algo A --actuator esc --evaluator batch
                  --trials N --seed S --out OUT/C-esc-{ga,pso} [EXTRA]

whose defaults for ``--actuator esc`` are the study (``tuning.search.defaults``): from the
bounds, latency- and model-aware, each stage's trial picked on the full tracks. All six runs
share one pool of workers (``--workers``, default one per core) or a Dask cluster
(``--scheduler``, as ``quadsitl tune``). Prints first the batch evaluator's throughput on all
workers against one (one local worker, or one worker of the same Dask cluster), measured in
the same run, then the wall time of each tuning and of the
whole study; and writes them as the section "The vehicle study" of ``--markdown``. A run
directory that holds a checkpoint is resumed. ``--presets`` copies each run's best gains to
``autopilot/presets/C-esc-{ga,pso}.yaml`` (each file's header gives the command that made
it), and the section gets a table of each new preset beside the one it replaced: the worst
axis's goodness on ``helix-esc`` and ``triangle-esc`` on the perfect link, under the vehicle
report's 10 ms link, and in the worst cell of the mass/inertia grid (-30 %, 0, +30 %).
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from autopilot.control.gains import Gains, load_gains
from autopilot.model import load_model
from link.shaping import Impairment
from plant.airframe import load_airframe
from tuning.analysis.robustness import robustness, worst_goodness
from tuning.analysis.scoring import score
from tuning.analysis.tuning_report import VEHICLE_HEADING, replace_section
from tuning.analysis.vehicle_report import LINK, MISMATCH, TRACKS, fly
from tuning.cli import _parser
from tuning.cli.tune import _config, _executor
from tuning.scenarios import load_scenario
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


def throughput(executor, chunks: int, repeats: int = 3) -> float:
    """Batch evaluations per second of roll populations of ``chunks`` x 50 candidates drawn in
    the study's bounds (each flies every case of the study), in tasks of 50: one worker flies
    them one after the other, ``chunks`` workers at once, so the ratio measures the workers,
    not a change of batch size. The best of ``repeats`` measurements: a worker still
    compiling or loading its kernels (a pool starts its workers as tasks come) is not what is
    measured."""
    config = study_config("pd", "ga", 1, 0)
    run = TuningRun(Path(os.devnull), config, {"completed": [], "current": None, "history": []})
    problem = run.stage_problem(0)
    rng = np.random.default_rng(0)
    lower, upper = problem.bounds
    populations = [rng.uniform(lower, upper, (50 * chunks, problem.n_vars)) for _ in range(2)]
    executor.evaluate(problem, populations[0][:2 * executor.workers], "batch")  # warm up
    best = 0.0
    for _ in range(repeats):  # the same candidates every time, for one worker and for all
        t0 = time.perf_counter()
        for population in populations:
            for part in np.split(population, chunks) if executor.workers == 1 else [population]:
                executor.evaluate(problem, part, "batch")
        best = max(best, 100 * chunks / (time.perf_counter() - t0))
    return best


def preset_figures(name: str, gains: Gains) -> list[float]:
    """The worst axis's goodness (%) of ``gains`` on each of ``TRACKS``: on the perfect link,
    under the vehicle report's ``LINK``, and in the worst cell of the ``MISMATCH`` grid of
    the autopilot's mass and inertia (-inf where a flight diverged)."""
    airframe, model = load_airframe(), load_model()
    out = []
    for track in TRACKS:
        for link in (Impairment(), LINK):
            flown = score(fly(name, gains, track, airframe, model, link))
            out.append(-math.inf if flown.diverged
                       else min(flown.metrics[a].goodness_pct for a in "xyz"))
        grid = robustness(load_scenario(track), [(name, gains)], airframe, model, MISMATCH,
                          MISMATCH)
        out.append(min(worst_goodness(p) for p in grid))
    return out


def _good(value: float) -> str:
    return "diverged" if value == -math.inf else f"{value:.2f}"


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
    parser.add_argument("--markdown", type=Path, default=ROOT / "docs" / "tuning-study.md",
                        help="the document whose vehicle study section is written")
    parser.add_argument("extra", nargs="*", help="further quadsitl tune flags, after --")
    args = parser.parse_args()
    args.out = args.out.resolve()
    os.chdir(ROOT)  # scenario and gain names in the commands are relative to the checkout
    executor = _executor(argparse.Namespace(scheduler=args.scheduler, workers=args.workers,
                                            dask_local=None))
    lines = [VEHICLE_HEADING, "",
             f"Generated by `python bench/vehicle_study.py --trials {args.trials} --seed "
             f"{args.seed}{' --scheduler ' + args.scheduler if args.scheduler else ''}"
             f"{' --presets' if args.presets else ''}"
             f"{' -- ' + ' '.join(args.extra) if args.extra else ''}` on {executor.description}: "
             "the plain command once per controller and algorithm, its defaults for "
             "`--actuator esc` (docs/tuning.md, \"The plain command\"). `quadsitl report "
             "vehicle --study DIR` gives each run's stages (docs/vehicle-report.md).", ""]
    compared = []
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
            text = (f"batch evaluator, roll stage of the study, {executor.workers} tasks of 50: "
                    f"{one.description}: {alone:.1f} evaluations/s; {executor.description}: "
                    f"{many:.1f} evaluations/s; ratio {many / alone:.2f}x")
            print(text, flush=True)
            lines += [f"Throughput, {text}.", ""]
        lines += ["| Run | Wall (s) | Evaluations | Command |", "|---|---|---|---|"]
        began = time.perf_counter()
        for controller in CONTROLLERS:
            for algo, paper_algo in ALGOS.items():
                config = study_config(controller, algo, args.trials, args.seed, args.extra)
                name = f"{controller}-esc-{paper_algo}"
                run_dir = args.out / name
                run = (TuningRun.resume(run_dir) if (run_dir / "checkpoint.json").exists()
                       else TuningRun.create(run_dir, config))
                t0 = time.perf_counter()
                summary = run.run(executor, progress=False)
                wall_s = time.perf_counter() - t0
                evaluations = sum(s["mean_evaluations"] * args.trials for s in summary["stages"])
                print(f"{name}: {wall_s:6.1f} s, {evaluations:.0f} evaluations; "
                      f"{config.command()}", flush=True)
                lines.append(f"| {name} | {wall_s:.0f} | {evaluations:.0f} | "
                             f"`{config.command()}` |")
                if args.presets:
                    preset = ROOT / "autopilot" / "presets" / f"{name}.yaml"
                    before = load_gains(preset) if preset.exists() else None
                    shutil.copyfile(run_dir / "best-gains.yaml", preset)
                    compared.append((name, before, load_gains(preset)))
        total = (time.perf_counter() - began) / 60
        print(f"whole study: {total:.1f} min on {executor.description} "
              f"({args.trials} trials per loop)")
        lines += ["", f"Whole study: {total:.1f} min ({args.trials} trials per loop).", ""]
    finally:
        executor.close()
    if compared:
        lines += ["### The presets it made, beside the ones they replaced", "",
                  "The worst axis's goodness (%), replaced preset -> new preset; 10 ms is the "
                  "vehicle report's link (10 ms + 1 ms jitter + 5 % loss each way, seed 1); "
                  "the worst cell is the lowest of the 3 x 3 grid of the autopilot's mass and "
                  "inertia at -30 %, 0, +30 % (`quadsitl robustness TRACK`).", "",
                  "| Preset | " + " | ".join(f"{t}{s}" for t in TRACKS
                                             for s in ("", ", 10 ms", ", worst cell")) + " |",
                  "|---|" + "---|" * 3 * len(TRACKS)]
        for name, before, after in compared:
            new = preset_figures(name, after)
            old = preset_figures(name, before) if before else [math.nan] * len(new)
            lines.append(f"| {name} | " + " | ".join(f"{_good(o)} -> {_good(n)}"
                                                    for o, n in zip(old, new)) + " |")
        lines.append("")
    path = replace_section(args.markdown, VEHICLE_HEADING, lines)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
