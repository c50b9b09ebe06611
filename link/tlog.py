"""Telemetry logs in the standard ``.tlog`` format: write them, read them back.

A ``.tlog`` is a plain sequence of records, each an 8-byte big-endian unsigned count of
microseconds since the Unix epoch (wall clock, the time the packet was sent or received),
followed by one raw MAVLink packet exactly as it went over the wire (v1 or v2, signature
included). There is no file header. MAVProxy, QGroundControl, Mission Planner and pymavlink's
tools (``mavlogdump.py``, ``mavgraph.py``, ...) all read it.

Flush policy of :class:`TlogWriter` (what a SIGKILL can lose)
--------------------------------------------------------------
Records are collected in a user-space buffer and handed to the operating system with one
``os.write`` per flush. A flush happens

* on :meth:`TlogWriter.write`, when the oldest record still in the buffer is ``flush_interval_s``
  (default 0.025 s) old or more, or the buffer holds ``max_buffer_bytes`` (default 64 KiB);
* on :meth:`TlogWriter.flush_if_due` under the same rule (call it from an idle loop), and
* unconditionally on :meth:`TlogWriter.flush` and :meth:`TlogWriter.close`.

Data handed to the OS survives the death of the process (SIGKILL included; not a power cut,
which would need ``fsync``). So a SIGKILL loses only records younger than
``flush_interval_s`` plus the longest gap between two calls of ``write``/``flush_if_due``:
with the default 0.025 s interval and a caller that writes or polls at least every 50 ms
(the ground-station logger polls every 20 ms; a control loop writes every tick), at most the
last 75 ms are lost (``bench/faults.py`` measures it on autopilots killed at random moments,
with ``unrecorded_tail``). Whole records are written, so a killed writer leaves at most one
partial record at the very end (only if the OS itself cut a write short), which readers skip.

The writer is not thread-safe: give each thread its own, or serialise the calls.
"""

from __future__ import annotations

import os
import struct
import time
from pathlib import Path

__all__ = ["TIMESTAMP", "TlogWriter", "read_tlog", "wall_clock_us"]

#: the record header: microseconds since the Unix epoch, unsigned 64-bit big-endian.
TIMESTAMP = struct.Struct(">Q")

_MAX_US = (1 << 64) - 1
BytesLike = bytes | bytearray | memoryview


def wall_clock_us() -> int:
    """Microseconds since the Unix epoch now (the wall clock, as tlog stamps are)."""
    return time.time_ns() // 1000


