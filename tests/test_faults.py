"""Process faults on a ground-station vehicle (real plant and autopilot processes, real UDP):
a paused plant (SIGSTOP) in lockstep, past and within the plant timeout, and processes killed
(SIGKILL) at seeded random moments, in lockstep and in real time.

What must hold: a paused lockstep plant passes no simulated time and fires no failsafe; a plant
paused past the timeout is given up by the autopilot and both end with exit 1 and their logs;
the survivor of a kill says so within 1.5 s and fails safe or ends, no process is left, and
the killed autopilot's tlog holds what it sent its ground station but at most the last 100 ms.
(``bench/faults.py`` runs the 50-trial version of the kills and the issue's 5 s / 15 s pauses.)
"""

import os
import random
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from gcs_helpers import (Vehicle, command_long, connect, drain, fly_until, heartbeat, mavlink,
                         recv)
from link.tlog import read_tlog, unrecorded_tail

LOITER = 4 << 16 | 3 << 24
SENSOR_BITS = 0x27
pytestmark = pytest.mark.timeout(120)


def log_text(vehicle: Vehicle, name: str) -> str:
    return (Path(vehicle.dir.name) / f"{name}.log").read_text()


def first_line_after(vehicle: Vehicle, name: str, text: str, timeout_s: float) -> float | None:
    """When ``text`` first appears in process ``name``'s output (None within ``timeout_s``)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if text in log_text(vehicle, name):
            return time.monotonic()
        time.sleep(0.01)
    return None


def healthy(conn, keep, vehicle: Vehicle) -> None:
    status = recv(conn, "SYS_STATUS", 20.0,
                  lambda m: m.onboard_control_sensors_health & SENSOR_BITS == SENSOR_BITS, keep)
    assert status is not None, f"no healthy sensors reached the ground station:\n{vehicle.output()}"


def take_off(conn, keep) -> None:
    assert command_long(conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
    assert command_long(conn, mavlink.MAV_CMD_NAV_TAKEOFF, *[float("nan")] * 6, 2.0).result == 0
    assert fly_until(conn, lambda m: m.z < -1.8, 20.0, keep) is not None


def test_a_plant_paused_5_s_in_lockstep_passes_no_time_and_fires_no_failsafe(tmp_path):
    with Vehicle(pace=2.0, actuator="esc") as vehicle:
        conn = connect(vehicle.gcs_port, vehicle)
        keep = lambda: heartbeat(conn)  # noqa: E731
        healthy(conn, keep, vehicle)
        take_off(conn, keep)
        plant = vehicle.procs["plant"]
        plant.send_signal(signal.SIGSTOP)
        paused = time.monotonic()
        seen = []
        while time.monotonic() - paused < 5.0:
            m = recv(conn, "LOCAL_POSITION_NED", 0.5, keepalive=keep)
            if m is not None and time.monotonic() - paused > 0.1:
                seen.append((m.time_boot_ms, m.x, m.y, m.z))
        plant.send_signal(signal.SIGCONT)
        # the state and the vehicle's clock (simulated time) stood still: no time passed
        assert len(seen) > 20 and len(set(seen)) == 1
        moving = recv(conn, "LOCAL_POSITION_NED", 3.0, lambda m: (m.x, m.y, m.z) != seen[0][1:],
                      keep)
        assert moving is not None, "the flight did not go on after SIGCONT"
        hb = recv(conn, "HEARTBEAT", 3.0, lambda m: m.get_srcComponent() == 1, keep)
        assert hb.custom_mode == LOITER  # still holding: no failsafe switched the mode
        assert abs(recv(conn, "LOCAL_POSITION_NED", 2.0, keepalive=keep).z + 2.0) < 0.3
        assert not [t for t in conn.texts if "lost" in t or "Failsafe" in t], conn.texts
        assert "no sensor data for 0.5 s: the plant is paused" in log_text(vehicle, "autopilot")
        assert "sensor stream lost" not in log_text(vehicle, "autopilot")
        conn.close()


def test_a_plant_paused_past_the_timeout_is_given_up_and_both_end_with_their_logs(tmp_path):
    tlog, plant_log = tmp_path / "vehicle.tlog", tmp_path / "plant.npz"
    with Vehicle(pace=2.0, actuator="esc", plant_args=("--log", str(plant_log), "--autopilot-timeout-s", "3"),
                 autopilot_args=("--tlog", str(tlog), "--plant-timeout-s", "2")) as vehicle:
        conn = connect(vehicle.gcs_port, vehicle)
        keep = lambda: heartbeat(conn)  # noqa: E731
        healthy(conn, keep, vehicle)
        plant, autopilot = vehicle.procs["plant"], vehicle.procs["autopilot"]
        plant.send_signal(signal.SIGSTOP)
        assert autopilot.wait(10) == 1, vehicle.output()
        assert "sensor stream lost for 2.0 s (giving up)" in log_text(vehicle, "autopilot")
        plant.send_signal(signal.SIGCONT)  # its autopilot is gone: it ends too
        assert plant.wait(20) == 1, vehicle.output()
        conn.close()
        assert "no autopilot for" in log_text(vehicle, "plant")
    assert np.load(plant_log)["t_us"].size > 0
    assert any(m.get_type() == "HEARTBEAT" for _, m in read_tlog(tlog))


TRIALS = [(victim, mode) for mode in ("lockstep", "realtime") for victim in ("plant", "autopilot")]


@pytest.mark.parametrize(("victim", "mode"), TRIALS)
def test_a_killed_process_is_reported_within_1_5_s_and_nothing_is_left(tmp_path, victim, mode):
    rng = random.Random(f"{victim}-{mode}")
    tlog = tmp_path / "vehicle.tlog"
    plant_args = ("--realtime",) if mode == "realtime" else ()
    with Vehicle(pace=1.0, actuator="esc", plant_args=(*plant_args, "--autopilot-timeout-s", "3"),
                 autopilot_args=("--tlog", str(tlog))) as vehicle:
        conn = connect(vehicle.gcs_port, vehicle)
        heard = []  # (arrival us, packet) of what the vehicle sent the ground station
        conn.message_hooks.append(lambda c, m: m.get_srcSystem() == 1 and heard.append(
            (time.time_ns() // 1000, m.get_msgbuf())))
        keep = lambda: heartbeat(conn)  # noqa: E731
        healthy(conn, keep, vehicle)
        recv(conn, "HEARTBEAT", rng.uniform(0.1, 1.5), lambda m: False, keep)  # a random moment
        survivor = "autopilot" if victim == "plant" else "plant"
        os.kill(vehicle.procs[victim].pid, signal.SIGKILL)
        killed_s, killed_us = time.monotonic(), time.time_ns() // 1000
        report = {"plant": "sensor stream lost",
                  "autopilot": "no answer from the autopilot" if mode == "lockstep"
                  else "actuator stream lost"}[victim]
        said = first_line_after(vehicle, survivor, report, 3.0)
        assert said is not None and said - killed_s < 1.5, vehicle.output()
        if victim == "plant":  # the autopilot fails safe and tells its ground station
            assert recv(conn, "STATUSTEXT", 2.0, lambda m: "sensor stream lost" in m.text, keep) \
                or any("sensor stream lost" in t for t in conn.texts)
            vehicle.procs["autopilot"].terminate()
            assert vehicle.procs["autopilot"].wait(10) == 0
        else:  # the plant ends on its own after its autopilot timeout
            assert vehicle.procs["plant"].wait(10) == 1, vehicle.output()
            drain(conn)  # what was on its way at the kill
            lost, lost_s = unrecorded_tail(read_tlog(tlog), heard, killed_us)
            assert heard and lost_s <= 0.1, (lost, lost_s)
        conn.close()
        assert all(p.poll() is not None for p in vehicle.procs.values())
