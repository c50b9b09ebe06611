"""UDP datagrams and the monotonic clock from compiled code: libc's ``recvfrom``, ``sendto``,
``poll``, ``clock_gettime`` and ``sched_yield``, called by name from numba kernels.

A lockstep tick is a few microseconds of compiled work around one datagram each way; entered
from Python, each socket call and each kernel call costs about as much as that work again (the
interpreter, the argument checks, a ``bytes`` object per datagram). These intrinsics let a
kernel run whole ticks, socket I/O included (``plant.lockstep``, ``autopilot.lockstep``).

The symbols are named, not addressed, so the compiled code is cached like any other kernel
(numba's JIT linker resolves them in the running process, where libc is loaded). Pointers are
passed as integers (``array.ctypes.data``). Only Linux (and POSIX systems with the same
``sockaddr_in`` layout) is supported, as for ``IP_RECVERR`` in ``link.mavlink``.
"""

from __future__ import annotations

import errno
import select
import socket

import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from link.jit import kernel

MSG_DONTWAIT = getattr(socket, "MSG_DONTWAIT", 0x40)
EAGAIN = errno.EAGAIN
CLOCK_MONOTONIC = getattr(__import__("time"), "CLOCK_MONOTONIC", 1)
SOCKADDR_IN = 16  # bytes of a struct sockaddr_in

_I32, _I64, _PTR = ir.IntType(32), ir.IntType(64), ir.IntType(8).as_pointer()


def _call(builder, name: str, result, arguments: list):
    """Call libc's ``name`` with ``arguments`` (pairs of IR type and value)."""
    fn = cgutils.get_or_insert_function(builder.module,
                                        ir.FunctionType(result, [t for t, _ in arguments]), name)
    return builder.call(fn, [v for _, v in arguments])


def _int(builder, value):
    return _I32, builder.trunc(value, _I32)


def _ptr(builder, value):
    return _PTR, builder.inttoptr(value, _PTR)


@intrinsic
def _recvfrom(typingctx, fd, buf, size, flags, addr, addr_len):
    def codegen(context, builder, signature, args):
        fd, buf, size, flags, addr, addr_len = args
        return _call(builder, "recvfrom", _I64, [
            _int(builder, fd), _ptr(builder, buf), (_I64, size), _int(builder, flags),
            _ptr(builder, addr), _ptr(builder, addr_len)])
    return types.int64(*[types.int64] * 6), codegen


@intrinsic
def _sendto(typingctx, fd, buf, size, flags, addr, addr_len):
    def codegen(context, builder, signature, args):
        fd, buf, size, flags, addr, addr_len = args
        return _call(builder, "sendto", _I64, [
            _int(builder, fd), _ptr(builder, buf), (_I64, size), _int(builder, flags),
            _ptr(builder, addr), _int(builder, addr_len)])
    return types.int64(*[types.int64] * 6), codegen


@intrinsic
def _clock_gettime(typingctx, clock, timespec):
    def codegen(context, builder, signature, args):
        out = _call(builder, "clock_gettime", _I32, [_int(builder, args[0]),
                                                      _ptr(builder, args[1])])
        return builder.sext(out, _I64)
    return types.int64(types.int64, types.int64), codegen


@intrinsic
def _poll(typingctx, fds, count, timeout_ms):
    def codegen(context, builder, signature, args):
        out = _call(builder, "poll", _I32, [_ptr(builder, args[0]), (_I64, args[1]),
                                            _int(builder, args[2])])
        return builder.sext(out, _I64)
    return types.int64(types.int64, types.int64, types.int64), codegen


@intrinsic
def _sched_yield(typingctx):
    def codegen(context, builder, signature, args):
        return builder.sext(_call(builder, "sched_yield", _I32, []), _I64)
    return types.int64(), codegen


@intrinsic
def _errno(typingctx):
    def codegen(context, builder, signature, args):
        where = _call(builder, "__errno_location", _I32.as_pointer(), [])
        return builder.sext(builder.load(where), _I64)
    return types.int64(), codegen


@kernel
def receive(fd: int, buf: np.ndarray, sender: np.ndarray, sender_len: np.ndarray) -> int:
    """One datagram from socket ``fd`` into ``buf`` (uint8), without waiting; its sender's
    ``sockaddr_in`` into ``sender`` (16 uint8). The datagram's length, or -errno (-EAGAIN:
    nothing there)."""
    sender_len[0] = SOCKADDR_IN
    n = _recvfrom(fd, buf.ctypes.data, buf.size, MSG_DONTWAIT, sender.ctypes.data,
                  sender_len.ctypes.data)
    return n if n >= 0 else -_errno()


@kernel
def readable(pollfds: np.ndarray) -> bool:
    """Whether one of the sockets of ``pollfds`` (``poll_set``) has a datagram or an error to
    read, without waiting: libc's ``poll``, which takes nothing off a socket (a recvfrom with
    MSG_PEEK would clear a pending error, which its owner must still see)."""
    return pollfds.shape[0] > 0 and _poll(pollfds.ctypes.data, pollfds.shape[0], 0) > 0


@kernel
def send(fd: int, buf: np.ndarray, n: int, peer: np.ndarray) -> int:
    """Send ``buf[:n]`` (uint8) from socket ``fd`` to the ``sockaddr_in`` ``peer`` (16 uint8);
    the bytes sent, or -errno."""
    sent = _sendto(fd, buf.ctypes.data, n, 0, peer.ctypes.data, SOCKADDR_IN)
    return sent if sent >= 0 else -_errno()


@kernel
def monotonic_ns(scratch: np.ndarray) -> int:
    """CLOCK_MONOTONIC in nanoseconds (``time.monotonic_ns``); ``scratch``: 2 int64."""
    _clock_gettime(CLOCK_MONOTONIC, scratch.ctypes.data)
    return scratch[0] * 1_000_000_000 + scratch[1]


@kernel
def yield_cpu() -> None:
    """Give the CPU to another runnable process (``os.sched_yield``)."""
    _sched_yield()


@kernel
def same_sender(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two ``sockaddr_in`` (16 uint8) name the same IPv4 address and port."""
    for i in range(8):  # family, port, address; the rest is padding
        if a[i] != b[i]:
            return False
    return True


def poll_set(sockets) -> np.ndarray:
    """The ``struct pollfd`` array of ``sockets`` for ``readable``: per socket its descriptor
    and ``POLLIN`` (int32, then two int16 of events and returned events)."""
    out = np.zeros((len(sockets), 2), np.int32)
    out[:, 0] = [sock.fileno() for sock in sockets]
    out[:, 1] = select.POLLIN  # events in the low half (little-endian), returned events 0
    return out


def sockaddr(address: tuple[str, int]) -> np.ndarray:
    """The ``sockaddr_in`` of an IPv4 (host, port), as 16 uint8 (Linux layout)."""
    out = np.zeros(SOCKADDR_IN, np.uint8)
    out[0:2] = np.frombuffer(np.uint16(socket.AF_INET).tobytes(), np.uint8)
    out[2:4] = np.frombuffer(address[1].to_bytes(2, "big"), np.uint8)
    out[4:8] = np.frombuffer(socket.inet_aton(socket.gethostbyname(address[0])), np.uint8)
    return out


def address_of(raw: np.ndarray) -> tuple[str, int]:
    """The (host, port) of a ``sockaddr_in`` (16 uint8)."""
    return socket.inet_ntoa(raw[4:8].tobytes()), int.from_bytes(raw[2:4].tobytes(), "big")
