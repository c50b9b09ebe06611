"""``quadsitl tune``: the GA / MPSO tuning study from the command line."""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys

from autopilot.control.gains import CONTROLLERS
from link.config import ConfigError, build
from link.process import exit_unless_stopped_within
from tuning.analysis.latency_sweep import parse_durations, parse_fractions
from tuning.cli.options import add_sensing_options, add_vehicle_options
from tuning.search.bounds import BOUNDS
from tuning.search.config import ALGORITHMS, TuneConfig
from tuning.search.defaults import actuator_defaults
from tuning.search.evaluators import EVALUATORS
from tuning.search.problem import COMBINE, LOOPS, OBJECTIVES
from tuning.search.tuner import TuningRun


def add_parser(sub) -> None:
    """Add the ``tune`` subcommand and its options to ``quadsitl``'s subparsers."""
    tune = sub.add_parser(
        "tune", help="tune a loop's gains with GA or MPSO (trials, checkpoints, statistics)",
        description="Tune gains with the GA or the MPSO on J of eq. (56), each candidate flown "
        "by a fresh plant-autopilot pair (sitl) or in one batch (batch). RUN_DIR gets the best "
        "gains (best-gains.yaml), history.csv, trials.md, convergence.png and summary.json.")
    tune.add_argument("--controller", choices=CONTROLLERS)
    tune.add_argument("--loop", choices=LOOPS + ("all",),
                      help="loop to tune; all = roll, pitch, yaw, altitude, then position")
    tune.add_argument("--algo", choices=ALGORITHMS)
    tune.add_argument("--trials", type=int, default=10, help="independent trials (default 10)")
    tune.add_argument("--seed", type=int, default=0, help="seed of the whole study (default 0)")
    tune.add_argument("--budget", type=int, metavar="EVALS",
                      help="most evaluations per trial and loop (default: the optimizer's stop "
                           "rules; with --actuator esc 300)")
    tune.add_argument("--evaluator", choices=EVALUATORS, default="sitl",
                      help="sitl: a forked plant-autopilot pair per candidate (default); "
                           "batch: the population as one in-process flight")
    tune.add_argument("--gains", help="base gains (preset or file): the options and the loops "
                      "not tuned yet; default: the --start gains, else with --bounds vehicle the "
                      "box's design point, else CONTROLLER-ga")
    add_vehicle_options(tune)
    add_sensing_options(tune)
    tune.add_argument("--actuator", choices=("esc", "ideal"),
                      help="fly every loop's scenario with this actuator (default: the "
                           "scenario's); esc also sets the defaults the vehicle needs "
                           "(docs/tuning.md): the trajectory starts, 0,10ms + 1ms + 5%%, "
                           "--combine worst, --objective vehicle, --bounds vehicle, "
                           "--integral, validation on helix-esc,triangle-esc")
    tune.add_argument("--scenario", action="append", metavar="LOOP=FILE[,FILE]",
                      help="replace a loop's tuning scenario (repeatable), e.g. "
                           "roll=step-roll-esc; several files: each candidate flies all, J "
                           "combined as over --delays")
    tune.add_argument("--option", action="append", metavar="KEY=VALUE",
                      help="replace an option of the base gains (repeatable), e.g. "
                           "saturation=airframe, mixer=airmode")
    tune.add_argument("--delays", metavar="LIST",
                      help="one-way link delays each candidate flies, both directions, e.g. "
                           "0,10ms (default 0: no link model)")
    tune.add_argument("--jitter", help="extra delay, uniform in [0, J], e.g. 1ms (default 0)")
    tune.add_argument("--loss", help="loss per direction, e.g. 5%% or 0,5%% (default 0)")
    tune.add_argument("--mass", metavar="LIST",
                      help="factors of the autopilot's believed mass against the plant's, "
                           "e.g. 0.7,1,1.3: every one with every --inertia is a further case "
                           "(default 1)")
    tune.add_argument("--inertia", metavar="LIST",
                      help="factors of the believed inertias (all three), e.g. 0.7,1,1.3 "
                           "(default 1)")
    tune.add_argument("--combine", choices=COMBINE,
                      help="J over the cases (scenarios, models, link conditions): mean "
                           "(default) or worst")
    tune.add_argument("--effort-weight", type=float, default=1e-4,
                      help="weight w of U^2 in J (default 1e-4, docs/tuning.md)")
    tune.add_argument("--saturation-weight", type=float, default=1.0,
                      help="J per second of all four rotors at a speed limit, added by "
                           "--objective vehicle (default 1)")
    tune.add_argument("--tracking-weight", type=float, default=4.0,
                      help="J per %% of NRMSE (eq. 60) of x, y and z summed, added by --objective "
                           "vehicle (default 4)")
    tune.add_argument("--passes", type=int, metavar="N",
                      help="run the stages N times, each later pass re-tuning every loop with "
                           "the others at their latest gains (default 1)")
    tune.add_argument("--population", type=int,
                      help="GA population / swarm size (default: Table 3, 50 / 10 per gain; "
                           "with --actuator esc 30)")
    tune.add_argument("--max-generations", type=int,
                      help="GA generations / MPSO iterations (default: Table 3, 100 / 200 per gain)")
    tune.add_argument("--timeout-s", type=float,
                      help="kill a SITL pair after this long (default 10 s + the flight)")
    tune.add_argument("--start", metavar="bounds|FILE",
                      help="bounds (default): every trial's first population uniform in the "
                           "bounds, as MATLAB's ga and particleswarm; a preset or gain file: its "
                           "gains of the loop are the first member (InitialPopulationMatrix)")
    tune.add_argument("--bounds", choices=BOUNDS,
                      help="paper: every gain in [0, 100]; vehicle: the gains whose closed-loop "
                           "poles the vehicle can follow (default with --actuator esc)")
    tune.add_argument("--integral", action=argparse.BooleanOptionalAction,
                      help="the position stage also tunes x.ki and y.ki (default with "
                           "--actuator esc)")
    tune.add_argument("--symmetric", action=argparse.BooleanOptionalAction,
                      help="the roll stage tunes roll and pitch alike (rp.kp ..., the same "
                           "poles) and the position stage x and y alike (xy.kp ...); default "
                           "with --actuator esc")
    tune.add_argument("--objective", choices=OBJECTIVES,
                      help="J of a candidate: loop, the tuned loop's term of eq. (56) (default, "
                           "the paper's procedure); total, the sum of every loop's; vehicle, "
                           "total plus --saturation-weight per second of all rotors at a speed "
                           "limit plus --tracking-weight per %% of NRMSE of x, y and z summed "
                           "(default with --actuator esc); nrmse, the largest NRMSE of x, y, z")
    tune.add_argument("--search-span", type=float, metavar="F",
                      help="search each gain in [base / F, base * F] instead of [0, 100]")
    tune.add_argument("--validate", metavar="FILE[,FILE]",
                      help="pick each loop's best trial by J on these scenarios (e.g. the full "
                           "helix-esc,triangle-esc), flown under the same --delays")
    tune.add_argument("--validate-links", type=int, metavar="N",
                      help="link realizations (seeds) each validation flight flies (default 1)")
    tune.add_argument("--validate-top", type=int, metavar="K",
                      help="validate each trial's K best distinct candidates and give the best "
                           "of them (default 1: the trial's best)")
    tune.add_argument("--validate-max", type=int, metavar="M",
                      help="validate at most M candidates per stage: every trial's best, then "
                           "the trials' next best in turn (default 0: no limit)")
    tune.add_argument("--validate-objective", choices=OBJECTIVES,
                      help="judge the validation flights by this objective (default: "
                           "--objective's; nrmse: the worst of x, y, z, 100 - goodness)")
    tune.add_argument("--validate-floor", type=float, metavar="PCT",
                      help="a goodness bound on model error: every validated candidate also "
                           "flies the first --validate scenario on the perfect link by an "
                           "autopilot believing each --validate-mass with each "
                           "--validate-inertia, and one below PCT %% on any axis in any cell "
                           "loses to all that keep it (default 0: none; 95 with --actuator esc)")
    tune.add_argument("--validate-mass", metavar="LIST",
                      help="believed-mass factors of the --validate-floor grid (default 1; "
                           "0.7,1,1.3 with --actuator esc)")
    tune.add_argument("--validate-inertia", metavar="LIST",
                      help="believed-inertia factors of the --validate-floor grid (default 1; "
                           "0.7,1,1.3 with --actuator esc)")
    tune.add_argument("--verify-top", type=int, default=0, metavar="K",
                      help="re-fly the K best candidates of each loop on SITL pairs")
    tune.add_argument("--out", metavar="RUN_DIR",
                      help="run directory (default runs/CONTROLLER-ALGO-LOOP-seedS)")
    tune.add_argument("--resume", metavar="RUN_DIR", help="continue an interrupted run")
    where = tune.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="local worker processes (default: cores)")
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on a Dask cluster")
    where.add_argument("--dask-local", type=int, metavar="N",
                       help="start a Dask LocalCluster with N workers")
    tune.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    tune.add_argument("--no-progress", action="store_true", help="no progress bar")


