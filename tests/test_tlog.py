"""Telemetry logs: the .tlog writer and reader, its SIGKILL durability, `quadsitl log` and `plot`.

Real files, real UDP sockets on loopback (ephemeral ports), real processes for the CLI.
"""

from __future__ import annotations

import itertools
import math
import re
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from link.logger import run_logger
from link.mavlink import UdpEndpoint
from link.tlog import TlogWriter, read_tlog, unrecorded_tail, wall_clock_us

ROOT = Path(__file__).resolve().parents[1]
T0_US = 1_700_000_000_123_457  # an arbitrary wall-clock stamp with all microsecond digits set


def vehicle_messages(n: int = 10, *, lat0: float | None = None):
    """HEARTBEAT, then ATTITUDE and a position per step: a rising circle with a turning yaw."""
    msgs = [mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
                                              0, 0, mavlink.MAV_STATE_STANDBY, 3)]
    for i in range(n):
        a = 2 * math.pi * i / n
        msgs.append(mavlink.MAVLink_attitude_message(i * 20, 0.1 * math.sin(a), -0.05, 0.3 * a, 0, 0, 0))
        if lat0 is None:
            msgs.append(mavlink.MAVLink_local_position_ned_message(
                i * 20, 3 * math.cos(a), 3 * math.sin(a), -0.2 * i, 0, 0, 0))
        else:  # 1e-5 deg of latitude north per step, 0.1 m up per step
            msgs.append(mavlink.MAVLink_global_position_int_message(
                i * 20, round((lat0 + 1e-5 * i) * 1e7), int(8.5e7), 500_000 + 100 * i,
                100 * i, 0, 0, 0, 0))
    return msgs


def encode(msgs, system_id: int = 1) -> list[bytes]:
    mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=1)
    return [bytes(m.pack(mav)) for m in msgs]


def write_tlog(path: Path, packets: list[bytes], step_us: int = 20_000) -> list[int]:
    stamps = [T0_US + k * step_us for k in range(len(packets))]
    with TlogWriter(path) as w:
        for t, p in zip(stamps, packets):
            w.write(p, t)
    return stamps


def quadsitl(*args: str) -> list[str]:
    return [sys.executable, "-m", "tuning.cli", *args]


def run(args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(args, check=False, capture_output=True, text=True, timeout=60, cwd=ROOT, **kw)


# ---------------------------------------------------------------------------
# Writer and reader
# ---------------------------------------------------------------------------


def test_written_tlog_reads_back_byte_identical_with_its_stamps(tmp_path):
    packets = encode(vehicle_messages(10))
    # a signed MAVLink 2 packet and a MAVLink 1 packet are logged as they are, too
    signer = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    signer.signing.secret_key = bytes(range(32))
    signer.signing.link_id, signer.signing.sign_outgoing = 1, True
    packets.append(bytes(mavlink.MAVLink_attitude_message(999, 0, 0, 0, 0, 0, 0).pack(signer)))
    v1 = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    packets.append(bytes(mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3).pack(v1, force_mavlink1=True)))
    assert packets[-2][0] == 0xFD and packets[-2][2] & 1 and packets[-1][0] == 0xFE

    path = tmp_path / "deep" / "dir" / "a.tlog"  # parent directories are created
    stamps = write_tlog(path, packets)

    raw = path.read_bytes()
    assert struct.unpack(">Q", raw[:8])[0] == T0_US  # big-endian microseconds since the epoch
    assert raw[8:8 + len(packets[0])] == packets[0]
    offset = 0
    for t, p in zip(stamps, packets):  # the file is exactly stamp, packet, stamp, packet, ...
        assert struct.unpack_from(">Q", raw, offset)[0] == t
        assert raw[offset + 8:offset + 8 + len(p)] == p
        offset += 8 + len(p)
    assert offset == len(raw)

    records = read_tlog(path)
    assert [t for t, _ in records] == stamps  # exact integer stamps
    assert all(b > a for (a, _), (b, _) in itertools.pairwise(records))
    assert [bytes(m.get_msgbuf()) for _, m in records] == packets
    assert [m.get_type() for _, m in records][:3] == ["HEARTBEAT", "ATTITUDE", "LOCAL_POSITION_NED"]
    assert records[2][1].x == pytest.approx(3.0)


