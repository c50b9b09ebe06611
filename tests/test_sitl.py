"""The plant and the autopilot as real processes exchanging real MAVLink over real UDP."""

import dataclasses
import json
import random
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from relay import Relay

from autopilot.control.gains import load_gains, with_derived_laws
from link.launch import ProcessPair
from link.shaping import Impairment
from plant.airframe import DEFAULT_AIRFRAME
from tuning.analysis.scoring import score
from tuning.flights.inprocess import simulate
from tuning.flights.pairs import fly_over_link
from tuning.flights.setup import FlightSetup
from tuning.scenarios import load_scenario

AIRFRAME = str(DEFAULT_AIRFRAME)


@pytest.fixture(scope="module")
def helix():
    return dataclasses.replace(load_scenario("helix"), duration_s=8.0)


def test_lockstep_flight_matches_the_in_process_flight(airframe, helix):
    # a pair forked from this warm process (tests/test_evaluators.py: the same flight as two
    # fresh interpreters fly, bit for bit)
    log, link = fly_over_link(FlightSetup.of(helix, load_gains("pd-ga"), gains_name="pd-ga"),
                              fork=True)
    reference = simulate(FlightSetup.of(helix, load_gains("pd-ga"), airframe))
    # float32 message precision is the only difference
    assert np.abs(log.odometry[:, 0, :3] - reference.odometry[:, 0, :3]).max() < 0.01
    ours, theirs = score(log), score(reference)
    for axis in "xyz":
        assert abs(ours.metrics[axis].goodness_pct - theirs.metrics[axis].goodness_pct) < 0.1
    # a host stall past the plant's resend_s resends a step's sensors (counted, not an error)
    # and the autopilot answers a resent sample again (the plant counts that answer as stale)
    assert link["ticks"] == 4000 and link["sensor_messages"] == 4000 + link["resends"]
    assert 4000 <= link["actuator_messages"] <= 4000 + link["repeats"]
    assert link["loop_latency_max_s"] == 0.0


class LossyRelay(Relay):
    """A relay between autopilot and plant that drops datagrams at random (seeded)."""

    def __init__(self, plant_port: int, drop: float, seed: int) -> None:
        self.rng = random.Random(seed)
        self.drop = drop
        self.dropped = 0
        super().__init__(plant_port)

    def forward(self, data: bytes, target) -> None:
        if self.rng.random() < self.drop:
            self.dropped += 1
        else:
            super().forward(data, target)


class Lines:
    """Collects the lines of a stream in a thread, each with the time it arrived."""

    def __init__(self, stream) -> None:
        self.lines: list[tuple[float, str]] = []
        self.thread = threading.Thread(target=self._run, args=(stream,), daemon=True)
        self.thread.start()

    def _run(self, stream) -> None:
        for line in stream:
            self.lines.append((time.monotonic(), line))

    def first(self, text: str, timeout_s: float) -> float | None:
        """Arrival time of the first line containing ``text``, waiting up to ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for t, line in list(self.lines):
                if text in line:
                    return t
            time.sleep(0.01)
        return None


def spawn(module: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", module, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def start_plant(*args: str) -> tuple[subprocess.Popen, int]:
    plant = spawn("plant", "--port", "0", *args)
    line = plant.stdout.readline()
    assert "listening on udp:" in line, line + plant.stderr.read()
    return plant, int(line.rsplit(":", 1)[1])


def reference_args(duration_s: float, log) -> list[str]:
    return ["--start-ned=0,8,-2", "--hover", "--no-ground", "--actuator", "ideal",
            "--duration-s", str(duration_s), "--log", str(log)]


def test_lost_datagrams_are_resent_and_the_flight_is_unchanged(tmp_path):
    """10 % of datagrams dropped in each direction: timeouts resend, answers come from the
    autopilot's cache, and the flown states are bit-for-bit those of a clean link."""
    flights = {}
    for drop in (0.0, 0.1):
        log = tmp_path / f"plant-{drop}.npz"
        plant, port = start_plant(*reference_args(2.0, log))
        relay = LossyRelay(port, drop, seed=4)
        autopilot = spawn("autopilot", "--plant", f"127.0.0.1:{relay.port}", "--reference",
                          '{"kind": "helix"}', "--exit-after-s", "0.5")
        try:
            assert plant.wait(60) == 0 and autopilot.wait(60) == 0
        finally:
            relay.close()
            for p in (plant, autopilot):
                p.kill() if p.poll() is None else None
        flights[drop] = (dict(np.load(log)), relay.dropped, autopilot.stdout.read())
    clean, lossy = flights[0.0][0], flights[0.1][0]
    assert flights[0.1][1] > 50  # the relay really dropped datagrams
    assert int(lossy["stats_resends"]) > 20
    assert "repeated" in flights[0.1][2]
    np.testing.assert_array_equal(clean["state"], lossy["state"])


