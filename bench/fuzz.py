"""Fuzz a hovering vehicle on every port it listens on (issue 11, point 3).

    python bench/fuzz.py [--datagrams 1000000] [--seed 0] [--rate 1000] [--foreign 100000]
                         [--together] [--max-queued BYTES]

A plant and an autopilot process (ground-station vehicle, ESC plant, lockstep) are started,
armed and taken off to 2 m through a ground-station socket; then ``link.fuzz`` datagrams go to:

* ``plant``: the plant's port, and ``autopilot``: the autopilot's plant-link socket, both from
  a forwarding proxy between the two (the autopilot's ``--plant`` is the proxy, so both trust
  its address): every real datagram is forwarded both ways and the fuzzed ones are injected
  from the trusted address, stamped around the current tick (``link.fuzz_grammars``);
* ``gcs`` and ``api``: the vehicle's two ground-station links, from sockets bound to the
  ports the autopilot was configured for (``--gcs-port``, ``--api-port``), so every datagram
  reaches the dispatcher; the same sockets are the real ground stations that take the
  vehicle's telemetry and send a GCS HEARTBEAT every 0.5 s;
* ``foreign``: the four ports again from a socket nobody trusts, with the most dangerous valid
  packets there are (``Intruder``): the peer policies must drop them unread.

One phase per port (``--together``: all at once). Per phase: datagrams sent, processes that
died, tracebacks (and "... failed: ..." lines) on either stderr, ticks of the plant and of the
autopilot as the proxy saw them and the ticks the plant flew without its autopilot's answer
(lost), the largest gap between HEARTBEATs on the ground-station sockets, the largest distance
from the hover point (the true position, read from the ODOMETRY the proxy forwards), datagrams
the kernel dropped at the receiving socket (it was not read fast enough) and the rate. The
totals row holds the processes' own tick counts from their last lines. With ``--max-queued``
the fuzzer waits while a receiving socket holds more than that many bytes: it then measures
robustness at the rate the vehicle reads, not how it sheds an overload.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import select
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pymavlink.dialects.v20 import common as mavlink

from link.fastcodec import split_packets
from link.hotpath import HotPath
from link.fuzz import Fuzzer, Mix
from link.fuzz_grammars import AutopilotPlantPort, GroundStationPort, Intruder, PlantPort

PORTS = ("plant", "autopilot", "gcs", "api", "foreign")
TICK_US = 2000  # 500 Hz control
INTRUDER_MIX = Mix(hostile=0.5, several=0.1)


@dataclass(frozen=True)
class FuzzPlan:
    """What to send: datagrams per trusted port, per port from the foreign socket, the seed, the
    rate per fuzzed port (datagrams/s), one phase per port or all at once, the hover height (m),
    the kinds of datagram (``link.fuzz.Mix``) and, for flow control, the most bytes a receiving
    socket may hold before the fuzzer waits for the process to read them (None: the rate
    alone, overloading a vehicle that cannot keep up: the kernel drops what overflows)."""

    datagrams: int = 1_000_000
    foreign: int = 100_000
    seed: int = 0
    rate_hz: float = 1000.0
    together: bool = False
    hover_m: float = 2.0
    mix: Mix = Mix()
    max_queued: int | None = None


@dataclass
class Phase:
    """What one phase measured (see the module docstring)."""

    ports: tuple[str, ...]
    sent: int = 0
    crashes: int = 0
    tracebacks: int = 0
    plant_ticks: int = 0
    autopilot_ticks: int = 0
    lost: int = 0
    max_gap_s: float = 0.0
    max_error_m: float = 0.0
    kernel_drops: int = 0
    drops_by_port: dict = field(default_factory=dict)
    wall_s: float = 0.0
    cpu_s: dict = field(default_factory=dict)
    kinds: dict = field(default_factory=dict)

    @property
    def rate(self) -> float:
        return self.sent / self.wall_s if self.wall_s else 0.0


@dataclass
class Result:
    """Every phase, the processes' own last lines and what they printed."""

    phases: list[Phase]
    plant_ticks: int
    autopilot_ticks: int
    exit_codes: dict
    stdout: dict
    stderr: dict


