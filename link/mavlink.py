"""MAVLink 2 over UDP: one endpoint per socket, bound to loopback unless told otherwise.

pymavlink's MAVLink 2 dialect encodes and parses (with ``link.fastcodec`` taking the hot
lockstep messages); this module only owns the socket, the peer address and the select-based
receive. An endpoint with no peer answers whoever spoke last
(like pymavlink's ``udpin``); give each ground station its own endpoint.
"""

from __future__ import annotations

import os
import select
import socket
import time

from pymavlink.dialects.v20 import common as mavlink

from link.fastcodec import FastCodec, HotPath, split_packets

Address = tuple[str, int]


def parse_address(text: str) -> Address:
    """``HOST:PORT`` (or ``udp:HOST:PORT``, ``udpout:...``) as a (host, port) tuple."""
    parts = text.split(":")
    if parts[0] in ("udp", "udpin", "udpout"):
        parts = parts[1:]
    if len(parts) != 2 or not parts[1].isdigit():
        raise ValueError(f"address must be HOST:PORT, got {text!r}")
    return parts[0], int(parts[1])


class UdpEndpoint:
    """A MAVLink 2 endpoint on one UDP socket."""

    def __init__(self, bind: Address = ("127.0.0.1", 0), peer: Address | None = None,
                 system_id: int = 1, component_id: int = 1, tap=None) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(bind)
        self.sock.setblocking(False)
        self.peer = peer
        self.mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self.codec = FastCodec()
        self.hot = HotPath(self.mav)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.sent = 0
        self.received = 0
        self.tap = tap  # a link.tlog.TlogWriter that records every packet sent and received

    @property
    def address(self) -> Address:
        return self.sock.getsockname()

    def send(self, msg) -> bytes:
        """Encode and send ``msg`` to the peer; returns the packet (nothing sent without a peer)."""
        packet = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self.send_bytes(packet)
        return packet

    def send_bytes(self, packet: bytes) -> None:
        if self.peer is not None:
            try:
                self.sock.sendto(packet, self.peer)
                self.sent += 1
            except OSError:  # peer gone (ICMP port unreachable): the caller's timeouts notice
                pass
            if self.tap is not None:
                for one in split_packets(packet):
                    self.tap.write(one)

    def receive_datagrams(self, timeout_s: float = 0.0, spin_s: float = 0.0) -> list[bytes]:
        """Raw datagrams that arrive within ``timeout_s`` (at least one, or none).

        ``spin_s`` > 0 first polls the socket for that long (yielding the CPU between polls)
        before sleeping in ``select``: a lockstep partner usually answers within a few hundred
        microseconds, and waking from a sleep costs about as much again.
        """
        first = None
        if spin_s > 0.0:
            deadline = time.perf_counter() + min(spin_s, timeout_s)
            while first is None and time.perf_counter() < deadline:
                try:
                    first = self.sock.recvfrom(65535)
                except (BlockingIOError, InterruptedError):
                    os.sched_yield()
                except OSError:
                    break
        if first is None:
            ready, _, _ = select.select([self.sock], [], [], max(0.0, timeout_s - spin_s))
            if not ready:
                return []
        out = []
        while True:
            if first is not None:
                (data, sender), first = first, None
            else:
                try:
                    data, sender = self.sock.recvfrom(65535)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    break
            if self.peer is None or self.peer != sender:
                self.peer = sender
            if self.tap is not None:
                for one in split_packets(data):
                    self.tap.write(one)
            out.append(data)
        return out

    def parse(self, data: bytes) -> list:
        """The messages of one datagram (the lean codec for hot messages, else pymavlink)."""
        fast = self.codec.decode_all(data)
        if fast is not None:
            self.received += len(fast)
            return fast
        out = []
        for msg in self.parser.parse_buffer(data) or ():
            if msg.get_type() != "BAD_DATA":
                self.received += 1
                out.append(msg)
        return out

    def receive(self, timeout_s: float = 0.0, spin_s: float = 0.0) -> list:
        """Messages that arrive within ``timeout_s`` (see ``receive_datagrams``)."""
        return [msg for data in self.receive_datagrams(timeout_s, spin_s) for msg in self.parse(data)]

    def close(self) -> None:
        self.sock.close()
        if self.tap is not None:
            self.tap.flush()
