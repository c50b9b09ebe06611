"""A ground-station-style telemetry logger: listen on UDP, heartbeat as a GCS, write a ``.tlog``.

``quadsitl log --connect udp:127.0.0.1:14550 -o flight.tlog`` runs :func:`run_logger`:

* ``udp:HOST:PORT`` / ``udpin:HOST:PORT`` bind that address (port 0: any free port) and answer
  whoever sent the last datagram, like pymavlink's ``udpin`` and a ground station on 14550;
  ``udpout:HOST:PORT`` binds an ephemeral port and talks to that address from the start.
* Once it has a peer it sends a GCS ``HEARTBEAT`` (type GCS, autopilot INVALID, system 255,
  component 190 = MAV_COMP_ID_MISSIONPLANNER) at once and then at 1 Hz, so a vehicle that waits
  for a ground station sees one. It requests no streams and sends nothing else.
* Every received MAVLink packet is written as one tlog record, stamped with the wall-clock time
  its datagram was received: the raw bytes exactly as they came (pymavlink's parser only frames
  them; ``get_msgbuf()`` is the original packet, signature included, and messages outside the
  dialect are kept as they are). A datagram holding several packets gives several records; bytes
  that frame no packet are counted as ``bad_bytes`` and not logged. The logger's own heartbeats
  are not logged.
* It stops on SIGINT/SIGTERM (when run with ``handle_signals``), on ``duration_s`` or on a set
  ``stop`` event: it then drains what the socket already holds, closes the file (nothing received
  is lost) and returns a :class:`LogSummary`.
"""

from __future__ import annotations

import os
import select
import signal
import socket
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from link.mavlink import Address, parse_address
from link.tlog import TlogWriter, wall_clock_us

__all__ = ["GCS_COMPONENT_ID", "GCS_SYSTEM_ID", "LogSummary", "parse_connect", "run_logger",
           "stop_on_signals"]

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = mavlink.MAV_COMP_ID_MISSIONPLANNER
HEARTBEAT_PERIOD_S = 1.0
#: longest wait in the receive loop; keeps the tlog flush (see link.tlog) and stop checks timely
POLL_S = 0.02


@dataclass
class LogSummary:
    """What a logging run saw: packets written per message type, heartbeats sent, time span."""

    path: str
    counts: Counter = field(default_factory=Counter)
    datagrams: int = 0
    bad_bytes: int = 0
    heartbeats_sent: int = 0
    duration_s: float = 0.0
    peer: Address | None = None

    @property
    def packets(self) -> int:
        """Packets written to the tlog."""
        return sum(self.counts.values())

    def line(self) -> str:
        """One-line human summary, message types by descending count."""
        kinds = ", ".join(f"{k} {n}" for k, n in sorted(self.counts.items(),
                                                         key=lambda kv: (-kv[1], kv[0])))
        peer = f" from {self.peer[0]}:{self.peer[1]}" if self.peer else ""
        bad = f", {self.bad_bytes} unframed bytes dropped" if self.bad_bytes else ""
        return (f"logged {self.packets} packets{peer} in {self.duration_s:.1f} s to {self.path}"
                f" ({kinds or 'no messages'}); sent {self.heartbeats_sent} GCS heartbeats{bad}")


def parse_connect(text: str) -> tuple[Address, Address | None]:
    """``udp:``/``udpin:HOST:PORT`` -> (bind there, no peer); ``udpout:HOST:PORT`` -> (any, peer)."""
    address = parse_address(text)
    if text.startswith("udpout:"):
        local = address[0] in ("localhost",) or address[0].startswith("127.")
        return ("127.0.0.1" if local else "0.0.0.0", 0), address
    return address, None


@contextmanager
def stop_on_signals(stop: threading.Event,
                    signals: tuple[int, ...] = (signal.SIGINT, signal.SIGTERM)) -> Iterator[None]:
    """Within the block, ``signals`` set ``stop`` instead of killing the process (main thread only)."""
    previous = {}
    for sig in signals:
        previous[sig] = signal.signal(sig, lambda *_: stop.set())
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _heartbeat(mav: mavlink.MAVLink) -> bytes:
    return mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE,
        3).pack(mav)


def run_logger(connect: str, output: str | os.PathLike, *, duration_s: float | None = None,
               stop: threading.Event | None = None, handle_signals: bool = False,
               on_ready: Callable[[Address], None] | None = None) -> LogSummary:
    """Log everything received on ``connect`` to the tlog ``output`` until stopped.

    Stops after ``duration_s`` (if given), when ``stop`` is set, or (``handle_signals``) on
    SIGINT/SIGTERM. ``on_ready`` is called with the bound address once the socket listens.
    """
    if duration_s is not None and duration_s < 0:
        raise ValueError(f"duration must be >= 0 s, got {duration_s}")
    bind, peer = parse_connect(connect)
    stop = stop or threading.Event()
    # no SO_REUSEADDR: a port another ground station already holds is an error, not a silent share
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(bind)
        sock.setblocking(False)
        with TlogWriter(output) as writer, \
                (stop_on_signals(stop) if handle_signals else nullcontext()):
            summary = LogSummary(path=str(output), peer=peer)
            if on_ready is not None:
                on_ready(sock.getsockname())
            _loop(sock, writer, summary, peer, duration_s, stop)
    finally:
        sock.close()
    return summary


def _loop(sock: socket.socket, writer: TlogWriter, summary: LogSummary, peer: Address | None,
          duration_s: float | None, stop: threading.Event) -> None:
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    mav = mavlink.MAVLink(None, srcSystem=GCS_SYSTEM_ID, srcComponent=GCS_COMPONENT_ID)
    fixed_peer = peer is not None
    start = time.monotonic()
    deadline = None if duration_s is None else start + duration_s
    next_heartbeat = start  # as soon as there is someone to send it to
    last_t_us = 0

    def receive_all() -> None:
        nonlocal peer, last_t_us
        while True:
            try:
                data, sender = sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # ICMP port unreachable after an earlier heartbeat: keep listening
                continue
            t_us = last_t_us = max(wall_clock_us(), last_t_us)
            summary.datagrams += 1
            if not fixed_peer and sender != peer:
                peer = summary.peer = sender
            for msg in parser.parse_buffer(data) or ():
                if msg.get_type() == "BAD_DATA":
                    summary.bad_bytes += len(msg.get_msgbuf())
                    continue
                writer.write(msg.get_msgbuf(), t_us)
                summary.counts[msg.get_type()] += 1

    while not stop.is_set():
        now = time.monotonic()
        if deadline is not None and now >= deadline:
            break
        if peer is not None and now >= next_heartbeat:
            try:
                sock.sendto(_heartbeat(mav), peer)
                summary.heartbeats_sent += 1
            except OSError:
                pass
            next_heartbeat += HEARTBEAT_PERIOD_S
            if next_heartbeat <= now:  # first contact, or a stall: 1 Hz from now on
                next_heartbeat = now + HEARTBEAT_PERIOD_S
        wait = POLL_S if deadline is None else min(POLL_S, max(0.0, deadline - now))
        if select.select([sock], [], [], wait)[0]:
            receive_all()
        writer.flush_if_due()
    receive_all()  # what the kernel already holds was received: log it too
    summary.duration_s = time.monotonic() - start
