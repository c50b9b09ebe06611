"""``quadsitl sitl``: one command that starts whole vehicles (a plant and an autopilot each) for
ground stations and MAVSDK scripts, as PX4's ``make px4_sitl`` does.

Vehicle ``i`` of ``--count N`` (instances ``--instance`` .. ``--instance + N - 1``) gets PX4's
per-instance ports (plant 4560+i, ground station 14550+i, API/offboard 14540+i), system id 1+i
and a home ``--spacing-m`` further east per instance (each vehicle's local frame starts at its
own home, as each PX4 instance's does, so one script flies every vehicle the same way).
By default the pair runs in lockstep paced to real time (``--speed`` for faster, ``--realtime``
for the wall clock); Ctrl-C or SIGTERM stops everything and exits 0, and a process that dies
stops the rest and exits 1 with its last lines (``link.supervisor``). ``--signing-key FILE``
(checked here, then handed to every autopilot as a file name, never as a passphrase on a
command line) signs every vehicle's ground-station links; ``--api-unsigned`` keeps their API
links unsigned for MAVSDK. ``--ready-fd FD`` tells a parent where every vehicle is reached, as
one JSON line (``link.readiness``), once all serve: each process says it is ready the same way.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

from autopilot.__main__ import API_BASE_PORT, GCS_BASE_PORT, is_loopback
from autopilot.control.gains import CONTROLLERS, default_preset, preset_names
from autopilot.estimation.params import load_ekf_params
from link.config import ConfigError
from link.geo import Home, home_argument, ned_to_geodetic
from link.readiness import announce
from link.signing import read_key_file
from link.supervisor import Child, Supervisor, SupervisorError
from plant.__main__ import BASE_PORT as PLANT_BASE_PORT
from plant.sensors.profile import load_sensors
from tuning.cli.fly import add_link_arguments, link_conditions
from tuning.cli.options import add_sensing_options, add_vehicle_options

MAX_INSTANCE = 250  # system ids 1..255 and the ports stay below 65536


def add_parser(sub) -> None:
    """Add ``sitl`` and its options to ``quadsitl``'s subparsers."""
    p = sub.add_parser("sitl", help="start vehicles (plant + autopilot) for ground stations and "
                       "MAVSDK", description=__doc__.split("\n\n")[0].replace("\n", " "))
    p.add_argument("--controller", choices=CONTROLLERS,
                   help="inner-loop controller (default: the one of --gains, else pd)")
    p.add_argument("--gains", help=f"preset ({', '.join(preset_names())}) or gain file (default: "
                                   "the tuned preset of the controller for --actuator)")
    add_vehicle_options(p)
    p.add_argument("--actuator", choices=("esc", "ideal"), default="esc",
                   help="rotors driven through the ESCs (the ST-450 as built, default) or ideal")
    p.add_argument("--wind", type=json.loads, metavar="JSON",
                   help='wind parameters, e.g. \'{"mean_force_n": [0.3, 0.2, 0], '
                        '"gust_force_std_n": 0.5}\' (default calm)')
    p.add_argument("--seed", type=int, default=0, help="wind seed (default 0)")
    clock = p.add_mutually_exclusive_group()
    clock.add_argument("--speed", type=speed_argument, default=1.0, metavar="FACTOR|max",
                       help="lockstep at most FACTOR times real time (default 1, as PX4's "
                            "PX4_SIM_SPEED_FACTOR), or max: as fast as it goes")
    clock.add_argument("--realtime", action="store_true",
                       help="plant and autopilot on the wall clock instead of lockstep")
    p.add_argument("--instance", type=int, default=0, help="the first vehicle's instance number")
    p.add_argument("--count", type=int, default=1, help="how many vehicles (default 1)")
    p.add_argument("--home", type=home_argument, default=Home(), metavar="LAT,LON,ALT",
                   help="home of instance 0: degrees, degrees, m AMSL (default PX4's Zurich)")
    p.add_argument("--spacing-m", type=float, default=3.0,
                   help="each instance's home this far east of the one before (default 3 m)")
    p.add_argument("--gcs-host", default="127.0.0.1",
                   help="host of the ground stations and API clients (default 127.0.0.1)")
    p.add_argument("--tlog", type=Path, metavar="FILE",
                   help="record the ground-station links to this .tlog (FILE-I.tlog per "
                        "instance I when --count > 1)")
    p.add_argument("--signing-key", type=Path, metavar="FILE",
                   help="MAVLink 2 signing of every vehicle's ground-station links with the key "
                        "SHA-256(passphrase) (MAVProxy: 'signing key PASSPHRASE'); FILE holds the "
                        "passphrase: leading and trailing spaces, tabs, CR and LF are stripped, "
                        "the rest must be one word of printable ASCII (quadsitl autopilot --help)")
    p.add_argument("--api-unsigned", action="store_true",
                   help="with --signing-key, keep the API links (MAVSDK, which cannot sign) "
                        "unsigned; they stay on this host (--gcs-host must be loopback)")
    p.add_argument("--truth-log", type=Path, metavar="FILE",
                   help="keep each vehicle's true state per tick in this .npz (the plant's --log; "
                        "with --count N, FILE-INSTANCE.npz)")
    p.add_argument("--ready-fd", type=int, metavar="FD",
                   help="once every vehicle serves, write where each is reached ({\"vehicles\": "
                        "[{\"system_id\", \"gcs\", \"mavsdk\", \"plant\", ...}]}) as one JSON "
                        "line to this file descriptor and close it (link.readiness)")
    p.add_argument("--battery", choices=("pack", "ideal"), default="pack",
                   help="pack (default, as PX4 SITL simulates one): the airframe's 3S LiPo "
                        "drains, sags and limits the rotors, reported as BATTERY_STATUS; ideal: "
                        "the paper's supply, no battery reported")
    p.add_argument("--battery-start-pct", type=float, default=100.0, metavar="PCT",
                   help="the pack's charge at the start, 0..100 %% (default 100)")
    add_link_arguments(p)
    # as PX4 SITL flies EKF2 on simulated sensors (scenario flights keep truth and ideal)
    add_sensing_options(p, sensors="sitl", estimator="ekf")


