"""``quadsitl latency-sweep SCENARIO``: metrics against link delay, per set of gains.

The points are independent lockstep flights: on threads of this process (``--jobs``, spawned
pairs) or as tasks of a Dask cluster (``--scheduler``, ``--dask-local``: pairs forked from the
warm workers, ``tuning.search.executors.DaskExecutor``). Either way the results come back in
grid order, so the table is the same whatever flew it. ``--inprocess`` flies the compiled loop
with the same seeded link model instead (the same numbers). The progress bar goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence

import numpy as np

from autopilot.control.gains import CONTROLLERS
from autopilot.model import load_model
from link.config import ConfigError
from plant.airframe import load_airframe
from tuning.cli.fly import parse_gain_list
from tuning.cli.options import add_sensing_options, add_vehicle_options, sensing_json, sensing_of
from tuning.scenarios import load_scenario


def add_parser(sub) -> None:
    """Add ``latency-sweep`` and its options to ``quadsitl``'s subparsers."""
    sweep = sub.add_parser("latency-sweep", help="metrics against link delay, per set of gains")
    sweep.add_argument("scenario", help="built-in name or scenario file")
    which = sweep.add_mutually_exclusive_group()
    which.add_argument("--gains", metavar="A,B,C",
                       help="comma list of presets or gain files (default: the GA preset of "
                            "each of --controllers)")
    which.add_argument("--controllers", help=f"comma list of controllers, each flown with its "
                                             f"GA preset (default {','.join(CONTROLLERS)})")
    sweep.add_argument("--delays", default="0,2,5,10,20,40ms",
                       help="one-way delays applied to each direction, e.g. 0,2,5,10ms")
    sweep.add_argument("--jitter", default="0ms", help="extra delay, uniform in [0, J]")
    sweep.add_argument("--loss", default="0", help="loss per direction, e.g. 0,5%%")
    sweep.add_argument("--seed", type=int, default=0, help="seed of the link impairments")
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--jobs", type=int, default=2,
                       help="pairs flown at once in this process (default 2)")
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on a Dask cluster")
    where.add_argument("--dask-local", type=int, metavar="N",
                       help="start a Dask LocalCluster with N workers")
    where.add_argument("--inprocess", action="store_true",
                       help="fly the compiled in-process loop with the same seeded link "
                            "impairments and float32 wire: the lockstep numbers, much faster")
    add_vehicle_options(sweep)
    add_sensing_options(sweep)
    sweep.add_argument("--json", action="store_true", help="print one JSON object")
    sweep.add_argument("--plot", metavar="FILE", help="draw goodness and latency against delay")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")


def _gains(args: argparse.Namespace) -> list:
    """(name, gains) of ``--gains``, or the GA presets of ``--controllers``."""
    from tuning.analysis.latency_sweep import preset_gains

    if args.gains is not None:
        return parse_gain_list(args.gains)
    controllers = [c.strip() for c in (args.controllers or ",".join(CONTROLLERS)).split(",")
                   if c.strip()]
    unknown = sorted(set(controllers) - set(CONTROLLERS))
    if unknown or not controllers:
        raise ConfigError(f"--controllers: unknown {', '.join(unknown) or 'empty list'} "
                          f"(accepted: {', '.join(CONTROLLERS)})")
    if len(set(controllers)) != len(controllers):
        raise ConfigError(f"--controllers: a controller given twice in {args.controllers!r}")
    return preset_gains(controllers)


def dask_map(client) -> Callable:
    """A ``PointMap`` (``tuning.analysis.latency_sweep``) submitting each point as a task of
    the Dask ``client``; yields (index, result) as the tasks finish."""
    from distributed import as_completed

    def run(fn: Callable, calls: Sequence[tuple]):
        futures = [client.submit(fn, *args, pure=False) for args in calls]
        index = {future.key: i for i, future in enumerate(futures)}
        for future, result in as_completed(futures, with_results=True):
            yield index[future.key], result
    return run


