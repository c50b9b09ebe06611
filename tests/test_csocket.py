"""The compiled libc socket and clock kernels of ``link.csocket`` against Python's ``socket``
and ``time``, on real non-blocking loopback UDP sockets."""

import errno
import select
import socket
import sys
import time

import numpy as np
import pytest

from link.csocket import (address_of, monotonic_ns, poll_set, readable, receive, same_sender, send,
                          sockaddr, yield_cpu)

WAIT_S = 2.0  # the longest a datagram may take to cross the loopback


@pytest.fixture
def udp():
    """A factory of non-blocking UDP sockets bound to 127.0.0.1 (an ephemeral port)."""
    made = []

    def make():
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        s.setblocking(False)
        made.append(s)
        return s
    yield make
    for s in made:
        s.close()


def arrived(sock) -> bool:
    """Whether a datagram (or an error) is readable on ``sock`` within ``WAIT_S``."""
    return bool(select.select([sock], [], [], WAIT_S)[0])


def buffers(size=64):
    return np.zeros(size, np.uint8), np.zeros(16, np.uint8), np.zeros(1, np.uint32)


@pytest.mark.parametrize("payload", [b"\x00", b"hello", bytes(range(256)) * 4])
def test_send_delivers_the_bytes_unchanged(udp, payload):
    a, b = udp(), udp()
    buf = np.frombuffer(payload + b"tail not sent", np.uint8).copy()
    assert send(a.fileno(), buf, len(payload), sockaddr(b.getsockname())) == len(payload)
    assert arrived(b)
    data, sender = b.recvfrom(4096)
    assert data == payload
    assert sender == a.getsockname()


@pytest.mark.parametrize("payload", [b"x", b"\x01\x02\xfe\xff" * 10, bytes(64)])
def test_receive_gets_the_datagram_and_its_sender(udp, payload):
    a, b = udp(), udp()
    buf, sender, sender_len = buffers(64)
    assert receive(b.fileno(), buf, sender, sender_len) == -errno.EAGAIN  # nothing yet
    a.sendto(payload, b.getsockname())
    assert arrived(b)
    assert receive(b.fileno(), buf, sender, sender_len) == len(payload)
    assert buf[:len(payload)].tobytes() == payload
    assert address_of(sender) == a.getsockname()
    assert sender_len[0] == 16
    assert receive(b.fileno(), buf, sender, sender_len) == -errno.EAGAIN  # consumed


def test_a_datagram_longer_than_the_buffer_is_truncated_and_the_rest_dropped(udp):
    a, b = udp(), udp()
    a.sendto(bytes(range(100)), b.getsockname())
    assert arrived(b)
    buf, sender, sender_len = buffers(10)
    assert receive(b.fileno(), buf, sender, sender_len) == 10  # recvfrom: the bytes copied
    assert buf.tobytes() == bytes(range(10))
    assert receive(b.fileno(), buf, sender, sender_len) == -errno.EAGAIN


@pytest.fixture
def refused(udp):
    """A socket with IP_RECVERR that sent b"ping" to a closed port, and waited for the ICMP."""
    a, closed = udp(), udp()
    a.setsockopt(socket.IPPROTO_IP, 11, 1)  # IP_RECVERR (Linux)
    port = closed.getsockname()
    closed.close()
    assert send(a.fileno(), np.frombuffer(b"ping", np.uint8).copy(), 4, sockaddr(port)) == 4
    assert arrived(a)  # the "port unreachable" sets the socket's error
    return a, port


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="IP_RECVERR is Linux's")
def test_receive_reports_a_refused_port_once(refused):
    sock, port = refused
    assert receive(sock.fileno(), *buffers()) == -errno.ECONNREFUSED
    assert receive(sock.fileno(), *buffers()) == -errno.EAGAIN
    # the ICMP report stays on the error queue, for Python (link.mavlink) to read
    data, ancillary, _, to = sock.recvmsg(64, 512, socket.MSG_ERRQUEUE)
    assert (data, to) == (b"ping", port)
    assert int.from_bytes(ancillary[0][2][:4], sys.byteorder) == errno.ECONNREFUSED


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="IP_RECVERR is Linux's")
def test_readable_reports_a_refused_port_and_leaves_the_error_to_its_owner(refused):
    assert readable(poll_set([refused[0]]))
    assert receive(refused[0].fileno(), *buffers()) == -errno.ECONNREFUSED  # still pending


@pytest.mark.parametrize("count, target", [(1, 0), (3, 0), (3, 2)])
def test_readable_peeks_without_consuming(udp, count, target):
    socks = [udp() for _ in range(count)]
    fds = poll_set(socks)
    assert not readable(fds)
    sender = udp()
    sender.sendto(b"queued", socks[target].getsockname())
    assert arrived(socks[target])
    assert readable(fds)
    assert readable(fds)  # still there
    assert not readable(fds[:0])  # no sockets: nothing to read, even so
    assert socks[target].recvfrom(64) == (b"queued", sender.getsockname())
    assert not readable(fds)


@pytest.mark.parametrize("other, same", [
    (("127.0.0.1", 14550), True), (("127.0.0.1", 14551), False),
    (("127.0.0.2", 14550), False), (("10.0.0.1", 14550), False)])
def test_same_sender_compares_address_and_port(other, same):
    a = sockaddr(("127.0.0.1", 14550))
    assert same_sender(a, sockaddr(other)) is same
    assert same_sender(sockaddr(other), a) is same


def test_same_sender_ignores_the_padding():
    a, b = sockaddr(("127.0.0.1", 9)), sockaddr(("127.0.0.1", 9))
    b[8:] = 0xAA
    assert same_sender(a, b)


@pytest.mark.parametrize("port", [0, 1, 14550, 65535])
def test_localhost_resolves_like_its_address(port):
    assert sockaddr(("localhost", port)).tobytes() == sockaddr(("127.0.0.1", port)).tobytes()


@pytest.mark.parametrize("address", [("127.0.0.1", 14550), ("0.0.0.0", 0),
                                     ("255.255.255.255", 65535), ("192.168.1.20", 258)])
def test_address_of_inverts_sockaddr(address):
    raw = sockaddr(address)
    assert raw[:2].view(np.uint16)[0] == socket.AF_INET
    assert raw[2:4].tobytes() == address[1].to_bytes(2, "big")
    assert address_of(raw) == address


def test_monotonic_ns_is_time_monotonic_ns_and_never_decreases():
    scratch = np.zeros(2, np.int64)
    monotonic_ns(scratch)  # compiled before the windows
    for _ in range(100):
        before = time.monotonic_ns()
        value = monotonic_ns(scratch)
        assert before <= value <= time.monotonic_ns()
    values = np.array([monotonic_ns(scratch) for _ in range(10_000)])
    assert np.all(np.diff(values) >= 0) and values[-1] > values[0]


def test_yield_cpu_returns():
    assert yield_cpu() is None
