"""``quadsitl report paper|tuning|vehicle``: our figures beside the paper's tables."""

from __future__ import annotations

import argparse
from pathlib import Path

from autopilot.model import load_model
from link.config import ConfigError
from plant.airframe import load_airframe
from tuning.cli.options import add_sensing_options, add_vehicle_options, sensing_of


def add_parser(sub) -> None:
    """Add ``report`` and its options to ``quadsitl``'s subparsers."""
    report = sub.add_parser("report", help="compare with the paper's tables")
    report.add_argument("what", choices=("paper", "tuning", "vehicle"),
                        help="paper: fly the presets against Tables 6-9, 13, 14; tuning RUN_DIR: "
                             "a tuning run against Tables 6-12; vehicle: the benchmark of the "
                             "physical-vehicle presets on the ESC vehicle")
    report.add_argument("run_dir", nargs="?", metavar="RUN_DIR", help="tuning run directory")
    report.add_argument("--markdown", metavar="FILE", help="also write the report to FILE")
    report.add_argument("--study", metavar="DIR",
                        help="vehicle: the study's run directory (bench/vehicle_study.py --out) "
                             "for the tuning statistics")
    report.add_argument("--plots", metavar="DIR",
                        help="vehicle: write the plots (PNG) here, linked from the report")
    add_vehicle_options(report)
    add_sensing_options(report, title="sensors and estimation (report vehicle only; its "
                                      "section on the filter flies its own)")


def run(args: argparse.Namespace) -> int:
    """Run ``quadsitl report``; returns the exit code."""
    sensing = sensing_of(args)
    if args.what != "vehicle" and not sensing.default:
        raise ConfigError(f"report {args.what}: --sensors, --sensor-seed, --estimator and --ekf "
                          "apply to report vehicle only")
    if args.what == "tuning":
        from tuning.analysis.tuning_report import report_tuning
        if not args.run_dir:
            raise ConfigError("report tuning: give the RUN_DIR of a tuning run")
        try:
            text = report_tuning(args.run_dir) + "\n"
        except FileNotFoundError as exc:
            raise ConfigError(str(exc)) from None
    elif args.what == "vehicle":
        from tuning.analysis.vehicle_report import vehicle_report
        text = vehicle_report(load_airframe(args.airframe), load_model(args.model), args.study,
                              args.plots, sensing=sensing) + "\n"
    else:
        from tuning.analysis.paper_report import paper_report
        text = paper_report(load_airframe(args.airframe), load_model(args.model))
    print(text, end="")
    if args.markdown:
        Path(args.markdown).write_text(text)
    return 0
