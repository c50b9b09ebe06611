"""MAVLink 2 message signing of the ground-station links, with pymavlink's signing support.

The key is the SHA-256 of a passphrase's ASCII text, as MAVProxy's ``signing key PASSPHRASE``
derives it (``key_from_passphrase``, ``read_key_file``). One ``Keyring`` per vehicle holds the
key and the stream timestamps of every link; each signed link has a ``LinkSigning``: its
pymavlink ``MAVLinkSigning`` state (shared by the link's encoder and parser, so every packet
sent is signed), the parser that verifies what arrives, and the counts of what it dropped.

What a signed link accepts:

* packets signed with the current key whose timestamp is newer than the last one accepted from
  the same stream (link id, system id, component id), on any link of the vehicle: a captured
  packet sent again, to the same link or another one, is a replay and is dropped. A stream
  seen for the first time may be at most one minute older than the vehicle's clock (the
  MAVLink rule; timestamps count 10 us since 2015-01-01 UTC);
* HEARTBEAT and RADIO_STATUS unsigned or badly signed (PX4's list; a forged heartbeat can only
  keep the ground-station-loss failsafe from firing, never command the vehicle);
* nothing else: unsigned, badly signed, replayed and unknown-id packets are dropped, counted
  per kind, and the first of each kind is named once on stderr (message type only, never key
  material).

pymavlink's own ``check_signature`` records a stream's timestamp before it has checked the
signature, so one forged packet with a far-future timestamp would lock the real sender out
(and every forged stream id would stay in memory); ``VerifyingParser`` checks the signature
first, as the C library does, and only a verified packet moves a stream on.

``SETUP_SIGNING`` (``setup_signing_reply``): a new key is installed on every signed link only
when the vehicle is disarmed and the message itself arrived signed with the current key on a
signed link. It is refused while armed, on an unsigned link, on a vehicle started without a
key (the key comes from ``--signing-key``: over an unsigned link any process on the host could
lock the real ground station out), for the all-zero key (signing cannot be switched off over
the link) and for an initial timestamp the 48-bit wire field could not carry on from. Packets carrying SETUP_SIGNING are never written to a tlog (``carries_key``).
"""

from __future__ import annotations

import hashlib
import hmac
import os
import struct
import sys
import time
from dataclasses import dataclass, field
from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

from link.config import ConfigError

UNSIGNED_ACCEPTED = frozenset({mavlink.MAVLINK_MSG_ID_HEARTBEAT,
                               mavlink.MAVLINK_MSG_ID_RADIO_STATUS})
KEY_BYTES = 32
EPOCH_2015_S = 1420070400          # the signing timestamp's epoch, 2015-01-01 00:00:00 UTC
TICKS_PER_S = 100_000              # timestamps count 10 us
NEW_STREAM_AGE = 60 * TICKS_PER_S  # how much older than our clock a new stream may start
# the wire carries 48 bits: the vehicle's clock is never moved past this (2^32 packets short)
TIMESTAMP_LIMIT = 2 ** 48 - 2 ** 32
UNSIGNED, BAD_SIGNATURE, REPLAYED, UNKNOWN = "unsigned", "badly signed", "replayed", "unknown"
_TIMESTAMP = struct.Struct("<IH")  # the 48-bit timestamp as pymavlink reads it
_STX = 0xFD
_SETUP_SIGNING = mavlink.MAVLINK_MSG_ID_SETUP_SIGNING


def key_from_passphrase(passphrase: str) -> bytes:
    """The 32-byte signing key of ``passphrase``: SHA-256 of its ASCII text (MAVProxy's)."""
    return hashlib.sha256(passphrase.encode("ascii")).digest()


def read_key_file(path: str | os.PathLike) -> bytes:
    """The signing key of the passphrase file ``path``.

    Leading and trailing whitespace (spaces, tabs, CR, LF: the trailing newline) is stripped;
    what is left is the passphrase and must be one word of printable ASCII (no whitespace
    inside, since MAVProxy's ``signing key PASSPHRASE`` reads one word). Raises ConfigError
    naming the file (never its contents) when it cannot be read, is empty or is not that.
    """
    where = f"--signing-key {os.fspath(path)}"
    try:
        with open(path, "rb") as f:
            raw = f.read(4097)
    except OSError as exc:
        raise ConfigError(f"{where}: cannot read the passphrase file: "
                          f"{exc.strerror or type(exc).__name__}") from None
    if len(raw) > 4096:
        raise ConfigError(f"{where}: the passphrase file is longer than 4096 bytes")
    text = raw.strip(b" \t\r\n")
    if not text:
        raise ConfigError(f"{where}: the passphrase file is empty")
    if any(b > 0x7E for b in text):
        raise ConfigError(f"{where}: the passphrase is not ASCII text")
    if any(b <= 0x20 for b in text):
        raise ConfigError(f"{where}: the passphrase must be one word of printable ASCII "
                          "(no spaces, tabs, line breaks or control characters inside)")
    return key_from_passphrase(text.decode("ascii"))


