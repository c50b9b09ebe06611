"""The vehicle's face to ground stations: PX4-style links that stream telemetry and serve the
command, parameter and mission protocols.

Like PX4 SITL, the vehicle sends to the clients: each link is its own UDP endpoint bound to an
ephemeral local port and sending to a ground station's port (GCS 14550 + instance, API/offboard
14540 + instance); clients answer to that source port. ``GroundStations`` is the object the
autopilot loop polls (``poll(now_s, odometry)``, wall clock): it reads every link, runs what
arrived against the commander, the parameters and the mission, forwards the commander's
events (STATUSTEXT, MISSION_ITEM_REACHED, MISSION_CURRENT) to every link and sends what is due.
A refused PARAM_SET is answered, as PX4 does, with the unchanged PARAM_VALUE, and a WARNING
STATUSTEXT says why (``Parameters.refusal``).
"""

from __future__ import annotations

import contextlib
import math
import struct
import sys
import time
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.gcs import telemetry
from autopilot.commander.commander import VehicleCommander
from autopilot.commander.events import MissionEvent, StatusText, Verdict, offboard_setpoint
from autopilot.commander.sticks import Sticks
from autopilot.gcs.command_checks import invalid_parameter
from autopilot.gcs.commands import READ_ONLY, Command, execute
from autopilot.gcs.mission_protocol import MissionTransfer
from autopilot.gcs.parameters import Parameters
from autopilot.gcs.telemetry import VehicleView
from link.mavlink import UdpEndpoint
from link.param_encoding import param_from_wire, param_to_wire
from link.signing import setup_signing_reply

M = mavlink
GCS_RATES_HZ = MappingProxyType({M.MAVLINK_MSG_ID_HEARTBEAT: 1.0, M.MAVLINK_MSG_ID_SYS_STATUS: 2.0,
                M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 2.0, M.MAVLINK_MSG_ID_ATTITUDE: 20.0,
                M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 10.0, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 10.0,
                M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0, M.MAVLINK_MSG_ID_GPS_RAW_INT: 2.0,
                M.MAVLINK_MSG_ID_VFR_HUD: 4.0, M.MAVLINK_MSG_ID_HOME_POSITION: 1.0,
                M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0, M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: 1.0,
                M.MAVLINK_MSG_ID_SCALED_PRESSURE: 1.0, M.MAVLINK_MSG_ID_HIGHRES_IMU: 2.0,
                M.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0})
API_RATES_HZ = MappingProxyType({**GCS_RATES_HZ, M.MAVLINK_MSG_ID_ATTITUDE: 30.0,
                M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 30.0, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 30.0,
                M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 30.0, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5.0})
SENSOR_STALE_S = 0.5
DATAGRAMS_PER_PASS, MESSAGES_PER_PASS = 32, 64  # per link and pass of the autopilot loop (<= 5 ms)
PARAMS_PER_PASS = 8  # PARAM_VALUEs of a PARAM_REQUEST_LIST sent per pass (about 1600/s)
COMPONENT_ID = 1
FTP_ACK, FTP_NAK, FTP_OPEN_READ_ONLY, FTP_TERMINATE, FTP_RESET = 128, 129, 4, 1, 2
FTP_ERR_UNKNOWN_COMMAND, FTP_ERR_FILE_NOT_FOUND = 7, 10
# a refused PARAM_SET changes nothing on the vehicle: a warning, not a failure of the vehicle
PARAM_REFUSED_SEVERITY = M.MAV_SEVERITY_WARNING


def ftp_refusal(msg):
    """The answer to a MAVLink FTP request: this vehicle has no files.

    Opening a file is refused with FileNotFound, other requests with UnknownCommand, ending a
    session is acknowledged, so a client (MAVProxy fetching ``@PARAM/param.pck``) falls back
    to the parameter protocol at once instead of timing out.
    """
    seq, session, opcode = struct.unpack_from("<HBB", bytes(msg.payload[:4]))
    if opcode in (FTP_TERMINATE, FTP_RESET):
        reply, data = FTP_ACK, b""
    else:
        reply = FTP_NAK
        data = bytes([FTP_ERR_FILE_NOT_FOUND if opcode == FTP_OPEN_READ_ONLY else FTP_ERR_UNKNOWN_COMMAND])
    payload = struct.pack("<HBBBBBBI", (seq + 1) & 0xFFFF, session, reply, len(data), opcode, 0, 0, 0) + data
    return M.MAVLink_file_transfer_protocol_message(0, msg.get_srcSystem(), msg.get_srcComponent(),
                                                    list(payload.ljust(251, b"\0")))


@dataclass(frozen=True)
class LinkConfig:
    """One ground-station link: its name, where it sends (host, port; None: to the first
    client that speaks to it) and its stream rates (Hz)."""

    name: str
    peer: tuple[str, int] | None
    rates_hz: dict