@dataclasses.dataclass(frozen=True)
class Ports:
    """The UDP ports of vehicle instance ``i`` (PX4's numbering)."""

    instance: int

    @property
    def plant(self) -> int:
        return PLANT_BASE_PORT + self.instance

    @property
    def gcs(self) -> int:
        return GCS_BASE_PORT + self.instance

    @property
    def api(self) -> int:
        return API_BASE_PORT + self.instance

    @property
    def system_id(self) -> int:
        return 1 + self.instance


def speed_argument(text: str) -> float | None:
    """``--speed``: a factor of real time > 0, or ``max`` (None: unpaced lockstep)."""
    if text.strip().lower() == "max":
        return None
    try:
        speed = float(text)
    except ValueError:
        speed = math.nan
    if not speed > 0 or not math.isfinite(speed):
        raise argparse.ArgumentTypeError(f"must be a factor > 0 or max, got {text!r}")
    return speed


def _check(args: argparse.Namespace) -> None:
    if args.count < 1:
        raise ConfigError(f"--count must be at least 1, got {args.count}")
    if not 0 <= args.instance or args.instance + args.count - 1 > MAX_INSTANCE:
        raise ConfigError(f"--instance .. --instance + --count - 1 must lie in 0..{MAX_INSTANCE}, "
                          f"got {args.instance}..{args.instance + args.count - 1}")
    if args.sensor_seed < 0:
        raise ConfigError(f"--sensor-seed must be >= 0, got {args.sensor_seed}")
    if not 0.0 <= args.battery_start_pct <= 100.0:
        raise ConfigError(f"--battery-start-pct must lie in 0..100, got {args.battery_start_pct:g}")
    load_sensors(args.sensors)  # a bad profile or tuning stops here, before any process starts
    load_ekf_params(args.ekf)
    if args.signing_key is not None:
        read_key_file(args.signing_key)  # a bad file stops here, before any process starts
    elif args.api_unsigned:
        raise ConfigError("--api-unsigned needs --signing-key (without a key every link is "
                          "unsigned)")
    if args.api_unsigned and not is_loopback(args.gcs_host):
        raise ConfigError(f"--api-unsigned keeps the API links on this host: --gcs-host "
                          f"{args.gcs_host} must be a loopback address")


