"""A scenario flown by a real plant process and a real autopilot process over UDP.

The scenario becomes command-line flags of the two processes; each writes what it saw per tick
to an .npz log, and the two logs are joined into the same ``FlightLog`` the in-process flight
gives (truth from the plant in float64; references and inputs from the autopilot), so both are
scored by the same code.
"""

from __future__ import annotations

import dataclasses
import json
import tempfile
from pathlib import Path

import numpy as np

from autopilot.gains import load_gains
from link.launch import LaunchError, ProcessPair
from plant.airframe import load_airframe
from tuning.flight import FlightLog
from tuning.scenarios import Scenario


def _plant_args(scenario: Scenario, inner_rate_hz: float, airframe: str, log: Path,
                realtime: bool) -> list[str]:
    start = ",".join(f"{v:.17g}" for v in scenario.start_position())
    args = ["--airframe", airframe, "--rate-hz", f"{inner_rate_hz:g}",
            "--physics-rate-hz", f"{scenario.physics_rate_hz:g}", "--actuator", scenario.actuator,
            f"--start-ned={start}", "--hover", "--no-ground",
            "--wind", json.dumps(dataclasses.asdict(scenario.wind)), "--seed", str(scenario.seed),
            "--duration-s", f"{scenario.duration_s:.17g}", "--log", str(log)]
    return args + (["--realtime"] if realtime else [])


def fly_over_link(scenario: Scenario, gains: str, airframe: str, *, realtime: bool = False,
                  timeout_s: float | None = None) -> tuple[FlightLog, dict]:
    """Fly ``scenario`` with a plant and an autopilot process; (flight log, link statistics).

    ``gains`` and ``airframe`` are what the processes' ``--gains`` and ``--airframe`` accept.
    """
    loaded = load_gains(gains)
    af = load_airframe(airframe)
    if timeout_s is None:
        timeout_s = 60.0 + (scenario.duration_s * 1.5 if realtime else scenario.duration_s)
    with tempfile.TemporaryDirectory(prefix="quadsitl-") as tmp:
        plant_log, ap_log = Path(tmp) / "plant.npz", Path(tmp) / "autopilot.npz"
        reference = json.dumps(dataclasses.asdict(scenario.reference))
        with ProcessPair(
                _plant_args(scenario, loaded.options.inner_rate_hz, airframe, plant_log, realtime),
                ["--gains", gains, "--airframe", airframe, "--reference", reference,
                 "--physics-rate-hz", f"{scenario.physics_rate_hz:g}", "--exit-after-s", "0.5",
                 "--log", str(ap_log)]) as pair:
            results = pair.wait(timeout_s)
        for name, (code, _out, err) in results.items():
            if code != 0:
                raise LaunchError(f"{name} exited with {code}: {err.strip()}")
        plant, ap = dict(np.load(plant_log)), dict(np.load(ap_log))
    n = min(plant["t_us"].size, ap["t_us"].size)
    if n == 0 or not np.array_equal(plant["t_us"][:n], ap["t_us"][:n]):
        raise LaunchError("plant and autopilot logs do not cover the same ticks")
    state = plant["state"][:n]
    log = FlightLog(scenario, loaded.controller, gains, plant["t_us"][:n] / 1e6,
                    state[:, None, :13], ap["reference"][:n], ap["attitude_ref"][:n, None],
                    ap["u"][:n, None], ap["command"][:n, None], state[:, None, 13:17],
                    float(plant["stats_wall_s"]), af.hover_thrust_n)
    round_trip = plant["stats_round_trip_s"]
    link = {"mode": "realtime" if realtime else "lockstep", "ticks": int(n),
            "sensor_messages": int(plant["stats_sensor_messages"]),
            "actuator_messages": int(plant["stats_actuator_messages"]),
            "resends": int(plant["stats_resends"]), "repeats": int(ap["stats_repeats"]),
            "loop_latency_sim_s": 0.0,
            "round_trip_p50_s": float(np.percentile(round_trip, 50)),
            "round_trip_p99_s": float(np.percentile(round_trip, 99)),
            "round_trip_max_s": float(round_trip.max())}
    return log, link
