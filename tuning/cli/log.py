"""``quadsitl log``: a ground-station-style telemetry logger writing a .tlog."""

from __future__ import annotations

import argparse
import sys


def add_parser(sub) -> None:
    """Add ``log`` and its options to ``quadsitl``'s subparsers."""
    log = sub.add_parser("log", help="ground-station-style telemetry logger: write a .tlog",
                         description="Listen for MAVLink on UDP, answer the sender with a GCS "
                         "heartbeat at 1 Hz, write every received packet to a .tlog; stops on "
                         "SIGINT/SIGTERM or after --duration-s and prints a summary.")
    log.add_argument("--connect", default="udp:127.0.0.1:14550",
                     help="udp:HOST:PORT or udpin:HOST:PORT (bind and answer the last sender; "
                          "port 0 picks a free one), or udpout:HOST:PORT (default %(default)s)")
    log.add_argument("-o", "--output", required=True, help="tlog file to write (truncated)")
    log.add_argument("--duration-s", type=float, metavar="S", help="stop after S seconds")


def run(args: argparse.Namespace) -> int:
    """Run ``quadsitl log``; returns the exit code."""
    from link.logger import run_logger

    def ready(address) -> None:
        print(f"quadsitl log: listening on {address[0]}:{address[1]}, writing {args.output}",
              file=sys.stderr, flush=True)

    try:
        summary = run_logger(args.connect, args.output, duration_s=args.duration_s,
                             handle_signals=True, on_ready=ready)
    except (ValueError, OSError) as exc:
        print(f"quadsitl: error: log {args.connect}: {exc}", file=sys.stderr)
        return 2
    print(summary.line(), flush=True)
    return 0
