"""MAVLink 2 signing of the ground-station links (issue 11, point 4): real processes, real UDP.

A plant and an autopilot started with ``--signing-key FILE`` (the file holds a passphrase, the
key is its SHA-256, MAVProxy's derivation), flown from pymavlink clients that sign with
``setup_signing`` and from MAVProxy with ``signing key PASSPHRASE``:

* a client with the key arms and gets its COMMAND_ACKs; what the vehicle sends is signed;
* unsigned and wrongly signed COMMAND_LONG ARMs get no answer and the vehicle stays disarmed,
  while an unsigned GCS HEARTBEAT is taken (the ground-station-loss failsafe sees it come and
  go); the first drop of each kind is named on stderr and the exit summary counts every drop;
* a captured signed ARM sent again, to the same link or to the other one, is a replay: dropped;
* SETUP_SIGNING is refused while armed (the key stays) and rotates the key when disarmed;
  unsigned it is dropped;
* MAVProxy with the passphrase arms and takes off, MAVProxy without it cannot arm;
* neither the passphrase nor the keys (bytes or hex) appear in the output, the tlog or the
  parameters; bad key files are refused with one line naming the file, exit 2.

No test waits for a wall-clock sleep to be long enough: a dropped packet is known to have
been handled when a later signed request sent on the same socket is answered (the vehicle
reads a socket in order), or when the vehicle's tlog holds it; positive outcomes are waited for.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gcs_helpers import Vehicle, command_long, connect, drain, mavlink, recv
from link.mavlink import UdpEndpoint
from link.signing import (Keyring, LinkSigning, key_from_passphrase, read_key_file,
                          signing_timestamp)
from link.tlog import read_tlog

PASSPHRASE = "st450-Sign-7f3a9c"
KEY = key_from_passphrase(PASSPHRASE)
NEW_PASSPHRASE = "rotated-Key-51e0b2"
NEW_KEY = key_from_passphrase(NEW_PASSPHRASE)
WRONG_KEY = key_from_passphrase("not-the-vehicles-key")
ARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
UNSIGNED_ARMS = WRONG_KEY_ARMS = 5
pytestmark = pytest.mark.timeout(150)


def packer(key: bytes | None, system: int = 255, component: int = 190) -> mavlink.MAVLink:
    """A MAVLink encoder of its own: unsigned, or signing with ``key`` from the wall clock."""
    mav = mavlink.MAVLink(None, srcSystem=system, srcComponent=component)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = 7
        mav.signing.timestamp = signing_timestamp(time.time())
    return mav


def arm_packet(mav: mavlink.MAVLink, arm: bool = True) -> bytes:
    """COMMAND_LONG COMPONENT_ARM_DISARM for vehicle 1 packed (and signed) by ``mav``."""
    return mavlink.MAVLink_command_long_message(1, 1, ARM, 0, float(arm), 0, 0, 0, 0, 0, 0).pack(mav)


def _keep_acks(conn, msg) -> None:
    if msg.get_type() == "COMMAND_ACK":
        conn.acks.append((msg.command, msg.result))


def signed_connect(port: int, key: bytes, vehicle=None):
    """A pymavlink GCS on ``udpin:127.0.0.1:PORT`` that signs with ``key`` (and verifies what
    it hears), once the vehicle's first HEARTBEAT arrived. ``conn.acks`` keeps every
    (command, result) COMMAND_ACK, ``conn.texts`` every STATUSTEXT."""
    conn = connect(port, vehicle, key=key)
    conn.acks = []
    conn.message_hooks.append(_keep_acks)
    return conn


def ask(conn, command: int, *params: float):
    """COMMAND_LONG ``command`` and its COMMAND_ACK (None within 5 s). What queued up is read
    first: on a client that was idle the socket buffer is full, and the answer would be lost."""
    drain(conn)
    return command_long(conn, command, *params, timeout_s=5.0)


def handled(conn) -> None:
    """Return once the vehicle has handled everything ``conn`` sent before: a signed request
    on the same socket is answered (the vehicle reads each socket in order). What queued up is
    read first (the hooks keep its ACKs and texts): a full socket buffer would drop the answer."""
    ack = ask(conn, mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED


def vehicle_heartbeat(conn, timeout_s: float = 3.0):
    """The vehicle's next HEARTBEAT."""
    return recv(conn, "HEARTBEAT", timeout_s,
                lambda m: m.get_srcSystem() == 1 and m.type == mavlink.MAV_TYPE_QUADROTOR)