def _config(args: argparse.Namespace) -> TuneConfig:
    """The run's configuration: the flags given, else the actuator's defaults
    (``tuning.search.defaults``), else ``TuneConfig``'s."""
    missing = [f"--{k}" for k in ("controller", "loop", "algo") if getattr(args, k) is None]
    if missing:
        raise ConfigError(f"tune: {', '.join(missing)} required (or --resume RUN_DIR)")
    given = {"scenarios": args.scenario, "options": args.option, "combine": args.combine,
             "budget": args.budget, "population": args.population, "passes": args.passes, "start": args.start,
             "bounds": args.bounds, "integral": args.integral,
             "symmetric": args.symmetric, "objective": args.objective,
             "validate": args.validate.split(",") if args.validate else None,
             "validate_links": args.validate_links, "validate_top": args.validate_top,
             "validate_max": args.validate_max,
             "validate_objective": args.validate_objective,
             "validate_floor_pct": args.validate_floor}
    try:
        for flag, name in (("delays", "delays_s"), ("jitter", "jitter_s")):
            text = getattr(args, flag)
            if text is not None:
                given[name] = parse_durations(text)
        if args.loss is not None:
            given["losses"] = parse_fractions(args.loss)
        for flag, name in (("mass", "mass_scales"), ("inertia", "inertia_scales"),
                           ("validate_mass", "validate_mass_scales"),
                           ("validate_inertia", "validate_inertia_scales")):
            text = getattr(args, flag)
            if text is not None:
                given[name] = parse_factors(text, f"--{flag.replace('_', '-')}")
    except ValueError as exc:
        raise ConfigError(f"tune: {exc}") from None
    if "jitter_s" in given:
        if len(given["jitter_s"]) != 1:
            raise ConfigError(f"tune: --jitter takes one duration, got {args.jitter!r}")
        given["jitter_s"] = given["jitter_s"][0]
    actuator = args.actuator or "scenario"
    values = {**actuator_defaults(actuator),
              **{k: v for k, v in given.items() if v is not None}}
    return build(TuneConfig, {
        **values, "actuator": actuator,
        "controller": args.controller, "loop": args.loop, "algo": args.algo,
        "trials": args.trials, "seed": args.seed,
        "evaluator": args.evaluator, "gains": args.gains, "airframe": args.airframe,
        "model": args.model,
        "weights": {"effort": args.effort_weight, "saturation": args.saturation_weight,
                    "tracking": args.tracking_weight},
        "timeout_s": args.timeout_s,
        "verify_top": args.verify_top, "max_generations": args.max_generations,
        "search_span": args.search_span,
        "sensors": args.sensors, "sensor_seed": args.sensor_seed, "estimator": args.estimator,
        "ekf": args.ekf},
        source="quadsitl tune")


