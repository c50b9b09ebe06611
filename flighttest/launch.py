"""Starting one vehicle (a plant and an autopilot process) on free ports, with a held clock.

The plant binds a free port and holds its clock for this process (``plant.held_clock``); the
autopilot binds free ports for its ground-station links (``--listen``). Each says it is ready,
and where it listens, on a pipe (``link.readiness``): no port is fixed and no log line is read,
so any number of vehicles run beside each other and beside an interactive ``quadsitl sitl``.

Both are forked by a ``flighttest.zygote``, a warm process started once that has imported
and loaded everything they run: a vehicle then starts in a fraction of a second, where two
fresh interpreters take about three. They write their output to ``plant.log`` /
``autopilot.log`` in the vehicle's directory; they die with the zygote, and the zygote with
this process.
"""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import subprocess
import sys
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

from link.process import PARENT_ENV
from link.readiness import NotReady, wait_ready

READY_TIMEOUT_S = 900.0  # a cold numba cache compiles for minutes on a slow machine


class VehicleDied(AssertionError):
    """A process of the vehicle exited; the message has its exit code and last lines."""


@dataclass(frozen=True)
class VehicleConfig:
    """What one vehicle flies. ``speed`` is a factor of real time (None: as fast as it goes);
    ``wind`` the plant's wind parameters (``plant.wind.WindParams`` fields); ``link`` the
    impairments of both directions (``delay_s``, ``jitter_s``, ``loss``); ``home`` degrees,
    degrees, m AMSL (None: PX4's Zurich); ``battery`` ``pack`` (the airframe's, as PX4 SITL
    simulates one) or ``ideal``, ``battery_start_pct`` its charge at the start."""

    speed: float | None = 20.0
    seed: int = 0
    controller: str | None = None
    gains: str | None = None
    actuator: str = "esc"
    sensors: str = "sitl"
    estimator: str = "ekf"
    wind: dict = field(default_factory=dict)
    link: dict = field(default_factory=dict)
    home: tuple[float, float, float] | None = None
    system_id: int = 1
    battery: str = "pack"
    battery_start_pct: float = 100.0

    def plant_args(self) -> list[str]:
        args = ["--actuator", self.actuator, "--seed", str(self.seed), "--sensors", self.sensors,
                "--sensor-seed", str(self.seed), "--link-seed", str(self.seed),
                "--battery", self.battery, "--battery-start-pct", repr(float(self.battery_start_pct))]
        args += [] if self.speed is None else ["--pace", repr(float(self.speed))]
        args += ["--wind", json.dumps(self.wind)] if self.wind else []
        for key, value in self.link.items():
            for side in ("sensor", "actuator"):
                args += [f"--{side}-{key.replace('_', '-')}", repr(float(value))]
        return args + self._home()

    def autopilot_args(self) -> list[str]:
        args = ["--actuator", self.actuator, "--estimator", self.estimator,
                "--system-id", str(self.system_id)]
        for flag, value in (("--controller", self.controller), ("--gains", self.gains)):
            args += [flag, value] if value else []
        return args + self._home()

    def _home(self) -> list[str]:
        return [] if self.home is None else ["--home", ",".join(repr(float(v)) for v in self.home)]


class Zygote:
    """The parent's side of a ``flighttest.zygote``: started once, it forks every vehicle
    process (``run``) and tells when one exits (``exit_code``)."""

    def __init__(self, workdir: Path) -> None:
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.sock, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        self.codes: dict[int, int] = {}
        env = {**os.environ, "PYTHONUNBUFFERED": "1", PARENT_ENV: str(os.getpid())}
        self.log = self.workdir / "zygote.log"
        with open(self.log, "w") as out:
            self.popen = subprocess.Popen(
                [sys.executable, "-m", "flighttest.zygote", "--socket-fd", str(theirs.fileno())],
                stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT,
                pass_fds=(theirs.fileno(),), env=env, start_new_session=True)
        theirs.close()
        self._receive(lambda m: m.get("ready"), READY_TIMEOUT_S, "get warm")

    def _receive(self, wanted, timeout_s: float, what: str) -> dict:
        """The first message ``wanted(message)`` accepts (exit notices are kept on the way)."""
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([self.sock], [], [], max(0.0, min(0.25, left)))
            if not ready:
                if self.popen.poll() is not None or left <= 0:
                    raise VehicleDied(f"the vehicle zygote did not {what} (exit code "
                                      f"{self.popen.poll()}):\n{_tail(self.log)}")
                continue
            data = self.sock.recv(65536)
            if not data:
                raise VehicleDied(f"the vehicle zygote exited:\n{_tail(self.log)}")
            message = json.loads(data)
            if "exited" in message:
                self.codes[message["exited"]] = message["code"]
            if wanted(message):
                return message

    def run(self, name: str, argv: list[str], log: Path, fds: tuple[int, ...]) -> int:
        """Fork ``python -m NAME ARGV`` (``{fd0}``... naming ``fds``) with output to ``log``;
        its pid."""
        request = json.dumps({"run": name, "argv": argv, "log": str(log)}).encode()
        socket.send_fds(self.sock, [request], list(fds))
        return self._receive(lambda m: "pid" in m or "error" in m, 30.0, f"start {name}")["pid"]

    def exit_code(self, pid: int) -> int | None:
        """The exit code of child ``pid``, None while it runs."""
        while select.select([self.sock], [], [], 0.0)[0]:
            data = self.sock.recv(65536)
            if not data:
                break
            message = json.loads(data)
            if "exited" in message:
                self.codes[message["exited"]] = message["code"]
        if pid not in self.codes and self.popen.poll() is not None:
            return -1  # the zygote is gone, and its children with it
        return self.codes.get(pid)

    def close(self) -> None:
        self.sock.close()  # the zygote's loop ends; its children die with it
        try:
            self.popen.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait()


