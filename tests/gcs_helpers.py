"""Helpers of the ground-station tests: a plant + GCS-mode autopilot pair on free ports, and
small pymavlink conveniences (command with ACK, waiting for a message that satisfies a test).
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402  (MAVLINK20 must be set before the import)

mavlink = mavutil.mavlink


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Vehicle:
    """A plant process (paced lockstep) and an autopilot in ground-station mode.

    Both processes get ``actuator``: with ``ideal`` the autopilot's default gains are the
    paper's (``pd-ga``), with ``esc`` the tuned ``pd-esc-pso``; ``autopilot_args`` may name others.

    ``gcs_port`` and ``api_port`` are the ports the vehicle sends to (the clients listen there).
    Output goes to temporary files (``output()`` returns it for failure messages). ``close``
    terminates both, then kills what is left.
    """

    def __init__(self, pace: float = 2.0, gcs_port: int | None = None, api_port: int | None = None,
                 actuator: str = "ideal", plant_args=(), autopilot_args=(),
                 start_plant: bool = True) -> None:
        self.gcs_port = free_udp_port() if gcs_port is None else gcs_port
        self.api_port = free_udp_port() if api_port is None else api_port
        self.dir = tempfile.TemporaryDirectory(prefix="gcs-test-")
        self.procs: dict[str, subprocess.Popen] = {}
        self.files = {}
        try:
            if start_plant:
                # no spinning for answers: the autopilot and the clients need the CPU
                self._start("plant", ["-m", "plant", "--port", "0", "--pace", str(pace),
                                      "--actuator", actuator, "--spin-us", "0", *plant_args])
                plant_address = self._wait_line("plant", "listening on udp:").rsplit("udp:", 1)[1]
            else:  # a port nobody answers on: the autopilot never gets odometry
                plant_address = f"127.0.0.1:{free_udp_port()}"
            self._start("autopilot", ["-m", "autopilot", "--plant", plant_address,
                                      "--actuator", actuator,
                                      "--gcs-port", str(self.gcs_port), "--api-port", str(self.api_port),
                                      *autopilot_args])
        except Exception:
            self.close()
            raise

    def _start(self, name: str, args) -> None:
        out = open(Path(self.dir.name) / f"{name}.log", "w+")
        self.files[name] = out
        self.procs[name] = subprocess.Popen([sys.executable, *args], stdout=out, stderr=subprocess.STDOUT,
                                            env={**os.environ, "PYTHONUNBUFFERED": "1"})

    def _wait_line(self, name: str, marker: str, timeout_s: float = 20.0) -> str:
        deadline = time.monotonic() + timeout_s
        path = Path(self.dir.name) / f"{name}.log"
        while time.monotonic() < deadline:
            for line in path.read_text().splitlines():
                if marker in line:
                    return line.strip()
            if self.procs[name].poll() is not None:
                break
            time.sleep(0.05)
        raise RuntimeError(f"{name} did not print {marker!r}:\n{self.output()}")

    def output(self) -> str:
        """What the processes printed so far."""
        return "\n".join(f"--- {name}\n{(Path(self.dir.name) / f'{name}.log').read_text()}"
                         for name in self.procs)

    def close(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.terminate()
        for proc in self.procs.values():
            try:
                proc.wait(timeout=3.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for f in self.files.values():
            f.close()
        self.dir.cleanup()

    def __enter__(self) -> "Vehicle":
        return self

    def __exit__(self, *_exc) -> None:
        self.close()


def connect(port: int, vehicle: Vehicle | None = None, timeout_s: float = 60.0,
            key: bytes | None = None):
    """A pymavlink GCS listening on ``port``, once the vehicle's first HEARTBEAT arrived.

    ``conn.texts`` collects every STATUSTEXT's text, ``conn.reached`` every reached item and
    ``conn.vehicle_ms`` the newest ``time_boot_ms`` (the vehicle's simulated clock). With
    ``key`` the connection signs what it sends and verifies what it hears. ``timeout_s`` is a
    bound, not a wait: the first HEARTBEAT usually comes within a second, later on a host busy
    with other tests; a timeout says what ``vehicle``'s processes printed.
    """
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255,
                                      source_component=mavlink.MAV_COMP_ID_MISSIONPLANNER)
    if key is not None:
        conn.setup_signing(key, sign_outgoing=True)
    conn.texts = []
    conn.reached = []
    conn.vehicle_ms = 0
    conn.message_hooks.append(_collect)
    hb = conn.wait_heartbeat(timeout=timeout_s)
    if hb is None:
        conn.close()
        said = "" if vehicle is None else f":\n{vehicle.output()}"
        raise TimeoutError(f"no HEARTBEAT on udp:{port} within {timeout_s} s{said}")
    return conn


def _collect(conn, msg) -> None:
    """Keep every STATUSTEXT (``conn.texts``) and MISSION_ITEM_REACHED (``conn.reached``), and
    the vehicle's clock (``conn.vehicle_ms``)."""
    kind = msg.get_type()
    if kind == "STATUSTEXT":
        conn.texts.append(msg.text)
    elif kind == "MISSION_ITEM_REACHED":
        conn.reached.append(msg.seq)
    stamp = getattr(msg, "time_boot_ms", None)
    if stamp is not None and msg.get_srcComponent() == 1:
        conn.vehicle_ms = max(conn.vehicle_ms, stamp)


# a wait counted in the vehicle's time still ends when that clock stops (a wedged vehicle):
# after this many wall-clock seconds per simulated second, plus a start
WALL_PER_VEHICLE_S = 4.0
WALL_START_S = 20.0


def recv(conn, kinds, timeout_s: float, condition=lambda m: True, keepalive=None,
         vehicle_clock: bool = False):
    """The first message of a type in ``kinds`` that satisfies ``condition``, or None at timeout.

    ``keepalive()``, if given, runs every 0.05 s meanwhile (heartbeats, offboard setpoints).
    With ``vehicle_clock`` the timeout counts the vehicle's (simulated) time, so that a flight
    gets the same time on a slow or busy host as on a fast one.
    """
    kinds = [kinds] if isinstance(kinds, str) else list(kinds)
    start_ms = conn.vehicle_ms if vehicle_clock else 0
    deadline = time.monotonic() + (WALL_START_S + WALL_PER_VEHICLE_S * timeout_s
                                   if vehicle_clock else timeout_s)
    last_keep = 0.0
    while time.monotonic() < deadline and not (
            vehicle_clock and conn.vehicle_ms - start_ms > timeout_s * 1000):
        if keepalive is not None and time.monotonic() - last_keep >= 0.05:
            keepalive()
            last_keep = time.monotonic()
        wait = max(0.005, deadline - time.monotonic())
        msg = conn.recv_match(type=kinds, blocking=True,
                              timeout=min(wait, 0.05) if keepalive or vehicle_clock else wait)
        if msg is not None and condition(msg):
            return msg
    return None


class LinkClock:
    """Time since it was made, on the lesser of the wall clock and the vehicle's clock: how the
    vehicle counts a silent peer (``autopilot.commander.failsafes``), so a timeout measured
    with it is the same on a fast host (wall clock the lesser) and a busy one (vehicle time)."""

    def __init__(self, conn) -> None:
        self.conn = conn
        self.wall_s = time.monotonic()
        self.vehicle_ms = conn.vehicle_ms

    def elapsed_s(self) -> float:
        return min(time.monotonic() - self.wall_s, (self.conn.vehicle_ms - self.vehicle_ms) / 1000)


def hold(conn, seconds: float, keepalive=None) -> None:
    """Let ``seconds`` of the vehicle's time pass (reading, so forgetting, what arrives)."""
    recv(conn, "LOCAL_POSITION_NED", seconds, lambda m: False, keepalive, vehicle_clock=True)


def command_long(conn, command: int, *params: float, timeout_s: float = 1.0):
    """Send COMMAND_LONG ``command`` (params 1-7, missing ones 0) and return its COMMAND_ACK."""
    p = list(params) + [0.0] * (7 - len(params))
    conn.mav.command_long_send(conn.target_system, conn.target_component, command, 0, *p)
    return recv(conn, "COMMAND_ACK", timeout_s, lambda m: m.command == command)


def heartbeat(conn) -> None:
    """One GCS HEARTBEAT."""
    conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)