def armed(conn) -> bool:
    """Whether the vehicle's next fresh HEARTBEAT (what queued up is read first) says armed."""
    drain(conn)
    beat = vehicle_heartbeat(conn)
    assert beat is not None
    return bool(beat.base_mode & ARMED)


def text_arrives(conn, words: str, timeout_s: float = 5.0) -> bool:
    """Whether a STATUSTEXT containing ``words`` came or comes within ``timeout_s``."""
    return bool(any(words in t for t in conn.texts)
                or recv(conn, "STATUSTEXT", timeout_s, lambda m: words in m.text))


def key_file(directory: Path, text: str | bytes, name: str = "key") -> Path:
    path = directory / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return path


def secrets() -> list[bytes]:
    """Every form in which the passphrases and keys must never show."""
    out = []
    for phrase, key in ((PASSPHRASE, KEY), (NEW_PASSPHRASE, NEW_KEY)):
        out += [phrase.encode(), key, key.hex().encode(), key.hex().upper().encode(),
                repr(key)[2:-1].encode()]
    return out


# --- one signed vehicle for the tests below, in order ---------------------------------------


class Signed:
    """The vehicle, its signed GCS client, its tlog and what the tests sent it."""

    def __init__(self, vehicle: Vehicle, conn, tlog: Path) -> None:
        self.vehicle, self.conn, self.tlog = vehicle, conn, tlog
        self.api = None


@pytest.fixture(scope="module")
def signed(tmp_path_factory):
    directory = tmp_path_factory.mktemp("signing")
    tlog = directory / "vehicle.tlog"
    keyfile = key_file(directory, PASSPHRASE + "\n")
    with Vehicle(pace=2.0, actuator="esc",
                 autopilot_args=("--signing-key", str(keyfile), "--tlog", str(tlog))) as vehicle:
        conn = signed_connect(vehicle.gcs_port, KEY, vehicle)
        state = Signed(vehicle, conn, tlog)
        try:
            yield state
        finally:
            conn.close()
            if state.api is not None:
                state.api.close()


def test_a_client_with_the_key_arms_and_gets_its_acks(signed):
    conn = signed.conn
    line = signed.vehicle._wait_line("autopilot", "MAVLink 2 signing on")
    assert "gcs and api" in line
    beat = vehicle_heartbeat(conn)
    assert beat.get_signed()  # verified by the client with the key
    assert ask(conn, ARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
    assert armed(conn)
    assert ask(conn, ARM, 0).result == mavlink.MAV_RESULT_ACCEPTED
    assert not armed(conn)


def test_unsigned_and_wrongly_signed_commands_are_dropped_heartbeats_are_not(signed):
    conn, vehicle = signed.conn, signed.vehicle
    before = len(conn.acks)
    unsigned, wrong = packer(None), packer(WRONG_KEY)
    for _ in range(UNSIGNED_ARMS):
        conn.write(arm_packet(unsigned))
    for _ in range(WRONG_KEY_ARMS):
        conn.write(arm_packet(wrong))
    handled(conn)
    assert [a for a in conn.acks[before:] if a[0] == ARM] == []  # no answer at all
    assert not armed(conn)
    line = vehicle._wait_line("autopilot", "gcs link drops an unsigned")
    assert "COMMAND_LONG" in line and "only HEARTBEAT and RADIO_STATUS may come unsigned" in line
    assert "COMMAND_LONG" in vehicle._wait_line("autopilot", "gcs link drops a badly signed")
    # an unsigned GCS HEARTBEAT is taken: the ground-station-loss failsafe sees it come and go
    drain(conn)
    conn.mav.param_set_send(1, 1, b"COM_DL_LOSS_T", 1.0, mavlink.MAV_PARAM_TYPE_REAL32)
    value = recv(conn, "PARAM_VALUE", 3.0, lambda m: m.param_id == "COM_DL_LOSS_T")
    assert value is not None and value.param_value == 1.0
    beat = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                             0, 0, 0, 3)
    conn.write(beat.pack(unsigned))
    assert text_arrives(conn, "Connection to ground station lost", 10.0)
    conn.write(beat.pack(wrong))  # a badly signed HEARTBEAT is taken too
    assert text_arrives(conn, "Ground station connection regained", 5.0)
    drain(conn)
    conn.mav.param_set_send(1, 1, b"COM_DL_LOSS_T", 5.0, mavlink.MAV_PARAM_TYPE_REAL32)
    assert recv(conn, "PARAM_VALUE", 3.0, lambda m: m.param_id == "COM_DL_LOSS_T") is not None


