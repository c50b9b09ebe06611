"""``python -m autopilot`` (also ``quadsitl autopilot``): the autopilot process."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

from autopilot.gains import CONTROLLERS, load_gains
from autopilot.references import Reference
from autopilot.sitl import AutopilotProcess, ReferenceCommander
from link.config import ConfigError, build_tagged
from link.mavlink import UdpEndpoint, parse_address
from plant.airframe import DEFAULT_AIRFRAME, load_airframe
from link.process import install_stop_handlers


def parser() -> argparse.ArgumentParser:
    """The command-line parser of the autopilot process."""
    p = argparse.ArgumentParser(prog="quadsitl autopilot", description=(
        "Run the nested-loop autopilot against a plant process over MAVLink: one "
        "HIL_ACTUATOR_CONTROLS per sensor tick."))
    p.add_argument("--plant", required=True, metavar="HOST:PORT", help="the plant's UDP address")
    p.add_argument("--controller", choices=CONTROLLERS, help="inner-loop controller")
    p.add_argument("--gains", help="gain preset or file (default CONTROLLER-ga)")
    p.add_argument("--airframe", default=str(DEFAULT_AIRFRAME),
                   help="airframe file of the model the autopilot designs against")
    p.add_argument("--physics-rate-hz", type=float, default=1000.0,
                   help="the plant's physics rate (the loop rates must divide it)")
    p.add_argument("--bind", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--reference", type=json.loads, metavar="JSON",
                   help='fly this reference from t = 0, e.g. \'{"kind": "helix"}\'')
    p.add_argument("--exit-after-s", type=float,
                   help="exit when the plant has been silent this long (after it started)")
    p.add_argument("--log", type=Path, help="write what the autopilot saw and did to this .npz")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the autopilot process; returns the exit code."""
    args = parser().parse_args(argv)
    try:
        name = args.gains or f"{args.controller or 'pd'}-ga"
        gains = load_gains(name)
        if args.controller and gains.controller != args.controller:
            raise ConfigError(f"--gains {name} holds {gains.controller} gains, "
                              f"but --controller is {args.controller}")
        airframe = load_airframe(args.airframe)
        if args.reference is None:
            raise ConfigError("--reference is required (ground-station flight comes later)")
        reference = build_tagged(Reference, args.reference, source="--reference")
        plant = UdpEndpoint((args.bind, 0), parse_address(args.plant))
        process = AutopilotProcess(gains, airframe, plant, ReferenceCommander(reference, 1.0 / gains.options.inner_rate_hz),
                                   physics_rate_hz=args.physics_rate_hz,
                                   exit_after_s=args.exit_after_s, log_path=args.log)
    except (ConfigError, ValueError) as exc:
        print(f"quadsitl autopilot: error: {exc}", file=sys.stderr)
        return 2
    install_stop_handlers(process)
    stats = process.run()
    plant.close()
    print(f"autopilot: stopped after {stats['ticks']} ticks ({stats['repeats']} repeated)",
          flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
