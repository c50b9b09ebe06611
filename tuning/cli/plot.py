"""``quadsitl plot FLIGHT.tlog``: draw the flown path and attitudes of a telemetry log."""

from __future__ import annotations

import argparse
import sys


def add_parser(sub) -> None:
    """Add ``plot`` and its options to ``quadsitl``'s subparsers."""
    plot = sub.add_parser("plot", help="draw the flown path and attitudes of a .tlog")
    plot.add_argument("tlog", help="telemetry log (.tlog)")
    plot.add_argument("-o", "--output", help="figure file (PNG, PDF, SVG); default TLOG.png")


def run(args: argparse.Namespace) -> int:
    """Run ``quadsitl plot``; returns the exit code."""
    from tuning.analysis.log_plots import NoPositionError, plot_tlog

    try:
        out = plot_tlog(args.tlog, args.output)
    except (NoPositionError, FileNotFoundError) as exc:
        print(f"quadsitl: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0