def _tail(path: Path, count: int = 20) -> str:
    """The last ``count`` lines of file ``path``, indented."""
    try:
        with open(path, errors="replace") as f:
            lines = deque(f, maxlen=count)
    except OSError:
        return "  (no output)"
    return "".join(f"  {line}" for line in lines).rstrip("\n") or "  (no output)"


class Process:
    """One vehicle process forked by ``zygote``, its output in ``log``; ``ready_fd`` is the
    read end of its readiness pipe."""

    def __init__(self, zygote: Zygote, name: str, argv: list[str], log: Path,
                 fds: tuple[int, ...], ready_fd: int) -> None:
        self.zygote, self.name, self.log, self.ready_fd = zygote, name, log, ready_fd
        self.pid = zygote.run(name, argv, log, fds)

    def poll(self) -> int | None:
        return self.zygote.exit_code(self.pid)

    def wait_ready(self) -> dict:
        try:
            return wait_ready(self.ready_fd, READY_TIMEOUT_S, lambda: self.poll() is None)
        except NotReady as exc:
            self.stop()
            raise VehicleDied(f"{self.name} did not start ({exc}; exit code {self.poll()}):\n"
                              f"{self.last_lines()}") from None

    def last_lines(self, count: int = 20) -> str:
        """The last ``count`` lines the process printed, indented."""
        return _tail(self.log, count)

    def stop(self, grace_s: float = 3.0) -> int:
        """SIGTERM (it stops cleanly and writes its logs), SIGKILL after ``grace_s``."""
        for sig, wait_s in ((signal.SIGTERM, grace_s), (signal.SIGKILL, 5.0)):
            if self.poll() is not None:
                break
            try:
                os.kill(self.pid, sig)
            except ProcessLookupError:
                pass
            deadline = time.monotonic() + wait_s
            while self.poll() is None and time.monotonic() < deadline:
                time.sleep(0.01)
        return self.poll()


class VehicleProcesses:
    """The plant and the autopilot of one vehicle, started in ``workdir``.

    ``clock_in`` / ``clock_out`` are this side of the plant's clock pipes (write grants,
    read holds); ``links`` the autopilot's link addresses ({"gcs": (host, port), "api": ...}).
    ``start_s`` is the wall time from the first fork to both ready.
    """

    def __init__(self, config: VehicleConfig, workdir: Path, zygote: Zygote,
                 tlog: Path | None = None) -> None:
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.processes: list[Process] = []
        began = time.monotonic()
        grant_r, self.clock_in = os.pipe()
        self.clock_out, hold_w = os.pipe()
        ready_r, ready_w = os.pipe()
        try:
            try:
                plant = Process(zygote, "plant", ["--port", "0", "--ready-fd", "{fd0}",
                                                  "--clock-fd", "{fd1},{fd2}",
                                                  *config.plant_args()],
                                self.workdir / "plant.log", (ready_w, grant_r, hold_w), ready_r)
            finally:
                for fd in (ready_w, grant_r, hold_w):  # the child has its own copies
                    os.close(fd)
            self.processes.append(plant)
            self.plant_address = plant.wait_ready()["plant"]
            ready_r, ready_w = os.pipe()
            argv = ["--plant", self.plant_address, "--listen", "--ready-fd", "{fd0}",
                    *config.autopilot_args()]
            argv += ["--tlog", str(tlog)] if tlog is not None else []
            try:
                autopilot = Process(zygote, "autopilot", argv, self.workdir / "autopilot.log",
                                    (ready_w,), ready_r)
            finally:
                os.close(ready_w)
            self.processes.append(autopilot)
            ready = autopilot.wait_ready()
        except BaseException:
            self.close()
            raise
        self.links = {name: _address(ready[name]) for name in ("gcs", "api") if name in ready}
        self.start_s = time.monotonic() - began

    def check_alive(self) -> None:
        """Raise ``VehicleDied`` (exit code, last lines) if a process has exited."""
        for proc in self.processes:
            code = proc.poll()
            if code is not None:
                raise VehicleDied(f"the vehicle's {proc.name} exited with code {code}; its last "
                                  f"lines:\n{proc.last_lines()}\n"
                                  + "".join(f"{other.name}'s last lines:\n{other.last_lines()}\n"
                                            for other in self.processes if other is not proc))

    def last_lines(self) -> str:
        """Both processes' last lines, for a failure report."""
        return "\n".join(f"{proc.name} (exit code {proc.poll()}):\n{proc.last_lines()}"
                         for proc in self.processes)

    def close(self) -> dict[str, int]:
        """Stop the autopilot (its tlog closes), then the plant; their exit codes."""
        codes = {proc.name: proc.stop() for proc in reversed(self.processes)}
        for fd in (self.clock_in, self.clock_out):
            try:
                os.close(fd)
            except OSError:
                pass
        self.clock_in = self.clock_out = -1
        return codes


def _address(text: str) -> tuple[str, int]:
    host, port = text.rsplit(":", 1)
    return host, int(port)
