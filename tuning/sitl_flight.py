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
import time
from pathlib import Path

import numpy as np

from autopilot.gains import Gains, load_gains
from autopilot.sitl import AutopilotProcess, ReferenceCommander
from link.launch import ForkedPair, LaunchError, ProcessPair
from link.mavlink import UdpEndpoint
from link.process import install_stop_handlers
from link.shaping import Impairment
from plant.airframe import Airframe, load_airframe
from plant.sitl import PlantConfig, PlantProcess
from tuning.flight import FlightLog
from tuning.scenarios import Scenario


def _plant_args(scenario: Scenario, inner_rate_hz: float, airframe: str, log: Path,
                realtime: bool, sensor: Impairment, actuator: Impairment, link_seed: int) -> list[str]:
    start = ",".join(f"{v:.17g}" for v in scenario.start_position())
    args = ["--airframe", airframe, "--rate-hz", f"{inner_rate_hz:g}",
            "--physics-rate-hz", f"{scenario.physics_rate_hz:g}", "--actuator", scenario.actuator,
            f"--start-ned={start}", "--hover", "--no-ground",
            "--wind", json.dumps(dataclasses.asdict(scenario.wind)), "--seed", str(scenario.seed),
            "--duration-s", f"{scenario.duration_s:.17g}", "--log", str(log)]
    for side, imp in (("sensor", sensor), ("actuator", actuator)):
        args += [f"--{side}-delay-s", f"{imp.delay_s:.17g}", f"--{side}-jitter-s",
                 f"{imp.jitter_s:.17g}", f"--{side}-loss", f"{imp.loss:.17g}"]
    return args + ["--link-seed", str(link_seed)] + (["--realtime"] if realtime else [])


class PairTimeout(LaunchError):
    """The pair did not finish its flight within the timeout (both processes were killed)."""


def _run_pair(plant_args: list[str], autopilot_args: list[str], timeout_s: float) -> float:
    """Fly a pair of fresh interpreters to the end of the plant's duration; the start cost, s."""
    t0 = time.perf_counter()
    with ProcessPair(plant_args, autopilot_args + ["--exit-after-s", "0.5"]) as pair:
        start_s = time.perf_counter() - t0
        try:
            results = pair.wait(timeout_s)
        except LaunchError as exc:
            raise PairTimeout(str(exc)) from None
    for name, (code, _out, err) in results.items():
        if code != 0:
            raise LaunchError(f"{name} exited with {code}: {err.strip()}")
    return start_s


def _serve(process, endpoint: UdpEndpoint) -> int:
    """A forked child's life: the process's loop until done or stopped, then close its socket."""
    install_stop_handlers(process)
    process.run()
    endpoint.close()
    return 0


def _run_forked_pair(scenario: Scenario, gains: Gains, airframe: Airframe, workdir: Path,
                     timeout_s: float, realtime: bool, sensor: Impairment, actuator: Impairment,
                     link_seed: int, spin_s: float) -> float:
    """Fly a pair forked from this warm process; the start cost (building both loops, forking).

    The loops are built here with the same settings the command lines of ``_plant_args`` give
    (tests check both paths fly the same flight bit for bit), the plant's socket bound before
    the autopilot is built, so both children start at once. The autopilot is stopped as soon
    as the plant has flown the duration.
    """
    t0 = time.perf_counter()
    plant_link = UdpEndpoint(("127.0.0.1", 0))
    plant = PlantProcess(PlantConfig(
        airframe=airframe, control_rate_hz=gains.options.inner_rate_hz,
        physics_rate_hz=scenario.physics_rate_hz, actuator=scenario.actuator,
        wind=scenario.wind, seed=scenario.seed, start_ned_m=tuple(scenario.start_position()),
        start_hovering=True, ground=False, duration_s=scenario.duration_s, realtime=realtime,
        sensor_link=sensor, actuator_link=actuator, link_seed=link_seed, spin_s=spin_s,
        log_path=workdir / "plant.npz"), plant_link)
    autopilot_link = UdpEndpoint(("127.0.0.1", 0), plant_link.address)
    autopilot = AutopilotProcess(
        gains, airframe, autopilot_link,
        ReferenceCommander(scenario.reference, 1.0 / gains.options.inner_rate_hz),
        physics_rate_hz=scenario.physics_rate_hz, log_path=workdir / "autopilot.npz",
        spin_s=spin_s)
    try:
        with ForkedPair(lambda: _serve(plant, plant_link), lambda: _serve(autopilot, autopilot_link),
                        workdir) as pair:
            start_s = time.perf_counter() - t0
            if pair.wait("plant", timeout_s) is None:
                raise PairTimeout(f"the pair did not finish within {timeout_s:g} s")
            pair.terminate("autopilot")
            for name, code in pair.codes.items():
                if code != 0:
                    raise LaunchError(f"{name} exited with {code}: {pair.stderr(name).strip()}")
    finally:  # the children held their own copies
        plant_link.close()
        autopilot_link.close()
    return start_s


