"""``quadsitl sitl`` as a user runs it: real processes, real UDP, MAVSDK-Python from PyPI.

* With no vehicle flags (the EKF on simulated sensors, as PX4 SITL), the README's MAVSDK script
  (examples/mavsdk_flight.py) flies it: arm, take off, an offboard move that arrives within
  0.15 m overshoot and then holds within 0.10 m, a two-waypoint mission, a landing; Ctrl-C then
  stops both processes and exits 0 (the truth on ideal sensors is flown in the pymavlink
  ground-station tests, test_gcs_pymavlink.py).
* GPS off in a 5 m hover (MAVSDK's Failure plugin, refused until SYS_FAILURE_EN is 1): the
  local position is reported invalid within EKF2_NOAID_TOUT, the vehicle lands level on its
  height, disarms and says why (examples/mavsdk_gps_loss.py).
* ``--count 2 --speed 4``: two vehicles at four times real time, one MAVSDK script each, both
  fly (the link timeouts count the lesser of wall and plant time, so 20 Hz wall-clock offboard
  setpoints are as fresh at 4x as at 1x), one with SMC and one with BSC (the scripts set
  ``AP_CONTROLLER``: every bank holds gains that fly the ESC vehicle, to the same bounds);
  their homes lie ``--spacing-m`` apart; SIGTERM ends.
* A process that dies stops the other and the command exits 1 with its last lines; a port in
  use and bad flags are refused with a message.

Each test uses its own ``--instance`` (ports 4560+i, 14550+i, 14540+i) to keep clear of a
vehicle a developer may be running on the default ports.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from link.geo import Home, geodetic_to_ned

POS_HORIZ_REL = 8  # ESTIMATOR_STATUS_FLAGS: the local horizontal position is valid

pytest.importorskip("mavsdk", reason="MAVSDK-Python 4.x flies these tests (pip install mavsdk)")

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "mavsdk_flight.py"
GPS_LOSS = ROOT / "examples" / "mavsdk_gps_loss.py"
pytestmark = pytest.mark.timeout(240)


class Sitl:
    """``quadsitl sitl ARGS`` in the background, its output collected line by line."""

    def __init__(self, *args: str) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", "tuning.cli", "sitl", *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1"})
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    @property
    def output(self) -> str:
        return "\n".join(self.lines)

    def wait_for(self, text: str, timeout_s: float = 120.0) -> str:
        """The first output line containing ``text`` (fails if the command ends without it)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            found = next((line for line in self.lines if text in line), None)
            if found is not None:
                return found
            if self.proc.poll() is not None:
                self._reader.join(5.0)
                break
            time.sleep(0.05)
        raise AssertionError(f"no line with {text!r}:\n{self.output}")

    def stop(self, sig: int = signal.SIGINT, timeout_s: float = 30.0) -> int:
        """Send ``sig``, wait for the exit code."""
        self.proc.send_signal(sig)
        code = self.proc.wait(timeout=timeout_s)
        self._reader.join(5.0)
        return code

    def __enter__(self) -> "Sitl":
        return self

    def __exit__(self, *_exc) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def processes_with(text: str) -> list[int]:
    """Pids of the running processes whose command line contains ``text``."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and entry.name != str(os.getpid()):
            try:
                cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if text in cmdline:
                pids.append(int(entry.name))
    return pids


def run_example(port: int, *args: str, timeout_s: float = 150.0,
                script: Path = EXAMPLE) -> dict[str, str]:
    """Run ``script`` (examples/mavsdk_flight.py) against API port ``port``; its output lines by
    stage."""
    out = subprocess.run([sys.executable, str(script), "--port", str(port), *args],
                         capture_output=True, text=True, timeout=timeout_s)
    assert out.returncode == 0, out.stdout + out.stderr[-3000:]
    return {line.split(":")[0].split()[0]: line for line in out.stdout.splitlines()}


def number_after(line: str, words: str) -> float:
    """The number that follows ``words`` in ``line``."""
    return float(line.split(words, 1)[1].split()[0])


def check_flight(stages: dict[str, str]) -> None:
    """The example's report: healthy, took off, arrived and held, mission, landed."""
    assert stages["health"] == "health all ok: True"
    # the script waits until above 1.9 m and prints two decimals
    assert number_after(stages["took"], "relative altitude") >= 1.9
    for stage in ("offboard", "mission"):  # the offboard point, the mission's last waypoint
        line = stages[stage]
        assert number_after(line, "overshoot") <= 0.15, line
        assert number_after(line, "held within") <= 0.10, line
    assert stages["mission"].startswith("mission finished: True (2 of 2 items)")
    assert stages["landed"] == "landed and disarmed: True | landed state: ON_GROUND"