class GroundStationLink:
    """One ground station's UDP endpoint, its telemetry schedule and its mission transfer."""

    def __init__(self, config: LinkConfig, endpoint: UdpEndpoint, transfer: MissionTransfer,
                 now_s: float) -> None:
        self.config = config
        self.endpoint = endpoint
        self.transfer = transfer
        self.interval_s = {mid: 1.0 / hz for mid, hz in config.rates_hz.items()}
        self.foreign_reported = False
        self.param_cursor: int | None = None  # the next PARAM_VALUE of a PARAM_REQUEST_LIST
        # staggered first sends so the streams do not all fall due together
        self.next_s = {mid: now_s + 0.001 * i for i, mid in enumerate(self.interval_s)}

    def can_send(self, msg_id: int) -> bool:
        """True when this link can build message ``msg_id`` on request."""
        return msg_id in telemetry.BUILDERS

    def set_interval(self, msg_id: int, interval_us: float) -> int:
        """SET_MESSAGE_INTERVAL, as the MAVLink spec reads it: -1 stops the stream, 0 restores
        its default, a positive finite value is the interval in us (at most 200 Hz); the
        MAV_RESULT. A message this vehicle does not stream is UNSUPPORTED; any other interval
        (NaN, infinite, below -1 or between -1 and 0) is DENIED, and so is stopping or
        re-timing HEARTBEAT, which a ground station needs to know the vehicle is there (only
        0, its default 1 Hz, is accepted)."""
        if msg_id not in telemetry.BUILDERS:
            return M.MAV_RESULT_UNSUPPORTED
        valid = interval_us in (-1.0, 0.0) or (math.isfinite(interval_us) and interval_us > 0)
        if not valid or (msg_id == M.MAVLINK_MSG_ID_HEARTBEAT and interval_us != 0.0):
            return M.MAV_RESULT_DENIED
        if interval_us < 0:
            self.interval_s.pop(msg_id, None)
        elif interval_us == 0:
            hz = self.config.rates_hz.get(msg_id)
            if hz is None:
                self.interval_s.pop(msg_id, None)
            else:
                self.interval_s[msg_id] = 1.0 / hz
        else:
            self.interval_s[msg_id] = max(interval_us * 1e-6, 0.005)
        self.next_s.setdefault(msg_id, 0.0)
        return M.MAV_RESULT_ACCEPTED

    def due(self, now_s: float) -> list[int]:
        """Ids of the streams whose time has come (their next time is moved on); none while
        the link has no client to send to."""
        if self.endpoint.peer is None:
            return []
        out = []
        for mid, interval in self.interval_s.items():
            if now_s >= self.next_s.get(mid, 0.0):
                out.append(mid)
                self.next_s[mid] = max(self.next_s.get(mid, 0.0) + interval, now_s)
        return out

    def send(self, msg) -> None:
        self.endpoint.send(msg)