def fly_over_link(scenario: Scenario, gains: str | Gains, airframe: str | Airframe, *,
                  realtime: bool = False,
                  sensor: Impairment = Impairment(), actuator: Impairment = Impairment(),
                  link_seed: int = 0, timeout_s: float | None = None,
                  fork: bool = False, spin_s: float = 0.0005) -> tuple[FlightLog, dict]:
    """Fly ``scenario`` with a plant and an autopilot process; (flight log, link statistics).

    ``gains`` and ``airframe`` are what the processes' ``--gains`` and ``--airframe`` accept
    (or, with ``fork``, loaded objects); ``sensor`` and ``actuator`` impair the two directions
    of the link (seeded by ``link_seed``). ``fork`` forks the pair from this process (which
    should be warm, ``tuning.template``) instead of starting two interpreters; ``spin_s`` is
    how long its processes poll their socket before sleeping (the processes' ``--spin-us``;
    0 when several pairs share a core). Raises ``PairTimeout`` after ``timeout_s`` and
    ``LaunchError`` when a process fails; the statistics include the pair's ``start_s``.
    """
    loaded = gains if not isinstance(gains, (str, Path)) else load_gains(gains)
    af = airframe if not isinstance(airframe, (str, Path)) else load_airframe(airframe)
    gains_name = str(gains) if isinstance(gains, (str, Path)) else loaded.source
    if timeout_s is None:
        timeout_s = 60.0 + (scenario.duration_s * 1.5 if realtime else scenario.duration_s)
    with tempfile.TemporaryDirectory(prefix="quadsitl-") as tmp:
        plant_log, ap_log = Path(tmp) / "plant.npz", Path(tmp) / "autopilot.npz"
        reference = json.dumps(dataclasses.asdict(scenario.reference))
        if fork:
            start_s = _run_forked_pair(scenario, loaded, af, Path(tmp), timeout_s, realtime,
                                       sensor, actuator, link_seed, spin_s)
        else:
            start_s = _run_pair(
                _plant_args(scenario, loaded.options.inner_rate_hz, str(airframe), plant_log,
                            realtime, sensor, actuator, link_seed),
                ["--gains", str(gains), "--airframe", str(airframe), "--reference", reference,
                 "--physics-rate-hz", f"{scenario.physics_rate_hz:g}", "--log", str(ap_log)],
                timeout_s)
        plant, ap = dict(np.load(plant_log)), dict(np.load(ap_log))
    n = plant["t_us"].size
    if n == 0 or ap["t_us"].size == 0:
        raise LaunchError("the flight logged no ticks")
    # the autopilot's latest computation at or before each plant tick (it skips ticks whose
    # sample the link delayed or lost; its inputs are held meanwhile)
    latest = np.clip(np.searchsorted(ap["t_us"], plant["t_us"], side="right") - 1, 0, None)
    # a diverged flight ends early: pad with NaN so it scores as diverged over the full duration
    total = int(round(scenario.duration_s * loaded.options.inner_rate_hz))
    tick_s = 1.0 / loaded.options.inner_rate_hz

    def full(a: np.ndarray) -> np.ndarray:
        return a if a.shape[0] >= total else np.concatenate(
            [a, np.full((total - a.shape[0],) + a.shape[1:], np.nan)])

    state = full(plant["state"])
    reference = scenario.reference(np.arange(total) * tick_s)
    log = FlightLog(scenario, loaded.controller, gains_name, np.arange(total) * tick_s,
                    state[:, None, :13], reference, full(ap["attitude_ref"][latest])[:, None],
                    full(ap["u"][latest])[:, None], full(plant["command"])[:, None],
                    state[:, None, 13:17], float(plant["stats_wall_s"]), af.hover_thrust_n)
    return log, {**link_statistics(plant, ap, realtime, int(n)), "start_s": start_s}


def _percentiles(values: np.ndarray, name: str) -> dict:
    if values.size == 0:
        return {}
    return {f"{name}_p50_s": float(np.percentile(values, 50)),
            f"{name}_p99_s": float(np.percentile(values, 99)), f"{name}_max_s": float(values.max())}


def link_statistics(plant: dict, ap: dict, realtime: bool, ticks: int) -> dict:
    """The ``link`` object of ``quadsitl fly --json``: message counts, losses and latencies.

    ``loop_latency_*``: simulated time from a sensor sample to the moment the actuator answer
    computed from it takes effect in the plant; ``round_trip_*``: wall time per tick of the
    plant (lockstep: send, autopilot, answer); ``period_*``/``jitter_*``: the autopilot loop
    on the wall clock (real time).
    """
    out = {"mode": "realtime" if realtime else "lockstep", "ticks": ticks,
           "diverged": bool(plant["stats_diverged"]),
           "sensor_messages": int(plant["stats_sensor_messages"]),
           "actuator_messages": int(plant["stats_actuator_messages"]),
           "resends": int(plant["stats_resends"]), "repeats": int(ap["stats_repeats"]),
           "sensor_lost": int(plant["stats_sensor_lost"]),
           "actuator_lost": int(plant["stats_actuator_lost"]),
           "latency_samples": int(plant["stats_loop_latency_s"].size)}
    out.update(_percentiles(plant["stats_loop_latency_s"], "loop_latency"))
    out.update(_percentiles(plant["stats_round_trip_s"], "round_trip"))
    if realtime:
        periods = ap["stats_periods_s"]
        if periods.size:
            nominal = float(np.median(periods))
            jitter = np.abs(periods - nominal)
            out.update({"period_p50_s": nominal, "jitter_p50_s": float(np.percentile(jitter, 50)),
                        "jitter_p99_s": float(np.percentile(jitter, 99)),
                        "jitter_max_s": float(jitter.max()),
                        "missed_deadlines": int((periods > 1.5 * nominal).sum())})
    return out