def signing_timestamp(now_s: float) -> int:
    """The MAVLink signing timestamp of Unix time ``now_s``: 10 us units since 2015-01-01."""
    return max(0, int((now_s - EPOCH_2015_S) * TICKS_PER_S))


def carries_key(packet: bytes) -> bool:
    """True when ``packet`` (one MAVLink packet) is a SETUP_SIGNING, whose payload is a key."""
    return (len(packet) >= 10 and packet[0] == _STX
            and (packet[7] | packet[8] << 8 | packet[9] << 16) == _SETUP_SIGNING)


def _report_to_stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def _message_name(msg_id: int) -> str:
    cls = mavlink.mavlink_map.get(msg_id)
    return cls.msgname if cls is not None else f"message id {msg_id}"


class Keyring:
    """The signing key of one vehicle and the stream timestamps all its signed links share.

    ``install`` puts a new key on every link attached. Its ``repr`` shows no key material.
    """

    def __init__(self, key: bytes) -> None:
        if len(key) != KEY_BYTES:
            raise ValueError(f"a signing key has {KEY_BYTES} bytes, got {len(key)}")
        self._key = bytes(key)
        self.streams: dict[tuple[int, int, int], int] = {}
        self._links: list[mavlink.MAVLinkSigning] = []

    def __repr__(self) -> str:
        return f"Keyring(<{KEY_BYTES}-byte key>, {len(self._links)} links)"

    def attach(self, signing: mavlink.MAVLinkSigning) -> None:
        """Give a link's signing state this key and the shared stream timestamps."""
        signing.secret_key = self._key
        signing.stream_timestamps = self.streams
        self._links.append(signing)

    def install(self, key: bytes, initial_timestamp: int) -> None:
        """Use ``key`` on every attached link from now on; no link's clock goes back."""
        if len(key) != KEY_BYTES:
            raise ValueError(f"a signing key has {KEY_BYTES} bytes, got {len(key)}")
        self._key = bytes(key)
        for signing in self._links:
            signing.secret_key = self._key
            signing.timestamp = max(signing.timestamp, initial_timestamp)

    def holds(self, key: bytes) -> bool:
        """Whether ``key`` is the current key (compared in constant time)."""
        return hmac.compare_digest(self._key, bytes(key))


class VerifyingParser(mavlink.MAVLink):
    """pymavlink's parser (robust) whose signature check verifies before it trusts a timestamp.

    ``failure`` is why the last check failed (``BAD_SIGNATURE`` or ``REPLAYED``), None after a
    good one; ``LinkSigning``'s unsigned-callback reads and clears it.
    """

    def __init__(self, signing: mavlink.MAVLinkSigning, clock: Callable[[], float]) -> None:
        super().__init__(None)
        self.robust_parsing = True
        self.signing = signing
        self.clock = clock
        self.failure: str | None = None

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:
        """True when the signature of ``msgbuf`` is right and its timestamp new for its stream."""
        signing = self.signing
        digest = hashlib.sha256(signing.secret_key + bytes(msgbuf[:-6])).digest()[:6]
        if not hmac.compare_digest(digest, bytes(msgbuf[-6:])):
            self.failure = BAD_SIGNATURE
            return False
        low, high = _TIMESTAMP.unpack_from(msgbuf, len(msgbuf) - 12)
        timestamp = low | high << 32
        stream = (msgbuf[-13], srcSystem, srcComponent)
        now = max(signing.timestamp, signing_timestamp(self.clock()))
        last = signing.stream_timestamps.get(stream)
        stale = timestamp <= last if last is not None else timestamp + NEW_STREAM_AGE < now
        if stale:
            self.failure = REPLAYED
            return False
        signing.stream_timestamps[stream] = timestamp
        signing.timestamp = max(now, min(timestamp, TIMESTAMP_LIMIT))
        self.failure = None
        return True


@dataclass
class SigningCounts:
    """What one signed link took in: verified packets, unsigned ones it let through, drops
    (per kind, and per kind and message type in ``by_type``)."""

    verified: int = 0
    unsigned_accepted: int = 0
    unsigned: int = 0
    bad_signature: int = 0
    replayed: int = 0
    unknown: int = 0
    by_type: dict[tuple[str, str], int] = field(default_factory=dict)

    @property
    def dropped(self) -> int:
        """Every packet dropped for its signature (or the lack of one)."""
        return self.unsigned + self.bad_signature + self.replayed + self.unknown