class GroundStations:
    """Every ground-station link of one vehicle, polled from the autopilot loop.

    ``host`` (optional) is the autopilot process: its flight controller's motor commands give
    VFR_HUD's throttle, its latest sensor readings GPS_RAW_INT, SCALED_PRESSURE and
    HIGHRES_IMU, its filter's status ESTIMATOR_STATUS and, with its failures, the health bits.
    """

    def __init__(self, links: list[tuple[LinkConfig, UdpEndpoint]], commander: VehicleCommander,
                 params: Parameters, system_id: int = 1, host=None) -> None:
        now = time.monotonic()
        self.commander = commander
        self.params = params
        self.system_id = system_id
        self.host = host
        self.links = [GroundStationLink(cfg, ep, MissionTransfer(
                          commander.mission_store, commander.set_mission_current,
                          commander.fence), now)
                      for cfg, ep in links]
        self.odometry: np.ndarray | None = None
        self.odometry_s = -1e9
        self.home_version = 0
        self.announced = (commander.armed, commander.mode)
        self.view: VehicleView | None = None
        self.failed_streams: set[int] = set()  # said once on stderr

    def close(self) -> None:
        for link in self.links:
            link.endpoint.close()

    @property
    def sockets(self) -> list:
        """The links' sockets: a datagram on one wakes the autopilot loop (``autopilot.sitl``)."""
        return [link.endpoint.sock for link in self.links]

    # --- the ground-station hook of autopilot.sitl --------------------------------------------

    def poll(self, now_s: float, odometry: np.ndarray | None) -> None:
        """Serve what arrived, forward the commander's events, send the streams that are due.
        The answers to one request go in one datagram, and so does the rest of a pass to a
        link (``UdpEndpoint.batched``): a client reads the first answers while the next are
        built."""
        if odometry is not None and odometry is not self.odometry:
            self.odometry, self.odometry_s = odometry, now_s
        self.view = None
        for link in self.links:
            # a bounded share per pass: a flood waits in the socket (the kernel drops the
            # excess) while the streams that are due, HEARTBEAT first, still go out
            for msg in link.endpoint.receive(0.0, max_datagrams=DATAGRAMS_PER_PASS)[:MESSAGES_PER_PASS]:
                try:
                    with link.endpoint.batched():
                        self._dispatch(link, msg, now_s)
                except Exception as exc:  # a malformed request must not take the vehicle down
                    print(f"autopilot: {link.config.name} link: {msg.get_type()} failed: {exc!r}",
                          file=sys.stderr, flush=True)
        with contextlib.ExitStack() as stack:
            for link in self.links:
                stack.enter_context(link.endpoint.batched())
            self._send_due(now_s)

    def _send_due(self, now_s: float) -> None:
        """What a pass sends unasked: mission and parameter transfers under way, the
        commander's events, a changed mode or home, the streams that are due."""
        for link in self.links:
            if link.endpoint.first_foreign is not None and not link.foreign_reported:
                host, port = link.endpoint.first_foreign
                peer_host, peer_port = link.endpoint.peer
                print(f"autopilot: {link.config.name} link ignores udp:{host}:{port}: it serves "
                      f"udp:{peer_host}:{peer_port} alone", file=sys.stderr, flush=True)
                link.foreign_reported = True
            for reply in link.transfer.poll(now_s):
                link.send(reply)
            if link.param_cursor is not None:
                stop = min(link.param_cursor + PARAMS_PER_PASS, len(self.params))
                for spec in self.params.specs[link.param_cursor:stop]:
                    link.send(self._param_value(spec.name))
                link.param_cursor = stop if stop < len(self.params) else None
        self._forward_events()
        state = (self.commander.armed, self.commander.mode)
        if state != self.announced:  # a mode or arming change is told at once, not within 1 s
            self.announced = state
            self._broadcast_built(M.MAVLINK_MSG_ID_HEARTBEAT, now_s)
        if self.commander.home_version != self.home_version and self.commander.home_ned is not None:
            self.home_version = self.commander.home_version
            self._broadcast_built(M.MAVLINK_MSG_ID_HOME_POSITION, now_s)
        for link in self.links:
            for msg_id in link.due(now_s):
                try:
                    msg = telemetry.build(msg_id, self._view(now_s))
                    if msg is not None:
                        link.send(msg)
                except Exception as exc:  # a stream that cannot be built must not end the vehicle
                    if msg_id not in self.failed_streams:
                        self.failed_streams.add(msg_id)
                        print(f"autopilot: {link.config.name} link: message {msg_id} not sent: "
                              f"{exc!r}", file=sys.stderr, flush=True)

    def notify(self, text: str) -> None:
        """A failsafe event of the autopilot loop (e.g. the sensor stream lost): STATUSTEXT."""
        self._broadcast(M.MAVLink_statustext_message(M.MAV_SEVERITY_CRITICAL, text[:50].encode(), 0, 0))

    # --- inside ----------------------------------------------------------------------------------

    def _view(self, now_s: float) -> VehicleView:
        if self.view is None:
            s = self.commander.status()
            fresh = now_s - self.odometry_s < SENSOR_STALE_S
            throttle = 0.0
            host = self.host
            if s.armed and host is not None:
                throttle = float(np.mean(host.controller.command[0]))
            sensing = {} if host is None else host.sensing_view(s.plant_time_s)
            self.view = VehicleView(
                time_boot_ms=int(s.plant_time_s * 1000), odometry=s.odometry,
                euler=s.euler, armed=s.armed, mode=s.mode, landed_state=s.landed_state,
                critical=s.gcs_lost or not fresh, sensors_ok=fresh,
                prearm_ok=s.armed or not s.arming_problem, home_ned=s.home_ned, throttle=throttle,
                mission_seq=s.mission_seq, mission_total=s.mission_total,
                mission_state=s.mission_state, origin=s.origin,
                uid=0x5154_0000_0000 + self.system_id, battery=s.battery,
                battery_level=s.battery_level, geofence=s.geofence, **sensing)
        return self.view

    def _broadcast(self, msg) -> None:
        for link in self.links:
            link.send(msg)

    def _broadcast_built(self, msg_id: int, now_s: float) -> None:
        msg = telemetry.build(msg_id, self._view(now_s))
        if msg is not None:
            self._broadcast(msg)

    def _broadcast_text(self, event: StatusText) -> None:
        self._broadcast(M.MAVLink_statustext_message(event.severity, event.text.encode(), 0, 0))

    def _forward_events(self) -> None:
        for event in self.commander.drain_events():
            if isinstance(event, StatusText):
                self._broadcast_text(event)
            elif isinstance(event, MissionEvent) and event.kind == "reached":
                self._broadcast(M.MAVLink_mission_item_reached_message(event.seq))
            elif isinstance(event, MissionEvent):
                self._broadcast(M.MAVLink_mission_current_message(
                    event.seq, len(self.commander.mission_store), M.MISSION_STATE_ACTIVE, 0))
            self.view = None

    def _for_me(self, msg) -> bool:
        system = getattr(msg, "target_system", 0)
        component = getattr(msg, "target_component", 0)
        return system in (0, self.system_id) and component in (0, COMPONENT_ID)

    def _dispatch(self, link: GroundStationLink, msg, now_s: float) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if msg.type == M.MAV_TYPE_GCS:
                self.commander.gcs_heartbeat(now_s)
            return
        if kind == "TIMESYNC":
            if msg.tc1 == 0:
                link.send(M.MAVLink_timesync_message(time.monotonic_ns(), msg.ts1))
            return
        if not self._for_me(msg):
            return
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._command(link, msg, now_s)
            if msg.command in READ_ONLY:
                return
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            setpoint = offboard_setpoint(msg, now_s)
            if setpoint is not None:
                self.commander.set_offboard_setpoint(setpoint)
        elif kind == "MANUAL_CONTROL":  # out-of-range sticks or another vehicle's: dropped
            sticks = Sticks.of(msg.x, msg.y, msg.z, msg.r)
            if sticks is not None and msg.target in (0, self.system_id):
                self.commander.manual_control(sticks, now_s)
        elif kind.startswith("PARAM_"):
            self._parameter(link, msg)
        elif kind == "FILE_TRANSFER_PROTOCOL":
            link.send(ftp_refusal(msg))
        elif kind == "SETUP_SIGNING":  # link.signing decides (and never tells the key)
            link.send(setup_signing_reply(link.endpoint.signing, msg, self.commander.armed))
        elif kind.startswith("MISSION_"):
            for reply in link.transfer.handle(msg, now_s):
                link.send(reply)
        self.view = None

    def _command(self, link: GroundStationLink, msg, now_s: float) -> None:
        cmd = Command.from_message(msg)
        problem = invalid_parameter(cmd)
        if problem:
            verdict, followups = Verdict(M.MAV_RESULT_DENIED, f"Command {cmd.command}: {problem}"), []
            self._broadcast_text(StatusText.refusal(verdict))
        else:
            try:
                verdict, followups = execute(cmd, self.commander, link, now_s)
            except Exception as exc:  # answered FAILED rather than never
                print(f"autopilot: command {msg.command} failed: {exc!r}", file=sys.stderr, flush=True)
                verdict, followups = Verdict(M.MAV_RESULT_FAILED), []
        link.send(M.MAVLink_command_ack_message(msg.command, verdict.result, 0, 0,
                                                msg.get_srcSystem(), msg.get_srcComponent()))
        self._forward_events()
        for msg_id in followups:
            built = telemetry.build(msg_id, self._view(now_s))
            if built is not None:
                link.send(built)

    def _param_value(self, name: str):
        i = self.params.index[name]
        spec = self.params.specs[i]
        return M.MAVLink_param_value_message(
            name.encode(), param_to_wire(self.params.values[i], spec.param_type), spec.param_type,
            len(self.params), i)

    def _parameter(self, link: GroundStationLink, msg) -> None:
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_LIST":
            link.param_cursor = 0  # streamed by poll; a repeated request restarts, never queues
        elif kind == "PARAM_REQUEST_READ":
            # the spec: index -1 names the parameter by its id; any other index is the index
            if 0 <= msg.param_index < len(self.params):
                link.send(self._param_value(self.params.specs[msg.param_index].name))
            elif msg.param_index == -1 and self.params.spec(msg.param_id) is not None:
                link.send(self._param_value(msg.param_id))
        elif kind == "PARAM_SET":
            spec = self.params.spec(msg.param_id)
            if spec is None:  # no PARAM_VALUE: there is no such value; PX4 says why, so do we
                link.send(M.MAVLink_statustext_message(  # ascii(): quoted, non-ASCII escaped
                    PARAM_REFUSED_SEVERITY, f"unknown parameter {ascii(msg.param_id)}"[:50].encode(), 0, 0))
                return
            value = param_from_wire(msg.param_value, msg.param_type)
            reason = self.params.refusal(spec.name, value)
            if reason:  # told before the unchanged PARAM_VALUE, so a client has it on its answer
                self._broadcast_text(StatusText.of(PARAM_REFUSED_SEVERITY, reason))
            changed = self.params.set(spec.name, value)
            for name in dict.fromkeys([spec.name] + changed):
                self._broadcast(self._param_value(name))
