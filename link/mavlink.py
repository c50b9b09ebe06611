"""MAVLink 2 over UDP: one endpoint per socket, bound to loopback unless told otherwise.

pymavlink's MAVLink 2 dialect encodes and parses (with ``link.fastcodec`` taking the hot
lockstep messages); this module only owns the socket, the peer address and the select-based
receive. Who an endpoint listens to is its ``accept`` policy:

* ``ANY_SENDER``: it answers whoever spoke last (like pymavlink's ``udpin``); give each ground
  station its own endpoint;
* ``PEER_ONLY``: only datagrams from its configured peer count (the autopilot's link to its
  plant);
* ``FIRST_SENDER``: the first sender becomes its peer and is served alone until it has been
  silent for ``release_after_s`` (the plant, which learns its autopilot from its first packet).

Datagrams from anyone else are dropped unread and counted (``foreign``, with the first such
sender in ``first_foreign``), so no other process on the host can take a link over.

A peer whose port is closed (its process is gone) is told apart from a silent one (a paused
process): the socket asks for ICMP errors (Linux ``IP_RECVERR``), and a "port unreachable"
from the peer sets ``peer_refused_s``; ``peer_gone`` is true while nothing was heard from the
peer since.

An endpoint given a ``link.signing.LinkSigning`` signs every packet it sends (MAVLink 2
signing) and hands on only what verifies (plus unsigned HEARTBEAT and RADIO_STATUS): its
datagrams bypass the lean codec, whose fast path checks no signature. The plant link stays
unsigned (the local lockstep pair). No endpoint writes a SETUP_SIGNING packet, whose payload is
a key, to its tlog.
"""

from __future__ import annotations

import contextlib
import os
import select
import socket
import time
from typing import Iterator

from pymavlink.dialects.v20 import common as mavlink

from link.fastcodec import FastCodec, split_packets
from link.hotpath import HotPath
from link.signing import LinkSigning, carries_key

Address = tuple[str, int]
ANY_SENDER, PEER_ONLY, FIRST_SENDER = "any", "peer", "first"
IP_RECVERR = getattr(socket, "IP_RECVERR", 11)  # Linux; Python does not name it
BATCH_BYTES = 1472  # a batched datagram's payload at most: one Ethernet frame's (IPv4, UDP)