def _number(value: float) -> str:
    return f"{value:.17g}"


def _home(home: Home) -> str:
    """``home`` as the ``--home LAT,LON,ALT`` of both processes."""
    return ",".join(_number(v) for v in (home.lat_deg, home.lon_deg, home.alt_m))


def plant_command(args: argparse.Namespace, ports: Ports, home: Home) -> list[str]:
    """``python -m plant`` for one vehicle."""
    # the plant polls for the autopilot's answer (it comes within tens of us; waking from a
    # sleep costs as much again), yielding the CPU to the clients between polls
    argv = [sys.executable, "-m", "plant", "--port", str(ports.plant), "--airframe", args.airframe,
            "--actuator", args.actuator, "--seed", str(args.seed), "--spin-us", "500", "--home",
            _home(home)]
    if args.realtime:
        argv += ["--realtime"]
    elif args.speed is not None:
        argv += ["--pace", _number(args.speed)]
    # each vehicle its own sensors: the seed counts up from --sensor-seed with the instance
    argv += ["--sensors", args.sensors, "--sensor-seed",
             str(args.sensor_seed + ports.instance - args.instance)]
    argv += ["--battery", args.battery, "--battery-start-pct", _number(args.battery_start_pct)]
    if args.truth_log is not None:
        argv += ["--log", str(_per_vehicle(args.truth_log, args, ports, ".npz"))]
    if args.wind is not None:
        argv += ["--wind", json.dumps(args.wind)]
    conditions = link_conditions(args)
    if conditions is not None:
        for side, imp in zip(("sensor", "actuator"), conditions[:2]):
            argv += [f"--{side}-delay-s", _number(imp.delay_s), f"--{side}-jitter-s",
                     _number(imp.jitter_s), f"--{side}-loss", _number(imp.loss)]
        argv += ["--link-seed", str(conditions[2])]
    return argv


def autopilot_command(args: argparse.Namespace, ports: Ports, home: Home) -> list[str]:
    """``python -m autopilot`` for one vehicle, in ground-station mode."""
    argv = [sys.executable, "-m", "autopilot", "--plant", f"127.0.0.1:{ports.plant}",
            "--actuator", args.actuator, "--model", args.model, "--instance", str(ports.instance),
            "--system-id", str(ports.system_id), "--gcs-host", args.gcs_host, "--home",
            _home(home)]
    for flag, value in (("--controller", args.controller), ("--gains", args.gains)):
        argv += [flag, value] if value else []
    if args.signing_key is not None:  # the file's name: no passphrase on a command line
        argv += ["--signing-key", str(args.signing_key.resolve())]
        argv += ["--api-unsigned"] if args.api_unsigned else []
    if args.tlog is not None:
        argv += ["--tlog", str(_per_vehicle(args.tlog, args, ports, ".tlog"))]
    return argv + ["--estimator", args.estimator, "--ekf", args.ekf]


def _per_vehicle(path: Path, args: argparse.Namespace, ports: Ports, suffix: str) -> Path:
    """``path`` itself for one vehicle; ``STEM-INSTANCE.SUFFIX`` beside it for several."""
    if args.count == 1:
        return path
    return path.with_name(f"{path.stem}-{ports.instance}{path.suffix or suffix}")


def vehicles(args: argparse.Namespace) -> list[tuple[Ports, Home]]:
    """(ports, home) of every vehicle the flags ask for."""
    out = []
    for instance in range(args.instance, args.instance + args.count):
        lat, lon, alt = ned_to_geodetic(0.0, args.spacing_m * (instance - args.instance), 0.0,
                                        args.home)
        out.append((Ports(instance), Home(lat, lon, alt)))
    return out


