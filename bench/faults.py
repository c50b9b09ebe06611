"""Process faults on a ground-station vehicle, many times: a table of what the survivor did.

    python bench/faults.py [--trials 50] [--seed 0] [--no-pauses]

Each trial starts a plant (lockstep at real-time pace, or real time) and a ground-station
autopilot writing a tlog, waits for healthy telemetry at a pymavlink ground station, waits a
seeded random 0.2-3 s, SIGKILLs the plant or the autopilot, and measures: how soon the survivor
said so (its stderr), whether it failed safe (the autopilot's "sensor stream lost" STATUSTEXT)
or ended on its own (the plant, exit 1 after --autopilot-timeout-s), processes left behind, and
how much of the killed autopilot's tlog was lost (the span of packets its ground station heard
that the tlog lacks; beside it the kill time minus the last record, which also counts any quiet
spell before the kill). Then the
issue's pauses with the default timeouts: the plant SIGSTOPped 5 s in lockstep (no failsafe,
no simulated time) and 15 s (the autopilot gives up at 10 s; both exit 1 with their logs).
"""

from __future__ import annotations

import argparse
import math
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from link.tlog import read_tlog, unrecorded_tail  # noqa: E402

M = mavutil.mavlink
SENSOR_BITS = 0x27


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Pair:
    """A plant and a ground-station autopilot, their output in files, a pymavlink GCS."""

    def __init__(self, workdir: Path, realtime: bool, autopilot_args=(), plant_args=()) -> None:
        self.dir = workdir
        self.gcs_port = free_port()
        mode = ["--realtime"] if realtime else ["--pace", "1"]
        self.procs = {}
        self._start("plant", ["-m", "plant", "--port", "0", "--spin-us", "0", "--actuator", "esc",
                              *mode, *plant_args])
        address = self._wait("plant", "listening on udp:").rsplit("udp:", 1)[1].strip()
        self.tlog = workdir / "vehicle.tlog"
        self._start("autopilot", ["-m", "autopilot", "--plant", address, "--gcs-port",
                                  str(self.gcs_port), "--api-port", "0", "--tlog", str(self.tlog),
                                  *autopilot_args])
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{self.gcs_port}",
                                               source_system=255)
        self.texts: list[str] = []
        self.heard: list[tuple[int, bytes]] = []  # (arrival us, packet) from the vehicle
        self.conn.message_hooks.append(lambda c, m: m.get_srcSystem() == 1 and self.heard.append(
            (time.time_ns() // 1000, m.get_msgbuf())))

    def _start(self, name: str, args) -> None:
        out = open(self.dir / f"{name}.log", "w")
        self.procs[name] = subprocess.Popen([sys.executable, *args], stdout=out,
                                            stderr=subprocess.STDOUT,
                                            env={**os.environ, "PYTHONUNBUFFERED": "1"})

    def output(self, name: str) -> str:
        return (self.dir / f"{name}.log").read_text()

    def _wait(self, name: str, text: str, timeout_s: float = 30.0) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for line in self.output(name).splitlines():
                if text in line:
                    return line
            time.sleep(0.01)
        raise RuntimeError(f"{name} did not print {text!r}:\n{self.output(name)}")

    def said_at(self, name: str, text: str, timeout_s: float) -> float | None:
        try:
            self._wait(name, text, timeout_s)
            return time.monotonic()
        except RuntimeError:
            return None

    def serve(self, seconds: float, until=lambda m: False):
        """Read the GCS link for ``seconds`` (heartbeats sent); the first message ``until`` likes."""
        deadline = time.monotonic() + seconds
        last = 0.0
        while time.monotonic() < deadline:
            if time.monotonic() - last > 0.2:
                self.conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                last = time.monotonic()
            m = self.conn.recv_match(blocking=True, timeout=0.05)
            if m is None:
                continue
            if m.get_type() == "STATUSTEXT":
                self.texts.append(m.text)
            if until(m):
                return m
        return None

    def healthy(self) -> bool:
        return self.serve(30.0, lambda m: m.get_type() == "SYS_STATUS" and
                          m.onboard_control_sensors_health & SENSOR_BITS == SENSOR_BITS) is not None

    def close(self) -> int:
        """Stop what is left; the number of processes that had to be killed."""
        left = 0
        for proc in self.procs.values():
            if proc.poll() is None:
                left += 1
                proc.kill()
                proc.wait()
        self.conn.close()
        return left


def kill_trial(rng: random.Random, victim: str, realtime: bool) -> dict:
    with tempfile.TemporaryDirectory(prefix="faults-") as tmp:
        pair = Pair(Path(tmp), realtime, plant_args=("--autopilot-timeout-s", "3"))
        try:
            if not pair.healthy():
                raise RuntimeError(pair.output("autopilot"))
            pair.serve(rng.uniform(0.2, 3.0))
            os.kill(pair.procs[victim].pid, signal.SIGKILL)
            killed_s, killed_us = time.monotonic(), time.time_ns() // 1000
            survivor = "autopilot" if victim == "plant" else "plant"
            text = ("sensor stream lost" if victim == "plant" else
                    "actuator stream lost" if realtime else "no answer from the autopilot")
            said = pair.said_at(survivor, text, 5.0)
            row = {"report_s": None if said is None else said - killed_s, "tlog_lost_s": 0.0,
                   "tlog_quiet_s": 0.0}
            if victim == "plant":
                told = pair.serve(2.0, lambda m: m.get_type() == "STATUSTEXT"
                                  and "sensor stream lost" in m.text)
                row["safe"] = told is not None or any("sensor stream lost" in t for t in pair.texts)
                pair.procs["autopilot"].terminate()
                row["safe"] &= pair.procs["autopilot"].wait(10) == 0
            else:
                row["safe"] = pair.procs["plant"].wait(10) == 1  # ended on its own
                while pair.conn.recv_match(blocking=False) is not None:
                    pass  # what was on its way at the kill
                records = read_tlog(pair.tlog)
                row["tlog_lost_s"] = unrecorded_tail(records, pair.heard, killed_us)[1]
                # the age of the last record at the kill: lost records and any quiet spell
                row["tlog_quiet_s"] = (killed_us - records[-1][0]) / 1e6 if records else math.inf
        finally:
            row["left"] = pair.close()
        return row


def pause_trial(pause_s: float) -> dict:
    with tempfile.TemporaryDirectory(prefix="faults-") as tmp:
        pair = Pair(Path(tmp), realtime=False, plant_args=("--log", str(Path(tmp) / "p.npz")))
        try:
            pair.healthy()
            before = pair.serve(1.0, lambda m: m.get_type() == "LOCAL_POSITION_NED")
            plant = pair.procs["plant"]
            plant.send_signal(signal.SIGSTOP)
            positions = set()
            deadline = time.monotonic() + pause_s
            while time.monotonic() < deadline:
                m = pair.serve(deadline - time.monotonic(), lambda m: m.get_type() == "LOCAL_POSITION_NED")
                if m is not None:
                    positions.add((m.x, m.y, m.z))
            plant.send_signal(signal.SIGCONT)
            pair.serve(2.0)
            ap_code, plant_code = pair.procs["autopilot"].poll(), None
            if ap_code is not None:
                plant_code = plant.wait(20)
            row = {"pause_s": pause_s, "states_seen": len(positions), "autopilot_exit": ap_code,
                   "plant_exit": plant_code, "failsafe": any("lost" in t for t in pair.texts),
                   "plant_log": (Path(tmp) / "p.npz").exists() if plant_code is not None else None,
                   "tlog_records": len(read_tlog(pair.tlog)), "before": before is not None,
                   "running_after": sum(p.poll() is None for p in pair.procs.values())}
        finally:
            pair.close()
        return row


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=50, help="kill trials in all (default 50)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-pauses", action="store_true", help="skip the SIGSTOP trials")
    args = p.parse_args()
    rng = random.Random(args.seed)
    cases = [(v, rt) for rt in (False, True) for v in ("plant", "autopilot")]
    rows = {case: [] for case in cases}
    for i in range(args.trials):
        case = cases[i % len(cases)]
        rows[case].append(kill_trial(rng, *case))
    print(f"SIGKILL at a random moment (seed {args.seed}): survivor report within 1.5 s, "
          f"failsafe or own end, processes left; tlog lost: the span of what the ground station "
          f"heard and the tlog lacks; last record age: kill time minus the tlog's last record")
    print(f"{'killed':10} {'mode':9} {'trials':>6} {'reported':>9} {'max_report_s':>12} "
          f"{'safe':>5} {'left':>5} {'tlog_lost_max_ms':>16} {'last_record_age_max_ms':>22}")
    for (victim, rt), rs in rows.items():
        reports = [r["report_s"] for r in rs if r["report_s"] is not None]
        within = sum(1 for r in reports if r < 1.5)
        print(f"{victim:10} {'realtime' if rt else 'lockstep':9} {len(rs):6d} {within:5d}/{len(rs):<3d} "
              f"{max(reports, default=float('nan')):12.2f} {sum(r['safe'] for r in rs):5d} "
              f"{sum(r['left'] for r in rs):5d} {1e3 * max(r['tlog_lost_s'] for r in rs):16.1f} "
              f"{1e3 * max(r['tlog_quiet_s'] for r in rs):22.1f}")
    if not args.no_pauses:
        print("\nSIGSTOP of the plant in lockstep (default timeouts: autopilot 10 s, plant 10 s)")
        for pause_s in (5.0, 15.0):
            print(pause_trial(pause_s))


if __name__ == "__main__":
    main()