def udp_sockets() -> dict[int, tuple[int, int]]:
    """{local port: (bytes queued, datagrams dropped)} of the host's UDP sockets (/proc/net/udp)."""
    out: dict[int, tuple[int, int]] = {}
    for line in Path("/proc/net/udp").read_text().splitlines()[1:]:
        parts = line.split()
        port = int(parts[1].split(":")[1], 16)
        queued, drops = out.get(port, (0, 0))
        out[port] = (queued + int(parts[4].split(":")[1], 16), drops + int(parts[-1]))
    return out


def cpu_seconds(pid: int) -> float:
    """User and system CPU time a process has used (/proc/PID/stat), s."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def bad_lines(text: str) -> int:
    """Tracebacks and caught failures ("... failed: ...") in a process's stderr."""
    return sum(1 for line in text.splitlines() if "Traceback" in line or " failed: " in line)


class Rig:
    """The two processes, the proxy and the ground-station sockets, in one event loop."""

    def __init__(self, workdir: Path) -> None:
        self.dir = Path(workdir)
        self.sockets = {}
        for name in ("proxy", "gcs", "api", "foreign"):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", 0))
            s.setblocking(False)
            self.sockets[name] = s
        self.procs: dict[str, subprocess.Popen] = {}
        self.files = {}
        self.plant = self._start("plant", ["-m", "plant", "--port", "0", "--spin-us", "0"])
        self.plant_address = ("127.0.0.1", int(self._wait_line("plant", "listening on udp:").rsplit(":", 1)[1]))
        self._start("autopilot", ["-m", "autopilot", "--plant",
                                  f"127.0.0.1:{self.sockets['proxy'].getsockname()[1]}",
                                  "--gcs-port", str(self.sockets["gcs"].getsockname()[1]),
                                  "--api-port", str(self.sockets["api"].getsockname()[1])])
        self.autopilot_address = None
        self.vehicle = {"gcs": None, "api": None}  # the vehicle's link endpoints
        self.hot = HotPath(mavlink.MAVLink(None))
        self.gcs_mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        self.now_us = -1
        self.answered_us = -1
        self.position = None
        self.reference = None
        self.beats: dict[str, float | None] = {"gcs": None, "api": None}
        self.phase: Phase | None = None
        self.next_keepalive = 0.0

    def _start(self, name: str, args: list[str]) -> subprocess.Popen:
        out = open(self.dir / f"{name}.out", "w+")
        err = open(self.dir / f"{name}.err", "w+")
        self.files[name] = (out, err)
        self.procs[name] = subprocess.Popen([sys.executable, *args], stdout=out, stderr=err, cwd=ROOT,
                                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
        return self.procs[name]

    def text(self, name: str, stream: str) -> str:
        """What process ``name`` wrote to ``stream`` ('out' or 'err') so far."""
        return (self.dir / f"{name}.{stream}").read_text(errors="replace")

    def _wait_line(self, name: str, marker: str, timeout_s: float = 60.0) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for line in self.text(name, "out").splitlines():
                if marker in line:
                    return line
            if self.procs[name].poll() is not None:
                break
            time.sleep(0.02)
        raise RuntimeError(f"{name} did not print {marker!r}: {self.text(name, 'err')}")

    def pump(self, timeout_s: float) -> None:
        """Serve every socket once (waiting up to ``timeout_s``), and the keep-alive."""
        ready, _, _ = select.select(list(self.sockets.values()), [], [], timeout_s)
        for sock in ready:
            for _ in range(256):
                try:
                    data, sender = sock.recvfrom(65535)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:  # ICMP: a process is gone (seen by the crash check)
                    break
                if sock is self.sockets["proxy"]:
                    self._forward(data, sender)
                elif sock is not self.sockets["foreign"]:
                    self._telemetry("gcs" if sock is self.sockets["gcs"] else "api", data, sender)
        now = time.monotonic()
        if now >= self.next_keepalive:
            self.next_keepalive = now + 0.5
            beat = self.gcs_mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                                 0, 0, 0).pack(self.gcs_mav)
            for link in ("gcs", "api"):
                self.send(link, beat)

    def send(self, port: str, data: bytes) -> bool:
        """Send ``data`` to ``port`` from the socket it trusts ('foreign:PORT': from the
        untrusted one); False when that is not possible (yet)."""
        sock = self.sockets["foreign"] if port.startswith("foreign:") else None
        target = port.split(":")[-1]
        if sock is None:
            sock = self.sockets["proxy" if target in ("plant", "autopilot") else target]
        address = {"plant": self.plant_address, "autopilot": self.autopilot_address}.get(
            target, self.vehicle.get(target))
        if address is None:
            return False
        try:
            sock.sendto(data, address)
            return True
        except (BlockingIOError, ConnectionRefusedError):
            return False

    def _forward(self, data: bytes, sender) -> None:
        if sender == self.plant_address:
            fast = self.hot.odometry(data)
            if fast is not None:
                self._sample(*fast)
            if self.autopilot_address is not None:
                self.sockets["proxy"].sendto(data, self.autopilot_address)
            return
        if self.autopilot_address is None:
            self.autopilot_address = sender
        if sender != self.autopilot_address:
            return
        fast = self.hot.actuators(data)
        if fast is not None and fast[0] == self.now_us and self.answered_us != self.now_us:
            self.answered_us = self.now_us
            if self.phase is not None:
                self.phase.autopilot_ticks += 1
        self.sockets["proxy"].sendto(data, self.plant_address)

    def _sample(self, stamp: int, odometry: np.ndarray) -> None:
        """A sensor datagram of the plant: a new tick (was the last one answered?), the state."""
        if stamp != self.now_us:
            if self.phase is not None:
                self.phase.plant_ticks += 1
                if self.now_us >= 0 and self.answered_us != self.now_us:
                    self.phase.lost += 1  # the plant moved on without its autopilot's answer
            self.now_us = stamp
        self.position = odometry[:3]
        if self.phase is not None and self.reference is not None:
            self.phase.max_error_m = max(self.phase.max_error_m,
                                         float(np.linalg.norm(odometry[:3] - self.reference)))

    def _telemetry(self, link: str, data: bytes, sender) -> None:
        if self.vehicle[link] is None:
            self.vehicle[link] = sender
        # a datagram may carry several packets (the vehicle batches a poll's answers)
        if any(len(one) >= 12 and one[0] == 0xFD and one[5] == 1 and one[7:10] == b"\0\0\0"
               for one in split_packets(data)):
            now = time.monotonic()
            last = self.beats[link]
            if self.phase is not None and last is not None:
                self.phase.max_gap_s = max(self.phase.max_gap_s, now - last)
            self.beats[link] = now

    def until(self, condition, timeout_s: float, what: str) -> None:
        """Pump until ``condition()`` holds; RuntimeError with the processes' output after
        ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline or any(p.poll() is not None for p in self.procs.values()):
                raise RuntimeError(f"{what} did not happen: {self.output()}")
            self.pump(0.01)

    def command(self, command: int, *params: float) -> None:
        p = list(params) + [math.nan] * (7 - len(params))
        msg = self.gcs_mav.command_long_encode(1, 1, command, 0, *p)
        self.send("gcs", msg.pack(self.gcs_mav))

    def take_off(self, height_m: float) -> None:
        """Arm, take off to ``height_m`` and settle 2 s (simulated) at the hover point."""
        self.until(lambda: self.vehicle["gcs"] and self.vehicle["api"] and self.now_us > 0, 60.0,
                   "the vehicle's first telemetry and odometry")
        self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, 0)
        self.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, height_m)
        self.until(lambda: self.position is not None and self.position[2] < -(height_m - 0.05), 60.0,
                   f"take-off to {height_m} m")
        settled = self.now_us + 2_000_000
        self.until(lambda: self.now_us >= settled, 60.0, "settling in the hover")
        self.reference = self.position.copy()

    def fuzz(self, ports: tuple[str, ...], plan: FuzzPlan, names: tuple[str, ...]) -> Phase:
        """One phase: ``plan.datagrams`` to each of ``ports`` (``plan.foreign`` to each of the
        four from the untrusted socket for 'foreign'), at ``plan.rate_hz`` for the largest
        count, the others spread over the same time (with ``plan.max_queued``: never more
        queued at the receiving socket)."""
        phase = self.phase = Phase(ports)
        targets = []
        for i, port in enumerate(ports):
            if port == "foreign":
                for j, inner in enumerate(PORTS[:4]):
                    grammar = Intruder("gcs" if inner in ("gcs", "api") else inner, names)
                    targets.append((f"foreign:{inner}", Fuzzer(grammar, plan.seed * 100 + 50 + j,
                                                               INTRUDER_MIX), plan.foreign))
                continue
            grammar = {"plant": PlantPort(TICK_US), "autopilot": AutopilotPlantPort(),
                       "gcs": GroundStationPort(param_names=names),
                       "api": GroundStationPort(param_names=names)}[port]
            targets.append((port, Fuzzer(grammar, plan.seed * 100 + PORTS.index(port), plan.mix),
                            plan.datagrams))
        receivers = self._receiving_ports()
        sockets0 = udp_sockets()
        drops0 = {port: sockets0.get(p, (0, 0))[1] for port, p in receivers.items()}
        errors0 = {name: len(self.text(name, "err")) for name in self.procs}
        cpu0 = {name: cpu_seconds(p.pid) for name, p in self.procs.items()}
        cpu0["rig"] = time.process_time()
        sent = {name: 0 for name, _, _ in targets}
        duration_s = max(total for _, _, total in targets) / plan.rate_hz  # all end together
        interval = {name: duration_s / total for name, _, total in targets}
        start = time.monotonic()
        due = {name: start for name, _, _ in targets}
        full: set[str] = set()  # receivers holding more than plan.max_queued
        checked = 0.0
        while any(sent[name] < total for name, _, total in targets):
            if any(p.poll() is not None for p in self.procs.values()):
                break
            now = time.monotonic()
            if plan.max_queued is not None and now - checked > 0.01:
                checked, queues = now, udp_sockets()
                full = {port for port, p in receivers.items()
                        if queues.get(p, (0, 0))[0] > plan.max_queued}
            for name, fuzzer, total in targets:
                if name.split(":")[-1] in full:
                    due[name] = max(due[name], now + interval[name])  # wait for the reader
                    continue
                burst = 0
                while sent[name] < total and due[name] <= now and burst < 20:
                    _, data = fuzzer.datagram(max(self.now_us, 0))
                    if self.send(name, data):
                        sent[name] += 1
                    due[name] += interval[name]
                    burst += 1
            self.pump(max(0.0, min(due.values()) - time.monotonic()))
        end = time.monotonic() + 0.3
        while time.monotonic() < end:  # let the last datagrams be read and answered
            self.pump(0.01)
        phase.wall_s = time.monotonic() - start
        phase.sent = sum(sent.values())
        phase.crashes = sum(p.poll() is not None for p in self.procs.values())
        if not phase.crashes:
            phase.cpu_s = {name: cpu_seconds(p.pid) - cpu0[name] for name, p in self.procs.items()}
        phase.cpu_s["rig"] = time.process_time() - cpu0["rig"]
        phase.tracebacks = sum(bad_lines(self.text(name, "err")[errors0[name]:]) for name in self.procs)
        sockets1 = udp_sockets()
        phase.drops_by_port = {port: sockets1.get(p, (0, 0))[1] - drops0[port]
                               for port, p in receivers.items()}
        phase.kernel_drops = sum(phase.drops_by_port.values())
        for name, fuzzer, _ in targets:
            for kind, n in fuzzer.counts.items():
                phase.kinds[kind] = phase.kinds.get(kind, 0) + n
        self.phase = None
        return phase

    def _receiving_ports(self) -> dict[str, int]:
        """The local ports of the processes' sockets the fuzz goes to."""
        out = {"plant": self.plant_address[1]}
        if self.autopilot_address is not None:
            out["autopilot"] = self.autopilot_address[1]
        for link, address in self.vehicle.items():
            if address is not None:
                out[link] = address[1]
        return out

    def stop(self) -> tuple[dict, dict, dict]:
        """Stop the plant, then the autopilot (SIGTERM; killed after 5 s); (exit codes, stdout,
        stderr) by process."""
        codes = {}
        for name in ("plant", "autopilot"):
            proc = self.procs[name]
            if proc.poll() is None:
                proc.terminate()
            try:
                codes[name] = proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                codes[name] = proc.wait()
        for out, err in self.files.values():
            out.close()
            err.close()
        for s in self.sockets.values():
            s.close()
        return (codes, {n: self.text(n, "out") for n in self.procs},
                {n: self.text(n, "err") for n in self.procs})

    def output(self) -> str:
        """The processes' output so far, for error messages."""
        return "\n".join(f"--- {n} {s}\n{self.text(n, s)[-3000:]}" for n in self.procs
                         for s in ("out", "err"))

    def kill(self) -> None:
        """Kill whatever still runs (after a failure)."""
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def parameter_names() -> tuple[str, ...]:
    """The ground-station vehicle's parameter names (the ones PARAM_SET may name)."""
    from autopilot.control.gains import load_gains
    from autopilot.gcs.parameters import Parameters
    return tuple(spec.name for spec in Parameters(load_gains("pd-esc-pso"), actuator="esc").specs)


