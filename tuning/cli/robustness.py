"""``quadsitl robustness SCENARIO``: each set of gains flown with a wrong mass and inertia belief.

The plant flies the true airframe (``--airframe``); the autopilot believes ``--model`` with its
mass scaled by (1 + m) for each m of ``--mass`` and its inertias by (1 + i) for each i of
``--inertia``. The computation is ``tuning.analysis.robustness``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re

from autopilot.control.gains import CONTROLLERS, default_preset
from autopilot.model import load_model
from link.config import ConfigError
from plant.airframe import load_airframe
from tuning.cli.fly import parse_gain_list
from tuning.cli.options import add_sensing_options, add_vehicle_options, sensing_json, sensing_of
from tuning.scenarios import load_scenario, scenario_names

DEFAULT_GAINS = ",".join(default_preset(c) for c in CONTROLLERS)
DEFAULT_ERRORS = "-30%,0,+30%"


def add_parser(sub) -> None:
    """Add ``robustness`` and its options to ``quadsitl``'s subparsers."""
    robust = sub.add_parser(
        "robustness", help="gains flown with a wrong mass and inertia in the autopilot's model",
        description="Fly each set of gains with the autopilot's vehicle model scaled against "
        "the plant's truth: mass by (1 + m), each inertia by (1 + i), every combination.")
    # "-30%,0,+30%" starts with '-': let this parser take it as a value, as it does "-3"
    robust._negative_number_matcher = re.compile(r"^-[\d.]")
    robust.add_argument("scenario", help=f"built-in name ({', '.join(scenario_names())}) or "
                                         "YAML file")
    robust.add_argument("--gains", default=DEFAULT_GAINS, metavar="A,B,C",
                        help=f"comma list of presets or gain files (default {DEFAULT_GAINS})")
    shown = DEFAULT_ERRORS.replace("%", "%%")  # help strings are %-formatted
    robust.add_argument("--mass", default=DEFAULT_ERRORS, metavar="M,...",
                        help=f"errors of the believed mass, %% or fractions, each > -100 %% "
                             f"(default {shown})")
    robust.add_argument("--inertia", default=DEFAULT_ERRORS, metavar="I,...",
                        help=f"errors of the believed inertias (all three), %% or fractions, "
                             f"each > -100 %% (default {shown})")
    add_vehicle_options(robust)  # the errors scale --model; the plant flies --airframe
    add_sensing_options(robust)
    robust.add_argument("--seed", type=int, help="override the scenario's wind seed")
    mode = robust.add_mutually_exclusive_group()
    mode.add_argument("--inprocess", action="store_true",
                      help="fly in this process, the compiled loop (the default)")
    mode.add_argument("--lockstep", action="store_true",
                      help="fly each point as a lockstep plant-autopilot pair over UDP")
    robust.add_argument("--jobs", type=int, default=2,
                        help="with --lockstep, pairs flown at once (default 2)")
    robust.add_argument("--png", metavar="FILE",
                        help="also draw the grid as a heat map of the worst axis's goodness")
    robust.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    """Run ``quadsitl robustness``; returns the exit code."""
    from tuning.analysis import robustness as rb

    try:
        masses = rb.parse_errors(args.mass, "--mass")
        inertias = rb.parse_errors(args.inertia, "--inertia")
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc
    if args.jobs < 1:
        raise ConfigError(f"--jobs must be >= 1, got {args.jobs}")
    gains = parse_gain_list(args.gains)
    scenario = load_scenario(args.scenario)
    if args.seed is not None:
        if args.seed < 0:
            raise ConfigError(f"--seed must be >= 0, got {args.seed}")
        scenario = dataclasses.replace(scenario, seed=args.seed)
    airframe, model = load_airframe(args.airframe), load_model(args.model)
    sensing = sensing_of(args)
    points = rb.robustness(scenario, gains, airframe, model, masses, inertias,
                           lockstep=args.lockstep, jobs=args.jobs, sensing=sensing)
    how = "lockstep over UDP" if args.lockstep else "in-process"
    if args.png:
        rb.heatmap(points, args.png, f"{scenario.name} (seed {scenario.seed}), {how}")
    if args.json:
        print(json.dumps({"scenario": scenario.name, "seed": scenario.seed, "model": model.name,
                          "airframe": args.airframe, "mode": "lockstep" if args.lockstep
                          else "inprocess", **sensing_json(args),
                          "points": rb.as_records(points)}))
    else:
        print(f"{scenario.name} (seed {scenario.seed}), {how}: the autopilot's model "
              f"{model.name!r} with mass x (1 + mass_%) and inertias x (1 + inertia_%), "
              "the plant the true airframe" + ("" if sensing.default
                                               else f"; {sensing.describe()}"))
        print(rb.format_robustness(points))
    return 0
