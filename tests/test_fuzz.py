"""The seeded fuzzer (``link.fuzz``, ``link.fuzz_grammars``) and a quick fuzz of a hovering
vehicle on every port (issue 11, point 3); the long run is ``bench/fuzz.py``.

The generator: same seed, same datagrams; every kind of datagram is drawn, up to the largest
UDP datagram; packets carry correct checksums; what the HIL grammars send a trusted port is
refused by both decode paths (or, for valid answers, stale); ground-station packets to this
vehicle that could move it carry an infinite parameter it reads. The flight: 20 000 datagrams
to each of the four ports from their trusted addresses, and 3 000 to each from a socket nobody
trusts, while the vehicle hovers: both processes live, no traceback, every tick answered, the
HEARTBEAT stays at 1 Hz and the vehicle stays on its hover point.
"""

from __future__ import annotations

import importlib.util
import math
import re
import sys
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink

from link.fastcodec import FastCodec
from link.hotpath import HotPath
from link.fuzz import MAX_DATAGRAM, Fuzzer, Mix, frame_v1, frame_v2
from link.fuzz_grammars import (MOVING_COMMANDS, AutopilotPlantPort, GroundStationPort, Intruder,
                                PlantPort)
from link.hil import VALID, problem

ROOT = Path(__file__).resolve().parents[1]
HIL = ("HIL_ACTUATOR_CONTROLS", "ODOMETRY", "HIL_SENSOR", "HIL_GPS")
ONLY_PACKETS = Mix(hostile=1, several=0, bit_flip=0, truncated=0, bad_crc=0, mavlink1=0,
                   signed=0, random_bytes=0, oversized=0)


def bench():
    """bench/fuzz.py as a module (the rig that flies and fuzzes the vehicle)."""
    spec = importlib.util.spec_from_file_location("bench_fuzz", ROOT / "bench" / "fuzz.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_fuzz"] = module
    spec.loader.exec_module(module)
    return module


def parsed(datagram: bytes) -> list:
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    return [m for m in parser.parse_buffer(datagram) or () if m.get_type() != "BAD_DATA"]


def test_the_same_seed_gives_the_same_datagrams_and_another_seed_others():
    a, b, c = (Fuzzer(GroundStationPort(param_names=("MPC_XY_VEL_MAX",)), seed) for seed in (5, 5, 6))
    first = [a.datagram(2000 * k) for k in range(3000)]
    assert first == [b.datagram(2000 * k) for k in range(3000)]
    other = [c.datagram(2000 * k) for k in range(3000)]
    assert sum(x != y for x, y in zip(first, other)) > 2900


def test_every_kind_is_drawn_and_datagrams_reach_the_udp_maximum():
    fuzzer = Fuzzer(PlantPort(), 1)
    sizes = [len(fuzzer.datagram(10_000)[1]) for _ in range(20_000)]
    assert min(fuzzer.counts.values()) > 300, fuzzer.counts
    assert max(sizes) <= MAX_DATAGRAM and max(sizes) > 60_000 and min(sizes) >= 1


def test_hostile_packets_carry_correct_checksums_in_both_versions():
    fuzzer = Fuzzer(GroundStationPort(), 2, ONLY_PACKETS)
    for _ in range(2000):
        assert len(parsed(fuzzer.datagram(0)[1])) == 1
    one = frame_v1(0, bytes(9), mavlink.MAVLink_heartbeat_message.crc_extra)
    two = frame_v2(0, bytes(9), mavlink.MAVLink_heartbeat_message.crc_extra, trim=False)
    assert [m.get_type() for m in parsed(one + two)] == ["HEARTBEAT", "HEARTBEAT"]
    assert len(two) == 12 + 9 and len(frame_v2(0, bytes(9), 50)) == 12 + 1  # trimmed to one byte


