"""Position control of the ground-station vehicle: overshoot and hold of 1-20 m moves per controller.

    python bench/position_control.py                       # the defaults of quadsitl sitl, calm air
    python bench/position_control.py --wind helix-esc      # in the gusty wind of a scenario
    python bench/position_control.py --feedforward 0       # without the acceleration feed-forward

Each row takes off to 2 m, then moves the distance toward north-east by a DO_REPOSITION hold
(``goto``), a 20 Hz offboard position setpoint or a one-waypoint mission, flown in process
(plant, commander and controller of ``python -m autopilot``, tuning.flights.moves) with each
controller's default gains for the ESC-driven ST-450. Columns: overshoot past the target along
the line (m), time to come within 0.10 m (s), whether it stayed within 0.10 m from then on,
and the largest distance from the target from 1 s after arriving to the end (at least 10 s).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from autopilot.control.gains import CONTROLLERS, default_preset, load_gains  # noqa: E402
from autopilot.model import load_model  # noqa: E402
from plant.airframe import load_airframe  # noqa: E402
from tuning.flights.moves import ARRIVED_M, KINDS, fly_move  # noqa: E402
from tuning.scenarios import load_scenario  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--controllers", default=",".join(CONTROLLERS))
    p.add_argument("--kinds", default=",".join(KINDS))
    p.add_argument("--distances", default="1,2,5,10,20", help="metres, comma-separated")
    p.add_argument("--heading-deg", type=float, default=45.0, help="direction of the moves")
    p.add_argument("--wind", metavar="SCENARIO", help="fly in this scenario's wind (and seed)")
    p.add_argument("--feedforward", type=float, default=1.0,
                   help="AP_ACC_FF, the weight of the acceleration feed-forward (default 1)")
    args = p.parse_args()
    model, airframe = load_model("st450"), load_airframe()
    wind, seed = None, 0
    if args.wind:
        scenario = load_scenario(args.wind)
        wind, seed = scenario.wind, scenario.seed
    print(f"{'controller':10s} {'gains':12s} {'kind':8s} {'distance m':>10s} {'overshoot m':>11s} "
          f"{'arrival s':>9s} {'stayed':>6s} {'hold m':>7s}")
    worst: dict[str, tuple[float, float]] = {}
    started = time.perf_counter()
    for controller in args.controllers.split(","):
        name = default_preset(controller, "esc")
        gains = load_gains(name)
        for kind in args.kinds.split(","):
            for distance in (float(d) for d in args.distances.split(",")):
                f = fly_move(gains, model, airframe, kind, distance, args.heading_deg, wind=wind,
                             seed=seed, feedforward=args.feedforward)
                print(f"{controller:10s} {name:12s} {kind:8s} {distance:10.1f} {f.overshoot_m:11.3f} "
                      f"{f.arrival_s:9.2f} {'yes' if f.stayed else 'no':>6s} {f.hold_m:7.3f}",
                      flush=True)
                over, hold = worst.get(controller, (-1e9, -1e9))
                worst[controller] = (max(over, f.overshoot_m), max(hold, f.hold_m))
    print(f"\nworst per controller (overshoot bound 0.15 m, hold bound {ARRIVED_M:.2f} m):")
    for controller, (over, hold) in worst.items():
        print(f"  {controller}: overshoot {over:.3f} m, hold {hold:.3f} m")
    print(f"({time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
