"""``quadsitl fly SCENARIO``: fly a scenario and print its metrics."""

from __future__ import annotations

import argparse
import dataclasses
import json

import numpy as np

from autopilot.control.gains import CONTROLLERS, default_preset, load_gains, preset_names
from autopilot.model import DEFAULT_MODEL, load_model
from link.config import ConfigError
from plant.airframe import DEFAULT_AIRFRAME, load_airframe
from tuning.analysis.scoring import FlightScore, score
from tuning.flights.log import FlightLog
from tuning.flights.setup import FlightSetup
from tuning.scenarios import load_scenario, scenario_names


def add_parser(sub) -> None:
    """Add ``fly`` and its options to ``quadsitl``'s subparsers."""
    fly = sub.add_parser("fly", help="fly a scenario (plant and autopilot processes over UDP)")
    fly.add_argument("scenario", help=f"built-in name ({', '.join(scenario_names())}) or YAML file")
    fly.add_argument("--controller", choices=CONTROLLERS,
                     help="inner-loop controller (default: the one of --gains, else pd)")
    fly.add_argument("--gains", help=f"preset ({', '.join(preset_names())}) or gain file; "
                                     "default CONTROLLER-ga")
    fly.add_argument("--airframe", default=str(DEFAULT_AIRFRAME),
                     help="airframe YAML file of the vehicle the plant simulates")
    fly.add_argument("--model", default=str(DEFAULT_MODEL), metavar="FILE",
                     help="vehicle model the autopilot designs against (default: st450, equal "
                          "to the airframe; another file flies with a model mismatch)")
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


def resolve_gains(controller: str | None, gains: str | None):
    """(name, gains) of ``--gains`` (default: the controller's default preset), checked against
    ``--controller``."""
    name = gains or default_preset(controller)
    loaded = load_gains(name)
    if controller and loaded.controller != controller:
        raise ConfigError(f"--gains {name} holds {loaded.controller} gains, "
                          f"but --controller is {controller}")
    return name, loaded


def run(args: argparse.Namespace) -> int:
    """Run ``quadsitl fly``; returns the exit code."""
    from tuning.flights.inprocess import simulate

    scenario = load_scenario(args.scenario)
    if args.actuator:
        scenario = dataclasses.replace(scenario, actuator=args.actuator)
    if args.seed is not None:
        scenario = dataclasses.replace(scenario, seed=args.seed)
    gains_name, gains = resolve_gains(args.controller, args.gains)
    model = load_model(args.model)
    setup = FlightSetup(scenario, gains, load_airframe(args.airframe), model, gains_name=gains_name)
    link = None
    if args.inprocess:
        # load the compiled kernels from numba's cache before the timed flight
        simulate(dataclasses.replace(setup, scenario=dataclasses.replace(scenario, duration_s=0.01)))
        log = simulate(setup)
    else:
        from tuning.flights.pairs import fly_over_link
        log, link = fly_over_link(setup, realtime=args.realtime)
    result = score(log)
    if args.csv:
        from tuning.analysis.export import write_flight_csv
        write_flight_csv(log, args.csv)
    if args.plot:
        from tuning.analysis.plots import plot_flight
        plot_flight(log, args.plot)
    if args.json:
        print(json.dumps({
            "scenario": scenario.name, "controller": gains.controller, "gains": gains_name,
            "model": model.name,
            "duration_s": scenario.duration_s, "wall_s": log.wall_s,
            "J": result.objective.total, "J_loops": result.objective.per_loop,
            "u1_convention": result.u1_convention, "diverged": result.diverged,
            "metrics": {axis: m.as_dict() for axis, m in result.metrics.items()},
            **({"link": link} if link is not None else {})}))
    else:
        mismatch = load_model() != model
        print(format_table(log, result, link, model.name if mismatch else None))
    return 0


def format_table(log: FlightLog, result: FlightScore, link: dict | None = None,
                 model: str | None = None) -> str:
    """Human-readable metrics table of a scored flight; ``model`` names an autopilot model
    other than the default one."""
    def cell(value, digits):
        return "-" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"

    s = log.scenario
    how = "in-process" if link is None else f"{link['mode']} over UDP"
    believes = f", autopilot model {model!r}" if model else ""
    lines = [f"{s.name}: {log.controller} with {log.gains_name}{believes}, {how}, {s.duration_s:g} s "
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