def run(plan: FuzzPlan, workdir: Path) -> Result:
    """Fly the vehicle, fuzz it as ``plan`` says, stop it; the measurements."""
    rig = Rig(workdir)
    try:
        rig.take_off(plan.hover_m)
        names = parameter_names()
        groups = [tuple(PORTS)] if plan.together else [(p,) for p in PORTS]
        phases = [rig.fuzz(group, plan, names) for group in groups]
        codes, stdout, stderr = rig.stop()
    except BaseException:
        rig.kill()
        raise
    ticks = {}
    for name in ("plant", "autopilot"):
        found = re.search(rf"{name}: stopped after (\d+) ticks", stdout[name])
        ticks[name] = int(found.group(1)) if found else -1
    return Result(phases, ticks["plant"], ticks["autopilot"], codes, stdout, stderr)


def table(result: Result) -> str:
    """The measurements as a table, one row per phase and the totals."""
    head = (f"{'port':<28} {'datagrams':>10} {'crashes':>7} {'tracebacks':>10} "
            f"{'ticks plant/autopilot (lost)':>29} {'max HEARTBEAT gap s':>19} "
            f"{'max position error m':>20} {'kernel drops':>12} {'rate /s':>8}")
    lines = [head, "-" * len(head)]
    for p in result.phases:
        ticks = f"{p.plant_ticks}/{p.autopilot_ticks} ({p.lost})"
        lines.append(f"{'+'.join(p.ports):<28} {p.sent:>10} {p.crashes:>7} {p.tracebacks:>10} "
                     f"{ticks:>29} {p.max_gap_s:>19.3f} {p.max_error_m:>20.4f} "
                     f"{p.kernel_drops:>12} {p.rate:>8.0f}")
    total = sum(p.sent for p in result.phases)
    lost = sum(p.lost for p in result.phases)
    ticks = f"{result.plant_ticks}/{result.autopilot_ticks} ({lost})"
    lines.append(f"{'total (processes count)':<28} {total:>10} "
                 f"{sum(c != 0 for c in result.exit_codes.values()):>7} "
                 f"{sum(bad_lines(t) for t in result.stderr.values()):>10} {ticks:>29} "
                 f"{max(p.max_gap_s for p in result.phases):>19.3f} "
                 f"{max(p.max_error_m for p in result.phases):>20.4f} "
                 f"{sum(p.kernel_drops for p in result.phases):>12} "
                 f"{total / max(1e-9, sum(p.wall_s for p in result.phases)):>8.0f}")
    return "\n".join(lines)


