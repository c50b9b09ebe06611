"""``quadsitl latency-sweep SCENARIO``: metrics against link delay, per controller."""

from __future__ import annotations

import argparse
import json

import numpy as np

from autopilot.control.gains import CONTROLLERS
from autopilot.model import DEFAULT_MODEL, load_model
from link.config import ConfigError
from plant.airframe import DEFAULT_AIRFRAME, load_airframe
from tuning.scenarios import load_scenario


def add_parser(sub) -> None:
    """Add ``latency-sweep`` and its options to ``quadsitl``'s subparsers."""
    sweep = sub.add_parser("latency-sweep", help="metrics against link delay, per controller")
    sweep.add_argument("scenario", help="built-in name or scenario file")
    sweep.add_argument("--controllers", default="pd,smc,bsc", help="comma list (GA presets)")
    sweep.add_argument("--delays", default="0,2,5,10,20,40ms",
                       help="one-way delays applied to each direction, e.g. 0,2,5,10ms")
    sweep.add_argument("--jitter", default="0ms", help="extra delay, uniform in [0, J]")
    sweep.add_argument("--loss", default="0", help="loss per direction, e.g. 0,5%%")
    sweep.add_argument("--seed", type=int, default=0, help="seed of the link impairments")
    sweep.add_argument("--jobs", type=int, default=2, help="pairs flown at once")
    sweep.add_argument("--airframe", default=str(DEFAULT_AIRFRAME), help="airframe YAML file")
    sweep.add_argument("--model", default=str(DEFAULT_MODEL), metavar="FILE",
                       help="vehicle model the autopilot designs against (default: st450)")
    sweep.add_argument("--json", action="store_true", help="print one JSON object")
    sweep.add_argument("--plot", metavar="FILE", help="draw goodness and latency against delay")


def run(args: argparse.Namespace) -> int:
    """Run ``quadsitl latency-sweep``; returns the exit code."""
    from tuning.analysis import latency_sweep as ls

    try:
        delays, jitter = ls.parse_durations(args.delays), ls.parse_durations(args.jitter)[0]
        losses = ls.parse_fractions(args.loss)
    except (ValueError, IndexError) as exc:
        raise ConfigError(f"latency-sweep: {exc}") from exc
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    unknown = sorted(set(controllers) - set(CONTROLLERS))
    if unknown:
        raise ConfigError(f"--controllers: unknown {', '.join(unknown)} "
                          f"(accepted: {', '.join(CONTROLLERS)})")
    scenario = load_scenario(args.scenario)
    points = ls.sweep(scenario, controllers, delays, jitter, losses, load_airframe(args.airframe),
                      load_model(args.model), args.seed, args.jobs)
    if args.plot:
        ls.plot_sweep(points, args.plot)
    if args.json:
        best = ls.largest_survived(points)
        print(json.dumps({
            "scenario": scenario.name, "jitter_s": jitter, "seed": args.seed,
            "points": [{"controller": p.controller, "delay_s": p.delay_s, "loss": p.loss,
                        "loop_latency_p50_s": p.loop_latency_p50_s, "diverged": p.diverged,
                        "survived": p.survived, "J": p.objective if np.isfinite(p.objective) else None,
                        "goodness_pct": {a: (g if np.isfinite(g) else None)
                                         for a, g in p.goodness_pct.items()}} for p in points],
            "largest_delay_survived_s": {c: {f"{loss:g}": d for loss, d in v.items()}
                                         for c, v in best.items()}}))
    else:
        print(f"{scenario.name}: lockstep flights, delay and jitter on both directions, "
              f"seed {args.seed}")
        print(ls.format_sweep(points, jitter))
    return 0