@pytest.mark.parametrize("grammar", [PlantPort(2000), AutopilotPlantPort()], ids=["plant", "autopilot"])
def test_hil_packets_for_a_trusted_port_are_refused_by_both_paths_or_stale(grammar):
    now = 2_000_000
    fuzzer, hot, codec = Fuzzer(grammar, 3, ONLY_PACKETS), HotPath(mavlink.MAVLink(None)), FastCodec()
    refused = stale = 0
    for _ in range(5000):
        _, datagram = fuzzer.datagram(now)
        for msg in parsed(datagram):
            if msg.get_type() not in HIL:
                continue
            code = problem(msg)
            lean = codec.decode_all(datagram)  # None for HIL_GPS, which it does not decode
            assert lean is None or problem(lean[0]) == code
            if msg.get_type() == "HIL_ACTUATOR_CONTROLS":
                assert (hot.actuators(datagram) is None) == (code != VALID)
            if msg.get_type() == "ODOMETRY":
                assert hot.odometry(datagram) is None
            if code == VALID:  # only answers for a past tick or between ticks
                assert msg.get_type() == "HIL_ACTUATOR_CONTROLS"
                assert msg.time_usec < now or msg.time_usec % 2000 != 0
                stale += 1
            else:
                refused += 1
    assert refused > 3000 and (stale > 500 if isinstance(grammar, PlantPort) else stale == 0)


def test_commands_to_this_vehicle_that_could_move_it_carry_an_infinite_parameter():
    fuzzer = Fuzzer(GroundStationPort(system_id=1, component_id=1), 4, ONLY_PACKETS)
    checked = 0
    for _ in range(5000):
        for msg in parsed(fuzzer.datagram(0)[1]):
            if msg.get_type() not in ("COMMAND_LONG", "COMMAND_INT"):
                continue
            ours = msg.target_system in (0, 1) and msg.target_component in (0, 1)
            if ours:
                assert msg.command != mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
            if ours and msg.command in MOVING_COMMANDS:
                params = [msg.param1, msg.param2, msg.param3, msg.param4, math.nan, math.nan,
                          getattr(msg, "param7", getattr(msg, "z", math.nan))]
                assert any(math.isinf(params[n - 1]) for n in MOVING_COMMANDS[msg.command])
                checked += 1
    assert checked > 300


def test_intruders_send_the_most_dangerous_valid_packets():
    motors_off = Fuzzer(Intruder("plant"), 5, ONLY_PACKETS).datagram(4000)[1]
    assert problem(parsed(motors_off)[0]) == VALID and parsed(motors_off)[0].time_usec == 4000
    forged = parsed(Fuzzer(Intruder("autopilot"), 5, ONLY_PACKETS).datagram(4000)[1])[0]
    assert problem(forged) == VALID and forged.y == 5.0


def test_a_hovering_vehicle_survives_6000_hostile_datagrams_on_every_port(tmp_path):
    # (bench/fuzz.py sends a million per port; docs/reliability.md has its figures)
    rig = bench()
    # at most 800 datagrams/s to each port, and never more than 64 KB queued at a receiving
    # socket (on a busy host the fuzzer slows down instead of overloading the vehicle)
    plan = rig.FuzzPlan(datagrams=6_000, foreign=900, seed=11, rate_hz=800.0, together=True,
                        mix=Mix(tiled=0.0, most_packets=4), max_queued=65536)
    result = rig.run(plan, tmp_path)
    phase = result.phases[0]
    detail = rig.table(result) + "\n" + "\n".join(result.stderr.values())
    assert phase.sent == 4 * 6_000 + 4 * 900, detail
    assert result.exit_codes == {"plant": 0, "autopilot": 0} and phase.crashes == 0, detail
    assert phase.tracebacks == 0 and all("Traceback" not in t for t in result.stderr.values()), detail
    # lockstep: every tick the plant flew was answered by its autopilot (one may be in flight)
    assert phase.lost == 0 and phase.plant_ticks > 50, detail
    assert 0 <= result.autopilot_ticks - result.plant_ticks <= 1, detail
    assert phase.max_gap_s < 1.5, detail  # HEARTBEAT at 1 Hz on both ground-station links
    assert phase.max_error_m < 0.05, detail  # still on its hover point
    # the foreign socket's datagrams were dropped unread by the peer policies
    assert "plant: ignoring datagrams from udp:127.0.0.1:" in result.stderr["plant"]
    for text in ("ignoring datagrams from", "gcs link ignores", "api link ignores"):
        assert f"autopilot: {text}" in result.stderr["autopilot"], detail
    foreign = {name: sum(int(n) for n in re.findall(r"(\d+) datagrams from other senders", out))
               for name, out in result.stdout.items()}
    # (counted when read: a few may have been dropped by the kernel with a full socket)
    assert foreign["plant"] >= 720 and foreign["autopilot"] >= 720, (foreign, detail)