def test_the_unrecorded_tail_is_what_a_peer_heard_and_the_tlog_lacks(tmp_path):
    packets = encode(vehicle_messages(10))  # 21 packets, sent 20 ms apart
    write_tlog(tmp_path / "a.tlog", packets[:17])  # the writer was killed after 17
    records = read_tlog(tmp_path / "a.tlog")
    heard = [(T0_US + 20_000 * k + 100, p) for k, p in enumerate(packets)]  # 0.1 ms on the way
    kill_us = T0_US + 20_000 * 20 + 5_000
    # packets 17-20 were heard and never recorded: from the arrival of 17 (340.1 ms) to the kill
    assert unrecorded_tail(records, heard, kill_us) == (4, pytest.approx(0.0649))
    assert unrecorded_tail(records, heard[:17], kill_us) == (0, 0.0)
    # one read after the kill counts as arrived at the kill; a gap before the kill counts nothing
    assert unrecorded_tail(records, heard[:17] + [(kill_us + 9_000, packets[17])], kill_us) == (1, 0.0)


def test_default_stamps_are_the_wall_clock_and_never_go_back(tmp_path):
    packet = encode(vehicle_messages(1))[1]
    before = wall_clock_us()
    with TlogWriter(tmp_path / "b.tlog") as w:
        written = [w.write(packet) for _ in range(200)]
    after = wall_clock_us()
    assert before <= written[0] and written[-1] <= after
    assert all(b >= a for a, b in itertools.pairwise(written))
    assert [t for t, _ in read_tlog(tmp_path / "b.tlog")] == written


def test_flush_policy_truncation_and_close(tmp_path):
    path = tmp_path / "c.tlog"
    path.write_bytes(b"old contents to be truncated")
    packet = encode(vehicle_messages(1))[1]
    w = TlogWriter(path, flush_interval_s=0.05)
    assert path.stat().st_size == 0
    w.write(packet, T0_US)
    assert path.stat().st_size == 0  # buffered: younger than the flush interval
    assert not w.flush_if_due()
    time.sleep(0.06)
    assert w.flush_if_due() and path.stat().st_size == 8 + len(packet)
    w.write(packet, T0_US + 1)
    time.sleep(0.06)
    w.write(packet, T0_US + 2)  # a write finds the oldest buffered record due and flushes both
    assert path.stat().st_size == 3 * (8 + len(packet))
    w.write(packet, T0_US + 3)
    w.flush()
    assert path.stat().st_size == 4 * (8 + len(packet))
    w.close()
    w.close()  # idempotent
    assert w.closed and w.records == 4
    with pytest.raises(ValueError, match="closed"):
        w.write(packet)
    with pytest.raises(ValueError):
        TlogWriter(tmp_path / "d.tlog").write(b"")


def test_mavlogdump_reads_a_written_tlog(tmp_path):
    packets = encode(vehicle_messages(4))
    path = tmp_path / "dump.tlog"
    write_tlog(path, packets)
    script = Path(sys.executable).parent / "mavlogdump.py"  # pymavlink's installed script
    cmd = [sys.executable, str(script)] if script.is_file() else \
        [sys.executable, "-m", "pymavlink.tools.mavlogdump"]
    out = run(cmd + [str(path)])
    assert out.returncode == 0, out.stderr
    lines = [line for line in out.stdout.splitlines() if line.strip()]
    types = [re.search(r": ([A-Z_0-9]+) \{", line).group(1) for line in lines]
    assert types == [m.get_type() for m in vehicle_messages(4)]
    assert "x : 3.0" in lines[2] and "mavlink_version : 3" in lines[0]


# ---------------------------------------------------------------------------
# SIGKILL durability
# ---------------------------------------------------------------------------

_WRITER_CHILD = r"""
import sys, time
from pymavlink.dialects.v20 import common as mavlink
from link.tlog import TlogWriter
mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
w = TlogWriter(sys.argv[1])
bursty = sys.argv[2] == "bursty"
i = 0
while True:
    packet = mavlink.MAVLink_attitude_message(i, 0.001 * i, 0, 0, 0, 0, 0).pack(mav)
    t = w.write(packet)
    print(t, i, flush=True)
    i += 1
    if not bursty:
        time.sleep(0.002)           # a steady 500 Hz writer
    elif i % 5 == 0:                # bursts of 5, then 60 ms idle, polling the flush
        for _ in range(3):
            time.sleep(0.02)
            w.flush_if_due()
"""


