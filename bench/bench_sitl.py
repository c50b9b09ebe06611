"""Speed of the two-process SITL pair: lockstep real-time factor and real-time jitter.

    python bench/bench_sitl.py [--seconds 10]

Figures printed:
* lockstep: a 10 s helix at 1 kHz physics and 250 Hz control flown by a plant process and an
  autopilot process over UDP, as a real-time factor, beside the in-process flight of the same
  scenario measured in this run (the baseline), with the wall time per tick;
* the per-tick cost of the parts of a lockstep round trip, measured one by one in this process:
  physics (4 steps), encoding the sensor datagram, decoding it, control, encoding and decoding
  the answer (the compiled codec of ``link.fastcodec.HotPath``), and a bare UDP ping-pong
  between two processes (the socket floor);
* stock pymavlink encoding and decoding of the same three messages, for comparison;
* real time at 250 Hz and 500 Hz: the autopilot's loop period jitter (p50, p99, max) and the
  deadlines it missed (periods over 1.5x nominal).
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml
from udp_floor import udp_round_trip_s  # bench/, the script's folder


def gains_file(directory: Path, inner_hz: float, outer_hz: float) -> str:
    from autopilot.control.gains import PRESET_DIR
    data = yaml.safe_load((PRESET_DIR / "pd-ga.yaml").read_text())
    data["options"].update(inner_rate_hz=inner_hz, outer_rate_hz=outer_hz)
    path = directory / f"pd-ga-{inner_hz:g}.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def per_us(fn, n: int = 2000) -> float:
    fn()
    began = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - began) / n * 1e6


def breakdown() -> dict[str, float]:
    from pymavlink.dialects.v20 import common as mavlink

    from autopilot.control.flight_controller import FlightController
    from autopilot.control.gains import load_gains
    from autopilot.model import load_model
    from link.hotpath import HotPath
    from plant.airframe import load_airframe
    from plant.vehicle import Plant

    af = load_airframe()
    plant = Plant(af, 1000.0, actuator="ideal")
    hot = HotPath(mavlink.MAVLink(None, srcSystem=1, srcComponent=1))
    hot.warm_up()
    x = plant.state[0]
    v3 = np.array([0.1, 0.2, -9.8])
    s13 = np.concatenate([v3, v3, v3, [1000.0, 0.0, 10.0, 15.0]])
    sensor = hot.sensor_datagram(1, s13, x[:13], 0x1BFF)
    answer = hot.actuator_packet(1, np.full(4, 0.4), True, True)
    controller = FlightController(load_gains("pd-ga"), load_model(), 1000.0)
    odom, ref = x[None, :13].copy(), np.zeros(18)
    out = {
        "physics (4 steps)": per_us(lambda: plant.step(np.full(4, 0.426), 4)),
        "encode sensor datagram": per_us(lambda: hot.sensor_datagram(1, s13, x[:13], 0x1BFF)),
        "decode sensor datagram (odometry)": per_us(lambda: hot.odometry(sensor)),
        "control": per_us(lambda: controller.update(0, odom, ref, True)),
        "encode answer": per_us(lambda: hot.actuator_packet(1, np.full(4, 0.4), True, True)),
        "decode answer": per_us(lambda: hot.actuators(answer)),
        "UDP ping-pong (socket floor)": udp_round_trip_s(False, payload=b"x" * 300) * 1e6,
    }
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    parser = mavlink.MAVLink(None)
    cov = [float("nan")] + [0.0] * 20

    def stock_encode():
        return (mav.hil_sensor_encode(1, *v3, *v3, *v3, 1000.0, 0.0, 10.0, 15.0, 0x1BFF, 0).pack(mav)
                + mav.odometry_encode(1, 1, 1, *x[:3], list(x[6:10]), *x[3:6], *x[10:13], cov, cov,
                                      0, 0, 100).pack(mav),
                mav.hil_actuator_controls_encode(1, [0.4] * 4 + [0.0] * 12, 128, 1).pack(mav))

    packets = stock_encode()
    out["stock pymavlink encode (3 messages)"] = per_us(stock_encode, 1000)
    out["stock pymavlink decode (3 messages)"] = per_us(
        lambda: (parser.parse_buffer(packets[0]), parser.parse_buffer(packets[1])), 1000)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds of helix")
    args = parser.parse_args()

    from autopilot.control.gains import load_gains
    from plant.airframe import load_airframe
    from tuning.flights.inprocess import simulate
    from tuning.flights.pairs import fly_over_link
    from tuning.flights.setup import FlightSetup
    from tuning.scenarios import load_scenario

    scenario = dataclasses.replace(load_scenario("helix"), duration_s=args.seconds)
    with tempfile.TemporaryDirectory() as tmp:
        g250 = gains_file(Path(tmp), 250.0, 50.0)
        g500 = gains_file(Path(tmp), 500.0, 100.0)
        simulate(FlightSetup.of(scenario, load_gains(g250), load_airframe()))
        inprocess = simulate(FlightSetup.of(scenario, load_gains(g250), load_airframe())).wall_s
        log, link = fly_over_link(FlightSetup.of(scenario, load_gains(g250), gains_name=g250))
        ticks = link["ticks"]
        print(f"lockstep pair, {args.seconds:g} s helix, physics 1 kHz, control 250 Hz, PD")
        print(f"  two processes over UDP: wall {log.wall_s:7.3f} s   real-time factor "
              f"{args.seconds / log.wall_s:7.1f}x   {log.wall_s / ticks * 1e6:6.0f} us per tick "
              f"(round trip p50 {link['round_trip_p50_s'] * 1e6:.0f} us)")
        print(f"  in-process (baseline):  wall {inprocess:7.3f} s   real-time factor "
              f"{args.seconds / inprocess:7.0f}x   ratio pair / in-process "
              f"{inprocess / log.wall_s:.3f}")
        print("per-tick parts, measured alone (us):")
        for name, us in breakdown().items():
            print(f"  {name:<40}{us:8.1f}")
        print("real time (wall clock), 5 s helix:")
        short = dataclasses.replace(scenario, duration_s=5.0)
        for rate, gains in ((250, g250), (500, g500)):
            _, rt = fly_over_link(FlightSetup.of(short, load_gains(gains), gains_name=gains), realtime=True)
            print(f"  {rate} Hz: period p50 {rt['period_p50_s'] * 1e3:.3f} ms, jitter p50 "
                  f"{rt['jitter_p50_s'] * 1e3:.3f} ms, p99 {rt['jitter_p99_s'] * 1e3:.3f} ms, "
                  f"max {rt['jitter_max_s'] * 1e3:.3f} ms, missed deadlines "
                  f"{rt['missed_deadlines']} of {rt['ticks']}, loop latency p50 "
                  f"{rt['loop_latency_p50_s'] * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