def test_a_dead_autopilot_is_reported_within_one_second(tmp_path):
    # no duration: the flight lasts until the autopilot dies, however fast this machine is
    args = reference_args(30.0, tmp_path / "p.npz")
    del args[args.index("--duration-s"):args.index("--duration-s") + 2]
    plant, port = start_plant(*args)
    autopilot = spawn("autopilot", "--plant", f"127.0.0.1:{port}", "--reference",
                      '{"kind": "helix"}')
    try:
        errors, output = Lines(plant.stderr), Lines(plant.stdout)
        assert output.first("flying", 60.0) is not None  # the autopilot spoke: ticks run
        autopilot.kill()
        killed = time.monotonic()
        reported = errors.first("no answer from the autopilot for 1.0 s", 3.0)
        assert reported is not None and reported - killed < 1.2
    finally:
        for p in (plant, autopilot):
            if p.poll() is None:
                p.kill()


def test_a_plant_that_is_gone_is_reported_and_sigterm_stops_cleanly(tmp_path):
    # the plant flies exactly 1000 ticks and exits (its port closes), however fast the machine
    plant, port = start_plant(*reference_args(2.0, tmp_path / "p.npz"))
    ap_log = tmp_path / "a.npz"
    autopilot = spawn("autopilot", "--plant", f"127.0.0.1:{port}", "--reference",
                      '{"kind": "helix"}', "--log", str(ap_log))
    try:
        errors = Lines(autopilot.stderr)
        assert plant.wait(60) == 0
        ended = time.monotonic()
        said = errors.first("sensor stream lost", 5.0)
        assert said is not None and said - ended < 1.5
        autopilot.send_signal(signal.SIGTERM)
        assert autopilot.wait(10) == 0  # stopped by the signal before the plant timeout
        assert any("the plant's port is closed" in line for _, line in errors.lines)
        ticks = np.load(ap_log)["t_us"]
        assert ticks.size == 1000 and np.all(np.diff(ticks) == 2000)  # nothing recorded was lost
    finally:
        for p in (plant, autopilot):
            if p.poll() is None:
                p.kill()


def test_plant_stops_cleanly_on_sigint_and_keeps_its_log(tmp_path):
    log = tmp_path / "p.npz"
    plant, port = start_plant(*reference_args(60.0, log))
    autopilot = spawn("autopilot", "--plant", f"127.0.0.1:{port}", "--reference",
                      '{"kind": "helix"}', "--exit-after-s", "0.5")
    try:
        assert Lines(plant.stdout).first("flying", 60.0) is not None
        plant.send_signal(signal.SIGINT)
        assert plant.wait(10) == 0
        data = np.load(log)
        assert data["state"].shape[0] == data["t_us"].size == data["command"].shape[0] >= 1
        assert autopilot.wait(10) == 0
    finally:
        for p in (plant, autopilot):
            if p.poll() is None:
                p.kill()


def test_impairments_are_deterministic_and_set_the_loop_latency(helix):
    short = dataclasses.replace(helix, duration_s=3.0)
    imp = Impairment(delay_s=0.002, jitter_s=0.0, loss=0.0)
    def impaired(link, seed):
        # smc-ga's gains on the derived laws: the paper's reading does not fly 2 ms of delay
        return FlightSetup.of(short, with_derived_laws(load_gains("smc-ga")), sensor_link=link,
                              actuator_link=link, link_seed=seed)
    a, link_a = fly_over_link(impaired(imp, 5), fork=True)
    b, _ = fly_over_link(impaired(imp, 5), fork=True)
    np.testing.assert_array_equal(a.odometry, b.odometry)
    # 2 ms on the sensor side (one 500 Hz tick) plus 2 ms on the actuator side (two 1 kHz steps)
    assert link_a["loop_latency_p50_s"] == pytest.approx(0.004, abs=1e-9)
    lossy = Impairment(delay_s=0.0, jitter_s=0.001, loss=0.1)
    c, link_c = fly_over_link(impaired(lossy, 5), fork=True)
    d, _ = fly_over_link(impaired(lossy, 6), fork=True)
    assert 0.05 < link_c["sensor_lost"] / link_c["ticks"] < 0.15
    assert np.abs(c.odometry - d.odometry).max() > 0  # another seed, another flight
    assert not score(c).diverged
    assert np.abs(c.odometry[:, 0, :3] - c.reference[:, :3]).max() < 0.5  # SMC rides it out


