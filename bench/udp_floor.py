"""The floor under any lockstep tick: a UDP round trip between two processes on loopback."""

from __future__ import annotations

import os
import socket
import time


def udp_round_trip_s(busy: bool, n: int = 3000, payload: bytes = b"x") -> float:
    """The mean round trip (s) of ``payload`` between this process and a forked echo over
    loopback UDP: ``busy`` polls non-blocking sockets (the floor of a spinning lockstep pair),
    else both block in ``recvfrom`` (the floor of one that sleeps). The first 200 are warm-up."""
    a, b = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2))
    a.bind(("127.0.0.1", 0))
    b.bind(("127.0.0.1", 0))
    pid = os.fork()
    if pid == 0:
        b.setblocking(not busy)
        while True:
            try:
                data, sender = b.recvfrom(65536)
            except BlockingIOError:
                continue
            if data == b"q":
                os._exit(0)
            b.sendto(data, sender)
    a.setblocking(not busy)
    target = b.getsockname()
    began = None
    for i in range(n + 200):
        if i == 200:
            began = time.perf_counter()
        a.sendto(payload, target)
        while True:
            try:
                a.recvfrom(65536)
                break
            except BlockingIOError:
                continue
    elapsed = time.perf_counter() - began
    a.sendto(b"q", target)
    os.waitpid(pid, 0)
    return elapsed / n
