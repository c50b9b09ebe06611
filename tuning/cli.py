"""The ``quadsitl`` command: fly scenarios, tune gains, report against the paper, replay logs."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from autopilot.gains import CONTROLLERS, load_gains, preset_names
from link.config import ConfigError
from link.launch import LaunchError
from plant.airframe import DEFAULT_AIRFRAME, load_airframe
from tuning import tune_cli
from tuning.scenarios import load_scenario, scenario_names


PROCESSES = {"plant": "run the plant process (quadsitl plant --help)",
             "autopilot": "run the autopilot process (quadsitl autopilot --help)"}


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="quadsitl", description="ST-450 quadrotor SITL over MAVLink: plant and autopilot "
        "processes, the paper's scenarios and tables, telemetry logs, latency sweeps.")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, text in PROCESSES.items():
        sub.add_parser(name, help=text, add_help=False)

    fly = sub.add_parser("fly", help="fly a scenario (plant and autopilot processes over UDP)")
    fly.add_argument("scenario", help=f"built-in name ({', '.join(scenario_names())}) or YAML file")
    fly.add_argument("--controller", choices=CONTROLLERS,
                     help="inner-loop controller (default: the one of --gains, else pd)")
    fly.add_argument("--gains", help=f"preset ({', '.join(preset_names())}) or gain file; "
                                     "default CONTROLLER-ga")
    fly.add_argument("--airframe", default=str(DEFAULT_AIRFRAME), help="airframe YAML file")
    fly.add_argument("--actuator", choices=("esc", "ideal"), help="override the scenario's actuator")
    fly.add_argument("--seed", type=int, help="override the scenario's wind seed")
    mode = fly.add_mutually_exclusive_group()
    mode.add_argument("--inprocess", action="store_true",
                      help="fly in this process (no MAVLink), the compiled loop")
    mode.add_argument("--realtime", action="store_true",
                      help="plant and autopilot on the wall clock instead of lockstep")
    fly.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    fly.add_argument("--csv", metavar="FILE", help="write the flown time series as CSV")
    fly.add_argument("--plot", metavar="FILE", help="draw the flight (PNG, PDF, SVG)")

    report = sub.add_parser("report", help="compare with the paper's tables")
    report.add_argument("what", choices=("paper", "tuning"),
                        help="paper: fly the presets against Tables 6-9, 13, 14; tuning RUN_DIR: "
                             "a tuning run against Tables 6-12")
    report.add_argument("run_dir", nargs="?", metavar="RUN_DIR", help="tuning run directory")
    report.add_argument("--markdown", metavar="FILE", help="also write the report to FILE")
    report.add_argument("--airframe", default=str(DEFAULT_AIRFRAME))

    tune_cli.add_parser(sub)

    sweep = sub.add_parser("latency-sweep", help="metrics against link delay, per controller")
    sweep.add_argument("scenario", help="built-in name or scenario file")
    sweep.add_argument("--controllers", default="pd,smc,bsc", help="comma list (GA presets)")
    sweep.add_argument("--delays", default="0,2,5,10,20,40ms",
                       help="one-way delays applied to each direction, e.g. 0,2,5,10ms")
    sweep.add_argument("--jitter", default="0ms", help="extra delay, uniform in [0, J]")
    sweep.add_argument("--loss", default="0", help="loss per direction, e.g. 0,5%%")
    sweep.add_argument("--seed", type=int, default=0, help="seed of the link impairments")
    sweep.add_argument("--jobs", type=int, default=2, help="pairs flown at once")
    sweep.add_argument("--airframe", default=str(DEFAULT_AIRFRAME))
    sweep.add_argument("--json", action="store_true", help="print one JSON object")
    sweep.add_argument("--plot", metavar="FILE", help="draw goodness and latency against delay")

    replay = sub.add_parser("replay", help="open-loop replay of a motor log through the plant")
    replay.add_argument("input", help="CSV with t,w1..w4 (rad/s) or t,u1..u4 (normalized)")
    replay.add_argument("-o", "--output", required=True, help="output CSV of the flown state")
    replay.add_argument("--airframe", default=str(DEFAULT_AIRFRAME))

    log = sub.add_parser("log", help="ground-station-style telemetry logger: write a .tlog",
                         description="Listen for MAVLink on UDP, answer the sender with a GCS "
                         "heartbeat at 1 Hz, write every received packet to a .tlog; stops on "
                         "SIGINT/SIGTERM or after --duration-s and prints a summary.")
    log.add_argument("--connect", default="udp:127.0.0.1:14550",
                     help="udp:HOST:PORT or udpin:HOST:PORT (bind and answer the last sender; "
                          "port 0 picks a free one), or udpout:HOST:PORT (default %(default)s)")
    log.add_argument("-o", "--output", required=True, help="tlog file to write (truncated)")
    log.add_argument("--duration-s", type=float, metavar="S", help="stop after S seconds")

    plot = sub.add_parser("plot", help="draw the flown path and attitudes of a .tlog")
    plot.add_argument("tlog", help="telemetry log (.tlog)")
    plot.add_argument("-o", "--output", help="figure file (PNG, PDF, SVG); default TLOG.png")
    return parser


def _resolve_gains(controller: str | None, gains: str | None):
    name = gains or f"{controller or 'pd'}-ga"
    loaded = load_gains(name)
    if controller and loaded.controller != controller:
        raise ConfigError(f"--gains {name} holds {loaded.controller} gains, "
                          f"but --controller is {controller}")
    return name, loaded


def _fly(args: argparse.Namespace) -> int:
    import dataclasses

    from tuning.flight import simulate
    from tuning.scoring import score

    airframe = load_airframe(args.airframe)
    scenario = load_scenario(args.scenario)
    if args.actuator:
        scenario = dataclasses.replace(scenario, actuator=args.actuator)
    if args.seed is not None:
        scenario = dataclasses.replace(scenario, seed=args.seed)
    gains_name, gains = _resolve_gains(args.controller, args.gains)
    link = None
    if args.inprocess:
        # load the compiled kernels from numba's cache before the timed flight
        simulate(dataclasses.replace(scenario, duration_s=0.01), gains, airframe)
        log = simulate(scenario, gains, airframe, gains_name=gains_name)
    else:
        from tuning.sitl_flight import fly_over_link
        log, link = fly_over_link(scenario, gains_name, args.airframe, realtime=args.realtime)
    result = score(log)
    if args.csv:
        from tuning.export import write_flight_csv
        write_flight_csv(log, args.csv)
    if args.plot:
        from tuning.plots import plot_flight
        plot_flight(log, args.plot)
    if args.json:
        print(json.dumps({
            "scenario": scenario.name, "controller": gains.controller, "gains": gains_name,
            "duration_s": scenario.duration_s, "wall_s": log.wall_s,
            "J": result.objective.total, "J_loops": result.objective.per_loop,
            "u1_convention": result.u1_convention, "diverged": result.diverged,
            "metrics": {axis: m.as_dict() for axis, m in result.metrics.items()},
            **({"link": link} if link is not None else {})}))
    else:
        print(format_table(log, result, link))
    return 0


def format_table(log, result, link: dict | None = None) -> str:
    """Human-readable metrics table of a scored flight."""
    def cell(value, digits):
        return "-" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"

    s = log.scenario
    how = "in-process" if link is None else f"{link['mode']} over UDP"
    lines = [f"{s.name}: {log.controller} with {log.gains_name}, {how}, {s.duration_s:g} s "
             f"simulated in {log.wall_s:.3f} s ({s.duration_s / log.wall_s:.0f}x real time)"
             + ("  DIVERGED" if result.diverged else ""),
             f"{'axis':<6}{'rise_s':>9}{'overshoot_%':>13}{'settling_s':>12}{'ITAE':>11}"
             f"{'MSE':>11}{'NRMSE_%':>10}{'goodness_%':>12}"]
    for axis, m in result.metrics.items():
        lines.append(f"{axis:<6}{cell(m.rise_time_s, 3):>9}{cell(m.overshoot_pct, 2):>13}"
                     f"{cell(m.settling_time_s, 3):>12}{cell(m.itae, 4):>11}{cell(m.mse, 5):>11}"
                     f"{cell(m.nrmse_pct, 2):>10}{cell(m.goodness_pct, 2):>12}")
    loops = "  ".join(f"{k} {v:.3f}" for k, v in result.objective.per_loop.items())
    lines.append(f"J (eq. 56, U1 {result.u1_convention}): total {result.objective.total:.3f}  "
                 f"[{loops}]")
    if link is not None:
        lines.append(f"link: {link['ticks']} ticks, {link['sensor_messages']} sensor / "
                     f"{link['actuator_messages']} actuator messages, {link['resends']} resends; "
                     f"round trip p50 {link['round_trip_p50_s'] * 1e6:.0f} us, "
                     f"p99 {link['round_trip_p99_s'] * 1e6:.0f} us")
    return "\n".join(lines)


def _report(args: argparse.Namespace) -> int:
    if args.what == "tuning":
        from tuning.tuning_report import report_tuning
        if not args.run_dir:
            raise ConfigError("report tuning: give the RUN_DIR of a tuning run")
        try:
            text = report_tuning(args.run_dir) + "\n"
        except FileNotFoundError as exc:
            raise ConfigError(str(exc)) from None
    else:
        from tuning.report import paper_report
        text = paper_report(load_airframe(args.airframe))
    print(text, end="")
    if args.markdown:
        Path(args.markdown).write_text(text)
    return 0


def _latency_sweep(args: argparse.Namespace) -> int:
    from tuning import latency_sweep as ls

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
    points = ls.sweep(scenario, controllers, delays, jitter, losses, args.airframe, args.seed,
                      args.jobs)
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


def _replay(args: argparse.Namespace) -> int:
    from plant.replay import replay

    rows = replay(args.input, args.output, load_airframe(args.airframe))
    print(f"replayed {rows} samples of {args.input} -> {args.output}")
    return 0


def _log(args: argparse.Namespace) -> int:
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


def _plot(args: argparse.Namespace) -> int:
    from tuning.log_plots import NoPositionError, plot_tlog

    try:
        out = plot_tlog(args.tlog, args.output)
    except (NoPositionError, FileNotFoundError) as exc:
        print(f"quadsitl: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``quadsitl`` with ``argv`` (default: the command line); returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in PROCESSES:  # the long-running processes keep their own parsers
        module = importlib.import_module(f"{argv[0]}.__main__")
        return module.main(argv[1:])
    args = _parser().parse_args(argv)
    handlers = {"fly": _fly, "report": _report, "replay": _replay, "log": _log, "plot": _plot,
                "latency-sweep": _latency_sweep, "tune": tune_cli.run}
    try:
        return handlers[args.command](args)
    except (ConfigError, LaunchError) as exc:
        print(f"quadsitl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
