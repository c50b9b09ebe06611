"""The autopilot flown by MAVProxy (from PyPI), unchanged, scripted through its stdin.

MAVProxy listens on the GCS port (``udpin``) like it does for PX4 SITL on 14550. It is driven
in its normal interactive mode through stdin (its ``--non-interactive`` and ``--daemon`` modes
do not read commands): ``arm throttle``, ``takeoff 2``, ``long NAV_LAND``. Its telemetry log
(``--cmd "set flushlogs 1"``) is then read with pymavlink and must hold the vehicle's flight.
This flight goes through the ESCs (``--actuator esc``) with the ``pd-esc`` gains.
"""

import os
import shutil
import subprocess
import threading
import time

import pytest

from gcs_helpers import Vehicle, mavlink, mavutil

MAVPROXY = shutil.which("mavproxy.py")
if MAVPROXY is None:
    pytest.skip("mavproxy.py is not on PATH; install MAVProxy headless with "
                "'pip install pymavlink pyserial && pip install --no-deps MAVProxy'",
                allow_module_level=True)

pytestmark = pytest.mark.timeout(120)


class MavProxy:
    """A MAVProxy process on ``udpin:127.0.0.1:PORT`` whose console is read line by line."""

    def __init__(self, port: int, workdir: str) -> None:
        self.tlog = os.path.join(workdir, "flight.tlog")
        self.lines: list[str] = []
        self.proc = subprocess.Popen(
            [MAVPROXY, f"--master=udpin:127.0.0.1:{port}", "--mav20", f"--logfile={self.tlog}",
             f"--state-basedir={workdir}", "--cmd", "set flushlogs 1"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            cwd=workdir, env={**os.environ, "PYTHONUNBUFFERED": "1"})
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip())

    def send(self, command: str) -> None:
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def wait_for(self, text: str, timeout_s: float, after: int = 0) -> int:
        """Index of the first console line from ``after`` on that contains ``text``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for i in range(after, len(self.lines)):
                if text in self.lines[i]:
                    return i
            time.sleep(0.05)
        raise AssertionError(f"MAVProxy never printed {text!r}:\n" + "\n".join(self.lines[-60:]))

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                self.send("exit")
                self.proc.wait(timeout=5.0)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()


def read_tlog(path: str) -> list:
    """Every message of a .tlog, read with pymavlink's mavutil."""
    log = mavutil.mavlink_connection(path)
    out = []
    while True:
        msg = log.recv_match()
        if msg is None:
            return out
        out.append(msg)


def test_mavproxy_arms_takes_off_lands_and_logs(tmp_path):
    with Vehicle(pace=3.0, actuator="esc", autopilot_args=("--gains", "pd-esc")) as vehicle:
        mp = MavProxy(vehicle.gcs_port, str(tmp_path))
        try:
            mp.wait_for("Detected vehicle 1:1", 20.0)
            i = mp.wait_for("Received", 10.0)  # the parameter list
            mp.send("arm throttle")
            i = mp.wait_for("COMPONENT_ARM_DISARM: ACCEPTED", 5.0, i)
            mp.send("takeoff 2")
            i = mp.wait_for("NAV_TAKEOFF: ACCEPTED", 5.0, i)
            i = mp.wait_for("Takeoff complete", 20.0, i)
            time.sleep(1.0)
            mp.send("long NAV_LAND")
            i = mp.wait_for("NAV_LAND: ACCEPTED", 5.0, i)
            i = mp.wait_for("DISARMED", 25.0, i)
            time.sleep(1.0)
        finally:
            mp.close()
    messages = read_tlog(mp.tlog)
    vehicle_msgs = [m for m in messages if m.get_srcSystem() == 1 and m.get_srcComponent() == 1]
    beats = [m for m in vehicle_msgs if m.get_type() == "HEARTBEAT"]
    assert beats and all(b.autopilot == mavlink.MAV_AUTOPILOT_PX4 and b.type == mavlink.MAV_TYPE_QUADROTOR
                         for b in beats)
    armed = [bool(b.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED) for b in beats]
    assert True in armed and armed[-1] is False  # armed during the flight, disarmed at the end
    alts = [m.relative_alt / 1000.0 for m in vehicle_msgs if m.get_type() == "GLOBAL_POSITION_INT"]
    assert len(alts) > 50
    assert abs(max(alts) - 2.0) < 0.25, max(alts)
    assert abs(alts[-1]) < 0.1
    acks = {(m.command, m.result) for m in vehicle_msgs if m.get_type() == "COMMAND_ACK"}
    for command in (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, mavlink.MAV_CMD_NAV_TAKEOFF, mavlink.MAV_CMD_NAV_LAND):
        assert (command, mavlink.MAV_RESULT_ACCEPTED) in acks
    takeoffs = [m for m in messages if m.get_type() == "COMMAND_LONG" and m.command == mavlink.MAV_CMD_NAV_TAKEOFF]
    assert takeoffs and takeoffs[0].param7 == 2.0  # MAVProxy's "takeoff 2": a height above home


def test_mavproxy_uploads_a_fence_and_saves_the_same_back(tmp_path):
    """MAVProxy's ``fence`` module: ``fence load`` a QGC WPL file (an exclusion polygon and an
    inclusion circle, MISSION_TYPE_FENCE), then ``fence save`` what the vehicle sends back."""
    from link.geo import Home, ned_to_geodetic
    rows = []
    corners = [(14.0, 14.0), (26.0, 14.0), (26.0, 26.0), (14.0, 26.0)]
    for n, e in corners:
        lat, lon, _ = ned_to_geodetic(n, e, 0.0, Home())
        rows.append((mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 4, lat, lon))
    lat, lon, _ = ned_to_geodetic(5.0, 0.0, 0.0, Home())
    rows.append((mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 60, lat, lon))
    fence_file = tmp_path / "fence.txt"
    fence_file.write_text("QGC WPL 110\n" + "".join(
        f"{i}\t0\t{mavlink.MAV_FRAME_GLOBAL}\t{c}\t{p1}\t0\t0\t0\t{la:.7f}\t{lo:.7f}\t0\t1\n"
        for i, (c, p1, la, lo) in enumerate(rows)))
    saved = tmp_path / "saved.txt"
    with Vehicle(pace=3.0) as vehicle:
        mp = MavProxy(vehicle.gcs_port, str(tmp_path))
        try:
            mp.wait_for("Detected vehicle 1:1", 20.0)
            i = mp.wait_for("Received", 10.0)
            mp.send(f"fence load {fence_file}")
            i = mp.wait_for("Loaded 5", 10.0, i)
            i = mp.wait_for("Sent all 5", 10.0, i)
            mp.send(f"fence save {saved}")
            i = mp.wait_for("Saved 5", 10.0, i)
        finally:
            mp.close()
    back = [line.split("\t") for line in saved.read_text().splitlines()[1:]]
    assert [int(r[3]) for r in back] == [c for c, _, _, _ in rows]
    assert [float(r[4]) for r in back] == [float(p1) for _, p1, _, _ in rows]
    for r, (_, _, la, lo) in zip(back, rows):  # MAVProxy writes six decimals
        assert float(r[8]) == pytest.approx(la, abs=5e-7) and float(r[9]) == pytest.approx(lo, abs=5e-7)