class TlogWriter:
    """Writes MAVLink packets to a ``.tlog`` file, one timestamped record per packet.

    ``TlogWriter(path)`` creates the file (and its parent directories), truncating an existing
    one. Use as a context manager or call :meth:`close`. See the module docstring for the
    flush policy; ``flush_interval_s`` and ``max_buffer_bytes`` tune it.
    """

    def __init__(self, path: str | os.PathLike, *, flush_interval_s: float = 0.025,
                 max_buffer_bytes: int = 64 * 1024) -> None:
        if flush_interval_s < 0:
            raise ValueError(f"flush_interval_s must be >= 0, got {flush_interval_s}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fd: int | None = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._buffer = bytearray()
        self._interval_ns = int(flush_interval_s * 1e9)
        self._max_buffer = max_buffer_bytes
        self._pending_since_ns = 0  # monotonic time of the oldest record in the buffer
        self._last_t_us = 0
        #: records written so far (including those still in the buffer)
        self.records = 0
        #: bytes written so far (including those still in the buffer)
        self.bytes = 0

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._fd is None

    def write(self, packet: BytesLike, t_us: int | None = None) -> int:
        """Append one record: the stamp ``t_us`` (default: now) and the raw ``packet`` bytes.

        The default stamp is the wall clock, held non-decreasing within this writer (a clock
        stepped backwards repeats the last stamp); an explicit ``t_us`` is written as given.
        Returns the stamp written. Flushes when due (see the module docstring).
        """
        if self._fd is None:
            raise ValueError(f"write to closed tlog {self.path}")
        if not packet:
            raise ValueError("empty packet")
        if t_us is None:
            t_us = max(wall_clock_us(), self._last_t_us)
        elif not 0 <= t_us <= _MAX_US:
            raise ValueError(f"timestamp {t_us} us out of range for a tlog record")
        self._last_t_us = t_us
        if not self._buffer:
            self._pending_since_ns = time.monotonic_ns()
        self._buffer += TIMESTAMP.pack(t_us)
        self._buffer += packet
        self.records += 1
        self.bytes += 8 + len(packet)
        self.flush_if_due()
        return t_us

    def flush_if_due(self) -> bool:
        """Flush if the oldest buffered record is ``flush_interval_s`` old or the buffer is full.

        Cheap; call it from loops that may go a while without writing. Returns True if it flushed.
        """
        if self._buffer and (len(self._buffer) >= self._max_buffer or
                             time.monotonic_ns() - self._pending_since_ns >= self._interval_ns):
            self.flush()
            return True
        return False

    def flush(self) -> None:
        """Hand every buffered record to the operating system now."""
        if self._fd is None or not self._buffer:
            return
        view = memoryview(self._buffer)
        try:
            while view:
                n = os.write(self._fd, view)
                view = view[n:]
        finally:
            view.release()
        self._buffer.clear()

    def close(self) -> None:
        """Flush and close the file (idempotent)."""
        if self._fd is None:
            return
        try:
            self.flush()
        finally:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> TlogWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # a writer dropped without close() still keeps its records
        try:
            self.close()
        except (OSError, AttributeError):  # at interpreter exit, or a half-built writer
            pass

    def __repr__(self) -> str:
        state = "closed" if self.closed else "open"
        return f"TlogWriter({str(self.path)!r}, {self.records} records, {state})"


def read_tlog(path: str | os.PathLike, *, include_bad: bool = False) -> list[tuple[int, object]]:
    """Every message of a ``.tlog`` as ``(t_us, message)`` pairs, in file order.

    Parsing is pymavlink's own tlog reader (``mavutil.mavlogfile``, what
    ``mavutil.mavlink_connection`` uses for log files), so what this returns is what
    ``mavlogdump.py`` and MAVProxy see. pymavlink auto-detects MAVLink 1 and 2 packets whether
    or not ``MAVLINK20`` is set (on the first v2 packet it switches its global dialect to v2 and
    sets ``MAVLINK20=1`` in this process's environment). ``t_us`` is the record's exact integer
    stamp. ``message.get_msgbuf()`` is the packet's raw bytes. Unparseable bytes (``BAD_DATA``)
    are left out unless ``include_bad``.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such tlog: {path}")
    from pymavlink import mavutil

    data = path.read_bytes()
    log = mavutil.mavlogfile(str(path))
    out: list[tuple[int, object]] = []
    try:
        while True:
            offset = log.f.tell()  # where pre_message reads this record's stamp
            msg = log.recv_msg()
            if msg is None:
                break
            if msg.get_type() == "BAD_DATA" and not include_bad:
                continue
            t_us = round(msg._timestamp * 1e6)
            if offset + 8 <= len(data):
                exact = TIMESTAMP.unpack_from(data, offset)[0]
                if abs(exact - t_us) <= 1:  # same record (not a re-synchronised one)
                    t_us = exact
            out.append((t_us, msg))
    finally:
        log.close()
    return out


def unrecorded_tail(records: list[tuple[int, object]], received: list[tuple[int, bytes]],
                    end_us: int) -> tuple[int, float]:
    """What a killed writer's tlog lost of what a peer heard from it: (packets, seconds).

    ``records`` are ``read_tlog``'s pairs; ``received`` are (arrival us, raw packet) pairs of
    what a peer got from the writer's process, the last ones possibly read after ``end_us``
    (the kill; they count as arrived then). A packet is recorded when the tlog holds the same
    bytes. The seconds run from the arrival of the first unrecorded packet to ``end_us``
    (0 when every packet is recorded): the span of the lost records. Unlike the age of the last
    record, a quiet spell of the writer before the kill (nothing sent) counts nothing.
    """
    recorded = {bytes(msg.get_msgbuf()) for _, msg in records}
    missing = [min(t_us, end_us) for t_us, packet in received if bytes(packet) not in recorded]
    return len(missing), ((end_us - min(missing)) / 1e6 if missing else 0.0)