def parse_factors(text: str, flag: str) -> list[float]:
    """``0.7,1,1.3`` as positive finite factors, each given once (ValueError naming ``flag``)."""
    out = []
    for item in (t.strip() for t in text.split(",")):
        try:
            value = float(item)
        except ValueError:
            raise ValueError(f"{flag}: not a factor: {item!r} (use e.g. 0.7,1,1.3)") from None
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{flag}: {item} is out of range (accepted: a finite factor > 0)")
        out.append(value)
    if len(set(out)) != len(out):
        raise ValueError(f"{flag}: a value given twice in {text!r}")
    return out


def _executor(args: argparse.Namespace):
    from tuning.search.executors import DaskExecutor, LocalExecutor
    if args.scheduler:
        return DaskExecutor(scheduler=args.scheduler)
    if args.dask_local is not None:
        return DaskExecutor(local_workers=args.dask_local)
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {args.workers}")
    return LocalExecutor(args.workers)


def run(args: argparse.Namespace) -> int:
    """Run ``quadsitl tune``; returns the exit code."""
    if args.resume:
        tuning = TuningRun.resume(args.resume)
    else:
        config = _config(args)
        out = args.out or f"runs/{config.controller}-{config.algo}-{config.loop}-seed{config.seed}"
        tuning = TuningRun.create(out, config)
    from tuning.search.executors import STOP_GRACE_S
    resume = (f"the checkpoint is kept. Continue with: quadsitl tune --resume "
              f"{tuning.run_dir}")

    def interrupt(*_args) -> None:
        """SIGINT and SIGTERM alike: a clean stop, which takes STOP_GRACE_S at most."""
        exit_unless_stopped_within(STOP_GRACE_S, f"quadsitl tune: the workers did not stop "
                                                 f"within {STOP_GRACE_S:g} s; exiting; {resume}")
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, interrupt)
    signal.signal(signal.SIGTERM, interrupt)
    executor = _executor(args)
    try:
        print(f"quadsitl tune: {tuning.config.controller} {tuning.config.algo} loop "
              f"{tuning.config.loop}, {tuning.config.trials} trials, evaluator "
              f"{tuning.config.evaluator}, {executor.description}; run dir {tuning.run_dir}",
              file=sys.stderr, flush=True)
        summary = tuning.run(executor, progress=not args.no_progress)
    except KeyboardInterrupt:
        print(f"quadsitl tune: interrupted; {resume}", file=sys.stderr, flush=True)
        return 130
    finally:
        executor.close()
    if args.json:
        print(json.dumps({k: v for k, v in summary.items() if k != "trials"}))
    else:
        print((tuning.run_dir / "trials.md").read_text(), end="")
    return 0
