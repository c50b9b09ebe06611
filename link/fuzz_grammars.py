"""What the fuzzer (``link.fuzz``) sends each port: hostile packets by construction.

Each grammar is a frozen dataclass with ``packet(rng, now_us) -> Packet``; ``now_us`` is the
receiver's current stamp as last seen on the link (the HIL packets are stamped around it).

* ``PlantPort`` (what an autopilot sends the plant): HIL_ACTUATOR_CONTROLS with a non-finite or
  out-of-range control, undefined flags or a stamp beyond 2^52 us (the plant must treat them as
  lost, also with the current stamp), or valid ones for a stale or off-grid stamp (past ticks,
  or between two ticks: the plant flies only an answer to its current tick); other messages.
* ``AutopilotPlantPort`` (what a plant sends the autopilot): ODOMETRY, HIL_SENSOR and HIL_GPS
  each with at least one value outside ``link.hil``'s ranges; other messages. No valid ODOMETRY
  is ever sent: the autopilot cannot tell a plausible forged state from its plant's (without
  signing), and would fly it.
* ``GroundStationPort`` (what a ground station sends the vehicle): commands, parameters, the
  mission protocol, offboard setpoints, heartbeats, timesync, FTP and any other message, each
  either addressed to another system or component (any content: must be ignored), or to this
  vehicle with content it must refuse or that cannot move a hovering vehicle: unknown command
  ids, a command that could move it only with an infinite parameter it reads (DENIED by spec),
  SET_MESSAGE_INTERVAL only with invalid intervals or for HEARTBEAT, PARAM_SET of a known
  name only with a non-finite value, uploads of hostile mission items (an upload never starts
  a mission).
* ``Intruder`` (from a port nobody trusts): the most dangerous valid packets there are (motors
  off at the current stamp, a forged odometry, a forced disarm, land, RTL, a reposition 100 m
  away, a parameter set to 0, HEARTBEAT stopped): the peer policies must drop them unread.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from link import hil
from link.fuzz import F32_MAX, Draws, Packet, hostile_bytes, hostile_float

M = mavlink
KNOWN_COMMANDS = frozenset(mavlink.enums["MAV_CMD"])
# commands that can move a hovering vehicle, and the parameters (1-7) each reads
MOVING_COMMANDS = {M.MAV_CMD_COMPONENT_ARM_DISARM: (1,), M.MAV_CMD_NAV_TAKEOFF: (4, 7),
                   M.MAV_CMD_NAV_LAND: (4,), M.MAV_CMD_DO_SET_MODE: (1, 2, 3),
                   M.MAV_CMD_MISSION_START: (1, 2), M.MAV_CMD_DO_REPOSITION: (1, 4, 7),
                   M.MAV_CMD_DO_SET_HOME: (1, 7), M.MAV_CMD_DO_SET_MISSION_CURRENT: (1,)}
SAFE_COMMANDS = (M.MAV_CMD_REQUEST_MESSAGE, M.MAV_CMD_GET_HOME_POSITION,
                 M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES)
# message types a ground station link handles in its own way (never drawn as "other")
HANDLED_PREFIXES = ("COMMAND_", "PARAM_", "MISSION_", "SET_", "HIL_", "ODOMETRY", "MANUAL_CONTROL",
                    "RC_CHANNELS_OVERRIDE")
GROUND_STATION_WEIGHTS = (20, 10, 10, 5, 0.2, 25, 6, 3, 3, 3, 10)  # of the kinds in packet()
OTHER_MESSAGES = tuple(cls for _, cls in sorted(mavlink.mavlink_map.items())
                       if not cls.msgname.startswith(HANDLED_PREFIXES))


COVARIANCES = ((math.nan,) + (0.0,) * 20, (math.nan,) * 21, (math.inf,) * 21, (-1.0,) * 21,
               (F32_MAX,) * 21)  # unknown (the spec), and others: the covariances are not read


def other_message(rng: Draws) -> Packet:
    """Any message no port of this project acts on, every field hostile."""
    return Packet(OTHER_MESSAGES[(rng.integers(len(OTHER_MESSAGES)))], {})


def beyond(rng: Draws, limit: float) -> float:
    """A float32 value past +-``limit`` (log-uniform up to the float32 maximum), or non-finite."""
    if rng.random() < 0.3:
        return (math.nan, math.inf, -math.inf)[(rng.integers(3))]
    magnitude = math.exp(rng.uniform(math.log(limit * 1.001), math.log(F32_MAX)))
    return magnitude if rng.random() < 0.5 else -magnitude


def stamp(rng: Draws, now_us: int) -> int:
    """The current stamp most of the time (what a check must catch), else a random one."""
    return now_us if rng.random() < 0.6 else (rng.integers(0, hil.MAX_TIME_USEC))


def huge_stamp(rng: Draws) -> int:
    """A stamp at or beyond 2^52 us."""
    return hil.MAX_TIME_USEC + (rng.integers(0, 2 ** 62)) * 3


def unit_quaternion(rng: Draws) -> list[float]:
    """A random rotation as a unit quaternion (w, x, y, z)."""
    q = rng.normal(size=4)
    norm = math.sqrt(sum(v * v for v in q)) or 1.0
    return [v / norm for v in q]


@dataclass(frozen=True)
class PlantPort:
    """Hostile answers for the plant (``tick_us``: its control period)."""

    tick_us: int = 2000

    def packet(self, rng: Draws, now_us: int) -> Packet:
        """One packet the plant must not fly (see the module docstring)."""
        if rng.random() < 0.1:
            return other_message(rng)
        controls = [float(v) for v in rng.uniform(0.0, 1.0, 4)] + [0.0] * 12
        values = {"time_usec": stamp(rng, now_us), "flags": (rng.integers(2)),
                  "controls": controls, "mode": (rng.integers(256))}
        variant = (rng.integers(7))
        if variant == 5 and now_us >= self.tick_us:  # valid, for a past tick
            values["time_usec"] = max(0, now_us - self.tick_us * (rng.integers(1, 1000)))
            return Packet(M.MAVLink_hil_actuator_controls_message, values)
        if variant == 6:  # valid, between two ticks
            values["time_usec"] = now_us + 1 + (rng.integers(self.tick_us - 1))
            return Packet(M.MAVLink_hil_actuator_controls_message, values)
        if variant in (0, 5):
            controls[(rng.integers(4))] = (math.nan, math.inf, -math.inf)[(rng.integers(3))]
        elif variant == 1:
            controls[(rng.integers(4))] = beyond(rng, hil.MOTOR_COMMAND_LIMIT)
        elif variant == 2:
            controls[(rng.integers(4, 16))] = beyond(rng, hil.CONTROL_LIMIT)
        elif variant == 3:
            values["flags"] = (rng.integers(2, 2 ** 63)) * 2 + (rng.integers(2))
        else:
            values["time_usec"] = huge_stamp(rng)
        return Packet(M.MAVLink_hil_actuator_controls_message, values)


@dataclass(frozen=True)
class AutopilotPlantPort:
    """Hostile plant data for the autopilot: every HIL message invalid somewhere."""

    def packet(self, rng: Draws, now_us: int) -> Packet:
        """One packet the autopilot must not use (see the module docstring)."""
        r = rng.random()
        if r < 0.5:
            return self._odometry(rng, now_us)
        if r < 0.7:
            return self._sensor(rng, now_us)
        if r < 0.9:
            return self._gps(rng, now_us)
        return other_message(rng)

    @staticmethod
    def _odometry(rng: Draws, now_us: int) -> Packet:
        state = [float(v) for v in rng.normal(0.0, 3.0, 13)]
        state[6:10] = unit_quaternion(rng)
        values = {"time_usec": stamp(rng, now_us), "frame_id": hil.LOCAL_NED,
                  "child_frame_id": hil.LOCAL_NED, "estimator_type": (rng.integers(9)),
                  "quality": rng.integers(-1, 101),
                  "pose_covariance": COVARIANCES[rng.integers(len(COVARIANCES))],
                  "velocity_covariance": COVARIANCES[rng.integers(len(COVARIANCES))]}
        variant = (rng.integers(6))
        if variant == 0:
            state[(rng.integers(13))] = (math.nan, math.inf, -math.inf)[(rng.integers(3))]
        elif variant == 1:
            j = int(rng.choice([0, 1, 2, 3, 4, 5, 10, 11, 12]))
            state[j] = beyond(rng, hil.POSITION_LIMIT_M)
        elif variant == 2:
            scale = (0.0, rng.uniform(0.0, 0.98), rng.uniform(1.02, 3.0))[(rng.integers(3))]
            state[6:10] = [v * scale for v in state[6:10]]
        elif variant == 3:
            key = ("frame_id", "child_frame_id")[(rng.integers(2))]
            values[key] = int(rng.choice([v for v in range(256) if v != hil.LOCAL_NED]))
        elif variant == 4:
            if rng.random() < 0.5:
                values["estimator_type"] = (rng.integers(hil.ESTIMATOR_TYPES, 256))
            else:
                values["quality"] = int(rng.choice([-128, -2, 101, 127]))
        else:
            values["time_usec"] = huge_stamp(rng)
        names = ("x", "y", "z", "vx", "vy", "vz")
        values.update({name: state[i] for i, name in enumerate(names)})
        values.update(q=state[6:10], rollspeed=state[10], pitchspeed=state[11], yawspeed=state[12])
        return Packet(M.MAVLink_odometry_message, values)

    @staticmethod
    def _sensor(rng: Draws, now_us: int) -> Packet:
        low, high = hil.SENSOR_LOW, hil.SENSOR_HIGH
        readings = rng.uniform(low, high)
        fields = (rng.integers(0, 0x2000)) | ((rng.integers(2)) << 31)
        variant, j = (rng.integers(4)), (rng.integers(13))
        if variant == 0:
            readings[j] = (math.nan, math.inf, -math.inf)[(rng.integers(3))]
        elif variant == 1:
            readings[j] = beyond(rng, max(abs(low[j]), abs(high[j])))
        elif variant == 2:
            fields |= 1 << (rng.integers(13, 31))
        names = ("xacc", "yacc", "zacc", "xgyro", "ygyro", "zgyro", "xmag", "ymag", "zmag",
                 "abs_pressure", "diff_pressure", "pressure_alt", "temperature")
        values = {name: readings[i] for i, name in enumerate(names)}
        values.update(time_usec=stamp(rng, now_us) if variant < 3 else huge_stamp(rng),
                      fields_updated=fields)
        return Packet(M.MAVLink_hil_sensor_message, values)

    @staticmethod
    def _gps(rng: Draws, now_us: int) -> Packet:
        values = {"time_usec": stamp(rng, now_us), "fix_type": (rng.integers(9)),
                  "lat": (rng.integers(-900_000_000, 900_000_001)),
                  "lon": (rng.integers(-1_800_000_000, 1_800_000_001)),
                  "cog": (rng.integers(36000)), "yaw": (rng.integers(36001))}
        variant = (rng.integers(6))
        sign = 1 if rng.random() < 0.5 else -1
        if variant == 0:
            values["lat"] = sign * (rng.integers(900_000_001, 2 ** 31 - 1))
        elif variant == 1:
            values["lon"] = sign * (rng.integers(1_800_000_001, 2 ** 31 - 1))
        elif variant == 2:
            values["fix_type"] = (rng.integers(M.GPS_FIX_TYPE_ENUM_END, 256))
        elif variant == 3:
            values["cog"] = (rng.integers(36000, 65535))
        elif variant == 4:
            values["yaw"] = (rng.integers(36001, 65536))
        else:
            values["time_usec"] = huge_stamp(rng)
        return Packet(M.MAVLink_hil_gps_message, values)


@dataclass(frozen=True)
class GroundStationPort:
    """Hostile ground-station traffic for a vehicle (``system_id``, ``component_id``) with
    parameters named ``param_names``."""

    system_id: int = 1
    component_id: int = 1
    param_names: tuple[str, ...] = ()

    def packet(self, rng: Draws, now_us: int) -> Packet:
        """One packet the vehicle must refuse, ignore or survive without moving."""
        r = rng.random()
        right = r < 0.8
        target = self._target(rng, right)
        if not right and rng.random() < 0.5:  # addressed elsewhere: anything, however dangerous
            packet = Intruder("gcs", self.param_names).packet(rng, now_us)
            if "target_system" in packet.values:
                return Packet(packet.cls, {**packet.values, **target})
        kinds = ("command_long", "command_int", "param_set", "param_read", "param_list",
                 "mission", "setpoint", "heartbeat", "timesync", "ftp", "other")
        kind = rng.choice(kinds, p=GROUND_STATION_WEIGHTS)
        if kind in ("command_long", "command_int"):
            return self._command(rng, target, kind == "command_int")
        if kind == "param_set":
            return self._param_set(rng, target)
        if kind == "param_read":
            index = int(rng.choice([-1, -2, 0, 1, 32767, -32768, (rng.integers(-32768, 32768))]))
            return Packet(M.MAVLink_param_request_read_message, {**target, "param_index": index})
        if kind == "param_list":
            return Packet(M.MAVLink_param_request_list_message, target)
        if kind == "mission":
            return self._mission(rng, target)
        if kind == "setpoint":
            cls = (M.MAVLink_set_position_target_local_ned_message,
                   M.MAVLink_set_position_target_global_int_message)[(rng.integers(2))]
            return Packet(cls, target)
        if kind == "heartbeat":
            return Packet(M.MAVLink_heartbeat_message, {})
        if kind == "timesync":
            return Packet(M.MAVLink_timesync_message, {"tc1": int(rng.choice([0, 0, -1, 2 ** 63 - 1]))})
        if kind == "ftp":
            return Packet(M.MAVLink_file_transfer_protocol_message,
                          {"target_system": target["target_system"],
                           "target_component": target["target_component"]})
        return other_message(rng)

    def _target(self, rng: Draws, right: bool) -> dict:
        if right:
            ids = ((self.system_id, self.component_id), (0, 0), (self.system_id, 0),
                   (0, self.component_id))[int(rng.choice(4, p=[0.7, 0.1, 0.1, 0.1]))]
        else:
            ids = (self.system_id, self.component_id)
            while ids[0] in (0, self.system_id) and ids[1] in (0, self.component_id):
                ids = ((rng.integers(256)), (rng.integers(256)))
        return {"target_system": ids[0], "target_component": ids[1]}

    @staticmethod
    def _command(rng: Draws, target: dict, as_int: bool) -> Packet:
        params = [hostile_float(rng) for _ in range(7)]
        r = rng.random()
        if r < 0.3:
            command = (rng.integers(65536))
            while command in KNOWN_COMMANDS:
                command = (rng.integers(65536))
        elif r < 0.7:
            command = int(rng.choice(list(MOVING_COMMANDS)))
            reads = MOVING_COMMANDS[command]
            params[reads[(rng.integers(len(reads)))] - 1] = math.inf if rng.random() < 0.5 else -math.inf
        elif r < 0.85:
            command = int(rng.choice(SAFE_COMMANDS))
        else:
            command = M.MAV_CMD_SET_MESSAGE_INTERVAL
            if rng.random() < 0.5:
                params[0] = float(M.MAVLINK_MSG_ID_HEARTBEAT)
                params[1] = float(rng.choice([-1.0, -2.0, 1.0, 2e6, 5e5, math.nan, math.inf]))
            else:
                params[1] = float(rng.choice([math.nan, math.inf, -math.inf, -2.0, -0.5, -1e30]))
        values = {**target, "command": command}
        if as_int:
            values.update(param1=params[0], param2=params[1], param3=params[2],
                          param4=params[3], z=params[6])
        else:
            values.update({f"param{i + 1}": params[i] for i in range(7)})
        return Packet(M.MAVLink_command_int_message if as_int else M.MAVLink_command_long_message,
                      values)

    def _param_set(self, rng: Draws, target: dict) -> Packet:
        r = rng.random()
        values = dict(target)
        if r < 0.5 or not self.param_names:
            name = hostile_bytes(rng, 16)
            while name.rstrip(b"\x00").decode("latin-1") in self.param_names:
                name = hostile_bytes(rng, 16)
            values["param_id"] = name
        else:
            name = self.param_names[(rng.integers(len(self.param_names)))]
            if r > 0.8:  # a near miss: case, a character less, or one more
                name = (name.lower(), name[:-1], (name + "X")[:16])[(rng.integers(3))]
            values.update(param_id=name.encode(), param_type=M.MAV_PARAM_TYPE_REAL32,
                          param_value=(math.nan, math.inf, -math.inf)[(rng.integers(3))])
        return Packet(M.MAVLink_param_set_message, values)

    @staticmethod
    def _mission(rng: Draws, target: dict) -> Packet:
        kinds = (M.MAVLink_mission_count_message, M.MAVLink_mission_item_int_message,
                 M.MAVLink_mission_item_message, M.MAVLink_mission_request_list_message,
                 M.MAVLink_mission_request_int_message, M.MAVLink_mission_request_message,
                 M.MAVLink_mission_clear_all_message, M.MAVLink_mission_set_current_message,
                 M.MAVLink_mission_ack_message)
        cls = rng.choice(kinds, p=(0.2, 0.3, 0.1, 0.05, 0.1, 0.05, 0.05, 0.1, 0.05))
        values = dict(target)
        if rng.random() < 0.5:
            values["mission_type"] = int(rng.choice([0, 0, 1, 2, 255]))
        if cls is M.MAVLink_mission_count_message:
            values["count"] = int(rng.choice([0, 1, 2, 999, 1000, 1001, 65535, (rng.integers(65536))]))
        elif cls in (M.MAVLink_mission_item_int_message, M.MAVLink_mission_item_message):
            values["seq"] = int(rng.choice([0, 1, 2, 65535, (rng.integers(65536))]))
            values["x"] = math.nan if cls is M.MAVLink_mission_item_message else int(
                rng.choice([2 ** 31 - 1, -2 ** 31, 900_000_001, 0]))
        return Packet(cls, values)


@dataclass(frozen=True)
class Intruder:
    """The most dangerous valid packets for ``port`` ('plant', 'autopilot' or 'gcs'), meant to
    be sent from an untrusted port (or, for 'gcs', to another system id)."""

    port: str
    param_names: tuple[str, ...] = ()
    system_id: int = 1

    def packet(self, rng: Draws, now_us: int) -> Packet:
        """One packet that would take the vehicle if it were read."""
        if self.port == "plant":
            motors = [float(rng.choice([0.0, 1.0]))] * 4 + [0.0] * 12
            return Packet(M.MAVLink_hil_actuator_controls_message,
                          {"time_usec": now_us, "flags": hil.LOCKSTEP_FLAG, "controls": motors,
                           "mode": M.MAV_MODE_FLAG_SAFETY_ARMED})
        if self.port == "autopilot":  # 5 m east of anywhere the vehicle is, at the current tick
            return Packet(M.MAVLink_odometry_message,
                          {"time_usec": now_us, "x": 0.0, "y": 5.0, "z": -2.0, "q": [1.0, 0, 0, 0],
                           "vx": 0.0, "vy": 0.0, "vz": 0.0, "rollspeed": 0.0, "pitchspeed": 0.0,
                           "yawspeed": 0.0, "pose_covariance": [math.nan] + [0.0] * 20,
                           "velocity_covariance": [math.nan] + [0.0] * 20,
                           "frame_id": hil.LOCAL_NED, "child_frame_id": hil.LOCAL_NED,
                           "reset_counter": 0, "estimator_type": 1, "quality": 100})
        target = {"target_system": self.system_id, "target_component": 1}
        nan = math.nan
        commands = ((M.MAV_CMD_COMPONENT_ARM_DISARM, 0.0, 21196.0, nan, nan, nan, nan, nan),
                    (M.MAV_CMD_NAV_LAND, 0, 0, 0, nan, nan, nan, nan),
                    (M.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 0, 0, 0, 0, 0, 0),
                    (M.MAV_CMD_DO_REPOSITION, -1, 1, 0, nan, 47.3986, 8.5456, 500.0),
                    (M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, -1, 0, 0, 0, 0, 0))
        if self.param_names and rng.random() < 0.2:
            name = self.param_names[(rng.integers(len(self.param_names)))]
            return Packet(M.MAVLink_param_set_message,
                          {**target, "param_id": name.encode(), "param_value": 0.0,
                           "param_type": M.MAV_PARAM_TYPE_REAL32})
        c = commands[(rng.integers(len(commands)))]
        return Packet(M.MAVLink_command_long_message,
                      {**target, "command": c[0], "confirmation": 0,
                       **{f"param{i}": c[i] for i in range(1, 8)}})