def describe(args: argparse.Namespace, fleet: list[tuple[Ports, Home]]) -> str:
    """What to connect to, in words (printed once every process is up)."""
    clock = ("on the wall clock" if args.realtime else
             "in lockstep as fast as it goes" if args.speed is None else
             f"in lockstep at up to {args.speed:g}x real time")
    if args.gains:
        flown = f"gains {args.gains}"
    else:
        controller = args.controller or CONTROLLERS[0]
        banks = ", ".join(f"{i} {default_preset(c, args.actuator)}" for i, c in enumerate(CONTROLLERS))
        flown = (f"gains {default_preset(controller, args.actuator)} (AP_CONTROLLER "
                 f"{CONTROLLERS.index(controller)}; the banks {banks})")
    lines = [f"sitl: {len(fleet)} vehicle(s) {clock}, {args.actuator} actuator, {flown}; "
             "Ctrl-C stops"]
    lines.append(f"sitl: {args.sensors} sensors (seeds from {args.sensor_seed}), the autopilots "
                 "fly " + (f"their estimate (ekf, tuning {args.ekf})" if args.estimator == "ekf"
                           else "the truth"))
    if args.signing_key is not None:
        lines.append("sitl: MAVLink 2 signing on the ground-station links (in MAVProxy: "
                     "'signing key PASSPHRASE' with the passphrase of --signing-key); MAVSDK "
                     + ("links unsigned (--api-unsigned)" if args.api_unsigned else
                        "links signed too (MAVSDK cannot sign: --api-unsigned)"))
    for ports, home in fleet:
        lines.append(f"sitl: vehicle {ports.instance} (system id {ports.system_id}, home "
                     f"{home.lat_deg:.6f} deg, {home.lon_deg:.6f} deg): ground station "
                     f"udpin:{args.gcs_host}:{ports.gcs} (e.g. mavproxy.py --master "
                     f"udpin:{args.gcs_host}:{ports.gcs}), MAVSDK udpin://0.0.0.0:{ports.api}, "
                     f"plant udp:127.0.0.1:{ports.plant}")
    return "\n".join(lines)


def connections(args: argparse.Namespace, ports: Ports, ready: dict[str, dict]) -> dict:
    """Where vehicle ``ports`` is reached, for ``--ready-fd``: its system id, the ground-station
    and MAVSDK connection strings, the plant's address and the autopilot's link sockets."""
    suffix = f" {ports.instance}" if args.count > 1 else ""
    return {"instance": ports.instance, "system_id": ports.system_id,
            "gcs": f"udpin:{args.gcs_host}:{ports.gcs}", "mavsdk": f"udpin://0.0.0.0:{ports.api}",
            "plant": ready[f"plant{suffix}"]["plant"],
            "links": {k: v for k, v in ready[f"autopilot{suffix}"].items() if k != "system_id"}}


def run(args: argparse.Namespace) -> int:
    """Run ``quadsitl sitl``; returns the exit code."""
    _check(args)
    fleet = vehicles(args)
    children = []
    for ports, home in fleet:
        suffix = f" {ports.instance}" if args.count > 1 else ""
        children += [Child(f"plant{suffix}", tuple(plant_command(args, ports, home)), ready=True),
                     Child(f"autopilot{suffix}", tuple(autopilot_command(args, ports, home)),
                           ready=True)]
    # a cold kernel cache (a first run, or new sources) compiles for minutes on a slow machine
    supervisor = Supervisor(children, ready_timeout_s=900.0)
    def started() -> None:
        print(describe(args, fleet), flush=True)
        announce(args.ready_fd, vehicles=[connections(args, ports, supervisor.ready)
                                          for ports, _ in fleet])

    try:
        return supervisor.run(on_started=started)
    except SupervisorError as exc:
        print(f"quadsitl sitl: error: {exc}", file=sys.stderr)
        return 1
