"""Speed of the in-process flight: real-time factor and batch throughput.

    python bench/bench_flight.py [--repeat 5]

Figures printed:
* real-time factor of a 10 s helix at 1 kHz physics (500 Hz inner, 100 Hz outer loop, PD);
* the same flight with numba's JIT disabled (the identical code run by CPython), measured in a
  subprocess of this run: the baseline the compiled kernels are compared against;
* batch throughput, vehicle physics steps per second, for 100 vehicles flying the helix at once
  with different gains (the tuner's population), against one vehicle.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys

import numpy as np


def helix_flight(duration_s: float, n_vehicles: int = 1, repeat: int = 3) -> dict:
    from autopilot.control.gains import load_gains, pack_gains
    from autopilot.control.layout import G_COUNT
    from plant.airframe import load_airframe
    from tuning.flights.inprocess import simulate
    from tuning.flights.setup import FlightSetup
    from tuning.scenarios import load_scenario

    airframe = load_airframe()
    scenario = dataclasses.replace(load_scenario("helix"), duration_s=duration_s)
    gains = load_gains("pd-ga")
    rng = np.random.default_rng(0)
    matrix = pack_gains(gains) * rng.uniform(0.9, 1.1, (n_vehicles, G_COUNT))
    short = FlightSetup.of(dataclasses.replace(scenario, duration_s=0.01), gains, airframe)
    simulate(short, n_vehicles=n_vehicles, gain_matrix=matrix)  # load compiled kernels
    walls = []
    for _ in range(repeat):
        log = simulate(FlightSetup.of(scenario, gains, airframe), n_vehicles=n_vehicles, gain_matrix=matrix)
        walls.append(log.wall_s)
    wall = min(walls)
    steps = round(duration_s * scenario.physics_rate_hz) * n_vehicles
    return {"wall_s": wall, "rtf": duration_s / wall, "vehicle_steps_per_s": steps / wall}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--_child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args._child:  # the interpreted baseline: one short flight, scaled
        print(json.dumps(helix_flight(1.0, repeat=1)))
        return

    compiled = helix_flight(10.0, repeat=args.repeat)
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    child = subprocess.run([sys.executable, __file__, "--_child"], env=env, check=True,
                           capture_output=True, text=True)
    interpreted = json.loads(child.stdout)
    batch = helix_flight(10.0, n_vehicles=100, repeat=max(1, args.repeat // 2))

    print("in-process flight, 10 s helix, physics 1 kHz, inner 500 Hz, outer 100 Hz, PD")
    print(f"  compiled (numba)        wall {compiled['wall_s'] * 1e3:8.1f} ms   "
          f"real-time factor {compiled['rtf']:8.0f}x")
    print(f"  same code, JIT disabled wall {10.0 / interpreted['rtf'] * 1e3:8.1f} ms   "
          f"real-time factor {interpreted['rtf']:8.1f}x   (1 s flight, scaled)")
    print(f"  ratio compiled / interpreted: {compiled['rtf'] / interpreted['rtf']:.0f}x")
    print("batch, 100 vehicles with different gains, same helix")
    print(f"  throughput {batch['vehicle_steps_per_s'] / 1e6:8.2f} M vehicle-steps/s   "
          f"(one vehicle: {compiled['vehicle_steps_per_s'] / 1e6:.2f} M/s, ratio "
          f"{batch['vehicle_steps_per_s'] / compiled['vehicle_steps_per_s']:.1f}x)")


if __name__ == "__main__":
    main()