class LinkSigning:
    """The signing of one link: what it sends is signed, what arrives must verify.

    ``label`` names the link in reports (``autopilot: gcs link``); ``report`` gets each first
    drop of a kind once (default: stderr); ``clock`` is the wall clock (Unix seconds).
    """

    def __init__(self, keyring: Keyring, link_id: int, label: str,
                 report: Callable[[str], None] = _report_to_stderr,
                 clock: Callable[[], float] = time.time) -> None:
        self.keyring = keyring
        self.label = label
        self.report = report
        self.clock = clock
        self.counts = SigningCounts()
        self._reported: set[str] = set()
        self.state = mavlink.MAVLinkSigning()
        self.state.link_id = link_id
        self.state.sign_outgoing = True
        self.state.timestamp = signing_timestamp(clock())
        self.state.allow_unsigned_callback = self._allow_unsigned
        keyring.attach(self.state)
        self.parser = VerifyingParser(self.state, clock)

    def __repr__(self) -> str:
        return f"LinkSigning({self.label!r}, link id {self.state.link_id})"

    def attach(self, mav: mavlink.MAVLink) -> None:
        """Make ``mav`` (a link's encoder) sign everything it packs."""
        mav.signing = self.state

    def stamp(self) -> None:
        """Before a send: the timestamp is at least the wall clock (a client that connects
        later must not see our stream start more than a minute in its past)."""
        self.state.timestamp = max(self.state.timestamp, signing_timestamp(self.clock()))

    def admits(self, msg) -> bool:
        """Whether a parsed message may be used: verified, or HEARTBEAT/RADIO_STATUS.

        pymavlink returns packets of unknown message ids before any check: they are dropped
        (and counted) here, so nothing unverified passes.
        """
        if msg.get_signed():
            self.counts.verified += 1
            return True
        msg_id = msg.get_msgId()
        if msg_id in UNSIGNED_ACCEPTED:
            return True  # counted by the callback
        self._drop(UNKNOWN, msg_id)
        return False

    def _allow_unsigned(self, _mav, msg_id: int) -> bool:
        """pymavlink's callback for a packet that is unsigned or failed its check."""
        failure, self.parser.failure = self.parser.failure, None
        if msg_id in UNSIGNED_ACCEPTED:
            self.counts.unsigned_accepted += 1
            return True
        self._drop(failure or UNSIGNED, msg_id)
        return False

    def _drop(self, kind: str, msg_id: int) -> None:
        if kind == UNSIGNED:
            self.counts.unsigned += 1
        elif kind == BAD_SIGNATURE:
            self.counts.bad_signature += 1
        elif kind == REPLAYED:
            self.counts.replayed += 1
        else:
            self.counts.unknown += 1
        name = _message_name(msg_id)
        self.counts.by_type[kind, name] = self.counts.by_type.get((kind, name), 0) + 1
        if kind not in self._reported:
            self._reported.add(kind)
            why = {UNSIGNED: "only HEARTBEAT and RADIO_STATUS may come unsigned",
                   BAD_SIGNATURE: "its signature is not the vehicle's key",
                   REPLAYED: "its timestamp is not newer than its stream's last",
                   UNKNOWN: "an unknown message cannot be verified"}[kind]
            article = "an" if kind[0] in "aeiou" else "a"
            self.report(f"{self.label} drops {article} {kind} {name} (MAVLink 2 "
                        f"signing is on: {why}); further {kind} packets are counted, not named")

    def summary(self) -> str:
        """The counts in one line (no key material)."""
        c = self.counts
        kinds = ", ".join(f"{kind} {name} {n}" for (kind, name), n in sorted(c.by_type.items()))
        return (f"{self.label} signing: {c.verified} verified, {c.unsigned_accepted} unsigned "
                f"HEARTBEAT/RADIO_STATUS accepted; dropped {c.unsigned} unsigned, "
                f"{c.bad_signature} badly signed, {c.replayed} replayed, {c.unknown} unknown"
                + (f" ({kinds})" if kinds else ""))


def setup_signing_verdict(signing: LinkSigning | None, msg, armed: bool) -> tuple[bool, str]:
    """(accepted, what to tell the ground station) for a SETUP_SIGNING ``msg``; installs the
    new key on every signed link when accepted (the rule is in the module docstring)."""
    if signing is None:
        return False, "SETUP_SIGNING refused: link not signed"
    if not msg.get_signed():
        return False, "SETUP_SIGNING refused: message not signed"
    if armed:
        return False, "SETUP_SIGNING refused: vehicle is armed"
    key = bytes(msg.secret_key)
    if len(key) != KEY_BYTES or not any(key):
        return False, "SETUP_SIGNING refused: signing cannot be disabled"
    if not 0 <= msg.initial_timestamp < TIMESTAMP_LIMIT:
        return False, "SETUP_SIGNING refused: timestamp out of range"
    signing.keyring.install(key, int(msg.initial_timestamp))
    return True, "Signing key changed on all signed links"


def setup_signing_reply(signing: LinkSigning | None, msg, armed: bool):
    """The STATUSTEXT that answers a SETUP_SIGNING ``msg`` (see ``setup_signing_verdict``)."""
    accepted, text = setup_signing_verdict(signing, msg, armed)
    severity = mavlink.MAV_SEVERITY_INFO if accepted else mavlink.MAV_SEVERITY_WARNING
    return mavlink.MAVLink_statustext_message(severity, text.encode()[:50], 0, 0)
