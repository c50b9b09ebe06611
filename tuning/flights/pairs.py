"""A flight setup flown by a real plant process and a real autopilot process over UDP.

Spawned pairs are two fresh interpreters (``python -m plant``, ``python -m autopilot``) started
with the command lines of the setup; forked pairs are built from the same setup in this warm
process and forked (``tuning.flights.template``). Each process writes what it saw per tick to
an .npz log, and the two logs are joined into the same ``FlightLog`` the in-process flight
gives (truth from the plant in float64; references and inputs from the autopilot), so both are
scored by the same code.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from autopilot.control.gains import write_gains
from link.config import dump
from link.launch import ForkedPair, LaunchError, ProcessPair
from link.mavlink import UdpEndpoint
from link.process import install_stop_handlers
from plant.__main__ import arguments as plant_arguments
from plant.sitl import PlantProcess
from tuning.flights.log import FlightLog
from tuning.flights.setup import FlightSetup


class PairTimeout(LaunchError):
    """The pair did not finish its flight within the timeout (both processes were killed)."""


def _run_spawned(setup: FlightSetup, workdir: Path, timeout_s: float, realtime: bool,
                 spin_s: float) -> float:
    """Fly a pair of fresh interpreters to the end of the plant's duration; the start cost, s.

    The airframe, model, gains, sensor profile and filter parameters are written to
    ``workdir`` for the processes to read.
    """
    airframe = dump(setup.airframe, workdir / "airframe.yaml")
    model = dump(setup.model, workdir / "model.yaml")
    gains = write_gains(setup.gains, workdir / "gains.yaml")
    sensors = dump(setup.sensors, workdir / "sensors.yaml")
    ekf = dump(setup.ekf, workdir / "ekf.yaml")
    plant_args = plant_arguments(setup.plant_config(realtime=realtime, spin_s=spin_s,
                                                    log_path=workdir / "plant.npz"), airframe,
                                 sensors)
    autopilot_args = setup.autopilot_arguments(gains, model, workdir / "autopilot.npz", ekf)
    t0 = time.perf_counter()
    with ProcessPair(plant_args, autopilot_args + ["--exit-after-s", "5"]) as pair:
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


def _run_forked(setup: FlightSetup, workdir: Path, timeout_s: float, realtime: bool,
                spin_s: float) -> float:
    """Fly a pair forked from this warm process; the start cost (building both loops, forking).

    Both loops are built here from the setup, the plant's socket bound before the autopilot is
    built, so both children start at once. The autopilot is stopped as soon as the plant has
    flown the duration.
    """
    t0 = time.perf_counter()
    plant_link = UdpEndpoint(("127.0.0.1", 0))
    plant = PlantProcess(setup.plant_config(realtime=realtime, spin_s=spin_s,
                                            log_path=workdir / "plant.npz"), plant_link)
    autopilot_link = UdpEndpoint(("127.0.0.1", 0), plant_link.address)
    autopilot = setup.autopilot(autopilot_link, spin_s=spin_s, log_path=workdir / "autopilot.npz")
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


def fly_over_link(setup: FlightSetup, *, realtime: bool = False, timeout_s: float | None = None,
                  fork: bool = False, spin_s: float = 0.0005) -> tuple[FlightLog, dict]:
    """Fly ``setup`` with a plant and an autopilot process; (flight log, link statistics).

    ``fork`` forks the pair from this process (which should be warm, ``tuning.flights.template``)
    instead of starting two interpreters; ``spin_s`` is how long its processes poll their
    socket before sleeping (the processes' ``--spin-us``; 0 when several pairs share a core).
    Raises ``PairTimeout`` after ``timeout_s`` and ``LaunchError`` when a process fails; the
    statistics include the pair's ``start_s``.
    """
    scenario = setup.scenario
    if timeout_s is None:
        timeout_s = 60.0 + (scenario.duration_s * 1.5 if realtime else scenario.duration_s)
    with tempfile.TemporaryDirectory(prefix="quadsitl-") as tmp:
        run = _run_forked if fork else _run_spawned
        start_s = run(setup, Path(tmp), timeout_s, realtime, spin_s)
        plant = dict(np.load(Path(tmp) / "plant.npz"))
        ap = dict(np.load(Path(tmp) / "autopilot.npz"))
    n = plant["t_us"].size
    if n == 0 or ap["t_us"].size == 0:
        raise LaunchError("the flight logged no ticks")
    # the autopilot's latest computation at or before each plant tick (it skips ticks whose
    # sample the link delayed or lost; its inputs are held meanwhile)
    latest = np.clip(np.searchsorted(ap["t_us"], plant["t_us"], side="right") - 1, 0, None)
    # a diverged flight ends early: pad with NaN so it scores as diverged over the full duration
    t_s, reference = setup.reference_table()

    def full(a: np.ndarray) -> np.ndarray:
        return a if a.shape[0] >= t_s.size else np.concatenate(
            [a, np.full((t_s.size - a.shape[0],) + a.shape[1:], np.nan)])

    state = full(plant["state"])
    log = FlightLog(scenario, setup.gains.controller, setup.gains_name, t_s,
                    state[:, None, :13], reference, full(ap["attitude_ref"][latest])[:, None],
                    full(ap["u"][latest])[:, None], full(plant["command"])[:, None],
                    state[:, None, 13:17], float(plant["stats_wall_s"]),
                    setup.airframe.hover_thrust_n,
                    # on the filter the autopilot's odometry is its estimate
                    full(ap["odometry"][latest])[:, None] if setup.estimator == "ekf" else None)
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
    plant (lockstep: send, autopilot, answer); ``autopilot_compute_*``: wall time from a
    sensor datagram's arrival at the autopilot to its answer's send (the autopilot's share of a
    round trip, without the sockets' wake-ups); ``period_*``/``jitter_*``: the autopilot loop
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
    out.update(_percentiles(ap["stats_compute_s"], "autopilot_compute"))
    if realtime:
        periods = ap["stats_periods_s"]
        if periods.size:
            nominal = float(np.median(periods))
            jitter = np.abs(periods - nominal)
            out.update({"period_p50_s": nominal, "period_mean_s": float(periods.mean()),
                        "jitter_p50_s": float(np.percentile(jitter, 50)),
                        "jitter_p99_s": float(np.percentile(jitter, 99)),
                        "jitter_max_s": float(jitter.max()),
                        "missed_deadlines": int((periods > 1.5 * nominal).sum())})
    return out
