"""Who a link listens to (issue 11, peers): real UDP sockets on loopback.

* ``PEER_ONLY`` (the autopilot's plant link) takes datagrams only from its configured peer;
* ``FIRST_SENDER`` (the plant) serves the first sender alone until it has been silent for
  ``release_after_s`` (on an injected clock: no waiting), then the next sender may take over;
* ``ANY_SENDER`` keeps pymavlink's ``udpin`` behaviour (the last sender is answered);
* a plant flying with its autopilot keeps it when another process sends it valid
  HIL_ACTUATOR_CONTROLS: the flight goes on, the intruder is counted and named once.
"""

from __future__ import annotations

import math
import socket
import time

import pytest

from gcs_helpers import Vehicle, command_long, connect, mavlink, recv  # first: sets MAVLINK20
from link.mavlink import ANY_SENDER, FIRST_SENDER, PEER_ONLY, UdpEndpoint

NAN = math.nan


class Clock:
    """A clock the test moves by hand."""

    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


def sender() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    return s


def received(endpoint: UdpEndpoint, *senders: socket.socket) -> list[bytes]:
    """Each of ``senders`` sends its port number; what ``endpoint`` accepts of them."""
    for s in senders:
        s.sendto(str(s.getsockname()[1]).encode(), endpoint.address)
    out, foreign_before = [], endpoint.foreign
    deadline = time.monotonic() + 2.0
    # wait until every datagram has arrived at the socket (accepted or counted as foreign)
    while (time.monotonic() < deadline
           and len(out) + endpoint.foreign - foreign_before < len(senders)):
        out += endpoint.receive_datagrams(0.05)
    return out


def test_peer_only_takes_datagrams_from_its_peer_alone():
    a, b = sender(), sender()
    endpoint = UdpEndpoint(peer=("localhost", a.getsockname()[1]), accept=PEER_ONLY)
    assert endpoint.peer == ("127.0.0.1", a.getsockname()[1])  # by address, not by name
    got = received(endpoint, b, a, b)
    assert got == [str(a.getsockname()[1]).encode()]
    assert endpoint.foreign == 2 and endpoint.first_foreign == b.getsockname()
    assert endpoint.peer == ("127.0.0.1", a.getsockname()[1])


def test_first_sender_is_served_alone_until_it_falls_silent():
    clock = Clock()
    a, b = sender(), sender()
    endpoint = UdpEndpoint(accept=FIRST_SENDER, release_after_s=1.0, clock=clock)
    assert received(endpoint, a) == [str(a.getsockname()[1]).encode()]
    assert endpoint.peer == a.getsockname()
    clock.now_s = 0.9
    assert received(endpoint, b) == [] and endpoint.foreign == 1
    assert received(endpoint, a) != []          # heard again at 0.9 s
    clock.now_s = 1.9                           # silent exactly 1 s: still served
    assert received(endpoint, b) == [] and endpoint.peer == a.getsockname()
    clock.now_s = 1.91                          # silent longer: the next sender takes over
    assert received(endpoint, b) == [str(b.getsockname()[1]).encode()]
    assert endpoint.peer == b.getsockname()


def test_any_sender_answers_the_last_one():
    a, b = sender(), sender()
    endpoint = UdpEndpoint(accept=ANY_SENDER)
    assert len(received(endpoint, a, b)) == 2
    assert endpoint.peer == b.getsockname() and endpoint.foreign == 0


def test_a_policy_must_be_known_and_peer_only_needs_a_peer():
    with pytest.raises(ValueError, match="accept must be one of"):
        UdpEndpoint(accept="everyone")
    with pytest.raises(ValueError, match="needs a peer"):
        UdpEndpoint(accept=PEER_ONLY)


def test_another_process_cannot_take_the_plant_from_its_autopilot():
    with Vehicle(pace=2.0, actuator="esc") as vehicle:
        conn = connect(vehicle.gcs_port, vehicle)
        try:
            assert command_long(conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
            assert command_long(conn, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN,
                                2.0).result == 0
            assert recv(conn, "LOCAL_POSITION_NED", 30.0, lambda m: m.z < -1.9) is not None, \
                vehicle.output()
            plant_port = int(vehicle._wait_line("plant", "listening on udp:").rsplit(":", 1)[1])
            intruder = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
            with sender() as s:
                for k in range(2000):  # valid answers: motors off, armed, lockstep
                    packet = intruder.hil_actuator_controls_encode(
                        k * 2000, [0.0] * 16, mavlink.MAV_MODE_FLAG_SAFETY_ARMED, 1).pack(intruder)
                    s.sendto(packet, ("127.0.0.1", plant_port))
            named = vehicle._wait_line("plant", "plant: ignoring datagrams from udp:127.0.0.1:")
            assert "serving the autopilot at udp:127.0.0.1:" in named
            # the vehicle still hovers on its own autopilot (motors off would drop it 2 m)
            heights = [m.z for m in (recv(conn, "LOCAL_POSITION_NED", 1.0) for _ in range(20))
                       if m is not None]
            assert len(heights) >= 10 and max(abs(z + 2.0) for z in heights) < 0.3, heights
            assert "sensor stream lost" not in vehicle.output()
            assert "autopilot now at" not in vehicle.output()
        finally:
            conn.close()


def test_a_ground_station_link_hears_only_its_configured_ground_station():
    with Vehicle(pace=2.0) as vehicle:
        conn = connect(vehicle.gcs_port, vehicle)
        rogue = None
        try:
            line = vehicle._wait_line("autopilot", "autopilot: gcs link to udp:")
            gcs_link_port = int(line.rsplit(":", 1)[1])  # "... from udp:127.0.0.1:PORT"
            rogue = mavutil_connection(gcs_link_port)
            rogue.mav.command_long_send(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                        1, 0, 0, 0, 0, 0, 0)
            # the configured GCS asks next; the vehicle reads its socket in order, so by this
            # answer the rogue's arm command has been dropped or obeyed
            ack = command_long(conn, mavlink.MAV_CMD_REQUEST_MESSAGE,
                               mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
            assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED
            beat = recv(conn, "HEARTBEAT", 3.0, lambda m: m.get_srcSystem() == 1)
            assert beat is not None and not beat.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
            assert rogue.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5) is None
            named = vehicle._wait_line("autopilot", "autopilot: gcs link ignores udp:127.0.0.1:")
            assert f"it serves udp:127.0.0.1:{vehicle.gcs_port} alone" in named
        finally:
            conn.close()
            if rogue is not None:
                rogue.close()


def mavutil_connection(vehicle_port: int):
    """A pymavlink client on its own port that sends to the vehicle's ``vehicle_port``."""
    from gcs_helpers import mavutil
    return mavutil.mavlink_connection(f"udpout:127.0.0.1:{vehicle_port}", source_system=254,
                                      source_component=190)


def test_an_endpoint_never_shares_a_port_with_another():
    """A port one endpoint holds is refused to the next (no SO_REUSEADDR: with it, Linux hands
    a port-0 bind a port another such socket holds, and two processes share it silently)."""
    first = UdpEndpoint(("127.0.0.1", 0))
    try:
        with pytest.raises(OSError, match="Address already in use"):
            UdpEndpoint(first.address)
        others = [UdpEndpoint(("127.0.0.1", 0)) for _ in range(200)]
        ports = {first.address[1]} | {e.address[1] for e in others}
        assert len(ports) == 201
        for e in others:
            e.close()
    finally:
        first.close()
