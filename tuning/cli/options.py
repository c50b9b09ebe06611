"""Options several ``quadsitl`` commands share: the plant's airframe and the autopilot's model,
the plant's sensors and what the autopilot estimates from them."""

from __future__ import annotations

import argparse
import dataclasses

from autopilot.estimation.params import tuning_names
from autopilot.failures import parse_failure
from autopilot.model import DEFAULT_MODEL
from autopilot.sitl import ESTIMATORS
from link.config import ConfigError
from plant.airframe import DEFAULT_AIRFRAME
from plant.sensors.profile import sensor_names
from tuning.flights.setup import DEFAULT_EKF, Sensing


def add_vehicle_options(parser: argparse.ArgumentParser, model: bool = True) -> None:
    """``--airframe`` (the truth the plant flies) and, with ``model``, ``--model`` (what the
    autopilot believes; another file than the default flies with a model mismatch)."""
    parser.add_argument("--airframe", default=str(DEFAULT_AIRFRAME),
                        help="airframe YAML file of the vehicle the plant simulates")
    if model:
        parser.add_argument("--model", default=str(DEFAULT_MODEL), metavar="FILE",
                            help="vehicle model the autopilot designs against (default: st450, "
                                 "equal to the airframe)")


def add_sensing_options(parser: argparse.ArgumentParser, sensors: str = "ideal",
                        estimator: str = "truth", failures: bool = False,
                        title: str = "sensors and estimation") -> None:
    """``--sensors``, ``--sensor-seed``, ``--estimator``, ``--ekf`` (and with ``failures``
    ``--fail``), with this command's defaults, in a help group named ``title``."""
    group = parser.add_argument_group(title)
    group.add_argument("--sensors", default=sensors, metavar="PROFILE|FILE",
                       help=f"the plant's sensor profile: {', '.join(sensor_names())} or a file "
                            f"(default {sensors})")
    group.add_argument("--sensor-seed", type=int, default=0, metavar="N",
                       help="seed of the sensor errors (independent of the wind and link seeds; "
                            "default 0)")
    group.add_argument("--estimator", choices=ESTIMATORS, default=estimator,
                       help=f"what the autopilot flies: truth (ODOMETRY) or ekf (its filter over "
                            f"the sensors; default {estimator})")
    group.add_argument("--ekf", default=DEFAULT_EKF, metavar="TUNING|FILE",
                       help=f"the filter's EKF2 parameters: {', '.join(tuning_names())} or a "
                            f"file (default {DEFAULT_EKF})")
    if failures:
        group.add_argument("--fail", action="append", default=[], metavar="UNIT:TYPE@TIME",
                           help="inject a failure at a simulated time, e.g. gps:off@30s, "
                                "gps:glitch@20s (a 50 m jump for 5 s; +DURATION sets it), "
                                "motor2:off@10s (units gyro, accel, mag, baro, gps, "
                                "motor1..motor4); repeatable")


def sensing_of(args: argparse.Namespace) -> Sensing:
    """The sensing of the command line's options (``add_sensing_options``)."""
    return Sensing.load(args.sensors, args.sensor_seed, args.estimator, args.ekf)


def sensing_json(args: argparse.Namespace) -> dict:
    """The sensing options of the command line as a ``--json`` object's keys."""
    return {"sensors": args.sensors, "sensor_seed": args.sensor_seed,
            "estimator": args.estimator, "ekf": args.ekf}


def with_sensing(setup, args: argparse.Namespace):
    """``setup`` with the sensing options of the command line (``add_sensing_options``),
    ``--fail`` included."""
    sensing = sensing_of(args)
    try:
        failures = tuple(parse_failure(text) for text in getattr(args, "fail", []))
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    return dataclasses.replace(sensing.apply(setup), failures=failures)
