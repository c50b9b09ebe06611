"""``python -m autopilot`` (also ``quadsitl autopilot``): the autopilot process.

With ``--reference`` it flies that trajectory from t = 0 (the scenario flights). Without, it is
a PX4-flavoured vehicle for ground stations: it sends to a GCS on udp 127.0.0.1:14550+instance
and an API/offboard client on 127.0.0.1:14540+instance, each from its own ephemeral port. With
``--list-params`` it prints the parameters of the vehicle the other flags describe and exits.
With ``--signing-key FILE`` every ground-station link signs what it sends and takes only
packets signed with that key (MAVLink 2 signing, ``link.signing``); ``--api-unsigned`` keeps the
API link, bound to this host, unsigned for MAVSDK, which cannot sign.
"""

from __future__ import annotations

import argparse
import ipaddress
import json
import socket
import sys
from pathlib import Path
from typing import Sequence

from autopilot.commander.commander import DEFAULT_ORIGIN, VehicleCommander
from autopilot.commander.mission import MissionStore
from autopilot.estimation.params import ekf_parameters, load_ekf_params, tuning_names
from autopilot.failures import failure_table, parse_failure
from autopilot.control.gains import (ACTUATORS, CONTROLLERS, default_preset, load_gains,
                                     with_acceleration_feedforward)
from autopilot.gcs.ground_station import API_RATES_HZ, GCS_RATES_HZ, GroundStations, LinkConfig
from autopilot.gcs.param_metadata import FORMATS, render
from autopilot.gcs.parameters import Parameters, RunningController
from autopilot.model import DEFAULT_MODEL, load_model
from autopilot.references import Reference
from autopilot.sitl import ESTIMATORS, AutopilotProcess, ReferenceCommander
from link.config import ConfigError, build_tagged
from link.geo import home_argument
from link.mavlink import FIRST_SENDER, PEER_ONLY, UdpEndpoint, parse_address
from link.process import die_with_launcher, install_stop_handlers, positive_seconds
from link.readiness import announce
from link.signing import Keyring, LinkSigning, read_key_file
from link.tlog import TlogWriter

GCS_BASE_PORT = 14550
API_BASE_PORT = 14540


def udp_port(text: str) -> int:
    """A UDP port number from the command line; 'none' (or 0) means the link is off."""
    if text.lower() == "none":
        return 0
    value = int(text)
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"port must be 0..65535 or 'none', got {text!r}")
    return value


