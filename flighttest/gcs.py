"""The flight test's own ground station: one pymavlink-encoded link to a vehicle's ``gcs`` port.

It keeps the latest message of each type, every STATUSTEXT and every reached mission item, and
speaks the vehicle's protocols the way a ground station does: commands answered by
COMMAND_ACK, parameters by PARAM_VALUE, missions by the mission protocol. Every wait here is
short and guarded by the wall clock (``LINK_TIMEOUT_S``): the vehicle's clock is held while
the test talks to it, so an answer that does not come within it is a vehicle that stopped
answering, never a slow flight.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from link.mavlink import PEER_ONLY, UdpEndpoint, mavlink
from link.param_encoding import param_from_wire, param_to_wire

LINK_TIMEOUT_S = 10.0
SYSTEM_ID, COMPONENT_ID = 255, mavlink.MAV_COMP_ID_MISSIONPLANNER
UNUSED_INT = 2**31 - 1  # COMMAND_INT's x, y: "here"
RESULTS = {v: k.removeprefix("MAV_RESULT_") for k, v in vars(mavlink).items()
           if k.startswith("MAV_RESULT_") and isinstance(v, int) and k != "MAV_RESULT_ENUM_END"}


class CommandRefused(AssertionError):
    """The vehicle answered a command, parameter or mission with a refusal."""


class LinkSilent(AssertionError):
    """The vehicle did not answer within ``LINK_TIMEOUT_S`` of wall time."""


@dataclass(frozen=True)
class Text:
    """A STATUSTEXT, with the simulated time it was received at (s)."""

    t_s: float
    severity: int
    text: str


class GroundStation:
    """The link; ``check_alive()`` raises when the vehicle's processes died; ``now_s()`` is the
    simulated time texts are stamped with."""

    def __init__(self, address: tuple[str, int], check_alive, now_s, target_system: int = 1,
                 tap=None) -> None:
        self.endpoint = UdpEndpoint(("127.0.0.1", 0), address, SYSTEM_ID, COMPONENT_ID,
                                    accept=PEER_ONLY, tap=tap)
        self.check_alive = check_alive
        self.now_s = now_s
        self.target = target_system
        self.latest: dict[str, object] = {}
        self.texts: list[Text] = []
        self.reached: list[int] = []
        self.heartbeats = True
        self.stream: tuple = ()  # messages sent with every datagram (an offboard setpoint)
        self.param_types: dict[str, int] = {}

    @property
    def mav(self):
        return self.endpoint.mav

    def close(self) -> None:
        self.endpoint.close()

    # --- receiving ----------------------------------------------------------------------------

    def _take(self, msg) -> None:
        kind = msg.get_type()
        if msg.get_srcSystem() != self.target:
            return
        self.latest[kind] = msg
        if kind == "STATUSTEXT":
            self.texts.append(Text(self.now_s(), msg.severity, msg.text))
        elif kind == "MISSION_ITEM_REACHED":
            self.reached.append(msg.seq)

    def pump(self, timeout_s: float = 0.0) -> list:
        """Read what arrives within ``timeout_s`` (wall); the messages."""
        messages = self.endpoint.receive(timeout_s)
        for msg in messages:
            self._take(msg)
        return messages

    def wait_for(self, done, what: str, timeout_s: float = LINK_TIMEOUT_S):
        """The first message for which ``done(msg)`` is true, within ``timeout_s`` of wall time."""
        deadline = time.monotonic() + timeout_s
        last_check = time.monotonic()
        while time.monotonic() < deadline:
            for msg in self.pump(min(0.1, max(0.0, deadline - time.monotonic()))):
                if done(msg):
                    return msg
            if time.monotonic() - last_check > 0.25:
                self.check_alive()
                last_check = time.monotonic()
        self.check_alive()
        raise LinkSilent(f"the vehicle did not answer {what} within {timeout_s:g} s of wall time")

    # --- sending ------------------------------------------------------------------------------

    def send(self, *messages) -> None:
        """Send ``messages`` in one datagram, after a HEARTBEAT (unless heartbeats are off) and
        the streamed messages."""
        messages = self.stream + messages
        if self.heartbeats:
            messages = (mavlink.MAVLink_heartbeat_message(
                mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3),) + messages
        packets = []
        for msg in messages:
            packets.append(msg.pack(self.mav))
            self.mav.seq = (self.mav.seq + 1) % 256
        self.endpoint.send_bytes(b"".join(packets))

    def refresh(self, message_ids: tuple[int, ...]) -> None:
        """Ask for one fresh message of each id (MAV_CMD_REQUEST_MESSAGE) and wait until the
        last has come: every message the vehicle sent before it has been read by then. The
        last id must be one the vehicle can always build (the others may be missing)."""
        self.send(*(mavlink.MAVLink_command_long_message(
            self.target, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0, mid, 0, 0, 0, 0, 0, 0)
            for mid in message_ids))
        acks = 0
        last = mavlink.mavlink_map[message_ids[-1]].msgname

        def done(msg) -> bool:
            nonlocal acks
            if msg.get_type() == "COMMAND_ACK" and msg.command == mavlink.MAV_CMD_REQUEST_MESSAGE:
                acks += 1
            return acks == len(message_ids) and msg.get_type() == last
        self.wait_for(done, "a message request")

    def command(self, command: int, *params: float, frame: int | None = None,
                refused_ok: bool = False) -> int:
        """Send COMMAND_LONG (or COMMAND_INT in ``frame``: params 5, 6 are x, y as ints) and
        return its MAV_RESULT; a refusal raises ``CommandRefused`` with the vehicle's words
        unless ``refused_ok``."""
        p = list(params) + [math.nan] * (7 - len(params))
        if frame is None:
            msg = mavlink.MAVLink_command_long_message(self.target, 1, command, 0, *p)
        else:
            msg = mavlink.MAVLink_command_int_message(self.target, 1, frame, command, 0, 0,
                                                      *p[:4], int(p[4]), int(p[5]), p[6])
        texts = len(self.texts)
        self.send(msg)
        ack = self.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command,
                            f"command {command}")
        if ack.result != mavlink.MAV_RESULT_ACCEPTED and not refused_ok:
            self.refresh((mavlink.MAVLINK_MSG_ID_HEARTBEAT,))  # the reason follows the ACK
            said = "; ".join(t.text for t in self.texts[texts:])
            name = mavlink.enums["MAV_CMD"][command].name if command in mavlink.enums["MAV_CMD"] else command
            raise CommandRefused(f"{name} refused ({RESULTS.get(ack.result, ack.result)})"
                                 + (f": {said}" if said else ""))
        return ack.result

    def _param_value(self, name: str, what: str) -> tuple[float, int]:
        msg = self.wait_for(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == name, what)
        self.param_types[name] = msg.param_type
        return param_from_wire(msg.param_value, msg.param_type), msg.param_type

    def get_param(self, name: str) -> float:
        """The value of parameter ``name``."""
        self.send(mavlink.MAVLink_param_request_read_message(self.target, 1, name.encode(), -1))
        return self._param_value(name, f"PARAM_REQUEST_READ {name}")[0]

    def set_param(self, name: str, value: float) -> float:
        """Set parameter ``name``; its new value (``CommandRefused`` if the vehicle kept another)."""
        if name not in self.param_types:
            self.get_param(name)  # its type: an integer travels bytewise (PX4's encoding)
        kind = self.param_types[name]
        texts = len(self.texts)
        self.send(mavlink.MAVLink_param_set_message(self.target, 1, name.encode(),
                                                    param_to_wire(value, kind), kind))
        answer, _ = self._param_value(name, f"PARAM_SET {name}")
        if not math.isclose(answer, value, rel_tol=1e-6, abs_tol=1e-6):
            said = "; ".join(t.text for t in self.texts[texts:])
            raise CommandRefused(f"{name} = {value:g} refused, it stays {answer:g}"
                                 + (f": {said}" if said else ""))
        return answer

    def upload_mission(self, items: list, mission_type: int = 0) -> None:
        """Upload MISSION_ITEM_INT ``items`` with the mission protocol (``mission_type``: 0
        the mission, MAV_MISSION_TYPE_FENCE the geofence)."""
        self.send(mavlink.MAVLink_mission_count_message(self.target, 1, len(items), mission_type))
        while True:
            msg = self.wait_for(lambda m: m.get_type() in ("MISSION_REQUEST_INT", "MISSION_ACK",
                                                           "MISSION_REQUEST"), "a mission upload")
            if msg.get_type() == "MISSION_ACK":
                if msg.type != mavlink.MAV_MISSION_ACCEPTED:
                    raise CommandRefused(f"mission upload refused (MAV_MISSION_RESULT {msg.type})")
                return
            if not 0 <= msg.seq < len(items):
                raise CommandRefused(f"the vehicle asked for mission item {msg.seq} of "
                                     f"{len(items)}")
            self.send(items[msg.seq])
