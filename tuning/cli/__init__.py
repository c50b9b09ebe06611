"""The ``quadsitl`` command: one module per subcommand, each with ``add_parser`` and ``run``.

The CLI is the top of the import graph: it may import everything below it (``tuning.search``,
``tuning.analysis``, ``tuning.flights``, ``tuning.scenarios``, ``autopilot``, ``plant``,
``link``) and nothing imports it. ``quadsitl plant`` and ``quadsitl autopilot`` hand their
arguments to the two processes' own parsers (``python -m plant``, ``python -m autopilot``).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from typing import Sequence

from link.config import ConfigError
from link.launch import LaunchError
from tuning.cli import fly, latency_sweep, log, plot, replay, report, robustness, sitl, tune

PROCESSES = {"plant": "run the plant process (quadsitl plant --help)",
             "autopilot": "run the autopilot process (quadsitl autopilot --help)"}
COMMANDS = {"sitl": sitl, "fly": fly, "report": report, "tune": tune, "latency-sweep": latency_sweep,
            "robustness": robustness, "replay": replay, "log": log, "plot": plot}


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="quadsitl", description="ST-450 quadrotor SITL over MAVLink: plant and autopilot "
        "processes, the paper's scenarios and tables, telemetry logs, latency sweeps.")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, text in PROCESSES.items():
        sub.add_parser(name, help=text, add_help=False)
    for module in COMMANDS.values():
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``quadsitl`` with ``argv`` (default: the command line); returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in PROCESSES:  # the long-running processes keep their own parsers
        module = importlib.import_module(f"{argv[0]}.__main__")
        return module.main(argv[1:])
    args = _parser().parse_args(argv)
    try:
        return COMMANDS[args.command].run(args)
    except (ConfigError, LaunchError) as exc:
        print(f"quadsitl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # the reader went away (``quadsitl fly ... | head``): end quietly, as Unix tools do;
        # stdout goes to /dev/null so that the flush at exit cannot complain either
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, what a shell reports for a tool ended by a closed pipe