def check_landing(truth_log: Path) -> None:
    """The vehicle's landings in a truth log: every touch of the ground (a tick at which it
    reached z = 0) slower than 1 m/s, no hop after the first (never 2 cm up again), and at
    rest on the ground at the end."""
    state = np.load(truth_log)["state"]
    down = np.flatnonzero((state[:-1, 2] < 0.0) & (state[1:, 2] >= 0.0))
    speeds = state[down, 5]  # the down speed at the last tick in the air
    assert down.size and speeds.max() < 1.0, speeds
    hop_m = -state[down[0]:, 2].min()  # how high it rose again after the first touch
    print(f"touchdowns at {np.round(speeds, 3)} m/s, then {hop_m:.3f} m up at most")
    assert hop_m < 0.02, (hop_m, speeds)
    assert state[-1, 2] >= 0.0 and np.abs(state[-1, 3:6]).max() < 1e-6, state[-1, :6]


def truth_arrival(truth_log: Path, start_ne: tuple[float, float],
                  target_ned: tuple[float, float, float], hold_s: float = 2.0) -> tuple[float, float]:
    """A move to ``target_ned`` from ``start_ne`` in the truth log, as the example measures it
    on the estimate: (overshoot past the target along the line from the start until the
    vehicle leaves it again, m; the largest distance from it from 1 s after first coming
    within 0.1 m, for ``hold_s`` or until it leaves, beyond 0.25 m, m)."""
    log = np.load(truth_log)
    t_s, p = log["t_us"] * 1e-6, log["state"][:, :3]
    distance = np.linalg.norm(p - np.array(target_ned), axis=1)
    first = int(np.argmax(distance <= 0.1))
    assert distance[first] <= 0.1, f"never within 0.1 m of {target_ned}"
    gone = np.flatnonzero(distance[first:] > 0.25)
    end = first + int(gone[0]) if gone.size else len(t_s)
    line = np.array(target_ned[:2]) - np.array(start_ne)
    along = (p[:end, :2] - np.array(start_ne)) @ line / np.linalg.norm(line) - np.linalg.norm(line)
    window = (t_s[:end] >= t_s[first] + 1.0) & (t_s[:end] <= t_s[first] + 1.0 + hold_s)
    assert window.any()
    return float(along.max()), float(distance[:end][window].max())


def test_the_readme_mavsdk_script_flies_quadsitl_sitl_with_no_flags(tmp_path):
    """The default vehicle flies its EKF on the sitl sensors; the script's flight holds (on
    what the vehicle reports), and so does the truth: issue 10's bounds, 0.15 m of overshoot
    and a hold within 0.10 m, measured in the truth log, where the vehicle also touched down
    once, slower than 1 m/s, with no hop (a touchdown its accelerometer felt)."""
    truth = tmp_path / "truth.npz"
    with Sitl("--instance", "31", "--truth-log", str(truth)) as sitl:
        sitl.wait_for("MAVSDK udpin://0.0.0.0:14571")
        stages = run_example(14571)
        assert sitl.stop(signal.SIGINT) == 0, sitl.output
    check_flight(stages)
    assert stages["controller"] == "controller: AP_CONTROLLER 0"
    assert "in lockstep at up to 1x real time" in sitl.output
    assert "sitl sensors (seeds from 0), the autopilots fly their estimate" in sitl.output
    # the defaults: each controller bank holds its tuned preset for the ESC-driven vehicle
    assert ("esc actuator, gains pd-esc-pso (AP_CONTROLLER 0; the banks 0 pd-esc-pso, "
            "1 smc-esc-pso, 2 bsc-esc-pso)") in sitl.output
    for name in ("plant", "autopilot"):
        assert any(line.startswith(f"[{name}] {name}: stopped after") for line in sitl.lines), \
            sitl.output
    assert not processes_with("127.0.0.1:4591"), "a process of the vehicle outlived it"
    for start, target in (((0.0, 0.0), (5.0, 3.0, -2.0)),  # offboard; the mission's last leg
                          ((0.0, 0.0), (-2.0, 2.0, -3.0))):
        overshoot, held = truth_arrival(truth, start, target)
        assert overshoot <= 0.15 and held <= 0.10, (target, overshoot, held)
    check_landing(truth)


