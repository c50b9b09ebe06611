"""A seeded MAVLink fuzzer: hostile datagrams for the ports of the plant and the autopilot.

``Fuzzer(grammar, seed).datagram(now_us)`` draws one datagram from
``numpy.random.default_rng(seed)`` (through ``Draws``, which takes its numbers in blocks: a
numpy call costs microseconds, a datagram should cost tens): the same seed and the same
sequence of ``now_us`` give the same datagrams. What a datagram is (``Mix``): one valid MAVLink 2
packet with hostile fields and a correct checksum, several of them back to back, such a packet
with bit flips, truncated, with a bad checksum, as a MAVLink 1 frame, signed with a random
signature, random bytes, or an oversized datagram (up to 65507 bytes, the largest UDP
datagram) of junk, of packets padded with junk or of packets tiled over it.

The grammars (``link.fuzz_grammars``) say which packets a port handles and make them hostile by
construction: everything a trusted sender can put in them must be refused, ignored or be
harmless to a hovering vehicle, so a fuzzed vehicle that moves has a bug. A field the grammar
leaves open gets a hostile value of its wire type (NaN, infinities, the float32 extremes,
denormals, integer extremes, random bytes in strings).
"""

from __future__ import annotations

import bisect
import itertools
import math
import re
import struct
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from link.fastcodec import x25_crc

F32_MAX = 3.4028234663852886e38
MAX_DATAGRAM = 65507  # the largest UDP payload over IPv4
HOSTILE_FLOATS = (math.nan, math.inf, -math.inf, F32_MAX, -F32_MAX, 1e30, -1e30, 1e10, -1e10,
                  1.4e-45, -0.0, 0.0, 1.0, -1.0, 65535.0, 2.0 ** 31, -(2.0 ** 31), 2.0 ** 63)
INT_RANGES = MappingProxyType({
    "B": (0, 2 ** 8 - 1), "b": (-2 ** 7, 2 ** 7 - 1), "H": (0, 2 ** 16 - 1),
    "h": (-2 ** 15, 2 ** 15 - 1), "I": (0, 2 ** 32 - 1), "i": (-2 ** 31, 2 ** 31 - 1),
    "Q": (0, 2 ** 64 - 1), "q": (-2 ** 63, 2 ** 63 - 1)})
BLOCK = 4096  # numbers drawn from the generator at a time
POOL = 512  # recent fresh packets a fuzzer sends again
NEAR_US = 10_000_000  # a packet stamped this close to the current tick is restamped when reused
KINDS = ("hostile", "several", "bit_flip", "truncated", "bad_crc", "mavlink1", "signed",
         "random_bytes", "oversized")  # of datagram, as ``Mix`` weighs them


class Draws:
    """Random numbers of one seeded numpy ``Generator``, drawn ``BLOCK`` at a time and handed
    out one by one, with the few ``Generator`` methods the grammars use (scalars, or lists for
    ``size``); ``bytes`` comes from the generator directly."""

    def __init__(self, seed: int) -> None:
        self.generator = np.random.default_rng(seed)
        self._uniform: list[float] = []
        self._normal: list[float] = []

    def random(self, size: int | None = None):
        """Uniform in [0, 1)."""
        if size is not None:
            return [self.random() for _ in range(size)]
        if not self._uniform:
            self._uniform = self.generator.random(BLOCK).tolist()
        return self._uniform.pop()

    def normal(self, loc: float = 0.0, scale: float = 1.0, size: int | None = None):
        """Normal(loc, scale)."""
        if size is not None:
            return [self.normal(loc, scale) for _ in range(size)]
        if not self._normal:
            self._normal = self.generator.standard_normal(BLOCK).tolist()
        return loc + scale * self._normal.pop()

    def uniform(self, low=0.0, high=1.0, size: int | None = None):
        """Uniform in [low, high) (element-wise for sequences of bounds)."""
        if size is not None:
            return [self.uniform(low, high) for _ in range(size)]
        if np.ndim(low):
            return [lo + (hi - lo) * self.random() for lo, hi in zip(low, high)]
        return low + (high - low) * self.random()

    def integers(self, low: int, high: int | None = None, size: int | None = None,
                 endpoint: bool = False):
        """Uniform integers in [low, high) ([0, low) with one bound; ``endpoint``: high too)."""
        if size is not None:
            return [self.integers(low, high, endpoint=endpoint) for _ in range(size)]
        if high is None:
            low, high = 0, low
        span = high - low + (1 if endpoint else 0)
        if span <= 2 ** 52:
            return low + min(span - 1, int(self.random() * span))
        wide = int(self.random() * 2 ** 32) << 32 | int(self.random() * 2 ** 32)
        return low + wide % span

    def choice(self, options, p=None):
        """One of ``options`` (a sequence, or ``range(options)`` for an int), by weights ``p``."""
        if isinstance(options, int):
            options = range(options)
        if p is None:
            return options[self.integers(len(options))]
        cumulative = list(itertools.accumulate(p))
        return options[min(len(options) - 1, bisect.bisect(cumulative, self.random() * cumulative[-1]))]

    def bytes(self, n: int) -> bytes:
        """``n`` random bytes."""
        return self.generator.bytes(n)