def drain(conn) -> None:
    """Read (and so forget) what has queued up, so the next message is a fresh one."""
    while conn.recv_match(blocking=False) is not None:
        pass


def position(conn, timeout_s: float = 2.0):
    """A fresh LOCAL_POSITION_NED (what queued up before is dropped)."""
    drain(conn)
    return recv(conn, "LOCAL_POSITION_NED", timeout_s)


def fly_until(conn, condition, timeout_s: float, keepalive=None):
    """The first LOCAL_POSITION_NED that satisfies ``condition`` within ``timeout_s`` of the
    vehicle's time (None at timeout)."""
    return recv(conn, "LOCAL_POSITION_NED", timeout_s, condition, keepalive, vehicle_clock=True)


def upload_mission(conn, items, timeout_s: float = 5.0) -> int:
    """Upload MISSION_ITEM_INT messages ``items`` (seq in order); returns the MISSION_ACK type."""
    conn.mav.mission_count_send(conn.target_system, conn.target_component, len(items), 0)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = recv(conn, ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"],
                   deadline - time.monotonic())
        if msg is None:
            break
        if msg.get_type() == "MISSION_ACK":
            return msg.type
        conn.mav.send(items[msg.seq])
    raise TimeoutError("mission upload did not finish")


def download_mission(conn, timeout_s: float = 5.0) -> list:
    """The vehicle's mission items (MISSION_ITEM_INT), downloaded one by one."""
    conn.mav.mission_request_list_send(conn.target_system, conn.target_component, 0)
    count = recv(conn, "MISSION_COUNT", timeout_s)
    if count is None:
        raise TimeoutError("no MISSION_COUNT")
    items = []
    for seq in range(count.count):
        conn.mav.mission_request_int_send(conn.target_system, conn.target_component, seq, 0)
        item = recv(conn, "MISSION_ITEM_INT", timeout_s, lambda m: m.seq == seq)
        if item is None:
            raise TimeoutError(f"no MISSION_ITEM_INT {seq}")
        items.append(item)
    conn.mav.mission_ack_send(conn.target_system, conn.target_component, 0, 0)
    return items
