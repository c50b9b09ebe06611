"""``quadsitl fly SCENARIO``: fly a scenario and print its metrics.

Also the flags every flying command shares: the link impairments (``add_link_arguments``,
the plant's own flags plus ``--link DELAY[,JITTER[,LOSS]]``) and the gains (``resolve_gains``,
``parse_gain_list`` for the commands that fly a list of them).
"""

from __future__ import annotations

import argparse
import dataclasses
import json

import numpy as np

from autopilot.control.gains import CONTROLLERS, Gains, default_preset, load_gains, preset_names
from autopilot.model import load_model
from link.config import ConfigError, build
from link.shaping import Impairment
from plant.airframe import load_airframe
from tuning.analysis.estimation import estimation_errors
from tuning.analysis.scoring import FlightScore, score
from tuning.cli.options import add_sensing_options, add_vehicle_options, with_sensing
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
                                     "default CONTROLLER-ga, on the esc actuator the "
                                     "controller's tuned vehicle preset (pd-esc-pso ...)")
    add_vehicle_options(fly)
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
    add_link_arguments(fly)
    add_sensing_options(fly, failures=True)


LINK_SIDES = ("sensor", "actuator")
_LINK_FIELDS = (("delay_s", "delay, s"), ("jitter_s", "extra delay, uniform in [0, J] s"),
                ("loss", "loss probability, 0..1"))


def add_link_arguments(parser: argparse.ArgumentParser) -> None:
    """The plant's link impairment flags (as ``python -m plant``) and the ``--link`` shorthand."""
    group = parser.add_argument_group(
        "link impairments", "delay, jitter and loss at the plant's edge (the flags of python -m "
        "plant); a per-direction flag overrides --link for its direction")
    group.add_argument("--link", metavar="DELAY[,JITTER[,LOSS]]",
                       help="both directions at once, e.g. 10ms,1ms,5%% (units as --delays of "
                            "latency-sweep; loss in %% or as a fraction)")
    for side in LINK_SIDES:
        for name, text in _LINK_FIELDS:
            group.add_argument(f"--{side}-{name.replace('_', '-')}", type=float,
                               dest=f"{side}_{name}", help=f"{side}-direction {text}")
    group.add_argument("--link-seed", type=int, help="seed of the link impairments (default 0)")


def parse_link(text: str) -> Impairment:
    """``DELAY[,JITTER[,LOSS]]`` (``10ms,1ms,5%``) as one direction's ``Impairment``."""
    from tuning.analysis.latency_sweep import parse_durations, parse_fractions

    form = "expected DELAY[,JITTER[,LOSS]], e.g. 10ms,1ms,5%"
    items = [t.strip() for t in text.split(",")]
    if not 1 <= len(items) <= 3 or not all(items):
        raise ConfigError(f"--link: {form}; got {text!r}")
    try:
        durations = parse_durations(",".join(items[:2]))
        loss = parse_fractions(items[2])[0] if len(items) == 3 else 0.0
    except ValueError as exc:
        raise ConfigError(f"--link: {exc} ({form})") from exc
    values = dict(zip(("delay_s", "jitter_s"), durations), loss=loss)
    return build(Impairment, values, source="--link")


def link_conditions(args: argparse.Namespace) -> tuple[Impairment, Impairment, int] | None:
    """(sensor, actuator, seed) of the link flags, or None when none is given."""
    flags = [getattr(args, f"{side}_{name}") for side in LINK_SIDES for name, _ in _LINK_FIELDS]
    if args.link is None and args.link_seed is None and all(v is None for v in flags):
        return None
    both = parse_link(args.link) if args.link is not None else Impairment()
    sides = []
    for side in LINK_SIDES:
        values = dataclasses.asdict(both)
        values.update({name: getattr(args, f"{side}_{name}") for name, _ in _LINK_FIELDS
                       if getattr(args, f"{side}_{name}") is not None})
        sides.append(build(Impairment, values, source=f"--{side}-*"))
    seed = 0 if args.link_seed is None else args.link_seed
    if seed < 0:
        raise ConfigError(f"--link-seed must be >= 0, got {seed}")
    return sides[0], sides[1], seed


def describe_link(conditions: tuple[Impairment, Impairment, int]) -> str:
    """The link conditions in words, e.g. ``link each way: delay 10 ms, jitter 1 ms, loss 5 %``."""
    def side(imp: Impairment) -> str:
        return (f"delay {imp.delay_s * 1e3:g} ms, jitter {imp.jitter_s * 1e3:g} ms, "
                f"loss {imp.loss * 100:g} %")
    sensor, actuator, seed = conditions
    if sensor == actuator:
        return f"link each way: {side(sensor)} (seed {seed})"
    return f"link sensor: {side(sensor)}; actuator: {side(actuator)} (seed {seed})"


def resolve_gains(controller: str | None, gains: str | None, actuator: str = "ideal"):
    """(name, gains) of ``--gains`` (default: the controller's default preset for the
    scenario's ``actuator``: the paper's on the ideal one, the tuned vehicle preset on the ESCs),
    checked against ``--controller``."""
    name = gains or default_preset(controller, actuator)
    loaded = load_gains(name)
    if controller and loaded.controller != controller:
        raise ConfigError(f"--gains {name} holds {loaded.controller} gains, "
                          f"but --controller is {controller}")
    return name, loaded


def parse_gain_list(text: str, flag: str = "--gains") -> list[tuple[str, Gains]]:
    """(name, gains) of each preset or gain file of a comma list, in its order; errors name
    ``flag``."""
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise ConfigError(f"{flag}: give at least one preset ({', '.join(preset_names())}) "
                          "or gain file")
    twice = sorted({name for name in names if names.count(name) > 1})
    if twice:
        raise ConfigError(f"{flag}: {', '.join(twice)} given twice")
    out = []
    for name in names:
        try:
            out.append((name, load_gains(name)))
        except ConfigError as exc:
            raise ConfigError(f"{flag}: {exc}") from exc
    return out