class GroundStation:
    """A pymavlink ground station listening on ``port`` in a thread: every STATUSTEXT and
    ESTIMATOR_STATUS with the vehicle's time (ms) of the latest stamped message before it."""

    def __init__(self, port: int) -> None:
        from pymavlink import mavutil
        self.link = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", dialect="common")
        self.texts: list[tuple[int, str]] = []
        self.estimator: list[tuple[int, int]] = []  # (time ms, flags)
        self.running = True
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        now_ms = 0
        while self.running:
            msg = self.link.recv_match(blocking=True, timeout=0.2)
            if msg is None:
                continue
            if hasattr(msg, "time_boot_ms"):
                now_ms = msg.time_boot_ms
            if msg.get_type() == "STATUSTEXT":
                self.texts.append((now_ms, msg.text))
            elif msg.get_type() == "ESTIMATOR_STATUS":
                self.estimator.append((msg.time_usec // 1000, msg.flags))

    def said_at_ms(self, text: str) -> int:
        """The vehicle's time at which it first said ``text``."""
        return next(t for t, said in self.texts if said.startswith(text))

    def close(self) -> None:
        self.running = False
        self.thread.join(2.0)
        self.link.close()


def test_gps_off_in_a_hover_lands_the_vehicle_on_its_height(tmp_path):
    truth = tmp_path / "truth.npz"
    with Sitl("--instance", "39", "--speed", "10", "--truth-log", str(truth)) as sitl:
        sitl.wait_for("MAVSDK udpin://0.0.0.0:14579")
        gcs = GroundStation(14589)
        try:
            stages = run_example(14579, script=GPS_LOSS)
        finally:
            gcs.close()
        assert sitl.stop(signal.SIGINT) == 0, sitl.output
    assert stages["refused"].startswith("refused while SYS_FAILURE_EN is 0: True"), stages
    assert stages["gps"] == "gps off: local position ok False"
    assert stages["landed"] == "landed and disarmed: True | landed state: ON_GROUND"
    said = stages["said"]
    for text in ("Failure injected: gps off", "Local position estimate invalid",
                 "Failsafe: no position, descending", "Disarmed after landing"):
        assert text in said, said
    # in the vehicle's time: the filter gives the position up after EKF2_NOAID_TOUT (5 s) of
    # dead reckoning, measured from the last GPS it fused (at the delayed horizon)
    injected = gcs.said_at_ms("Failure injected")
    invalid = gcs.said_at_ms("Local position estimate invalid")
    print(f"position invalid {(invalid - injected) / 1000:.2f} s after the injection")
    assert 4.0 <= (invalid - injected) / 1000 <= 5.5, gcs.texts
    flags = [f for t, f in gcs.estimator if t >= invalid + 500]
    assert flags and not any(f & POS_HORIZ_REL for f in flags), gcs.estimator
    check_landing(truth)


def test_two_vehicles_fly_at_four_times_real_time_one_mavsdk_script_each():
    # the truth on ideal sensors: the filter is the default test's; this one is about two vehicles
    with Sitl("--count", "2", "--instance", "33", "--speed", "4", "--estimator", "truth",
              "--sensors", "ideal") as sitl:
        sitl.wait_for("MAVSDK udpin://0.0.0.0:14574")
        results: dict[int, dict] = {}
        # holds watched 1.5 s of wall clock: 6 s of flight at 4x
        threads = [threading.Thread(target=lambda p=port, c=controller: results.__setitem__(
            p, run_example(p, "--hold-s", "1.5", "--controller", c)))
            for port, controller in ((14573, "1"), (14574, "2"))]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(200.0)
        assert sitl.stop(signal.SIGTERM) == 0, sitl.output
    assert sorted(results) == [14573, 14574], sitl.output
    for stages in results.values():
        check_flight(stages)
    assert [results[p]["controller"] for p in (14573, 14574)] == [
        "controller: AP_CONTROLLER 1", "controller: AP_CONTROLLER 2"]
    homes = [(number_after(r["home"], "latitude"), number_after(r["home"], "longitude"))
             for r in (results[14573], results[14574])]
    north_m, east_m, _ = geodetic_to_ned(*homes[1], 0.0, Home(*homes[0], 0.0))
    assert north_m == pytest.approx(0.0, abs=0.02)
    assert east_m == pytest.approx(3.0, abs=0.02)  # --spacing-m
    assert "vehicle 33 (system id 34" in sitl.output and "vehicle 34 (system id 35" in sitl.output
    assert not processes_with("127.0.0.1:4593") and not processes_with("127.0.0.1:4594")


def test_a_process_that_dies_stops_the_vehicle_and_exits_1_with_its_last_lines():
    with Sitl("--instance", "35") as sitl:
        sitl.wait_for("MAVSDK udpin://0.0.0.0:14575")
        autopilot = processes_with("--plant 127.0.0.1:4595")
        assert len(autopilot) == 1
        os.kill(autopilot[0], signal.SIGKILL)
        assert sitl.proc.wait(timeout=30.0) == 1
        sitl._reader.join(5.0)
    assert "sitl: autopilot exited with code -9; its last lines:" in sitl.output
    assert "  autopilot: gcs link to udp:127.0.0.1:14585" in sitl.output
    assert any(line.startswith("[plant] plant: stopped after") for line in sitl.lines)
    assert not processes_with("--port 4595")


def test_a_port_in_use_is_reported_with_the_plants_words():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 4597))
        out = subprocess.run([sys.executable, "-m", "tuning.cli", "sitl", "--instance", "37"],
                             capture_output=True, text=True, timeout=60)
    assert out.returncode == 1
    assert "quadsitl sitl: error: plant did not start" in out.stderr
    assert "Address already in use" in out.stdout + out.stderr