def test_a_replayed_signed_command_is_dropped_on_either_link(signed):
    conn, vehicle = signed.conn, signed.vehicle
    captured = arm_packet(conn.mav)  # signed with the key, the client's own stream
    drain(conn)
    conn.write(captured)
    ack = recv(conn, "COMMAND_ACK", 3.0, lambda m: m.command == ARM)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert ask(conn, ARM, 0).result == mavlink.MAV_RESULT_ACCEPTED
    assert not armed(conn)
    before = len(conn.acks)
    conn.write(captured)  # the same bytes again
    handled(conn)
    assert [a for a in conn.acks[before:] if a[0] == ARM] == []
    assert not armed(conn)
    assert "COMMAND_LONG" in vehicle._wait_line("autopilot", "gcs link drops a replayed")
    # the stream timestamps are the vehicle's, not the link's: replayed to the API link too
    signed.api = api = signed_connect(vehicle.api_port, KEY, vehicle)
    api.write(captured)
    handled(api)
    assert [a for a in api.acks if a[0] == ARM] == []
    assert not armed(conn)
    assert "COMMAND_LONG" in vehicle._wait_line("autopilot", "api link drops a replayed")


def test_setup_signing_is_refused_while_armed_and_rotates_the_key_when_disarmed(signed):
    conn = signed.conn
    assert ask(conn, ARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
    drain(conn)
    conn.mav.setup_signing_send(1, 1, list(NEW_KEY), signing_timestamp(time.time()))
    assert text_arrives(conn, "SETUP_SIGNING refused: vehicle is armed")
    assert ask(conn, ARM, 0).result == mavlink.MAV_RESULT_ACCEPTED  # the key stayed
    assert not armed(conn)
    # unsigned, SETUP_SIGNING is dropped before anyone reads it
    conn.write(mavlink.MAVLink_setup_signing_message(1, 1, list(NEW_KEY), 0).pack(packer(None)))
    handled(conn)
    assert not any("Signing key changed" in t for t in conn.texts)
    # disarmed and signed with the current key: every signed link takes the new key
    drain(conn)
    conn.mav.setup_signing_send(1, 1, list(NEW_KEY), signing_timestamp(time.time()))
    conn.setup_signing(NEW_KEY, sign_outgoing=True)  # as MAVProxy's "signing setup" does
    assert text_arrives(conn, "Signing key changed on all signed links")
    before = len(conn.acks)
    conn.write(arm_packet(packer(KEY)))  # the old key no longer commands
    handled(conn)  # the new key does
    assert [a for a in conn.acks[before:] if a[0] == ARM] == []
    assert not armed(conn)
    signed.api.setup_signing(NEW_KEY, sign_outgoing=True)
    handled(signed.api)  # the API link took the new key too


def test_nothing_tells_a_key_and_every_drop_is_counted(signed):
    conn, vehicle = signed.conn, signed.vehicle
    drain(conn)
    conn.mav.param_request_list_send(1, 1)
    first = recv(conn, "PARAM_VALUE", 5.0)
    assert first is not None
    names = {first.param_id}
    while len(names) < first.param_count:
        value = recv(conn, "PARAM_VALUE", 3.0)
        assert value is not None, f"{len(names)} of {first.param_count} parameters"
        names.add(value.param_id)
    assert not [n for n in names if any(s.decode("latin-1") in n for s in secrets())]
    assert not [n for n in names if "SIGN" in n or "KEY" in n]
    autopilot = vehicle.procs["autopilot"]
    autopilot.send_signal(signal.SIGTERM)
    assert autopilot.wait(timeout=15.0) == 0
    output = vehicle.output()
    gcs = re.search(r"gcs link signing: (\d+) verified, (\d+) unsigned HEARTBEAT/RADIO_STATUS "
                    r"accepted; dropped (\d+) unsigned, (\d+) badly signed, (\d+) replayed, "
                    r"(\d+) unknown \((.*)\)", output)
    assert gcs is not None, output
    verified, accepted, unsigned, bad, replayed, unknown = map(int, gcs.groups()[:6])
    # 5 unsigned ARMs + 1 unsigned SETUP_SIGNING; 5 wrong-key ARMs + 1 old-key ARM after the
    # rotation; 1 replay; the unsigned and the wrongly signed GCS heartbeat were taken
    assert (unsigned, bad, replayed, unknown) == (UNSIGNED_ARMS + 1, WRONG_KEY_ARMS + 1, 1, 0)
    assert accepted == 2 and verified >= 10  # every signed request of the tests above
    assert "unsigned COMMAND_LONG 5" in gcs.group(7) and "unsigned SETUP_SIGNING 1" in gcs.group(7)
    assert "api link signing:" in output and "1 replayed" in output.split("api link signing:")[1]
    tlog = signed.tlog.read_bytes()
    records = read_tlog(signed.tlog, include_bad=True)
    assert len(records) > 100
    assert any(m.get_msgbuf()[2] & mavlink.MAVLINK_IFLAG_SIGNED for _, m in records)
    assert not [m for _, m in records if m.get_msgId() == mavlink.MAVLINK_MSG_ID_SETUP_SIGNING]
    for secret in secrets():
        assert secret not in tlog, secret
        assert secret.decode("latin-1") not in output


# --- MAVProxy, with and without the passphrase ----------------------------------------------


def tlog_holds_arm(path: Path, timeout_s: float) -> bool:
    """Whether the vehicle's tlog (received packets included) comes to hold a COMMAND_LONG ARM."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists() and any(m.get_type() == "COMMAND_LONG" and m.command == ARM
                                 and m.param1 == 1.0 for _, m in read_tlog(path)):
            return True
        time.sleep(0.1)
    return False


def test_mavproxy_with_the_passphrase_flies_and_without_it_cannot_arm(tmp_path):
    if shutil.which("mavproxy.py") is None:
        pytest.skip("mavproxy.py is not on PATH (pip install --no-deps MAVProxy)")
    from test_gcs_mavproxy import MavProxy

    keyfile = key_file(tmp_path, PASSPHRASE + "\r\n")
    tlog = tmp_path / "vehicle.tlog"
    with Vehicle(pace=3.0, actuator="esc",
                 autopilot_args=("--signing-key", str(keyfile), "--tlog", str(tlog))) as vehicle:
        api = signed_connect(vehicle.api_port, KEY, vehicle)  # a signed observer on the API link
        try:
            (tmp_path / "unsigned").mkdir()
            mp = MavProxy(vehicle.gcs_port, str(tmp_path / "unsigned"))
            try:
                mp.wait_for("Detected vehicle 1:1", 20.0)
                mp.send("arm throttle")
                assert tlog_holds_arm(tlog, 10.0), vehicle.output()
                handled(api)
                handled(api)  # the vehicle polls the GCS link before the API link
                assert not armed(api)
                assert not any("ARM_DISARM: ACCEPTED" in line for line in mp.lines)
            finally:
                mp.close()
            (tmp_path / "signed").mkdir()
            mp = MavProxy(vehicle.gcs_port, str(tmp_path / "signed"))
            try:
                i = mp.wait_for("Detected vehicle 1:1", 20.0)
                mp.send(f"signing key {PASSPHRASE}")
                i = mp.wait_for("Setup signing key", 5.0, i)
                mp.send("arm throttle")
                i = mp.wait_for("COMPONENT_ARM_DISARM: ACCEPTED", 10.0, i)
                mp.send("takeoff 2")
                i = mp.wait_for("NAV_TAKEOFF: ACCEPTED", 5.0, i)
                mp.wait_for("Takeoff complete", 30.0, i)
                assert armed(api)
            finally:
                mp.close()
        finally:
            api.close()
        autopilot = vehicle.procs["autopilot"]
        autopilot.send_signal(signal.SIGTERM)
        assert autopilot.wait(timeout=15.0) == 0
        summary = vehicle._wait_line("autopilot", "gcs link signing:")
        assert "unsigned COMMAND_LONG" in summary, summary


# --- MAVSDK cannot sign: an unsigned API link, on request, on this host ---------------------


def test_api_unsigned_keeps_the_api_link_unsigned_and_the_gcs_link_signed(tmp_path):
    keyfile = key_file(tmp_path, PASSPHRASE + "\n")
    with Vehicle(pace=2.0, actuator="esc",
                 autopilot_args=("--signing-key", str(keyfile), "--api-unsigned")) as vehicle:
        line = vehicle._wait_line("autopilot", "MAVLink 2 signing on")
        assert "on the gcs link(s); api unsigned (--api-unsigned)" in line
        api = connect(vehicle.api_port, vehicle)  # an unsigned client, as MAVSDK is
        api.acks = []
        api.message_hooks.append(_keep_acks)
        gcs = signed_connect(vehicle.gcs_port, KEY, vehicle)
        try:
            assert not vehicle_heartbeat(api).get_signed()
            assert vehicle_heartbeat(gcs).get_signed()
            before = len(gcs.acks)
            gcs.write(arm_packet(packer(None)))  # unsigned on the GCS link: dropped
            handled(gcs)
            assert [a for a in gcs.acks[before:] if a[0] == ARM] == []
            assert ask(api, ARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
            assert armed(gcs)
            drain(api)
            api.mav.setup_signing_send(1, 1, list(NEW_KEY), signing_timestamp(time.time()))
            assert text_arrives(api, "SETUP_SIGNING refused: link not signed")
            assert ask(api, ARM, 0).result == mavlink.MAV_RESULT_ACCEPTED
            assert ask(gcs, ARM, 1).result == mavlink.MAV_RESULT_ACCEPTED  # key kept
            assert ask(gcs, ARM, 0).result == mavlink.MAV_RESULT_ACCEPTED
        finally:
            api.close()
            gcs.close()


# --- quadsitl sitl passes the key on ---------------------------------------------------------


def test_quadsitl_sitl_signs_every_ground_station_link(tmp_path):
    keyfile = key_file(tmp_path, PASSPHRASE + "\n")
    instance = 44  # ports 4604, 14594, 14584: clear of the other tests' and a developer's
    proc = subprocess.Popen([sys.executable, "-m", "tuning.cli", "sitl", "--instance",
                             str(instance), "--speed", "2", "--signing-key", str(keyfile)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    conn = None
    try:
        conn = signed_connect(14550 + instance, KEY)
        before = len(conn.acks)
        conn.write(arm_packet(packer(None)))
        handled(conn)
        assert [a for a in conn.acks[before:] if a[0] == ARM] == []
        assert ask(conn, ARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
        assert ask(conn, ARM, 0).result == mavlink.MAV_RESULT_ACCEPTED
    finally:
        if conn is not None:
            conn.close()
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30.0)
    assert proc.returncode == 0, out
    assert "sitl: MAVLink 2 signing on the ground-station links" in out
    assert "[autopilot] autopilot: MAVLink 2 signing on the gcs and api link(s)" in out
    assert PASSPHRASE not in out and KEY.hex() not in out


# --- key files -------------------------------------------------------------------------------


@pytest.mark.parametrize(("content", "words"), [
    (None, "cannot read the passphrase file: No such file or directory"),
    (b"", "the passphrase file is empty"),
    (b" \t\r\n\n", "the passphrase file is empty"),
    ("pässphrase\n".encode("utf-8"), "the passphrase is not ASCII text"),
    (b"two words\n", "the passphrase must be one word of printable ASCII"),
    (b"bell\x07\n", "the passphrase must be one word of printable ASCII"),
])
def test_bad_key_files_are_refused_in_one_line_naming_the_file(tmp_path, content, words):
    path = tmp_path / "key"
    if content is not None:
        path.write_bytes(content)
    for argv in (["-m", "autopilot", "--plant", "127.0.0.1:9"], ["-m", "tuning.cli", "sitl"]):
        out = subprocess.run([sys.executable, *argv, "--signing-key", str(path)],
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 2, out.stdout + out.stderr
        assert out.stdout == ""
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and f"--signing-key {path}: {words}" in lines[0], out.stderr
        if content and content.strip():
            assert content.strip().decode("latin-1") not in out.stderr


@pytest.mark.parametrize(("args", "words"), [
    ([], "--api-unsigned needs --signing-key"),
    (["--signing-key", "KEY", "--gcs-host", "10.9.8.7"], "must be loopback addresses"),
    (["--signing-key", "KEY", "--bind", "0.0.0.0"], "must be loopback addresses"),
])
def test_an_unsigned_api_link_needs_a_key_and_stays_on_this_host(tmp_path, args, words):
    path = key_file(tmp_path, PASSPHRASE + "\n")
    args = [str(path) if a == "KEY" else a for a in args]
    out = subprocess.run([sys.executable, "-m", "autopilot", "--plant", "127.0.0.1:9",
                          "--api-unsigned", *args], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and words in out.stderr, out.stderr


def test_the_passphrase_is_the_file_without_surrounding_whitespace(tmp_path):
    for text in (PASSPHRASE, PASSPHRASE + "\n", PASSPHRASE + "\r\n", f"  {PASSPHRASE}\t\n"):
        assert read_key_file(key_file(tmp_path, text)) == KEY
    assert KEY == hashlib.sha256(PASSPHRASE.encode("ascii")).digest()


# --- the verifying parser on its own (no processes) ------------------------------------------


def signed_endpoint(key: bytes = KEY, clock=time.time) -> tuple[UdpEndpoint, list[str]]:
    """A signed endpoint (its reports kept in a list) whose peer nobody listens on."""
    reports: list[str] = []
    endpoint = UdpEndpoint(peer=("127.0.0.1", 9),
                           signing=LinkSigning(Keyring(key), 0, "test link", reports.append, clock))
    return endpoint, reports


def test_a_forged_far_future_timestamp_does_not_lock_the_sender_out():
    endpoint, _ = signed_endpoint()
    try:
        forger = packer(WRONG_KEY)
        forger.signing.link_id = 7
        forger.signing.timestamp = 2 ** 48 - 10  # the stream id of the client below
        assert endpoint.parse(arm_packet(forger)) == []
        kinds = [m.get_type() for m in endpoint.parse(arm_packet(packer(KEY)))]
        assert kinds == ["COMMAND_LONG"]  # pymavlink's own check would have refused it
        assert endpoint.signing.counts.bad_signature == 1
    finally:
        endpoint.close()


def test_a_signed_endpoint_takes_no_unverified_hot_or_unknown_message():
    endpoint, reports = signed_endpoint()
    try:
        mav = packer(None)
        hil = mav.hil_actuator_controls_encode(1, [0.5] * 16, ARMED, 1).pack(mav)
        assert endpoint.parse(hil) == []  # the lean codec's fast path is bypassed
        unknown = bytearray(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav))
        unknown[7:10] = bytes([0x99, 0x99, 0x00])
        assert endpoint.parse(bytes(unknown)) == []
        counts = endpoint.signing.counts
        assert (counts.unsigned, counts.unknown) == (1, 1)
        assert any("HIL_ACTUATOR_CONTROLS" in r for r in reports)
        stale = packer(KEY)
        stale.signing.timestamp = signing_timestamp(time.time() - 120.0)  # a new stream 2 min old
        assert endpoint.parse(arm_packet(stale)) == [] and counts.replayed == 1
        assert "Keyring(<32-byte key>" in repr(endpoint.signing.keyring)
        assert KEY.hex() not in repr(endpoint.signing) + repr(endpoint.signing.keyring)
    finally:
        endpoint.close()


def test_setup_signing_takes_only_a_key_and_a_timestamp_it_can_carry_on_from():
    from link.signing import TIMESTAMP_LIMIT, setup_signing_verdict
    endpoint, _ = signed_endpoint()
    try:
        client = packer(KEY)

        def setup(key: bytes, timestamp: int):
            packet = mavlink.MAVLink_setup_signing_message(1, 1, list(key), timestamp).pack(client)
            (msg,) = endpoint.parse(packet)
            return setup_signing_verdict(endpoint.signing, msg, armed=False)

        assert setup(bytes(32), 0) == (False, "SETUP_SIGNING refused: signing cannot be disabled")
        assert setup(NEW_KEY, TIMESTAMP_LIMIT)[0] is False
        assert endpoint.signing.keyring.holds(KEY)
        assert setup(NEW_KEY, signing_timestamp(time.time()))[0] is True
        assert endpoint.signing.keyring.holds(NEW_KEY) and endpoint.signing.state.secret_key == NEW_KEY
        assert setup_signing_verdict(None, None, armed=False)[0] is False
    finally:
        endpoint.close()