@pytest.mark.parametrize("pattern", ["steady", "bursty"])
def test_sigkill_loses_at_most_the_last_100_ms(tmp_path, pattern):
    path = tmp_path / "kill.tlog"
    proc = subprocess.Popen([sys.executable, "-c", _WRITER_CHILD, str(path), pattern],
                            stdout=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        first = proc.stdout.readline()  # the child is writing
        assert first, "writer child died"
        time.sleep(1.0)
        kill_us = wall_clock_us()
        proc.send_signal(signal.SIGKILL)
        proc.wait(5)
        printed = [tuple(map(int, line.split())) for line in [first] + proc.stdout.readlines()]
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    logged = read_tlog(path)
    logged_t = [t for t, _ in logged]
    # the file holds a prefix of what was written, every record intact ...
    assert [m.time_boot_ms for _, m in logged] == list(range(len(logged)))
    assert logged_t == [t for t, _ in printed[:len(logged)]]
    # ... and every record older than 100 ms at the kill is in it
    old = [(t, i) for t, i in printed if t < kill_us - 100_000]
    assert len(old) > (200 if pattern == "steady" else 30)
    assert len(logged) >= len(old), (
        f"lost {len(old) - len(logged)} records older than 100 ms "
        f"(the newest lost was {(kill_us - old[len(logged)][0]) / 1000:.0f} ms old)")


# ---------------------------------------------------------------------------
# quadsitl log
# ---------------------------------------------------------------------------


def start_logger(out: Path, *extra: str) -> tuple[subprocess.Popen, tuple[str, int]]:
    proc = subprocess.Popen(quadsitl("log", "--connect", "udp:127.0.0.1:0", "-o", str(out), *extra),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    line = proc.stderr.readline()
    m = re.search(r"listening on ([\d.]+):(\d+)", line)
    if not m:
        proc.kill()
        raise AssertionError(f"logger did not start: {line}{proc.stderr.read()}")
    return proc, (m.group(1), int(m.group(2)))


def fly_vehicle(logger: tuple[str, int], n: int = 10) -> tuple[list[bytes], list]:
    """Send a vehicle's packets to the logger (one datagram holding two); return them and replies."""
    vehicle = UdpEndpoint(peer=logger)
    try:
        sent = []
        for k, msg in enumerate(vehicle_messages(n)):
            if k == 3:  # two packets in one datagram: split into two records
                a, b = msg.pack(vehicle.mav), vehicle_messages(n)[4].pack(vehicle.mav)
                vehicle.send_bytes(bytes(a) + bytes(b))
                sent += [bytes(a), bytes(b)]
                continue
            if k == 4:
                continue
            sent.append(bytes(vehicle.send(msg)))
            time.sleep(0.005)
        replies = []
        deadline = time.monotonic() + 1.5
        while time.monotonic() < deadline and not any(r.get_type() == "HEARTBEAT" for r in replies):
            replies += vehicle.receive(0.1)
        return sent, replies
    finally:
        vehicle.close()


def assert_gcs_heartbeat(replies) -> None:
    beats = [r for r in replies if r.get_type() == "HEARTBEAT"]
    assert beats, f"no GCS heartbeat came back: {replies}"
    hb = beats[0]
    assert hb.type == mavlink.MAV_TYPE_GCS and hb.autopilot == mavlink.MAV_AUTOPILOT_INVALID
    assert hb.get_srcSystem() == 255


def test_log_records_exactly_what_the_vehicle_sent_and_heartbeats_back(tmp_path):
    out = tmp_path / "flight.tlog"
    start_us = wall_clock_us()
    proc, address = start_logger(out, "--duration-s", "2")
    try:
        sent, replies = fly_vehicle(address)
        stdout, stderr = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr
    assert_gcs_heartbeat(replies)
    records = read_tlog(out)
    assert [bytes(m.get_msgbuf()) for _, m in records] == sent
    stamps = [t for t, _ in records]
    assert start_us <= stamps[0] and stamps[-1] <= wall_clock_us()
    assert all(b >= a for a, b in itertools.pairwise(stamps))
    assert f"logged {len(sent)} packets" in stdout
    assert "ATTITUDE 10" in stdout and "LOCAL_POSITION_NED 10" in stdout and "HEARTBEAT 1" in stdout


def test_log_stops_cleanly_on_sigterm_and_sigint(tmp_path):
    procs = {sig: start_logger(tmp_path / f"{sig.name}.tlog") for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        sent = {}
        for sig, (proc, address) in procs.items():
            sent[sig], replies = fly_vehicle(address, n=30)
            assert_gcs_heartbeat(replies)
            proc.send_signal(sig)
        for sig, (proc, _) in procs.items():
            stdout, stderr = proc.communicate(timeout=5)
            assert proc.returncode == 0, (sig, stderr)
            assert f"logged {len(sent[sig])} packets" in stdout
            records = read_tlog(tmp_path / f"{sig.name}.tlog")
            assert [bytes(m.get_msgbuf()) for _, m in records] == sent[sig]
    finally:
        for proc, _ in procs.values():
            if proc.poll() is None:
                proc.kill()


def test_logger_in_process_udpout_and_unknown_messages(tmp_path):
    """udpout: the logger heartbeats first; packets outside the dialect are kept byte for byte."""
    vehicle = UdpEndpoint()
    stop = threading.Event()
    result = {}
    thread = threading.Thread(target=lambda: result.update(summary=run_logger(
        f"udpout:127.0.0.1:{vehicle.address[1]}", tmp_path / "out.tlog", stop=stop)))
    thread.start()
    try:
        replies = []
        deadline = time.monotonic() + 2
        while not replies and time.monotonic() < deadline:
            replies = vehicle.receive(0.1)
        assert_gcs_heartbeat(replies)
        sent = [bytes(vehicle.send(m)) for m in vehicle_messages(3)]
        # a message id no pymavlink dialect knows (0xFFFF00), valid framing, arbitrary CRC
        unknown = bytes([0xFD, 3, 0, 0, 7, 1, 1, 0x00, 0xFF, 0xFF, 1, 2, 3, 0x55, 0xAA])
        vehicle.send_bytes(unknown)
        sent.append(unknown)
        time.sleep(0.1)
    finally:
        stop.set()
        thread.join(5)
        vehicle.close()
    summary = result["summary"]
    assert summary.heartbeats_sent >= 1 and summary.packets == len(sent)
    assert [bytes(m.get_msgbuf()) for _, m in read_tlog(tmp_path / "out.tlog")] == sent


# ---------------------------------------------------------------------------
# quadsitl plot
# ---------------------------------------------------------------------------


def test_plot_draws_path_and_attitude_with_units(tmp_path):
    path = tmp_path / "synthetic.tlog"
    write_tlog(path, encode(vehicle_messages(40)))
    png = tmp_path / "figs" / "flight.png"
    proc = subprocess.Popen(quadsitl("plot", str(path), "-o", str(png)), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT)

    from tuning.analysis.log_plots import tlog_figure, tlog_series
    fig = tlog_figure(path)
    labels = []
    for ax in fig.axes:
        assert ax.get_ylabel(), "an axes without a y label"
        for label in (ax.get_xlabel(), ax.get_ylabel(), getattr(ax, "get_zlabel", lambda: "")()):
            if label:  # time panels sharing the bottom one's x axis have no x label of their own
                assert re.search(r"\[(m|deg|s)\]$", label), f"no unit in axis label {label!r}"
                labels.append(label)
    assert "vehicle time (time_boot_ms) since its first message [s]" in labels
    assert {"roll [deg]", "pitch [deg]", "yaw [deg]", "height = -z [m]", "x (north) [m]",
            "y (east) [m]"} <= set(labels)
    assert "synthetic.tlog" in fig._suptitle.get_text() and " s" in fig._suptitle.get_text()
    s = tlog_series(path)
    assert s.position_source == "LOCAL_POSITION_NED" and len(s.t_pos_s) == 40
    assert s.duration_s == pytest.approx(39 * 0.02)  # the vehicle's clock: 40 steps of 20 ms
    assert s.wall_s == pytest.approx(80 * 0.02)  # 81 records 20 ms apart
    assert np.degrees(s.rpy_rad[-1, 2]) == pytest.approx(np.degrees(0.3 * 2 * math.pi * 39 / 40), abs=1e-3)

    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert str(png) in stdout


def test_plot_draws_a_faster_than_real_time_flight_on_the_vehicle_clock(tmp_path):
    # recorded at --speed 3: each 20 ms step of the vehicle's clock took 6.67 ms of wall clock
    from tuning.analysis.log_plots import tlog_series
    path = tmp_path / "speed3.tlog"
    step_us = round(20_000 / 3 / 2)  # two messages a step
    write_tlog(path, encode(vehicle_messages(30)), step_us=step_us)
    s = tlog_series(path)
    assert s.t_pos_s == pytest.approx(np.arange(30) * 0.02)
    assert s.t_att_s == pytest.approx(np.arange(30) * 0.02)
    assert s.duration_s == pytest.approx(29 * 0.02)
    assert s.wall_s == pytest.approx(60 * step_us * 1e-6)  # a heartbeat, then 60 records


def test_plot_falls_back_to_global_position(tmp_path):
    from tuning.analysis.log_plots import plot_tlog, tlog_series
    path = tmp_path / "global.tlog"
    write_tlog(path, encode(vehicle_messages(5, lat0=47.0)))
    s = tlog_series(path)
    assert s.position_source == "GLOBAL_POSITION_INT"
    # 1e-5 deg of latitude is 1.112 m north; 0.1 m up per step
    assert s.ned_m[4] == pytest.approx([4 * 1.11195, 0.0, -0.4], abs=1e-3)
    out = plot_tlog(path)
    assert out == path.with_suffix(".png") and out.read_bytes()[:4] == b"\x89PNG"


def test_plot_without_positions_fails_with_a_message(tmp_path):
    path = tmp_path / "attitude-only.tlog"
    write_tlog(path, encode([m for m in vehicle_messages(5) if m.get_type() != "LOCAL_POSITION_NED"]))
    out = run(quadsitl("plot", str(path)))
    assert out.returncode != 0
    assert "no position messages" in out.stderr and "LOCAL_POSITION_NED" in out.stderr
    assert not path.with_suffix(".png").exists()