@pytest.mark.parametrize(("flags", "message"), [
    (["--count", "0"], "--count must be at least 1, got 0"),
    (["--speed", "0"], "--speed: must be a factor > 0 or max, got '0'"),
    (["--speed", "fast"], "--speed: must be a factor > 0 or max, got 'fast'"),
    (["--instance", "250", "--count", "2"], "must lie in 0..250, got 250..251"),
    (["--home", "91,8,400"], "latitude must lie in -90..90 deg"),
])
def test_bad_flags_are_refused_with_what_is_accepted(capsys, flags, message):
    from tuning.cli import main
    try:
        code = main(["sitl", *flags])
    except SystemExit as exc:  # argparse's own refusals
        code = exc.code
    assert code == 2
    assert message in capsys.readouterr().err


def test_the_vehicles_say_where_they_are_on_the_ready_pipe():
    """``--ready-fd``: one JSON line once every vehicle serves, with its numbering's ports and
    its processes' own sockets; the ground station named there hears the vehicle."""
    from gcs_helpers import connect

    from link.readiness import wait_ready

    r, w = os.pipe()
    proc = subprocess.Popen([sys.executable, "-m", "tuning.cli", "sitl", "--instance", "41",
                             "--count", "2", "--ready-fd", str(w)], pass_fds=(w,),
                            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    os.close(w)
    try:
        ready = wait_ready(r, 120.0, alive=lambda: proc.poll() is None)
        vehicles = ready["vehicles"]
        assert [v["system_id"] for v in vehicles] == [42, 43]
        assert [v["gcs"] for v in vehicles] == ["udpin:127.0.0.1:14591", "udpin:127.0.0.1:14592"]
        assert [v["mavsdk"] for v in vehicles] == ["udpin://0.0.0.0:14581",
                                                   "udpin://0.0.0.0:14582"]
        assert [v["plant"] for v in vehicles] == ["127.0.0.1:4601", "127.0.0.1:4602"]
        assert set(vehicles[0]["links"]) == {"gcs", "api"}
        conn = connect(14592)
        assert conn.target_system == 43
        conn.close()
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