def _failure(text: str):
    """``parse_failure`` for an argparse ``type=``: its message becomes the flag's error."""
    try:
        return parse_failure(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def estimation(args, tick_s: float) -> dict:
    """The estimator, its packed parameters (declination looked up at ``--home``), the origin
    and the failure schedule of the command line, as ``AutopilotProcess`` takes them."""
    home = args.home
    return {"estimator": args.estimator, "origin": home,
            "ekf_params": ekf_parameters(load_ekf_params(args.ekf), home.lat_deg, home.lon_deg,
                                         home.alt_m),
            "failure_table": failure_table(tuple(args.fail), tick_s)}


def parser() -> argparse.ArgumentParser:
    """The command-line parser of the autopilot process."""
    p = argparse.ArgumentParser(prog="quadsitl autopilot", description=(
        "Run the nested-loop autopilot against a plant process over MAVLink: one "
        "HIL_ACTUATOR_CONTROLS per sensor tick."))
    # required unless --list-params (main checks it: argparse cannot make it conditional)
    p.add_argument("--plant", metavar="HOST:PORT", help="the plant's UDP address (required)")
    p.add_argument("--controller", choices=CONTROLLERS, help="inner-loop controller")
    p.add_argument("--gains", help="gain preset or file (default: the controller's preset for "
                                   "--actuator)")
    p.add_argument("--actuator", choices=ACTUATORS, default="esc",
                   help="the plant's actuator, for the default gains: esc (the plant's default, "
                        "the ST-450 as built) flies the tuned CONTROLLER-esc-pso presets, ideal "
                        "the paper's CONTROLLER-ga")
    p.add_argument("--model", default=str(DEFAULT_MODEL), metavar="FILE",
                   help="vehicle model the controllers design against: a file or a built-in "
                        "name (default: st450, equal to the plant's ST-450)")
    p.add_argument("--physics-rate-hz", type=float, default=1000.0,
                   help="the plant's physics rate (the loop rates must divide it)")
    p.add_argument("--bind", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--reference", type=json.loads, metavar="JSON",
                   help='fly this reference from t = 0, e.g. \'{"kind": "helix"}\'')
    p.add_argument("--exit-after-s", type=float,
                   help="exit when the plant has been silent this long (after it started)")
    p.add_argument("--plant-timeout-s", type=positive_seconds, default=10.0, metavar="S",
                   help="a plant silent this long is lost: failsafe, exit 1 (default 10; a "
                        "shorter silence is a paused plant, in lockstep no time passes)")
    p.add_argument("--log", type=Path, help="write what the autopilot saw and did to this .npz")
    p.add_argument("--tlog", type=Path, metavar="FILE",
                   help="record every packet of the ground-station links to this .tlog")
    e = p.add_argument_group("estimation and injected failures")
    e.add_argument("--estimator", choices=ESTIMATORS, default="truth",
                   help="what the controllers fly: truth (the plant's ODOMETRY) or ekf (the "
                        "filter over HIL_SENSOR and HIL_GPS; ODOMETRY is never read)")
    e.add_argument("--ekf", default="sitl", metavar="TUNING|FILE",
                   help=f"the filter's EKF2 parameters: {', '.join(tuning_names())} or a file "
                        "(default sitl)")
    e.add_argument("--fail", action="append", default=[], type=_failure, metavar="SPEC",
                   help="schedule a failure UNIT:TYPE@TIME[+DURATION] in simulated seconds "
                        "(units gyro, accel, mag, baro, gps, motor1..motor4; types off, stuck, "
                        "glitch); repeatable")
    g = p.add_argument_group("ground stations (without --reference)")
    g.add_argument("--instance", type=int, default=0,
                   help="instance number: offsets the default GCS and API ports")
    g.add_argument("--gcs-port", type=udp_port, metavar="PORT",
                   help=f"send to a GCS on this UDP port (default {GCS_BASE_PORT} + instance; "
                        "0 or 'none' disables)")
    g.add_argument("--api-port", type=udp_port, metavar="PORT",
                   help=f"send to an API/offboard client on this UDP port (default {API_BASE_PORT} "
                        "+ instance; 0 or 'none' disables)")
    g.add_argument("--gcs-host", default="127.0.0.1",
                   help="host of the ground stations (default 127.0.0.1)")
    g.add_argument("--listen", action="store_true",
                   help="instead of sending to the GCS and API ports, bind each link to a free "
                        "port on --bind and serve the first client that speaks to it (it "
                        "connects with udpout:HOST:PORT); --ready-fd tells the ports")
    g.add_argument("--ready-fd", type=int, metavar="FD",
                   help="once serving, write the links' addresses ({\"gcs\": \"HOST:PORT\", "
                        "\"api\": ...}, the bound ports) as one JSON line to this file "
                        "descriptor and close it (link.readiness)")
    g.add_argument("--system-id", type=int, default=1, help="MAVLink system id (default 1)")
    g.add_argument("--home", type=home_argument, default=DEFAULT_ORIGIN, metavar="LAT,LON,ALT",
                   help="geodetic origin of the local NED frame: degrees, degrees, m AMSL "
                        "(default PX4's Zurich)")
    s = p.add_argument_group("MAVLink 2 signing (ground-station links; the plant link is never "
                             "signed)")
    s.add_argument("--signing-key", type=Path, metavar="FILE",
                   help="sign every ground-station link with the key SHA-256(passphrase), as "
                        "MAVProxy's 'signing key PASSPHRASE' derives it; FILE holds the "
                        "passphrase: leading and trailing spaces, tabs, CR and LF (the trailing "
                        "newline) are stripped, the rest must be one word of printable ASCII. "
                        "Unsigned and badly signed packets are then dropped (HEARTBEAT and "
                        "RADIO_STATUS excepted), and so are replays")
    s.add_argument("--api-unsigned", action="store_true",
                   help="with --signing-key, keep the API link unsigned for MAVSDK (which "
                        "cannot sign); needs --gcs-host and --bind on this host (loopback)")
    m = p.add_argument_group("parameter metadata")
    m.add_argument("--list-params", action="store_true",
                   help="print every parameter (index, name, type, default, bounds, unit, "
                        "read-only, description) of the vehicle of --controller, --gains and "
                        "--model, then exit (needs no --plant)")
    m.add_argument("--format", choices=FORMATS, default="table",
                   help="--list-params output: aligned table (default), JSON or markdown")
    return p


def is_loopback(host: str) -> bool:
    """Whether ``host`` (a name or an address) is this machine's loopback address."""
    try:
        return ipaddress.ip_address(socket.gethostbyname(host)).is_loopback
    except (OSError, ValueError):
        return False


def link_signing(args, keyring: Keyring | None, name: str, link_id: int) -> LinkSigning | None:
    """The signing of ground-station link ``name`` (None: unsigned)."""
    if keyring is None or (name == "api" and args.api_unsigned):
        return None
    return LinkSigning(keyring, link_id, f"autopilot: {name} link")


def ground_station_endpoint(args, port: int, tap: TlogWriter | None,
                            signing: LinkSigning | None) -> UdpEndpoint:
    """The socket of one ground-station link.

    A ground station is known by its configured address, as PX4 SITL's ``mavlink start -o PORT
    -t HOST``: only it is heard and answered. With ``--listen`` the link binds a free port and
    serves the first client that speaks (as PX4's ``-u PORT``), alone until it has been silent
    for 5 s.
    """
    if args.listen:
        return UdpEndpoint((args.bind, 0), None, args.system_id, 1, tap=tap, accept=FIRST_SENDER,
                           release_after_s=5.0, signing=signing)
    return UdpEndpoint((args.bind, 0), (args.gcs_host, port), args.system_id, 1, tap=tap,
                       accept=PEER_ONLY, signing=signing)


def ground_station_vehicle(args, gains, model, plant, tap: TlogWriter | None = None,
                           keyring: Keyring | None = None):
    """The autopilot process as a ground-station vehicle: commander, parameters, links (signed
    with ``keyring``'s key when there is one)."""
    # the navigator's commanded point is jerk-limited with a known acceleration: fed forward
    # (AP_ACC_FF 1, as PX4); scenario flights keep their gain file's reading
    gains = with_acceleration_feedforward(gains)
    params = Parameters(gains, actuator=args.actuator, ekf=load_ekf_params(args.ekf))
    commander = VehicleCommander(params, MissionStore(), origin=args.home)
    gcs_port = GCS_BASE_PORT + args.instance if args.gcs_port is None else args.gcs_port
    api_port = API_BASE_PORT + args.instance if args.api_port is None else args.api_port
    links = [(LinkConfig(name, None if args.listen else (args.gcs_host, port), rates),
              ground_station_endpoint(args, port, tap, link_signing(args, keyring, name, link_id)))
             for link_id, (name, port, rates) in enumerate(
                 (("gcs", gcs_port, GCS_RATES_HZ), ("api", api_port, API_RATES_HZ)))
             if port]
    stations = GroundStations(links, commander, params, args.system_id)
    process = AutopilotProcess(gains, model, plant, commander,
                               physics_rate_hz=args.physics_rate_hz,
                               exit_after_s=args.exit_after_s, log_path=args.log,
                               ground_stations=[stations], partner_timeout_s=args.plant_timeout_s,
                               **estimation(args, 1.0 / gains.options.inner_rate_hz))
    params.apply = RunningController(process, model, args.physics_rate_hz)
    home = args.home

    def apply_ekf(ekf) -> None:  # the filter reads its packed parameters every tick
        process.ekf_params[:] = ekf_parameters(ekf, home.lat_deg, home.lon_deg, home.alt_m)

    params.apply_ekf = apply_ekf
    stations.host = process
    commander.failure_injector = process.inject_failure  # MAV_CMD_INJECT_FAILURE's end
    params.simulator = process.simulator_parameter  # SIM_BAT_*: the plant's pack
    if process.estimator == "ekf":  # arming and the position failsafe read the filter
        commander.watch_estimator(process.estimator_status[0])
    # the kernels first: the link lines below tell a supervisor (quadsitl sitl) the vehicle is
    # ready, and a client that connects then is answered at once, even after a cold compile
    print("autopilot: loading the compiled kernels (a first run compiles them: a minute or "
          "more)", flush=True)
    process.warm_up()
    for link in stations.links:
        host, port = link.endpoint.address
        if link.config.peer is None:
            print(f"autopilot: {link.config.name} link on udp:{host}:{port} (a client connects "
                  f"with udpout:{host}:{port})", flush=True)
        else:
            print(f"autopilot: {link.config.name} link to udp:{link.config.peer[0]}:"
                  f"{link.config.peer[1]} from udp:{host}:{port}", flush=True)
    if keyring is not None:
        signed = [link.config.name for link in stations.links if link.endpoint.signing is not None]
        unsigned = [link.config.name for link in stations.links if link.endpoint.signing is None]
        print(f"autopilot: MAVLink 2 signing on the {' and '.join(signed) or 'no'} link(s)"
              + (f"; {' and '.join(unsigned)} unsigned (--api-unsigned)" if unsigned else ""),
              flush=True)
    announce(args.ready_fd, system_id=args.system_id,
             **{link.config.name: "%s:%d" % link.endpoint.address for link in stations.links})
    return process, stations


def signing_keyring(args) -> Keyring | None:
    """The vehicle's keyring from ``--signing-key`` (None without); checks ``--api-unsigned``."""
    if args.signing_key is None:
        if args.api_unsigned:
            raise ConfigError("--api-unsigned needs --signing-key (without a key every link is "
                              "unsigned)")
        return None
    keyring = Keyring(read_key_file(args.signing_key))
    if args.api_unsigned and not (is_loopback(args.gcs_host) and is_loopback(args.bind)):
        raise ConfigError(f"--api-unsigned keeps the API link on this host: --gcs-host "
                          f"{args.gcs_host} and --bind {args.bind} must be loopback addresses")
    return keyring


def main(argv: Sequence[str] | None = None) -> int:
    """Run the autopilot process; returns the exit code."""
    die_with_launcher()
    p = parser()
    args = p.parse_args(argv)
    if args.plant is None and not args.list_params:
        p.error("the following arguments are required: --plant")
    try:
        name = args.gains or default_preset(args.controller, args.actuator)
        gains = load_gains(name)
        if args.controller and gains.controller != args.controller:
            raise ConfigError(f"--gains {name} holds {gains.controller} gains, "
                              f"but --controller is {args.controller}")
        model = load_model(args.model)
        if args.list_params:
            vehicle = f"controller {gains.controller}, gains {name}, model {model.name}"
            params = Parameters(with_acceleration_feedforward(gains), actuator=args.actuator,
                                ekf=load_ekf_params(args.ekf))
            print(render(params, args.format, vehicle), end="")
            return 0
        stations = tap = None
        keyring = signing_keyring(args)
        if args.reference is None:
            if not 1 <= args.system_id <= 255:
                raise ConfigError(f"--system-id must be 1..255, got {args.system_id}")
            plant = UdpEndpoint((args.bind, 0), parse_address(args.plant), accept=PEER_ONLY)
            tap = TlogWriter(args.tlog) if args.tlog else None
            process, stations = ground_station_vehicle(args, gains, model, plant, tap, keyring)
        else:
            reference = build_tagged(Reference, args.reference, source="--reference")
            plant = UdpEndpoint((args.bind, 0), parse_address(args.plant), accept=PEER_ONLY)
            process = AutopilotProcess(gains, model, plant, ReferenceCommander(reference, 1.0 / gains.options.inner_rate_hz),
                                       physics_rate_hz=args.physics_rate_hz,
                                       exit_after_s=args.exit_after_s, log_path=args.log,
                                       partner_timeout_s=args.plant_timeout_s,
                                       **estimation(args, 1.0 / gains.options.inner_rate_hz))
    except (ConfigError, ValueError, OSError) as exc:
        print(f"quadsitl autopilot: error: {exc}", file=sys.stderr)
        return 2
    install_stop_handlers(process)
    stats = process.run()
    plant.close()
    if stations is not None:
        for link in stations.links:
            if link.endpoint.signing is not None:
                print(link.endpoint.signing.summary(), file=sys.stderr, flush=True)
        stations.close()
        if tap is not None:
            tap.close()
    compute = sorted(stats["compute_s"]) or [0.0]
    print(f"autopilot: stopped after {stats['ticks']} ticks ({stats['repeats']} repeated); "
          f"compute per tick p50 {compute[len(compute) // 2] * 1e6:.0f} us", flush=True)
    return 1 if stats["plant_lost"] else 0


if __name__ == "__main__":
    sys.exit(main())