def run(args: argparse.Namespace) -> int:
    """Run ``quadsitl fly``; returns the exit code."""
    from tuning.flights.inprocess import simulate

    scenario = load_scenario(args.scenario)
    if args.actuator:
        scenario = dataclasses.replace(scenario, actuator=args.actuator)
    if args.seed is not None:
        scenario = dataclasses.replace(scenario, seed=args.seed)
    gains_name, gains = resolve_gains(args.controller, args.gains, scenario.actuator)
    model = load_model(args.model)
    conditions = link_conditions(args)
    setup = with_sensing(FlightSetup(scenario, gains, load_airframe(args.airframe), model,
                                     gains_name=gains_name), args)
    if conditions is not None:
        setup = dataclasses.replace(setup, sensor_link=conditions[0],
                                    actuator_link=conditions[1], link_seed=conditions[2])
    link = None
    if args.inprocess:
        # with link impairments the wire's float32 too, so the flight is the lockstep pair's
        wire = not (setup.sensor_link.perfect and setup.actuator_link.perfect)
        short = dataclasses.replace(setup, scenario=dataclasses.replace(scenario, duration_s=0.01))
        simulate(short, wire_float32=wire)  # load the compiled kernels before the timed flight
        log = simulate(setup, wire_float32=wire)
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
            **({"link_conditions": {
                "sensor": dataclasses.asdict(conditions[0]),
                "actuator": dataclasses.asdict(conditions[1]), "seed": conditions[2]}}
               if conditions is not None else {}),
            **({"link": link} if link is not None else {}),
            **({"estimation": {"sensors": setup.sensors.name, "sensor_seed": setup.sensor_seed,
                               **estimation_errors(log).as_dict()}}
               if log.estimate is not None else {})}))
    else:
        mismatch = load_model() != model
        print(format_table(log, result, link, model.name if mismatch else None,
                           describe_link(conditions) if conditions is not None else None))
        if log.estimate is not None:
            e = estimation_errors(log)
            print(f"estimate ({setup.sensors.name} sensors, seed {setup.sensor_seed}) against the "
                  f"truth after {e.after_s:g} s, RMS: position {e.horizontal_m:.3f} m horizontal, "
                  f"{e.vertical_m:.3f} m vertical; velocity {e.velocity_m_s:.3f} m/s; "
                  f"tilt {e.tilt_deg:.2f} deg; yaw {e.yaw_deg:.2f} deg")
    return 0


def format_table(log: FlightLog, result: FlightScore, link: dict | None = None,
                 model: str | None = None, conditions: str | None = None) -> str:
    """Human-readable metrics table of a scored flight; ``model`` names an autopilot model
    other than the default one, ``conditions`` the link impairments (``describe_link``)."""
    def cell(value, digits, width):
        """``value`` in fixed point, or in scientific notation where that would not leave a
        space in its column of ``width`` (a diverged flight's errors run to millions)."""
        if value is None or not np.isfinite(value):
            return "-"
        text = f"{value:.{digits}f}"
        return text if len(text) < width else f"{value:.3g}"

    s = log.scenario
    how = "in-process" if link is None else f"{link['mode']} over UDP"
    if log.estimate is not None:
        how = f"on its estimate, {how}"
    believes = f", autopilot model {model!r}" if model else ""
    how += f", {conditions}" if conditions else ""
    lines = [f"{s.name}: {log.controller} with {log.gains_name}{believes}, {how}, {s.duration_s:g} s "
             f"simulated in {log.wall_s:.3f} s ({s.duration_s / log.wall_s:.0f}x real time)"
             + ("  DIVERGED" if result.diverged else ""),
             f"{'axis':<6}{'rise_s':>9}{'overshoot_%':>13}{'settling_s':>12}{'ITAE':>11}"
             f"{'MSE':>11}{'NRMSE_%':>10}{'goodness_%':>12}"]
    for axis, m in result.metrics.items():
        lines.append(f"{axis:<6}{cell(m.rise_time_s, 3, 9):>9}{cell(m.overshoot_pct, 2, 13):>13}"
                     f"{cell(m.settling_time_s, 3, 12):>12}{cell(m.itae, 4, 11):>11}"
                     f"{cell(m.mse, 5, 11):>11}{cell(m.nrmse_pct, 2, 10):>10}"
                     f"{cell(m.goodness_pct, 2, 12):>12}")
    loops = "  ".join(f"{k} {v:.3f}" for k, v in result.objective.per_loop.items())
    lines.append(f"J (eq. 56, U1 {result.u1_convention}): total {result.objective.total:.3f}  "
                 f"[{loops}]")
    if link is not None:
        lines.append(f"link: {link['ticks']} ticks, {link['sensor_messages']} sensor / "
                     f"{link['actuator_messages']} actuator messages, {link['resends']} resends; "
                     f"round trip p50 {link['round_trip_p50_s'] * 1e6:.0f} us, "
                     f"p99 {link['round_trip_p99_s'] * 1e6:.0f} us")
        if conditions and "loop_latency_p50_s" in link:
            lines.append(f"impaired: {link['sensor_lost']} sensor / {link['actuator_lost']} "
                         f"actuator messages lost; loop latency p50 "
                         f"{link['loop_latency_p50_s'] * 1e3:.1f} ms, "
                         f"p99 {link['loop_latency_p99_s'] * 1e3:.1f} ms")
    return "\n".join(lines)