def main(argv=None) -> int:
    """Run the fuzz bench; prints the table (exit 1 if any pass criterion failed)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--datagrams", type=int, default=1_000_000, help="per trusted port")
    p.add_argument("--foreign", type=int, default=100_000, help="per port, from an untrusted socket")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--rate", type=float, default=1000.0, help="datagrams per second per port")
    p.add_argument("--together", action="store_true", help="all ports at once, one phase")
    p.add_argument("--max-queued", type=int, metavar="BYTES",
                   help="flow control: wait while a receiving socket holds more than this")
    args = p.parse_args(argv)
    plan = FuzzPlan(args.datagrams, args.foreign, args.seed, args.rate, args.together,
                    max_queued=args.max_queued)
    with tempfile.TemporaryDirectory(prefix="fuzz-") as workdir:
        t0 = time.monotonic()
        result = run(plan, Path(workdir))
        print(f"fuzz: seed {plan.seed}, {plan.datagrams} datagrams per port, {plan.foreign} per port "
              f"from a foreign socket, {time.monotonic() - t0:.0f} s")
        print(table(result))
        kinds: dict[str, int] = {}
        for phase in result.phases:
            for k, n in phase.kinds.items():
                kinds[k] = kinds.get(k, 0) + n
        print("kinds: " + ", ".join(f"{k} {n}" for k, n in kinds.items()))
        for name in ("plant", "autopilot"):
            for line in result.stdout[name].splitlines()[-3:]:
                print(f"[{name}] {line}")
    ok = (all(p.crashes == 0 and p.tracebacks == 0 and p.lost == 0 and p.max_gap_s < 1.5
              for p in result.phases) and 0 <= result.autopilot_ticks - result.plant_ticks <= 1)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
