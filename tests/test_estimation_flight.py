"""Flights on the estimate: the autopilot's filter over the plant's sensors, in process and as a
lockstep pair of processes (the same kernels: bit for bit the same flight)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink
from relay import Relay

from autopilot.control.gains import load_gains
from link.hotpath import HotPath
from link.shaping import Impairment
from plant.sensors.profile import load_sensors
from tuning.flights.inprocess import simulate
from tuning.flights.pairs import fly_over_link
from tuning.flights.setup import FlightSetup
from tuning.flights.template import warm_template
from tuning.scenarios import load_scenario

FIELDS = ("odometry", "attitude_ref", "u", "command", "rotor_speed")


@pytest.fixture(scope="module", autouse=True)
def warm():
    warm_template()


def on_ekf(scenario: str, duration_s: float, link: Impairment = Impairment(), seed: int = 3):
    sc = dataclasses.replace(load_scenario(scenario), duration_s=duration_s)
    return dataclasses.replace(FlightSetup.of(sc, load_gains("pd-esc-pso")), estimator="ekf",
                               sensors=load_sensors("sitl"), sensor_seed=seed, sensor_link=link,
                               actuator_link=link, link_seed=4)


@pytest.mark.parametrize("link", [Impairment(), Impairment(delay_s=0.001, jitter_s=0.001,
                                                           loss=0.05)], ids=["perfect", "impaired"])
def test_a_lockstep_pair_on_the_estimate_equals_the_in_process_flight(link):
    setup = on_ekf("helix-esc", 2.0, link)
    pair, stats = fly_over_link(setup, fork=True)
    inproc = simulate(setup, wire_float32=True)
    if not link.perfect:
        assert stats["sensor_lost"] > 0 and stats["actuator_lost"] > 0
    for field in FIELDS:
        np.testing.assert_array_equal(getattr(pair, field), getattr(inproc, field), err_msg=field)


def test_the_sensor_seed_sets_the_flight_and_the_estimate_is_not_the_truth():
    a, b, c = (simulate(on_ekf("hover-esc", 3.0, seed=s)) for s in (1, 1, 2))
    np.testing.assert_array_equal(a.odometry, b.odometry)
    np.testing.assert_array_equal(a.estimate, b.estimate)
    assert np.abs(a.odometry - c.odometry).max() > 1e-4
    error = np.abs(a.estimate[:, 0, :3] - a.odometry[:, 0, :3])
    assert 1e-4 < error.max() < 0.3  # noisy, and close



@pytest.mark.parametrize("seed", [1, 5])
def test_a_hover_on_the_estimate_holds_its_point(seed):
    """hover-esc for 20 s on ekf + sitl, scored on the truth: within 0.15 m of the point, and
    the estimate within the issue's bounds of the truth after the first 5 s."""
    log = simulate(on_ekf("hover-esc", 20.0, seed=seed))
    later = log.t_s >= 5.0
    truth, est = log.odometry[later, 0], log.estimate[later, 0]
    assert np.abs(truth[:, :3] - (0.0, 0.0, -2.0)).max() < 0.15
    rms = lambda a: float(np.sqrt(np.mean(a ** 2)))  # noqa: E731
    assert rms(np.linalg.norm(est[:, :2] - truth[:, :2], axis=1)) < 0.05
    assert rms(est[:, 2] - truth[:, 2]) < 0.10
    assert rms(np.linalg.norm(est[:, 3:6] - truth[:, 3:6], axis=1)) < 0.05


def test_two_fresh_interpreters_fly_the_filter_and_its_failures_as_the_in_process_flight():
    """``python -m plant --sensors FILE`` and ``python -m autopilot --estimator ekf --ekf FILE
    --fail ...``: the command lines carry everything (a GPS glitch and a stuck magnetometer
    scheduled mid-flight)."""
    from autopilot.failures import ScheduledFailure
    setup = dataclasses.replace(on_ekf("hover-esc", 1.5), failures=(
        ScheduledFailure("gps", "glitch", 0.5, 0.5), ScheduledFailure("mag", "stuck", 0.8)))
    pair, _ = fly_over_link(setup)
    inproc = simulate(setup, wire_float32=True)
    for field in FIELDS + ("estimate",):
        np.testing.assert_array_equal(getattr(pair, field), getattr(inproc, field), err_msg=field)
    clean = simulate(dataclasses.replace(setup, failures=()), wire_float32=True)
    assert np.abs(clean.estimate - inproc.estimate).max() > 0  # the failures acted


class FalseOdometryRelay(Relay):
    """Between a plant and an autopilot: every ODOMETRY the plant sends is replaced by one of
    a vehicle 30 m away, flying at 5 m/s, upside down (valid values, a correct checksum)."""

    FALSE = np.array([30.0, -30.0, -40.0, 5.0, 5.0, 5.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0])

    def __init__(self, plant_port: int) -> None:
        super().__init__(plant_port)
        self.lies = 0

    def forward(self, data: bytes, target) -> None:
        start, end = HotPath.find(data, mavlink.MAVLINK_MSG_ID_ODOMETRY)
        if target != self.plant and start >= 0:
            stamp = int.from_bytes(data[start + 10:start + 18], "little")
            readings = np.r_[0.0, 0.0, -9.81, np.zeros(6), 950.0, 0.0, 500.0, 15.0]
            lie = HotPath(mavlink.MAVLink(None, 1, 1)).sensor_datagram(stamp, readings,
                                                                       self.FALSE, 0)
            first, last = HotPath.find(lie, mavlink.MAVLINK_MSG_ID_ODOMETRY)
            data = data[:start] + lie[first:last] + data[end:]
            self.lies += 1
        super().forward(data, target)


def test_on_the_filter_the_autopilot_never_reads_odometry(tmp_path):
    """The same spawned flight twice, once with every ODOMETRY replaced by a false one on its
    way: on the filter the plant flies the same states bit for bit."""
    import subprocess
    import sys

    from autopilot.control.gains import write_gains
    from link.config import dump
    from plant.__main__ import arguments

    setup = on_ekf("hover-esc", 1.0)
    files = {"a": dump(setup.airframe, tmp_path / "a.yaml"),
             "m": dump(setup.model, tmp_path / "m.yaml"),
             "g": write_gains(setup.gains, tmp_path / "g.yaml"),
             "s": dump(setup.sensors, tmp_path / "s.yaml"), "e": dump(setup.ekf, tmp_path / "e.yaml")}
    states = []
    for lying in (False, True):
        log = tmp_path / f"plant-{lying}.npz"
        plant = subprocess.Popen(
            [sys.executable, "-m", "plant", "--port", "0",
             *arguments(setup.plant_config(log_path=log), files["a"], files["s"])],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = plant.stdout.readline()
        assert "listening on udp:" in line, line + plant.stderr.read()
        port = int(line.rsplit(":", 1)[1])
        relay = FalseOdometryRelay(port) if lying else None
        autopilot = subprocess.Popen(
            [sys.executable, "-m", "autopilot", "--plant",
             f"127.0.0.1:{relay.port if lying else port}", "--exit-after-s", "0.5",
             *setup.autopilot_arguments(files["g"], files["m"], tmp_path / "ap.npz", files["e"])],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            assert plant.wait(120) == 0 and autopilot.wait(60) == 0
        finally:
            if relay is not None:
                relay.close()
            for p in (plant, autopilot):
                p.kill() if p.poll() is None else None
        if lying:
            assert relay.lies >= 500  # every tick's ODOMETRY was a lie
        states.append(np.load(log)["state"])
    np.testing.assert_array_equal(states[0], states[1])
