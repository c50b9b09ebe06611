"""Starting one vehicle (a plant and an autopilot process) on free ports, with a held clock.

The plant binds a free port and holds its clock for this process (``plant.held_clock``); the
autopilot binds free ports for its ground-station links (``--listen``). Each says it is ready,
and where it listens, on a pipe (``link.readiness``): no port is fixed and no log line is read,
so any number of vehicles run beside each other and beside an interactive ``quadsitl sitl``.

Both processes write their output to ``plant.log`` / ``autopilot.log`` in the vehicle's
directory and die with this process (``link.process.die_with_launcher``).
"""

from __future__ import annotations

import json
import os
import signal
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
    degrees, m AMSL (None: PX4's Zurich)."""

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

    def plant_args(self) -> list[str]:
        args = ["--actuator", self.actuator, "--seed", str(self.seed), "--sensors", self.sensors,
                "--sensor-seed", str(self.seed), "--link-seed", str(self.seed), "--spin-us", "0"]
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


class Process:
    """One child process whose output goes to ``log``; ``ready`` is its readiness message."""

    def __init__(self, name: str, argv: list[str], log: Path, pass_fds: tuple[int, ...],
                 ready_fd: int) -> None:
        self.name = name
        self.log = log
        env = {**os.environ, "PYTHONUNBUFFERED": "1", PARENT_ENV: str(os.getpid())}
        with open(log, "w") as out:
            self.popen = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=out,
                                          stderr=subprocess.STDOUT, pass_fds=pass_fds, env=env,
                                          start_new_session=True)
        self.ready_fd = ready_fd

    def wait_ready(self) -> dict:
        try:
            return wait_ready(self.ready_fd, READY_TIMEOUT_S, lambda: self.popen.poll() is None)
        except NotReady as exc:
            self.popen.wait(timeout=5.0) if self.popen.poll() is None else None
            raise VehicleDied(f"{self.name} did not start ({exc}; exit code "
                              f"{self.popen.poll()}):\n{self.last_lines()}") from None

    def last_lines(self, count: int = 20) -> str:
        """The last ``count`` lines the process printed, indented."""
        try:
            with open(self.log, errors="replace") as f:
                lines = deque(f, maxlen=count)
        except OSError:
            return "  (no output)"
        return "".join(f"  {line}" for line in lines).rstrip("\n") or "  (no output)"

    def stop(self, grace_s: float = 3.0) -> int:
        """SIGTERM (it stops cleanly and writes its logs), SIGKILL after ``grace_s``."""
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGTERM)
            try:
                self.popen.wait(timeout=grace_s)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        return self.popen.returncode


class VehicleProcesses:
    """The plant and the autopilot of one vehicle, started in ``workdir``.

    ``clock_in`` / ``clock_out`` are this side of the plant's clock pipes (write grants,
    read holds); ``links`` the autopilot's link addresses ({"gcs": (host, port), "api": ...}).
    ``start_s`` is the wall time from the first fork to both ready.
    """

    def __init__(self, config: VehicleConfig, workdir: Path, tlog: Path | None = None) -> None:
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.processes: list[Process] = []
        began = time.monotonic()
        grant_r, self.clock_in = os.pipe()
        self.clock_out, hold_w = os.pipe()
        try:
            ready_r, ready_w = os.pipe()
            plant = Process("plant", [sys.executable, "-m", "plant", "--port", "0",
                                      "--ready-fd", str(ready_w),
                                      "--clock-fd", f"{grant_r},{hold_w}", *config.plant_args()],
                            self.workdir / "plant.log", (ready_w, grant_r, hold_w), ready_r)
            self.processes.append(plant)
            for fd in (ready_w, grant_r, hold_w):
                os.close(fd)
            self.plant_address = plant.wait_ready()["plant"]
            ready_r, ready_w = os.pipe()
            argv = [sys.executable, "-m", "autopilot", "--plant", self.plant_address, "--listen",
                    "--ready-fd", str(ready_w), *config.autopilot_args()]
            argv += ["--tlog", str(tlog)] if tlog is not None else []
            autopilot = Process("autopilot", argv, self.workdir / "autopilot.log", (ready_w,),
                                ready_r)
            self.processes.append(autopilot)
            os.close(ready_w)
            ready = autopilot.wait_ready()
        except BaseException:
            self.close()
            raise
        self.links = {name: _address(ready[name]) for name in ("gcs", "api") if name in ready}
        self.start_s = time.monotonic() - began

    def check_alive(self) -> None:
        """Raise ``VehicleDied`` (exit code, last lines) if a process has exited."""
        for proc in self.processes:
            code = proc.popen.poll()
            if code is not None:
                raise VehicleDied(f"the vehicle's {proc.name} exited with code {code}; its last "
                                  f"lines:\n{proc.last_lines()}\n"
                                  + "".join(f"{other.name}'s last lines:\n{other.last_lines()}\n"
                                            for other in self.processes if other is not proc))

    def last_lines(self) -> str:
        """Both processes' last lines, for a failure report."""
        return "\n".join(f"{proc.name} (exit code {proc.popen.poll()}):\n{proc.last_lines()}"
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
