"""Speed and reliability of the flight-test vehicle (``flighttest``), each against a baseline
measured in the same run.

    python bench/flight_tests.py [--spawns 40] [--seconds 20] [--uses 0] [--runs 0]

Figures printed:
* spawn to armable: a vehicle forked by the warm zygote, from the request to the first
  snapshot that says armable (p50, p95, max over ``--spawns``), against two fresh interpreters
  (``python -m plant``, ``python -m autopilot``) started to their readiness messages;
* the API's real-time factor at ``--sitl-speed max`` and 20 over a hover-and-hop flight of
  ``--seconds`` simulated seconds, as wall time per control tick, against the lockstep scenario
  pair of ``quadsitl fly`` (hover-esc, the SITL evaluator's pair) and the UDP round trip between
  two processes (busy-polled and blocking sockets) of the same run;
* ``examples/mavsdk_flight.py`` (MAVSDK-Python) flying ``quadsitl sitl --speed 20``, and two
  of them flying the two vehicles of ``quadsitl sitl --speed 10 --count 2`` at once: each
  plant's real-time factor, against the lockstep pair's tick;
* ``--uses N``: N fixture uses (a pytest run of one test parametrized N times), then the
  processes and UDP ports left behind (0 and 0 is the pass);
* ``--runs N``: N consecutive runs of ``pytest examples/flight_tests --sitl-speed 20``, the
  failures;
* ``--beside-sitl``: the examples (``pytest -n 2``) beside an interactive ``quadsitl sitl`` on
  the default ports, watched by a ground station: pytest's exit code, the interactive
  vehicle's longest HEARTBEAT gap, the foreign senders it reported.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from flighttest.launch import VehicleConfig, Zygote  # noqa: E402
from flighttest.vehicle import SitlVehicle  # noqa: E402
from link.readiness import wait_ready  # noqa: E402
from udp_floor import udp_round_trip_s  # noqa: E402  (bench/, the script's folder)

TICK_HZ = 500.0


def spawn_to_armable(zygote: Zygote, workdir: Path, count: int) -> np.ndarray:
    out = []
    for i in range(count):
        began = time.perf_counter()
        vehicle = SitlVehicle(VehicleConfig(speed=None), workdir / f"spawn-{i}", zygote)
        vehicle.wait_armable()
        out.append(time.perf_counter() - began)
        vehicle.close()
    return np.array(out)


def fresh_interpreters(workdir: Path, count: int) -> np.ndarray:
    """Two fresh interpreters, plant then autopilot, to their readiness messages."""
    out = []
    for i in range(count):
        began = time.perf_counter()
        procs = []
        r, w = os.pipe()
        procs.append(subprocess.Popen([sys.executable, "-m", "plant", "--port", "0",
                                       "--ready-fd", str(w), "--sensors", "sitl"],
                                      pass_fds=(w,), cwd=ROOT, stdout=subprocess.DEVNULL))
        os.close(w)
        plant = wait_ready(r, 600.0)["plant"]
        r, w = os.pipe()
        procs.append(subprocess.Popen([sys.executable, "-m", "autopilot", "--plant", plant,
                                       "--listen", "--estimator", "ekf", "--ready-fd", str(w)],
                                      pass_fds=(w,), cwd=ROOT, stdout=subprocess.DEVNULL))
        os.close(w)
        wait_ready(r, 600.0)
        out.append(time.perf_counter() - began)
        for proc in procs:
            proc.terminate()
            proc.wait()
    return np.array(out)


def api_flight(zygote: Zygote, workdir: Path, speed: float | None, seconds: float) -> float:
    """Wall time per control tick of a hover and a hop through the API (s)."""
    vehicle = SitlVehicle(VehicleConfig(speed=speed), workdir / f"flight-{speed}", zygote)
    try:
        vehicle.wait_armable()
        vehicle.arm()
        vehicle.takeoff(3.0)
        began_s, began = vehicle.t_s, time.perf_counter()
        vehicle.wait_altitude(2.9, 3.1)
        vehicle.goto(5.0, 2.0, -3.0)
        vehicle.run_for(max(0.0, seconds - (vehicle.t_s - began_s)))
        return (time.perf_counter() - began) / ((vehicle.t_s - began_s) * TICK_HZ)
    finally:
        vehicle.close()


def mavsdk_flights(speed: float, count: int, workdir: Path) -> list[float]:
    """``examples/mavsdk_flight.py`` flown against each vehicle of ``quadsitl sitl --speed
    SPEED --count COUNT`` at once: each plant's real-time factor (simulated over wall time,
    from its truth log), s/s."""
    logs = workdir / f"mavsdk-{speed:g}x{count}"
    logs.mkdir()
    r, w = os.pipe()
    sitl = subprocess.Popen([sys.executable, "-m", "tuning.cli", "sitl", "--speed", repr(speed),
                             "--count", str(count), "--truth-log", str(logs / "truth.npz"),
                             "--ready-fd", str(w)], pass_fds=(w,), cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    try:
        wait_ready(r, 600.0)
        flights = [subprocess.Popen([sys.executable, "examples/mavsdk_flight.py", "--port",
                                     str(14540 + i)], cwd=ROOT, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL) for i in range(count)]
        codes = [flight.wait(timeout=900) for flight in flights]
    finally:
        sitl.send_signal(signal.SIGINT)
        sitl.wait(timeout=60)
    if any(codes):
        raise SystemExit(f"examples/mavsdk_flight.py failed at --speed {speed:g} (exit codes "
                         f"{codes})")
    factors = []
    for log in sorted(logs.glob("truth*.npz")):
        with np.load(log) as truth:
            factors.append(truth["t_us"].shape[0] / TICK_HZ / float(truth["stats_wall_s"]))
    return factors


def lockstep_pair_tick_s(seconds: float) -> float:
    """Wall time per tick (the plant's round trip, p50) of ``quadsitl fly hover-esc``'s
    lockstep pair: two processes, the truth flown, 500 us of polling before sleeping."""
    import dataclasses

    from autopilot.control.gains import load_gains
    from tuning.flights.pairs import fly_over_link
    from tuning.flights.setup import FlightSetup
    from tuning.scenarios import load_scenario
    scenario = dataclasses.replace(load_scenario("hover-esc"), duration_s=seconds)
    stats = fly_over_link(FlightSetup.of(scenario, load_gains("pd-esc-pso")))[1]
    return stats["round_trip_p50_s"]


def leftovers(uses: int, workdir: Path) -> tuple[int, int]:
    """(processes, UDP ports) left behind by ``uses`` fixture uses."""
    test = workdir / "test_uses.py"
    test.write_text("import pytest\n\n@pytest.mark.parametrize('i', range(%d))\n"
                    "def test_use(sitl_vehicle, i):\n    sitl_vehicle.wait_armable()\n" % uses)
    before = udp_ports()
    subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p",
                    "no:xdist", str(test)], cwd=workdir, check=False)
    stale = subprocess.run(["pgrep", "-f", "flighttest.zygote|-m plant|-m autopilot"],
                           capture_output=True, text=True).stdout.split()
    return len(stale), len(udp_ports() - before)


def beside_sitl() -> tuple[int, float, int]:
    """``pytest -n 2 examples/flight_tests`` while an interactive ``quadsitl sitl`` runs on the
    default ports, watched by a ground station on udp 14550: (pytest's exit code, the longest
    gap between the interactive vehicle's HEARTBEATs, s, the lines in which its processes
    said they ignored a foreign sender)."""
    from link.mavlink import UdpEndpoint, mavlink
    sitl = subprocess.Popen([sys.executable, "-m", "tuning.cli", "sitl"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    watch = UdpEndpoint(("127.0.0.1", 14550))
    try:
        deadline = time.monotonic() + 120.0
        while not watch.receive(0.5) and time.monotonic() < deadline:
            pass  # its first HEARTBEAT: the interactive vehicle is up
        tests = subprocess.Popen([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                                  "-n", "2", "examples/flight_tests"], cwd=ROOT,
                                 stdout=subprocess.DEVNULL)
        last, gap = time.monotonic(), 0.0
        while tests.poll() is None:
            for msg in watch.receive(0.2):
                if msg.get_type() == "HEARTBEAT" and msg.type == mavlink.MAV_TYPE_QUADROTOR:
                    now = time.monotonic()
                    gap, last = max(gap, now - last), now
            watch.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, 8, 0, 0, 0, 3))
    finally:
        watch.close()
        sitl.terminate()
        output = sitl.communicate(timeout=30)[0]
    return tests.returncode, gap, sum("ignoring" in line for line in output.splitlines())


def udp_ports() -> set[str]:
    rows = Path("/proc/net/udp").read_text().splitlines()[1:]
    return {row.split()[1] for row in rows if row.split()[1].startswith("0100007F")}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--spawns", type=int, default=40)
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--uses", type=int, default=0)
    p.add_argument("--runs", type=int, default=0)
    p.add_argument("--beside-sitl", action="store_true",
                   help="run the examples beside an interactive quadsitl sitl (default ports)")
    args = p.parse_args()
    if args.beside_sitl:
        code, gap, ignored = beside_sitl()
        print(f"pytest -n 2 examples/flight_tests beside quadsitl sitl: exit code {code}; the "
              f"interactive vehicle's longest HEARTBEAT gap {gap:.2f} s, {ignored} foreign "
              f"senders reported")
        return
    workdir = Path(tempfile.mkdtemp(prefix="bench-flight-tests-"))
    zygote = Zygote(workdir / "zygote")
    try:
        warm = spawn_to_armable(zygote, workdir, args.spawns)
        fresh = fresh_interpreters(workdir, 4)
        print(f"spawn to armable, warm zygote: p50 {np.percentile(warm, 50) * 1e3:.0f} ms, p95 "
              f"{np.percentile(warm, 95) * 1e3:.0f} ms, max {warm.max() * 1e3:.0f} ms over "
              f"{len(warm)}; two fresh interpreters to ready: mean {fresh.mean() * 1e3:.0f} ms "
              f"(ratio {fresh.mean() / np.percentile(warm, 50):.0f}x)")
        busy, blocking = udp_round_trip_s(True), udp_round_trip_s(False)
        pair = lockstep_pair_tick_s(min(args.seconds, 10.0))
        print(f"UDP round trip between two processes: busy-polled {busy * 1e6:.1f} us, blocking "
              f"{blocking * 1e6:.1f} us; lockstep scenario pair (hover-esc): {pair * 1e6:.0f} us "
              f"a tick = {pair / busy:.1f}x the busy-polled floor")
        for speed in (None, 20.0):
            tick = api_flight(zygote, workdir, speed, args.seconds)
            name = "max" if speed is None else f"{speed:g}"
            print(f"flight-test API at --sitl-speed {name}: {tick * 1e6:.0f} us a tick, "
                  f"{1 / (tick * TICK_HZ):.1f}x real time; {tick / pair:.2f}x the lockstep pair's "
                  f"tick")
    finally:
        zygote.close()
    for speed, count in ((20.0, 1), (10.0, 2)):
        factors = mavsdk_flights(speed, count, workdir)
        print(f"examples/mavsdk_flight.py on quadsitl sitl --speed {speed:g}, {count} "
              f"vehicle{'s' if count > 1 else ''}: " + ", ".join(
                  f"{f:.1f}x real time ({1 / (f * TICK_HZ) / pair:.1f}x the lockstep pair's "
                  f"tick)" for f in factors))
    if args.uses:
        processes, ports = leftovers(args.uses, workdir)
        print(f"{args.uses} fixture uses: {processes} processes and {ports} UDP ports left behind")
    if args.runs:
        failures = 0
        for run in range(args.runs):
            done = subprocess.run(
                [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-n", "2",
                 "examples/flight_tests", "--sitl-speed", "20"], cwd=ROOT,
                capture_output=True, text=True)
            if done.returncode != 0:
                failures += 1
                print(f"run {run + 1} failed:\n" + "\n".join(
                    line for line in done.stdout.splitlines() if line.startswith("FAILED")))
        print(f"{args.runs} runs of examples/flight_tests at --sitl-speed 20: {failures} failed")


if __name__ == "__main__":
    main()
