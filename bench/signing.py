"""What MAVLink 2 signing costs per packet on a ground-station link (link.signing).

    python bench/signing.py [--packets 20000] [--repeat 5]

For ATTITUDE (the most frequent telemetry message, 20-30 Hz per link) and COMMAND_LONG, in
one run and on the same packets:

* send side: encoding as ``UdpEndpoint.send`` does without the socket, unsigned
  (``msg.pack``) against signed (``LinkSigning.stamp`` + ``msg.pack`` with the key: SHA-256
  over the packet and a 13-byte signature block);
* receive side: ``UdpEndpoint.parse`` of an unsigned endpoint on unsigned packets against a
  signed endpoint on signed packets (pymavlink decode plus ``VerifyingParser.check_signature``
  and ``LinkSigning.admits``; every packet a fresh timestamp, as on the wire), and the cost of
  dropping an unsigned and a badly signed packet (what a flood costs the vehicle).

Each figure is the best of ``--repeat`` passes over ``--packets`` packets, in microseconds per
packet, with its ratio to the unsigned baseline of the same run. The last line turns the
ATTITUDE send figures into CPU time per second at the vehicle's default stream rates (the GCS
and the API link together).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from autopilot.gcs.ground_station import API_RATES_HZ, GCS_RATES_HZ  # noqa: E402
from link.mavlink import UdpEndpoint  # noqa: E402
from link.signing import Keyring, LinkSigning, key_from_passphrase, signing_timestamp  # noqa: E402

KEY = key_from_passphrase("bench-passphrase")
OTHER_KEY = key_from_passphrase("not-the-key")


def messages() -> dict[str, object]:
    """The two messages measured, with typical field values."""
    return {
        "ATTITUDE": mavlink.MAVLink_attitude_message(123456, 0.01, -0.02, 1.57, 0.001, 0.002, 0.0),
        "COMMAND_LONG": mavlink.MAVLink_command_long_message(
            1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0),
    }


def encoder(key: bytes | None, system: int = 255) -> mavlink.MAVLink:
    """A pymavlink encoder, signing with ``key`` from the wall clock when given."""
    mav = mavlink.MAVLink(None, srcSystem=system, srcComponent=190)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.timestamp = signing_timestamp(time.time())
    return mav


def per_packet_us(run, n: int, repeat: int) -> float:
    """Best of ``repeat`` timings of ``run()`` (which handles ``n`` packets), us per packet."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best / n * 1e6


def signed_endpoint() -> UdpEndpoint:
    """A signed endpoint whose reports are discarded (its peer is a port nobody uses)."""
    return UdpEndpoint(peer=("127.0.0.1", 9),
                       signing=LinkSigning(Keyring(KEY), 0, "bench", report=lambda _text: None))


def measure(msg, n: int, repeat: int) -> dict[str, float]:
    """us per packet of each operation for ``msg``."""
    plain, signing_link = encoder(None), signed_endpoint()

    def pack_unsigned() -> None:
        for _ in range(n):
            msg.pack(plain)

    def pack_signed() -> None:
        for _ in range(n):
            signing_link.signing.stamp()  # what UdpEndpoint.send does before packing
            msg.pack(signing_link.mav)

    unsigned_packets = [msg.pack(plain)] * n
    fresh = encoder(KEY)
    forged = encoder(OTHER_KEY)
    out = {"pack unsigned": per_packet_us(pack_unsigned, n, repeat),
           "pack + sign": per_packet_us(pack_signed, n, repeat)}
    unsigned_endpoint = UdpEndpoint(peer=("127.0.0.1", 9))
    out["parse unsigned"] = per_packet_us(
        lambda: [unsigned_endpoint.parse(p) for p in unsigned_packets], n, repeat)
    best = float("inf")
    for _ in range(repeat):  # every pass its own fresh packets: a replay would be dropped
        packets = [msg.pack(fresh) for _ in range(n)]
        start = time.perf_counter()
        kept = sum(len(signing_link.parse(p)) for p in packets)
        best = min(best, time.perf_counter() - start)
        assert kept == n, f"{n - kept} of {n} signed packets dropped"
    out["parse + verify"] = best / n * 1e6
    out["drop unsigned"] = per_packet_us(
        lambda: [signing_link.parse(p) for p in unsigned_packets], n, repeat)
    bad_packets = [msg.pack(forged) for _ in range(n)]
    out["drop badly signed"] = per_packet_us(
        lambda: [signing_link.parse(p) for p in bad_packets], n, repeat)
    for endpoint in (signing_link, unsigned_endpoint):
        endpoint.close()
    return out


def main(argv=None) -> int:
    """Run the benchmark and print its table."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--packets", type=int, default=5000)
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args(argv)
    print(f"MAVLink 2 signing cost per packet (best of {args.repeat} x {args.packets} packets; "
          f"ratio to the unsigned baseline of this run)")
    print(f"{'message':<13} {'operation':<18} {'us/packet':>10} {'ratio':>7}")
    extra_us = 0.0
    for name, msg in messages().items():
        figures = measure(msg, args.packets, args.repeat)
        if name == "ATTITUDE":
            extra_us = figures["pack + sign"] - figures["pack unsigned"]
        baseline = {"pack": figures["pack unsigned"], "parse": figures["parse unsigned"],
                    "drop": figures["parse unsigned"]}
        for op, us in figures.items():
            ratio = us / baseline[op.split()[0]]
            print(f"{name:<13} {op:<18} {us:>10.2f} {ratio:>6.2f}x")
    rate = sum(GCS_RATES_HZ.values()) + sum(API_RATES_HZ.values())
    print(f"signing what the vehicle streams by default ({rate:.0f} packets/s on the GCS and API "
          f"links) costs {rate * extra_us / 1000:.2f} ms of CPU per second "
          f"({rate * extra_us / 1e4:.2f} % of one core)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
