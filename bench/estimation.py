"""The estimator on the vehicle: accuracy and consistency on hover-esc, the presets on the
estimate, and what the filter costs.

    python bench/estimation.py [--seeds 20] [--sensors sitl] [--ekf sitl] [--nees-states 8]
                               [--skip-presets] [--skip-cost]

1. hover-esc (60 s at 2 m in the paper's gusty wind), pd-esc-pso, ``--estimator ekf --sensors
   sitl --ekf sitl`` (``--sensors``, ``--ekf`` choose others), one flight per sensor seed: RMS errors of the estimate against the truth after the
   first 5 s (the issue's bounds: horizontal 0.05 m, vertical 0.10 m, velocity 0.05 m/s, tilt
   0.5 deg, yaw 2 deg). Consistency: the flight is flown tick by tick here with the same kernels
   as the in-process loop (checked: the same flight bit for bit), so the filter's own state and
   covariance at its horizon can be read each tick and compared with the truth at that time.
   NEES over the 8 kinematic error states (attitude, velocity, horizontal position; with
   ``--nees-states 6`` attitude and velocity only: on ``realistic`` the GPS's metre-level
   correlated error is an absolute position error no GPS-aided filter can observe, so the
   position's NEES measures the receiver, not the filter; it is then printed on its own; with
   ``5`` tilt and velocity: the realistic compass's hard iron is a heading error the filter has
   no states for, so the yaw's NEES measures the compass). Left out:
   the vertical position, which lives in the baro frame the filter fixed at its start
   (``-p_D = baro altitude - offset``; the offset's error is not a state), and the biases: the
   sitl sensors have none, so their truth is a constant 0 that the filter's random-walk belief
   in a bias cannot be consistent with (in hover, part of them is not even observable). The
   run-averaged NEES at each of the sampled times lies within its 95 % chi-square band
   [chi2(0.025, N 8) / N, chi2(0.975, N 8) / N] for a consistent filter at about 95 % of them. Test ratios are
   EKF2's (sqrt(innovation^2 / (gate^2 S))): their median and 95th percentile over the flights
   (a consistent filter's normalised innovation has a median of 0.67 sigma: 0.13 at a 5-sigma
   gate, 0.26 at the heading's 2.6).
2. helix-esc and triangle-esc with the six ESC presets on the truth, on ``sitl`` and on
   ``realistic`` (the autopilot believing its sitl tuning): goodness per axis, scored on the
   truth.
3. Cost: the in-process helix-esc on the truth and on the filter (real-time factors and their
   ratio), a forked lockstep pair's wall time per tick on both (its round trip swings by tens
   of us from run to run on a shared host, more than the filter costs: so also the autopilot's
   compute per tick, from a datagram's arrival to its answer, which leaves out the sockets'
   wake-ups, and the parts of a tick that differ, each timed alone in warm and in cold caches:
   the autopilot's decode and filter, the plant's sensors), and the batch throughput of 100
   vehicles on both (in interleaved pairs of runs, the ratio of each pair: a shared host's
   throughput swings by a third from run to run).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from autopilot.control.flight_controller import FlightController
from autopilot.failures import new_failure_state
from autopilot.sensing import sense_and_estimate
from link.hil_sensors import W_COUNT, W_FIELDS, W_SENSOR
from link.mavlink import UdpEndpoint
from autopilot.control.gains import load_gains, pack_gains
from autopilot.estimation.ekf import covariance, ekf_tick, horizon_state, new_memory
from autopilot.estimation.inputs import inputs_from_wire
from autopilot.estimation.layout import (I_COUNT, ST_COUNT, ST_HGT_TEST_RATIO, ST_MAG_TEST_RATIO,
                                         ST_POS_TEST_RATIO, ST_VEL_TEST_RATIO)
from autopilot.estimation.params import load_ekf_params
from plant.sensors.profile import load_sensors
from plant.vehicle import Plant
from tuning.analysis.estimation import estimation_errors
from tuning.analysis.scoring import score
from tuning.flights.inprocess import simulate
from tuning.flights.pairs import fly_over_link
from tuning.flights.setup import FlightSetup
from tuning.flights.template import warm_template
from tuning.scenarios import load_scenario

PRESETS = ("pd-esc-ga", "pd-esc-pso", "smc-esc-ga", "smc-esc-pso", "bsc-esc-ga", "bsc-esc-pso")
KEPT = np.r_[0:8]  # attitude, velocity, horizontal position (see the module docstring)
POSITION = np.r_[6:8]  # horizontal position alone
NEES_STATES = {8: KEPT, 6: np.r_[0:6], 5: np.r_[0:2, 3:6]}  # --nees-states
RATIOS = {"velocity": ST_VEL_TEST_RATIO, "position": ST_POS_TEST_RATIO,
          "height": ST_HGT_TEST_RATIO, "heading": ST_MAG_TEST_RATIO}


def on_filter(scenario: str, preset: str, sensors: str = "sitl", seed: int = 0) -> FlightSetup:
    setup = FlightSetup.of(load_scenario(scenario), load_gains(preset))
    return dataclasses.replace(setup, estimator="ekf", sensors=load_sensors(sensors),
                               sensor_seed=seed)


def fly_tick_by_tick(setup: FlightSetup, every: int = 25, kept: np.ndarray = KEPT):
    """The in-process flight of ``setup`` (no link, no failures) unrolled in Python: returns
    (truth (n, 13), estimate (n, 13), NEES samples, test ratios (n, 4))."""
    config = setup.plant_config()
    plant = Plant(setup.airframe, config.physics_rate_hz, actuator=config.actuator,
                  wind=config.wind_model(), state=config.initial_state())
    controller = FlightController(setup.gains, setup.model, config.physics_rate_hz)
    suite = config.sensor_suite(plant.state[0])
    t_s, reference = setup.reference_table()
    o = setup.origin
    origin, params = np.array([o.lat_deg, o.lon_deg, o.alt_m]), setup.ekf_parameters()
    memory, inputs = new_memory(1), np.zeros((1, I_COUNT))
    estimate, status = np.zeros((1, 13)), np.zeros((1, ST_COUNT))
    truth, est, ratios, nees = [], [], [], []
    for k in range(t_s.size):
        x = plant.state[0]
        truth.append(x[:13].copy())
        inputs_from_wire(k * config.tick_us / 1e6, suite.row(k, x, plant.last_wind), origin,
                         inputs[0])
        ekf_tick(inputs, params, memory, estimate, status)
        est.append(estimate[0].copy())
        ratios.append(status[0, list(RATIOS.values())].copy())
        if k % every == 0 and t_s[k] >= 5.0:
            nees.append([_nees(memory[0], truth, config.tick_us / 1e6, states)
                         for states in (kept, POSITION)])
        command = controller.update(k, estimate, reference[k], True)
        plant.step(command, controller.substeps)
    return np.array(truth), np.array(est), np.array(nees), np.array(ratios)


def _nees(memory_row: np.ndarray, truth: list, tick_s: float, kept: np.ndarray = KEPT) -> float:
    """e^T P^-1 e of the horizon state against the truth at the horizon time (``kept`` error
    states)."""
    h = horizon_state(memory_row)
    x = truth[int(round(h.time_s / tick_s))]
    q_true, q_est = x[[7, 8, 9, 6]], np.r_[h.q[1:], h.q[0]]  # scipy: x y z w
    theta = (Rotation.from_quat(q_true) * Rotation.from_quat(q_est).inv()).as_rotvec()
    error = np.r_[theta, x[3:6] - h.v, x[0:3] - h.p, -h.gyro_bias, -h.accel_bias][kept]
    p = covariance(memory_row)[np.ix_(kept, kept)]
    return float(error @ np.linalg.solve(p, error))


def hover(seeds: int, sensors: str = "sitl", ekf: str = "sitl", n_states: int = 8) -> None:
    print(f"hover-esc, pd-esc-pso, ekf ({ekf} tuning) on {sensors} sensors, {seeds} sensor seeds "
          "(errors after 5 s)")
    kept = NEES_STATES[n_states]
    rows, nees, ratios = [], [], []
    for seed in range(seeds):
        setup = dataclasses.replace(on_filter("hover-esc", "pd-esc-pso", sensors, seed),
                                    ekf=load_ekf_params(ekf))
        truth, est, n, r = fly_tick_by_tick(setup, kept=kept)
        if seed == 0:  # the unrolled flight is the in-process one
            log = simulate(setup)
            assert np.array_equal(log.odometry[:, 0], truth) and np.array_equal(log.estimate[:, 0], est)
        log = simulate(setup)
        e = estimation_errors(log)
        rows.append((e.horizontal_m, e.vertical_m, e.velocity_m_s, e.tilt_deg, e.yaw_deg))
        nees.append(n)
        ratios.append(r[log.t_s >= 5.0])
    rows = np.array(rows)
    print(f"  {'':<8}{'horizontal m':>14}{'vertical m':>12}{'velocity m/s':>14}{'tilt deg':>10}"
          f"{'yaw deg':>9}")
    for name, values in (("mean", rows.mean(0)), ("worst", rows.max(0)),
                         ("bound", (0.05, 0.10, 0.05, 0.5, 2.0))):
        print(f"  {name:<8}" + "".join(f"{v:>{w}.3f}" for v, w in zip(values, (14, 12, 14, 10, 9))))
    nees = np.array(nees)  # (seeds, samples, kept / position)
    for i, (what, dof) in enumerate(((f"{len(kept)} states", len(kept)),
                                     ("horizontal position alone", 2))):
        if i == 1 and len(kept) == 8:
            break
        averaged = nees[:, :, i].mean(axis=0)
        low, high = chi2.ppf(0.025, seeds * dof) / seeds, chi2.ppf(0.975, seeds * dof) / seeds
        inside = np.mean((averaged >= low) & (averaged <= high))
        print(f"  NEES ({what}, {nees.shape[1]} times from 5 s): time average "
              f"{averaged.mean():.2f} (expected {dof}); run-averaged within [{low:.2f}, "
              f"{high:.2f}] at {100 * inside:.1f} % of times (consistent: about 95 %)")
    r = np.concatenate(ratios)
    print("  test ratios (EKF2's; 1 rejects), median / 95th percentile: " + ", ".join(
        f"{name} {np.median(r[:, i][r[:, i] > 0]):.2f} / "
        f"{np.percentile(r[:, i][r[:, i] > 0], 95):.2f}" for i, name in enumerate(RATIOS)))


def presets(realistic_ekf: str = "sitl") -> None:
    print("\nsix ESC presets, goodness % x/y/z on the truth | ekf on sitl | ekf "
          f"({realistic_ekf} tuning) on realistic")
    for preset in PRESETS:
        for scenario in ("helix-esc", "triangle-esc"):
            cells = []
            for sensors in (None, "sitl", "realistic"):
                setup = (FlightSetup.of(load_scenario(scenario), load_gains(preset))
                         if sensors is None else on_filter(scenario, preset, sensors))
                if sensors == "realistic":
                    setup = dataclasses.replace(setup, ekf=load_ekf_params(realistic_ekf))
                result = score(simulate(setup))
                cells.append("/".join(f"{result.metrics[a].goodness_pct:.2f}" for a in "xyz"))
            print(f"  {preset:<12}{scenario:<14}" + " | ".join(cells))


def _per_call_us(call, n: int = 2000) -> float:
    """The best of three mean times of ``call(k)`` over ``n`` calls, us."""
    best = np.inf
    for _ in range(3):
        began = time.perf_counter()
        for k in range(n):
            call(k)
        best = min(best, (time.perf_counter() - began) / n * 1e6)
    return best


def _per_call_cold_us(call, n: int = 400) -> float:
    """The median time of ``call(k)`` with the caches evicted before each call (8 MB written
    through them, as a lockstep tick's socket calls and the other process's work do), us."""
    junk, times = np.ones(1 << 20), []
    for k in range(n):
        junk += 1.0
        began = time.perf_counter()
        call(k)
        times.append(time.perf_counter() - began)
    return float(np.median(times)) * 1e6


def tick_parts(truth: FlightSetup, filt: FlightSetup) -> None:
    """What a lockstep tick does differently on the filter, each part timed alone on a hover's
    readings (the rest of the tick, the controller and the physics, is the same code)."""
    x = filt.plant_config().initial_state()
    readings = {name: setup.plant_config().sensor_suite(x) for name, setup in
                (("ideal", truth), ("sitl", filt))}
    wind = np.zeros(6)
    rows = {name: np.array([suite.row(k, x, wind) for k in range(6000)])
            for name, suite in readings.items()}
    endpoint = UdpEndpoint(("127.0.0.1", 0))
    hot = endpoint.hot
    hot.warm_up()
    datagrams = [hot.sensor_datagram(k * 2000, r[W_SENSOR:W_SENSOR + 13], x[:13], int(r[W_FIELDS]))
                 for k, r in enumerate(rows["sitl"][:2000])]
    wire = np.zeros(W_COUNT)
    o = filt.origin
    origin, params = np.array([o.lat_deg, o.lon_deg, o.alt_m]), filt.ekf_parameters()
    table, failures = np.zeros((0, 4), dtype=np.int64), new_failure_state()[None]
    memory, inputs = new_memory(1), np.zeros((1, I_COUNT))
    estimate, status = np.zeros((1, 13)), np.zeros((1, ST_COUNT))
    for k in range(4000):  # the filter aligned and running, as in flight
        sense_and_estimate(k, k * 0.002, rows["sitl"][k][None], origin, table, failures, inputs,
                           params, memory, estimate, status)
    odometry = _per_call_us(lambda k: hot.odometry(datagrams[k]))
    sensor_row = _per_call_us(lambda k: hot.sensor_row(datagrams[k], wire))
    tail = rows["sitl"][4000:]
    step = [4000]

    def estimate_next(_k: int) -> None:
        k = step[0]
        sense_and_estimate(k, k * 0.002, rows["sitl"][k % 6000][None], origin, table, failures,
                           inputs, params, memory, estimate, status)
        step[0] = k + 1 if k + 1 < 6000 else 4000

    filter_us = _per_call_us(lambda k: sense_and_estimate(
        4000 + k, (4000 + k) * 0.002, tail[k][None], origin, table, failures, inputs, params,
        memory, estimate, status))
    cold = {"odometry": _per_call_cold_us(lambda k: hot.odometry(datagrams[k])),
            "sensor_row": _per_call_cold_us(lambda k: hot.sensor_row(datagrams[k], wire)),
            "filter": _per_call_cold_us(estimate_next)}
    endpoint.close()
    suites = {}
    for name, setup in (("ideal", truth), ("sitl", filt)):
        suite = setup.plant_config().sensor_suite(x)
        suites[name] = _per_call_us(lambda k, s=suite: s.row(s.tick, x, wind), n=1000)
    ekf_side = sensor_row + filter_us
    print(f"  a lockstep tick's parts alone (us): autopilot on the truth decodes ODOMETRY "
          f"{odometry:.1f}; on the filter it decodes HIL_SENSOR {sensor_row:.1f} and runs "
          f"sense_and_estimate {filter_us:.1f} (+{ekf_side - odometry:.1f}); plant sensors ideal "
          f"{suites['ideal']:.1f}, sitl {suites['sitl']:.1f} "
          f"({suites['sitl'] - suites['ideal']:+.1f}); HIL_GPS (8 Hz) adds its pymavlink "
          f"encode and decode on one tick in 62")
    print(f"  so a lockstep tick on the filter costs "
          f"{ekf_side - odometry + suites['sitl'] - suites['ideal']:+.1f} us of computing in warm "
          f"caches; in a process each tick starts with cold ones (socket calls, the other "
          f"process), timed so (median, caches evicted before each call): ODOMETRY decode "
          f"{cold['odometry']:.1f} us; HIL_SENSOR decode {cold['sensor_row']:.1f} and "
          f"sense_and_estimate {cold['filter']:.1f} us "
          f"({cold['sensor_row'] + cold['filter'] - cold['odometry']:+.1f})")


def cost() -> None:
    print("\ncost")
    truth = FlightSetup.of(load_scenario("helix-esc"), load_gains("pd-esc-pso"))
    filt = on_filter("helix-esc", "pd-esc-pso")
    walls = {"truth": [], "ekf": []}
    for setup in (truth, filt):
        simulate(dataclasses.replace(setup, scenario=dataclasses.replace(setup.scenario,
                                                                         duration_s=0.1)))
    for _ in range(5):  # interleaved, the best of each
        for name, setup in (("truth", truth), ("ekf", filt)):
            walls[name].append(simulate(setup).wall_s)
    walls = {name: min(values) for name, values in walls.items()}
    d = truth.scenario.duration_s
    print(f"  in-process helix-esc ({d:g} s): truth {d / walls['truth']:.0f}x real time, ekf "
          f"{d / walls['ekf']:.0f}x real time (ekf / truth wall {walls['ekf'] / walls['truth']:.2f})")
    short = dataclasses.replace(truth.scenario, duration_s=10.0)
    per_tick = {"truth": [], "ekf": []}
    compute = {"truth": [], "ekf": []}
    for _ in range(21):  # interleaved pairs: the host's noise is tens of us, so per-pair deltas
        for name, setup in (("truth", truth), ("ekf", filt)):
            stats = fly_over_link(dataclasses.replace(setup, scenario=short), fork=True)[1]
            per_tick[name].append(stats["round_trip_p50_s"] * 1e6)
            compute[name].append(stats["autopilot_compute_p50_s"] * 1e6)
    deltas = np.array(per_tick["ekf"]) - np.array(per_tick["truth"])
    compute_deltas = np.array(compute["ekf"]) - np.array(compute["truth"])
    print(f"  lockstep pair (forked), round trip per tick p50 over 21 interleaved pairs: truth "
          f"median {np.median(per_tick['truth']):.0f} us (best {min(per_tick['truth']):.0f}), "
          f"ekf median {np.median(per_tick['ekf']):.0f} us (best {min(per_tick['ekf']):.0f}); "
          f"ekf - truth per pair: median {np.median(deltas):+.0f} us, quartiles "
          f"{np.percentile(deltas, 25):+.0f} / {np.percentile(deltas, 75):+.0f} us; of it the "
          f"autopilot's compute (datagram in to answer out, p50): truth "
          f"{np.median(compute['truth']):.0f} us, ekf {np.median(compute['ekf']):.0f} us, per "
          f"pair {np.median(compute_deltas):+.1f} us (quartiles "
          f"{np.percentile(compute_deltas, 25):+.1f} / {np.percentile(compute_deltas, 75):+.1f})")
    tick_parts(truth, filt)
    matrix = np.tile(pack_gains(truth.gains), (100, 1))
    rates = {"truth": [], "ekf": []}
    for _ in range(9):  # interleaved pairs: each ratio is of two runs under the same host load
        for name, setup in (("truth", truth), ("ekf", filt)):
            log = simulate(dataclasses.replace(setup, scenario=short), n_vehicles=100,
                           gain_matrix=matrix)
            rates[name].append(100 * log.t_s.size / log.wall_s)
    ratios = np.array(rates["ekf"]) / np.array(rates["truth"])
    print(f"  batch of 100 vehicles, 10 s helix-esc, 9 interleaved pairs: truth "
          f"{np.median(rates['truth']) / 1e3:.0f} k vehicle-ticks/s (best "
          f"{max(rates['truth']) / 1e3:.0f} k), ekf {np.median(rates['ekf']) / 1e3:.0f} k (best "
          f"{max(rates['ekf']) / 1e3:.0f} k); ekf / truth per pair: median {np.median(ratios):.2f}, "
          f"range {ratios.min():.2f}-{ratios.max():.2f}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--sensors", default="sitl", help="the hover's sensor profile")
    p.add_argument("--ekf", default="sitl", help="the hover's filter tuning (name or file)")
    p.add_argument("--nees-states", type=int, choices=sorted(NEES_STATES), default=8,
                   help="8: attitude, velocity, horizontal position; 6: attitude, velocity; "
                        "5: tilt, velocity")
    p.add_argument("--realistic-ekf", default="sitl",
                   help="the tuning the presets fly on the realistic profile")
    p.add_argument("--skip-presets", action="store_true")
    p.add_argument("--skip-cost", action="store_true")
    args = p.parse_args()
    warm_template()
    began = time.perf_counter()
    hover(args.seeds, args.sensors, args.ekf, args.nees_states)
    if not args.skip_presets:
        presets(args.realistic_ekf)
    if not args.skip_cost:
        cost()
    print(f"\n({time.perf_counter() - began:.0f} s)")


if __name__ == "__main__":
    main()