def _executor(args: argparse.Namespace):
    """(Dask executor or None, its description) of ``--scheduler``/``--dask-local``/``--jobs``."""
    if args.inprocess:
        return None, "in-process"
    if args.scheduler is None and args.dask_local is None:
        if args.jobs < 1:
            raise ConfigError(f"--jobs must be >= 1, got {args.jobs}")
        return None, f"local, {args.jobs} pair{'s' if args.jobs > 1 else ''} at once"
    if args.dask_local is not None and args.dask_local < 1:
        raise ConfigError(f"--dask-local must be >= 1, got {args.dask_local}")
    from tuning.search.executors import DaskExecutor
    if args.dask_local is not None:
        executor = DaskExecutor(local_workers=args.dask_local)
    else:
        try:
            executor = DaskExecutor(scheduler=args.scheduler)
        except (OSError, TimeoutError) as exc:  # distributed's connection errors are OSErrors
            raise ConfigError(f"--scheduler {args.scheduler}: cannot connect ({exc})") from exc
    return executor, executor.description


def run(args: argparse.Namespace) -> int:
    """Run ``quadsitl latency-sweep``; returns the exit code."""
    from tqdm import tqdm

    from tuning.analysis import latency_sweep as ls

    try:
        delays, jitter = ls.parse_durations(args.delays), ls.parse_durations(args.jitter)[0]
        losses = ls.parse_fractions(args.loss)
    except (ValueError, IndexError) as exc:
        raise ConfigError(f"latency-sweep: {exc}") from exc
    if not delays or not losses:
        raise ConfigError("latency-sweep: --delays and --loss need at least one value each")
    if args.seed < 0:
        raise ConfigError(f"--seed must be >= 0, got {args.seed}")
    gains = _gains(args)
    scenario = load_scenario(args.scenario)
    airframe, model = load_airframe(args.airframe), load_model(args.model)
    sensing = sensing_of(args)
    executor, where = _executor(args)
    tqdm.monitor_interval = 0  # no monitor thread: pairs may be forked
    total = len(gains) * len(delays) * len(losses)
    try:
        with tqdm(total=total, disable=args.no_progress, unit="flight", desc=where,
                  file=sys.stderr, dynamic_ncols=True) as bar:
            points = ls.sweep(scenario, gains, delays, jitter, losses, airframe, model, args.seed,
                              args.jobs, on_point=lambda _point: bar.update(1),
                              map_points=dask_map(executor.client) if executor else None,
                              fork=executor is not None, inprocess=args.inprocess,
                              sensing=sensing)
    finally:
        if executor is not None:
            executor.close()
    if args.plot:
        ls.plot_sweep(points, args.plot)
    if args.json:
        print(json.dumps({**_as_json(scenario.name, jitter, args.seed, points),
                          **sensing_json(args)}))
    else:
        how = "in-process flights (the lockstep link model)" if args.inprocess else "lockstep flights"
        print(f"{scenario.name}: {how}, delay and jitter on both directions, "
              f"seed {args.seed}" + ("" if sensing.default else f"; {sensing.describe()}"))
        print(ls.format_sweep(points, jitter))
    return 0


def _as_json(scenario: str, jitter_s: float, seed: int, points: list) -> dict:
    """The ``--json`` object of a sweep."""
    from tuning.analysis.latency_sweep import largest_survived

    def finite(value: float) -> float | None:
        return value if np.isfinite(value) else None
    return {
        "scenario": scenario, "jitter_s": jitter_s, "seed": seed,
        "gains": list(dict.fromkeys(p.gains for p in points)),
        "points": [{"gains": p.gains, "controller": p.controller, "delay_s": p.delay_s,
                    "loss": p.loss, "loop_latency_p50_s": p.loop_latency_p50_s,
                    "diverged": p.diverged, "survived": p.survived, "J": finite(p.objective),
                    "goodness_pct": {a: finite(g) for a, g in p.goodness_pct.items()}}
                   for p in points],
        "largest_delay_survived_s": {name: {f"{loss:g}": d for loss, d in by_loss.items()}
                                     for name, by_loss in largest_survived(points).items()}}