@dataclass(frozen=True)
class Packet:
    """One message to send: its pymavlink class and the fields the grammar fixed (by name;
    arrays as sequences, strings as bytes); the others get hostile values of their type."""

    cls: type
    values: dict


@dataclass(frozen=True)
class Mix:
    """Relative shares of the kinds of datagram (they need not sum to 1), the share of tiled
    datagrams among the oversized ones, the most packets in a "several" datagram and the share
    of packets drawn fresh (the others are recent ones sent again, restamped: a fresh packet
    costs about 100 us of Python, a reused one 10)."""

    hostile: float = 0.40
    several: float = 0.08
    bit_flip: float = 0.12
    truncated: float = 0.08
    bad_crc: float = 0.08
    mavlink1: float = 0.06
    signed: float = 0.03
    random_bytes: float = 0.11
    oversized: float = 0.04
    tiled: float = 0.02  # of the oversized ones: packets tiled over the datagram (~800 of them)
    most_packets: int = 8  # in a "several" datagram
    fresh: float = 0.25  # of the packets: newly drawn (the others come from the pool)

    def kinds(self) -> tuple[tuple[str, ...], np.ndarray]:
        """(kind names, their probabilities)."""
        weights = np.array([getattr(self, n) for n in KINDS], dtype=float)
        return KINDS, weights / weights.sum()


def hostile_float(rng: Draws, scale: float = 10.0) -> float:
    """A float32 field's value: half the time one of ``HOSTILE_FLOATS``, else normal(0, scale)."""
    if rng.random() < 0.5:
        return HOSTILE_FLOATS[rng.integers(len(HOSTILE_FLOATS))]
    return rng.normal(0.0, scale)


def hostile_int(rng: Draws, code: str) -> int:
    """An integer field's value of struct type ``code``: an extreme (40 %), small (-4..4, 20 %)
    or uniform over the type's range."""
    lo, hi = INT_RANGES[code]
    r = rng.random()
    if r < 0.4:
        picks = (lo, hi, 0, 1, hi - 1, lo + 1) + ((-1,) if lo < 0 else ())
        return picks[rng.integers(len(picks))]
    if r < 0.6:
        return min(hi, max(lo, rng.integers(-4, 5)))
    return rng.integers(lo, hi, endpoint=True)


