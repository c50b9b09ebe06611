"""``quadsitl replay INPUT.csv``: open-loop replay of a motor log through the plant."""

from __future__ import annotations

import argparse

from plant.airframe import load_airframe
from tuning.cli.options import add_vehicle_options


def add_parser(sub) -> None:
    """Add ``replay`` and its options to ``quadsitl``'s subparsers."""
    replay = sub.add_parser("replay", help="open-loop replay of a motor log through the plant")
    replay.add_argument("input", help="CSV with t,w1..w4 (rad/s) or t,u1..u4 (normalized)")
    replay.add_argument("-o", "--output", required=True, help="output CSV of the flown state")
    add_vehicle_options(replay, model=False)


def run(args: argparse.Namespace) -> int:
    """Run ``quadsitl replay``; returns the exit code."""
    from plant.replay import replay

    rows = replay(args.input, args.output, load_airframe(args.airframe))
    print(f"replayed {rows} samples of {args.input} -> {args.output}")
    return 0
