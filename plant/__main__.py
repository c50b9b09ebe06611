"""``python -m plant`` (also ``quadsitl plant``): the plant process on a UDP port."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Sequence

from link.config import ConfigError, build
from link.geo import Home, home_argument
from link.mavlink import FIRST_SENDER, UdpEndpoint
from link.process import die_with_launcher, install_stop_handlers, positive_seconds
from link.shaping import Impairment
from link.readiness import announce
from plant.airframe import DEFAULT_AIRFRAME, load_airframe
from plant.held_clock import HeldClock, clock_fds
from plant.sensors.profile import load_sensors, sensor_names
from plant.sitl import PlantConfig, PlantProcess
from plant.wind import WindParams

BASE_PORT = 4560


def _triple(text: str) -> tuple[float, float, float]:
    values = tuple(float(v) for v in text.split(","))
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"expected three comma-separated numbers, got {text!r}")
    return values


def _clock_fds(text: str) -> tuple[int, int]:
    try:
        return clock_fds(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def parser() -> argparse.ArgumentParser:
    """The command-line parser of the plant process."""
    p = argparse.ArgumentParser(prog="quadsitl plant", description=(
        "Simulate the ST-450 and serve it over MAVLink (HIL_SENSOR, ODOMETRY, HIL_GPS out; "
        "HIL_ACTUATOR_CONTROLS in). Starts when the autopilot first speaks."))
    p.add_argument("--airframe", default=str(DEFAULT_AIRFRAME), help="airframe YAML file")
    p.add_argument("--bind", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, help=f"UDP port (default {BASE_PORT} + instance; 0 = any free)")
    p.add_argument("--instance", type=int, default=0, help="instance number, offsets the port")
    p.add_argument("--rate-hz", type=float, default=500.0, help="control (sensor) rate, Hz")
    p.add_argument("--physics-rate-hz", type=float, default=1000.0, help="physics rate, Hz")
    p.add_argument("--actuator", choices=("esc", "ideal"), default="esc")
    p.add_argument("--start-ned", type=_triple, default=(0.0, 0.0, 0.0), metavar="N,E,D",
                   help="start position, NED m")
    p.add_argument("--hover", action="store_true", help="start hovering (rotors at trim) in the air")
    p.add_argument("--no-ground", action="store_true", help="no ground plane at z = 0")
    p.add_argument("--wind", type=json.loads, default={}, metavar="JSON",
                   help='wind parameters, e.g. \'{"gust_force_std_n": 0.5}\'')
    p.add_argument("--seed", type=int, default=0, help="wind seed")
    p.add_argument("--home", type=home_argument, default=Home(), metavar="LAT,LON,ALT",
                   help="geodetic origin of the NED frame (HIL_GPS, barometer): degrees, degrees, "
                        "m AMSL (default PX4's Zurich)")
    p.add_argument("--sensors", default="ideal", metavar="PROFILE|FILE",
                   help=f"sensor profile: {', '.join(sensor_names())} or a file (default ideal: "
                        "no noise, no delay)")
    p.add_argument("--sensor-seed", type=int, default=0,
                   help="seed of the sensor errors (independent of the wind and link seeds)")
    p.add_argument("--battery", choices=("ideal", "pack"), default="ideal",
                   help="ideal (default): the paper's supply; pack: the airframe's battery "
                        "drains, its voltage sags and limits the rotors (plant.power)")
    p.add_argument("--battery-start-pct", type=float, default=100.0, metavar="PCT",
                   help="the pack's charge at the start, 0..100 %% (default 100)")
    p.add_argument("--duration-s", type=float, help="stop after this much simulated time")
    p.add_argument("--realtime", action="store_true", help="run on the wall clock, not lockstep")
    p.add_argument("--pace", type=float, metavar="FACTOR",
                   help="lockstep, but at most FACTOR times real time (1 = real time)")
    for side in ("sensor", "actuator"):
        p.add_argument(f"--{side}-delay-s", type=float, default=0.0,
                       help=f"{side}-direction link delay, s")
        p.add_argument(f"--{side}-jitter-s", type=float, default=0.0,
                       help=f"{side}-direction extra delay, uniform in [0, J] s")
        p.add_argument(f"--{side}-loss", type=float, default=0.0,
                       help=f"{side}-direction loss probability, 0..1")
    p.add_argument("--link-seed", type=int, default=0, help="seed of the link impairments")
    p.add_argument("--spin-us", type=float, default=500.0,
                   help="in lockstep, poll for the answer this long before sleeping (0: never)")
    p.add_argument("--log", type=Path, help="write the flown state per tick to this .npz file")
    p.add_argument("--ready-fd", type=int, metavar="FD",
                   help="once serving, write {\"plant\": \"HOST:PORT\"} as one JSON line to this "
                        "file descriptor and close it (link.readiness)")
    p.add_argument("--clock-fd", type=_clock_fds, metavar="IN,OUT",
                   help="lockstep on a held clock: simulated time passes only as far as granted "
                        "on IN; each hold is reported on OUT (plant.held_clock)")
    p.add_argument("--autopilot-timeout-s", type=positive_seconds, default=10.0, metavar="S",
                   help="end the flight (exit 1, log written) when no autopilot has answered "
                        "for this long (default 10)")
    return p


def _impairment(args: argparse.Namespace, side: str) -> Impairment:
    return build(Impairment, {"delay_s": getattr(args, f"{side}_delay_s"),
                              "jitter_s": getattr(args, f"{side}_jitter_s"),
                              "loss": getattr(args, f"{side}_loss")}, source=f"--{side}-*")


def config_from_args(args: argparse.Namespace) -> PlantConfig:
    """The ``PlantConfig`` the command line describes (raises ConfigError or ValueError)."""
    config = PlantConfig(
        airframe=load_airframe(args.airframe), control_rate_hz=args.rate_hz,
        physics_rate_hz=args.physics_rate_hz, actuator=args.actuator,
        wind=build(WindParams, args.wind, source="--wind"), seed=args.seed,
        start_ned_m=args.start_ned, start_hovering=args.hover, ground=not args.no_ground,
        duration_s=args.duration_s, realtime=args.realtime, pace=args.pace,
        sensor_link=_impairment(args, "sensor"), actuator_link=_impairment(args, "actuator"),
        link_seed=args.link_seed, spin_s=args.spin_us * 1e-6, log_path=args.log, home=args.home,
        partner_timeout_s=args.autopilot_timeout_s, sensors=load_sensors(args.sensors),
        sensor_seed=args.sensor_seed, battery=args.battery,
        battery_start_pct=args.battery_start_pct)
    config.substeps, config.tick_us  # validate the rates before binding
    return config


# PlantConfig fields without a flag: a config to be started from a command line keeps them
_NO_FLAG = ("resend_s", "dead_after_s", "motor_timeout_s")


def arguments(config: PlantConfig, airframe_path: str | Path,
              sensors_path: str | Path | None = None) -> list[str]:
    """The command-line flags that make ``python -m plant`` run ``config`` (the inverse of
    ``config_from_args``); ``airframe_path`` is a file holding ``config.airframe``,
    ``sensors_path`` one holding ``config.sensors`` (needed unless they are the ideal profile)."""
    defaults = PlantConfig(airframe=config.airframe)
    fixed = [name for name in _NO_FLAG if getattr(config, name) != getattr(defaults, name)]
    if fixed:
        raise ValueError(f"{', '.join(fixed)} cannot be set from the command line")
    def number(value: float) -> str:
        return f"{value:.17g}"
    args = ["--airframe", str(airframe_path), "--rate-hz", number(config.control_rate_hz),
            "--physics-rate-hz", number(config.physics_rate_hz), "--actuator", config.actuator,
            "--start-ned=" + ",".join(number(v) for v in config.start_ned_m),
            "--wind", json.dumps(dataclasses.asdict(config.wind)), "--seed", str(config.seed),
            "--link-seed", str(config.link_seed), "--spin-us", number(config.spin_s * 1e6),
            "--home", ",".join(number(v) for v in dataclasses.astuple(config.home)),
            "--autopilot-timeout-s", number(config.partner_timeout_s),
            "--sensor-seed", str(config.sensor_seed), "--battery", config.battery,
            "--battery-start-pct", number(config.battery_start_pct)]
    if sensors_path is not None:
        args += ["--sensors", str(sensors_path)]
    elif config.sensors != load_sensors():
        raise ValueError(f"sensor profile {config.sensors.name!r} needs a file to be passed on")
    for side, imp in (("sensor", config.sensor_link), ("actuator", config.actuator_link)):
        args += [f"--{side}-delay-s", number(imp.delay_s), f"--{side}-jitter-s",
                 number(imp.jitter_s), f"--{side}-loss", number(imp.loss)]
    for flag, on in (("--hover", config.start_hovering), ("--no-ground", not config.ground),
                     ("--realtime", config.realtime)):
        args += [flag] if on else []
    for flag, value in (("--duration-s", config.duration_s), ("--pace", config.pace)):
        args += [flag, number(value)] if value is not None else []
    return args + (["--log", str(config.log_path)] if config.log_path is not None else [])


def main(argv: Sequence[str] | None = None) -> int:
    """Run the plant process; returns the exit code."""
    die_with_launcher()
    args = parser().parse_args(argv)
    try:
        config = config_from_args(args)
    except (ConfigError, ValueError) as exc:
        print(f"quadsitl plant: error: {exc}", file=sys.stderr)
        return 2
    port = BASE_PORT + args.instance if args.port is None else args.port
    try:
        # the first autopilot that speaks is served alone until silent for the dead-partner time
        endpoint = UdpEndpoint((args.bind, port), accept=FIRST_SENDER,
                               release_after_s=config.dead_after_s)
    except OSError as exc:
        print(f"quadsitl plant: error: cannot bind udp:{args.bind}:{port}: {exc.strerror}",
              file=sys.stderr)
        return 2
    try:
        clock = None if args.clock_fd is None else HeldClock(*args.clock_fd)
        process = PlantProcess(config, endpoint, clock)
    except ValueError as exc:
        print(f"quadsitl plant: error: {exc}", file=sys.stderr)
        return 2
    install_stop_handlers(process)
    host, bound = endpoint.address
    print(f"plant: listening on udp:{host}:{bound}", flush=True)
    process.warm_up()
    announce(args.ready_fd, plant=f"{host}:{bound}")
    stats = process.run()
    endpoint.close()
    import numpy as np
    rt = np.array(stats["round_trip_s"] or [0.0]) * 1e6
    print(f"plant: stopped after {stats['ticks']} ticks ({stats['resends']} resends); round trip "
          f"p50 {np.percentile(rt, 50):.0f} us, p99 {np.percentile(rt, 99):.0f} us, max {rt.max():.0f} us",
          flush=True)
    if stats["invalid_actuator_messages"] or stats["foreign_datagrams"]:
        print(f"plant: dropped {stats['invalid_actuator_messages']} actuator messages with invalid "
              f"values, {stats['stale_actuator_messages']} stale ones and "
              f"{stats['foreign_datagrams']} datagrams from other senders", flush=True)
    return 1 if stats["autopilot_lost"] else 0


if __name__ == "__main__":
    sys.exit(main())