def is_heartbeat(data: bytes) -> bool:
    """Whether the datagram ``data`` starts with a MAVLink 2 HEARTBEAT (message id 0)."""
    return len(data) >= 10 and data[0] == 0xFD and data[7:10] == b"\0\0\0"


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
                 system_id: int = 1, component_id: int = 1, tap=None, accept: str = ANY_SENDER,
                 release_after_s: float = 1.0, clock=time.monotonic,
                 signing: LinkSigning | None = None) -> None:
        if accept not in (ANY_SENDER, PEER_ONLY, FIRST_SENDER):
            raise ValueError(f"accept must be one of {ANY_SENDER!r}, {PEER_ONLY!r}, "
                             f"{FIRST_SENDER!r}, got {accept!r}")
        if accept == PEER_ONLY and peer is None:
            raise ValueError("an endpoint that accepts only its peer needs a peer")
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        # no SO_REUSEADDR: with it Linux gives a port-0 bind a port another such socket holds
        # (seen: a flight test's ground station and another test's plant on one port), and a
        # fixed port in use would be shared silently instead of refused
        self.sock.bind(bind)
        self.sock.setblocking(False)
        try:
            self.sock.setsockopt(socket.IPPROTO_IP, IP_RECVERR, 1)
        except OSError:  # not Linux: a closed peer port then looks like a silent peer
            pass
        self.peer_refused_s = -float("inf")
        # senders are compared by IP address: a peer named "localhost" is 127.0.0.1
        self.peer = None if peer is None else (socket.gethostbyname(peer[0]), peer[1])
        self.accept = accept
        self.release_after_s = release_after_s
        self.clock = clock
        self.peer_heard_s = -float("inf")
        self.foreign = 0
        self.first_foreign: Address | None = None
        self.mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self.codec = FastCodec()
        self.hot = HotPath(self.mav)
        self.signing = signing
        if signing is None:
            self.parser = mavlink.MAVLink(None)
            self.parser.robust_parsing = True
        else:  # signs what is sent; the parser verifies (pymavlink, robust)
            signing.attach(self.mav)
            self.parser = signing.parser
        self.sent = 0
        self.received = 0
        self.woken = False  # a socket of receive_datagrams' wake_on was readable
        self.tap = tap  # a link.tlog.TlogWriter that records every packet sent and received
        self.batch: list[bytes] | None = None  # packets held by batched()

    @property
    def address(self) -> Address:
        return self.sock.getsockname()

    def send(self, msg) -> bytes:
        """Encode and send ``msg`` to the peer; returns the packet (nothing sent without a peer)."""
        if self.signing is not None:
            self.signing.stamp()
        packet = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self.send_bytes(packet)
        return packet

    def send_bytes(self, packet: bytes) -> None:
        """Send already encoded packet(s) to the peer (nothing without a peer); inside
        ``batched()`` they wait for the end of the block."""
        if self.batch is not None:
            if self.peer is not None:
                self.batch.append(packet)
            return
        if self.peer is not None:
            try:
                self.sock.sendto(packet, self.peer)
                self.sent += 1
            except ConnectionRefusedError:  # an earlier datagram found a closed port
                self.read_errors()
            except OSError:  # the caller's timeouts notice a peer that cannot be reached
                pass
            self._record(packet)

    @contextlib.contextmanager
    def batched(self) -> Iterator[None]:
        """Send what the block sends in as few datagrams as fit ``BATCH_BYTES`` each, at its
        end, as PX4's mavlink module does on UDP: one system call (and one wake-up of the
        receiver) for a burst of answers instead of one per message. Every MAVLink parser
        reads a datagram as a stream of packets."""
        if self.batch is not None:  # already batching: the outer block sends
            yield
            return
        self.batch = []
        try:
            yield
        finally:
            packets, self.batch = self.batch, None
            datagram = b""
            for packet in packets:
                if datagram and len(datagram) + len(packet) > BATCH_BYTES:
                    self.send_bytes(datagram)
                    datagram = b""
                datagram += packet
            if datagram:
                self.send_bytes(datagram)

    def _record(self, data: bytes) -> None:
        """Write the packets of ``data`` to the tap, except any that carries a signing key."""
        if self.tap is not None:
            for one in split_packets(data):
                if not carries_key(one):
                    self.tap.write(one)

    def receive_datagrams(self, timeout_s: float = 0.0, spin_s: float = 0.0,
                          max_datagrams: int | None = None, wake_on=()) -> list[bytes]:
        """Raw datagrams that arrive within ``timeout_s`` (at least one, or none); at most
        ``max_datagrams`` are read per call (the rest wait in the socket), so a flood cannot
        hold the caller's loop. A datagram on one of the sockets ``wake_on`` ends the wait too
        (none is then returned unless this socket has some): the caller serves them at once;
        ``woken`` says whether one of them was found readable by this call's wait (it is
        unknown, False, when this socket answered during the spin).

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
                except ConnectionRefusedError:
                    self.read_errors()
                except OSError:
                    break
        self.woken = False
        if first is None:
            ready, _, _ = select.select([self.sock, *wake_on], [], [],
                                        max(0.0, timeout_s - spin_s))
            self.woken = len(ready) > (self.sock in ready)
            if self.sock not in ready:
                return []
        out = []
        budget = -1 if max_datagrams is None else max_datagrams
        while budget != 0:
            budget -= 1
            if first is not None:
                (data, sender), first = first, None
            else:
                try:
                    data, sender = self.sock.recvfrom(65535)
                except (BlockingIOError, InterruptedError):
                    break
                except ConnectionRefusedError:
                    self.read_errors()
                    continue
                except OSError:
                    break
            if not self._accepts(sender):
                continue
            self._record(data)
            out.append(data)
        return out

    @property
    def peer_gone(self) -> bool:
        """True when the peer's port refused a datagram and nothing was heard from it since."""
        return self.peer_refused_s > self.peer_heard_s

    def credit(self, heard: int, foreign: int, first_foreign: Address | None) -> None:
        """Count what a compiled loop (``plant.lockstep``, ``autopilot.lockstep``) read from this
        socket itself: ``heard`` datagrams from the peer, ``foreign`` from other senders (the
        first of them ``first_foreign``), as ``receive`` counts its own."""
        if heard:
            self.peer_heard_s = self.clock()
        if foreign:
            self.foreign += foreign
            if self.first_foreign is None:
                self.first_foreign = first_foreign

    def read_errors(self) -> None:
        """Empty the socket's error queue; a refusal by the peer's address sets ``peer_refused_s``."""
        while True:
            try:
                _, _, _, address = self.sock.recvmsg(1, 512, socket.MSG_ERRQUEUE)
            except OSError:  # empty (BlockingIOError) or no error queue on this system
                return
            if address == self.peer:
                self.peer_refused_s = self.clock()

    def _accepts(self, sender: Address) -> bool:
        """Whether a datagram from ``sender`` counts (it may become the peer); counts the others."""
        if self.accept == ANY_SENDER or sender == self.peer or self.peer is None:
            self.peer = sender
            self.peer_heard_s = self.clock()
            return True
        if self.accept == FIRST_SENDER and self.clock() - self.peer_heard_s > self.release_after_s:
            self.peer, self.peer_heard_s = sender, self.clock()  # the old peer is gone
            return True
        self.foreign += 1
        if self.first_foreign is None:
            self.first_foreign = sender
        return False

    def parse(self, data: bytes) -> list:
        """The messages of one datagram (the lean codec for hot messages, else pymavlink; on a
        signed endpoint pymavlink alone, and only what ``LinkSigning.admits``)."""
        if self.signing is None:
            fast = self.codec.decode_all(data)
            if fast is not None:
                self.received += len(fast)
                return fast
        out = []
        for msg in self.parser.parse_buffer(data) or ():
            if msg.get_type() == "BAD_DATA":
                continue
            if self.signing is not None and not self.signing.admits(msg):
                continue
            self.received += 1
            out.append(msg)
        return out

    def receive(self, timeout_s: float = 0.0, spin_s: float = 0.0,
                max_datagrams: int | None = None) -> list:
        """Messages that arrive within ``timeout_s`` (see ``receive_datagrams``)."""
        return [msg for data in self.receive_datagrams(timeout_s, spin_s, max_datagrams)
                for msg in self.parse(data)]

    def close(self) -> None:
        self.sock.close()
        if self.tap is not None:
            self.tap.flush()