def hostile_bytes(rng: Draws, size: int) -> bytes:
    """A string field's bytes (``size`` at most): printable, any byte, full length without a
    NUL, empty, or with a NUL inside."""
    r = rng.random()
    n = size if r < 0.3 else rng.integers(0, size + 1)
    if r < 0.5:
        return bytes(33 + rng.integers(94) for _ in range(n))
    data = bytearray(1 + rng.integers(255) for _ in range(n))
    if n > 2 and r > 0.9:
        data[n // 2] = 0
    return bytes(data)


@dataclass(frozen=True)
class Layout:
    """A message's wire layout from pymavlink's ``unpacker``: (name, count, struct code) per
    field in wire order."""

    cls: type
    tokens: tuple[tuple[str, int, str], ...]

    @classmethod
    def of(cls, msg_cls: type) -> Layout:
        found = re.findall(r"(\d*)([a-zA-Z?])", msg_cls.unpacker.format[1:])
        return cls(msg_cls, tuple((name, int(count or 1), code) for name, (count, code)
                                  in zip(msg_cls.ordered_fieldnames, found)))

    def payload(self, rng: Draws, values: dict) -> bytes:
        """The full (untrimmed) payload with ``values`` and hostile values elsewhere."""
        flat = []
        for name, count, code in self.tokens:
            given = values.get(name)
            if code == "s":
                flat.append(given if given is not None else hostile_bytes(rng, count))
            elif given is not None:
                cast = float if code in "fd" else int
                flat += [cast(v) for v in (given if count > 1 else [given])]
            elif code in "fd":
                flat += [hostile_float(rng) for _ in range(count)]
            elif code in "Bb" and count > 8:  # byte arrays (FTP payloads, ...): any bytes
                raw = rng.bytes(count)
                flat += list(raw) if code == "B" else [v - 256 if v > 127 else v for v in raw]
            else:
                flat += [hostile_int(rng, code) for _ in range(count)]
        return self.cls.unpacker.pack(*flat)


def _crc(data: bytes, extra: int) -> int:
    return int(x25_crc(np.frombuffer(data, np.uint8), extra))


def frame_v2(msg_id: int, payload: bytes, crc_extra: int, seq: int = 0, system: int = 255,
             component: int = 190, trim: bool = True, signature: bytes | None = None) -> bytes:
    """A MAVLink 2 packet (trailing zero bytes of the payload trimmed unless ``trim`` is False;
    with a 13-byte ``signature`` it is marked signed and carries it)."""
    if trim:
        payload = payload.rstrip(b"\x00") or b"\x00"
    header = bytes([0xFD, len(payload), 1 if signature is not None else 0, 0, seq & 255,
                    system & 255, component & 255, msg_id & 255, (msg_id >> 8) & 255,
                    (msg_id >> 16) & 255])
    body = header + payload
    return body + struct.pack("<H", _crc(body[1:], crc_extra)) + (signature or b"")


def frame_v1(msg_id: int, payload: bytes, crc_extra: int, seq: int = 0, system: int = 255,
             component: int = 190) -> bytes:
    """A MAVLink 1 packet (message ids below 256; the payload untrimmed, at most 255 bytes)."""
    payload = payload[:255]
    body = bytes([0xFE, len(payload), seq & 255, system & 255, component & 255, msg_id & 255]) + payload
    return body + struct.pack("<H", _crc(body[1:], crc_extra))


class Fuzzer:
    """Hostile datagrams for one port: ``grammar.packet(rng, now_us)`` gives the packets, the
    ``Mix`` what is done with them. Deterministic in ``seed`` (see the module docstring)."""

    def __init__(self, grammar, seed: int, mix: Mix = Mix(), system_id: int = 255,
                 component_id: int = 190) -> None:
        self.grammar = grammar
        self.rng = Draws(seed)
        self.mix = mix
        self.kinds, self.shares = mix.kinds()
        self.shares = self.shares.tolist()
        self.system_id, self.component_id = system_id, component_id
        self.layouts: dict[type, Layout] = {}
        self.pool: list[tuple[type, bytes, int | None]] = []
        self.counts = {kind: 0 for kind in self.kinds}
        self.v1_messages = [cls for msg_id, cls in sorted(mavlink.mavlink_map.items()) if msg_id < 256]

    def packet(self, now_us: int, version: int = 2, signed: bool = False) -> bytes:
        """One packet of the grammar with a correct checksum (MAVLink 1 if ``version`` is 1
        and the message id fits; a random-id MAVLink 1 packet otherwise): a fresh one (the
        ``Mix.fresh`` share), else one of the last ``POOL`` fresh ones again, restamped as far
        from ``now_us`` as it was from its own (packets stamped near the current tick)."""
        rng = self.rng
        cls, payload = None, b""
        if self.pool and rng.random() >= self.mix.fresh:
            cls, payload, offset = self.pool[rng.integers(len(self.pool))]
            if offset is not None:
                if now_us + offset < 0:
                    cls = None  # too early for this one: a fresh one instead
                else:
                    payload = struct.pack("<Q", now_us + offset) + payload[8:]
        if cls is None:
            cls, payload = self._fresh(now_us)
        seq = rng.integers(256)
        if version == 1:
            if cls.id > 255:
                other = self.v1_messages[rng.integers(len(self.v1_messages))]
                junk = rng.bytes(rng.integers(256))
                return frame_v1(other.id, junk, other.crc_extra, seq, self.system_id,
                                self.component_id)
            return frame_v1(cls.id, payload, cls.crc_extra, seq, self.system_id, self.component_id)
        signature = rng.bytes(13) if signed else None
        return frame_v2(cls.id, payload, cls.crc_extra, seq, self.system_id,
                        self.component_id, trim=rng.random() < 0.9, signature=signature)

    def _fresh(self, now_us: int) -> tuple[type, bytes]:
        """A new packet of the grammar (class, payload), remembered in the pool."""
        p = self.grammar.packet(self.rng, now_us)
        layout = self.layouts.get(p.cls)
        if layout is None:
            layout = self.layouts[p.cls] = Layout.of(p.cls)
        payload = layout.payload(self.rng, p.values)
        stamp = p.values.get("time_usec")
        near = (stamp is not None and p.cls.ordered_fieldnames[0] == "time_usec"
                and abs(stamp - now_us) <= NEAR_US)
        entry = (p.cls, payload, stamp - now_us if near else None)
        if len(self.pool) < POOL:
            self.pool.append(entry)
        else:
            self.pool[self.rng.integers(POOL)] = entry
        return p.cls, payload

    def datagram(self, now_us: int = 0) -> tuple[str, bytes]:
        """(kind, datagram): the next hostile datagram; ``now_us`` is the receiver's current
        stamp as last seen (the HIL grammars stamp packets around it)."""
        rng = self.rng
        kind = rng.choice(self.kinds, p=self.shares)
        self.counts[kind] += 1
        if kind == "hostile":
            return kind, self.packet(now_us)
        if kind == "several":
            return kind, b"".join(self.packet(now_us) for _ in range(rng.integers(2, self.mix.most_packets + 1)))
        if kind == "mavlink1":
            return kind, self.packet(now_us, version=1)
        if kind == "signed":
            return kind, self.packet(now_us, signed=True)
        if kind == "random_bytes":
            return kind, self._junk(rng.integers(1, 300))
        if kind == "oversized":
            return kind, self._oversized(now_us)
        data = bytearray(self.packet(now_us))
        if kind == "bit_flip":
            for _ in range(rng.integers(1, 4)):
                bit = (rng.integers(len(data) * 8))
                data[bit // 8] ^= 1 << (bit % 8)
        elif kind == "truncated":
            data = data[:(rng.integers(1, len(data)))]
        else:  # bad_crc
            data[-2] ^= (rng.integers(1, 256))
        return kind, bytes(data)

    def _junk(self, size: int) -> bytes:
        """Random bytes with MAVLink start bytes at about 5 % of them (so parsers try to frame
        them)."""
        data = np.frombuffer(self.rng.bytes(size), np.uint8).copy()
        marks = np.frombuffer(self.rng.bytes(size), np.uint8)
        data[marks < 7] = 0xFD
        data[(marks >= 7) & (marks < 13)] = 0xFE
        return data.tobytes()

    def _oversized(self, now_us: int) -> bytes:
        """2 000 to 65 507 bytes: junk (half of them), a few packets padded with junk, or (the
        ``Mix.tiled`` share) a few packets tiled over the whole datagram (about 800 packets),
        the last one cut off."""
        size = self.rng.integers(2000, MAX_DATAGRAM + 1)
        r = self.rng.random()
        if r < 0.5:
            return self._junk(size)
        packets = b"".join(self.packet(now_us) for _ in range(self.rng.integers(1, 4)))
        if r < 1.0 - self.mix.tiled:
            return (packets + self._junk(max(0, size - len(packets))))[:size]
        return (packets * (size // len(packets) + 1))[:size]