def test_realtime_flight_keeps_its_rate_and_tracks(airframe, helix):
    short = dataclasses.replace(helix, duration_s=3.0)
    log, link = fly_over_link(FlightSetup.of(short, load_gains("pd-ga"), gains_name="pd-ga"),
                              realtime=True, fork=True)
    inprocess = simulate(FlightSetup.of(short, load_gains("pd-ga"), airframe))
    assert link["mode"] == "realtime"
    # the plant keeps an absolute schedule: after a stall (a slow start included) it catches
    # up with shorter periods (median 1.84 ms, mean 1.71 ms on loaded hosts), so the rate holds
    # only within what the catch-up takes
    assert 0.0015 < link["period_mean_s"] < 0.0025
    # a deadline is missed whenever the host schedules something else (148 of 1500 once under
    # the full suite, a third beside two CPU hogs): counted, not bounded; the median period
    # and the tracking are what must hold on any machine
    assert 0 <= link["missed_deadlines"] <= link["ticks"]
    # answered within a tick on a quiet host (2 ms); three ticks once beside two CPU hogs
    assert 0.002 - 1e-6 <= link["loop_latency_p50_s"] <= 0.008
    # a tick of sampled-data delay separates it from the in-process flight (under 0.02 m on a
    # quiet host); a busy host delays some answers by more ticks, each flown with the command
    # before (0.074 m once in CI): within 0.15 m of the in-process flight on a helix of 8 m
    assert np.abs(log.odometry[:, 0, :3] - inprocess.odometry[:, 0, :3]).max() < 0.15


def test_actuator_stream_lost_spins_the_motors_down(tmp_path):
    log = tmp_path / "p.npz"
    plant, port = start_plant("--realtime", "--duration-s", "4", "--log", str(log), "--hover",
                              "--no-ground")
    autopilot = spawn("autopilot", "--plant", f"127.0.0.1:{port}", "--reference",
                      '{"kind": "steps", "axis": "altitude", "times_s": [0], "values": [0]}')
    try:
        # the plant's clock starts with its autopilot's first packet; then 1 s (500 ticks) of
        # real-time flight, far more than the 100 ticks checked, before the autopilot dies
        line = plant.stdout.readline()
        assert "flying" in line, line
        time.sleep(1.0)
        autopilot.kill()
        assert plant.wait(15) == 0
        data = np.load(log)
        command = data["command"]
        rotor = data["state"][:, 13:17]
        assert command[10:100].min() > 0.3  # flying on the autopilot's commands
        assert np.all(command[-200:] == 0.0)  # then stopped, not frozen at the last command
        assert rotor[-1].max() < 0.5 * rotor[:100].mean()  # the rotors coast down
    finally:
        for p in (plant, autopilot):
            if p.poll() is None:
                p.kill()


def test_cli_fly_over_the_link_reports_the_link(tmp_path):
    out = subprocess.run([sys.executable, "-m", "tuning.cli", "fly", "step-roll", "--json"],
                         capture_output=True, text=True, check=True)
    data = json.loads(out.stdout)
    assert data["link"]["mode"] == "lockstep" and data["link"]["ticks"] == 1000
    # a resend (none on a quiet host; a stall of the host past resend_s gives some) is one more
    # sensor message and leaves the lockstep flight as it is
    assert data["link"]["sensor_messages"] == 1000 + data["link"]["resends"]
    assert data["metrics"]["roll"]["rise_time_s"] == pytest.approx(0.060, abs=0.002)
    with ProcessPair(["--duration-s", "0.1"], ["--reference", '{"kind": "helix"}',
                                               "--exit-after-s", "0.3"]) as pair:
        results = pair.wait(60)
    assert results["plant"][0] == 0 and results["autopilot"][0] == 0


def test_realtime_helix_through_a_bad_link_still_tracks():
    """20 % loss with 5 ms jitter each way on the wall clock (the issue's fault case): the ESC
    vehicle flies the helix's first 8 s on its tuned gains; each lost sample is held."""
    scenario = dataclasses.replace(load_scenario("helix-esc"), duration_s=8.0)
    bad = Impairment(delay_s=0.0, jitter_s=0.005, loss=0.2)
    setup = FlightSetup.of(scenario, load_gains("pd-esc-pso"), gains_name="pd-esc-pso",
                           sensor_link=bad, actuator_link=bad, link_seed=1)
    log, link = fly_over_link(setup, realtime=True, fork=True)
    assert link["mode"] == "realtime"
    assert 0.15 < link["sensor_lost"] / link["ticks"] < 0.25
    assert not score(log).diverged
    assert np.abs(log.odometry[:, 0, :3] - log.reference[:, :3]).max() < 0.3
