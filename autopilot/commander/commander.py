"""The commander of a ground-station-flown vehicle: arming, PX4-style flight modes, failsafes.

It implements the commander interface of ``autopilot.sitl``: ``armed``, ``setpoint(t_s,
odometry)`` once per control tick (plant time, 13-value odometry) and ``handle(msg, now_s)``
for the plant's other messages. Ground stations call its verbs (``arm``, ``takeoff``,
``set_mode``...) from the autopilot's loop with the wall-clock time; each verb returns a
``Verdict`` (a MAV_RESULT and, when refused, the reason, also queued as a STATUSTEXT).

Modes (PX4 main/sub modes, ``Mode``): POSCTL, ALTCTL and AUTO.LOITER hold the point where the
mode began (the stopping point when moving); AUTO.TAKEOFF climbs to ``MIS_TAKEOFF_ALT`` (or the
commanded height) above home, then holds (AUTO.LOITER); AUTO.LAND descends at
``MPC_LAND_SPEED``, detects touchdown (commanded point running ahead while the vehicle stops
descending, for 1 s) and disarms; AUTO.RTL flies to home at the current altitude and lands;
OFFBOARD follows SET_POSITION_TARGET_LOCAL_NED (position or velocity) and falls back to hold
when setpoints stop for ``COM_OF_LOSS_T``; AUTO.MISSION flies the uploaded items in order.

The controller gets a position reference (NED m) whose commanded point moves toward the target
with the speed limits ``MPC_XY_VEL_MAX``, ``MPC_Z_VEL_MAX_UP``/``_DN`` and acceleration
``MPC_ACC_MAX``, with its velocity as feed-forward, and a heading held (or commanded) at most
60 deg/s. Home is where the vehicle armed (the first position until then). Dynamics use the
plant's clock; link timeouts (offboard, ground-station heartbeat) use the wall clock.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from enum import Enum

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.mission import Leg, MissionStore, leg_of
from autopilot.control.layout import N_REF, R_EUL, R_POS, R_VEL
from autopilot.gcs.parameters import Parameters
from autopilot.commander.setpoint_shaper import SetpointShaper, planar_norm
from link.frames import quat_to_euler
from link.geo import Home, ned_to_geodetic

ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
DENIED = mavlink.MAV_RESULT_DENIED
TEMPORARILY_REJECTED = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
LIFTOFF_M = 0.3        # height above home at which the vehicle counts as in the air
TOUCHDOWN_S = 1.0      # how long the vehicle must stop descending while the point runs ahead
LAND_LEAD_M = 1.0      # how far below the vehicle the descent target sits
ARM_MAX_SPEED = 0.5    # arming check, m/s
LEASH_XY_M, LEASH_Z_M = 2.0, 1.2  # the commanded point never runs further ahead of the vehicle
POSITION_BITS, VELOCITY_BITS, YAW_BIT = 0x7, 0x38, 0x400


class Mode(Enum):
    """PX4 flight modes as (main mode, sub mode); ``custom_mode`` is PX4's HEARTBEAT encoding."""

    ALTCTL = (2, 0)
    POSCTL = (3, 0)
    TAKEOFF = (4, 2)
    LOITER = (4, 3)
    MISSION = (4, 4)
    RTL = (4, 5)
    LAND = (4, 6)
    OFFBOARD = (6, 0)

    @property
    def custom_mode(self) -> int:
        main, sub = self.value
        return main << 16 | sub << 24

    @classmethod
    def from_px4(cls, main: float, sub: float) -> "Mode | None":
        """The mode of DO_SET_MODE's main and sub mode (AUTO without a sub mode is LOITER)."""
        main_i = int(main) if math.isfinite(main) else -1
        sub_i = int(sub) if math.isfinite(sub) else 0
        if main_i == 4 and sub_i == 0:
            return cls.LOITER
        if main_i in (2, 6):
            sub_i = 0
        return next((m for m in cls if m.value == (main_i, sub_i)), None)


HOLD_MODES = (Mode.POSCTL, Mode.ALTCTL, Mode.LOITER)


@dataclass(frozen=True)
class Verdict:
    """A command's MAV_RESULT and, when it was refused, why."""

    result: int
    reason: str = ""


@dataclass(frozen=True)
class StatusText:
    """An event for the ground stations: MAV_SEVERITY and at most 50 characters of text."""

    severity: int
    text: str


@dataclass(frozen=True)
class MissionEvent:
    """``reached`` (MISSION_ITEM_REACHED) or ``current`` (MISSION_CURRENT) for item ``seq``."""

    kind: str
    seq: int


@dataclass(frozen=True)
class OffboardSetpoint:
    """The last SET_POSITION_TARGET_LOCAL_NED: NED position (m) and/or velocity (m/s), yaw (rad,
    NaN: keep), and when it arrived (wall clock, s)."""

    position: tuple[float, float, float] | None
    velocity: tuple[float, float, float] | None
    yaw: float
    received_s: float


def offboard_setpoint(msg, now_s: float) -> OffboardSetpoint | None:
    """The setpoint of a SET_POSITION_TARGET_LOCAL_NED in LOCAL_NED, or None if unusable."""
    if msg.coordinate_frame != mavlink.MAV_FRAME_LOCAL_NED:
        return None
    mask = msg.type_mask
    position = (msg.x, msg.y, msg.z) if not mask & POSITION_BITS else None
    velocity = (msg.vx, msg.vy, msg.vz) if not mask & VELOCITY_BITS else None
    values = (position or ()) + (velocity or ())
    if (position is None and velocity is None) or not all(map(math.isfinite, values)):
        return None
    yaw = msg.yaw if not mask & YAW_BIT and math.isfinite(msg.yaw) else math.nan
    return OffboardSetpoint(position, velocity, yaw, now_s)


class VehicleCommander:
    """Arming, modes and failsafes; turns the mode into the controller's position reference."""

    def __init__(self, params: Parameters, mission: MissionStore, origin: Home = Home()) -> None:
        self.params = params
        self.mission = mission
        self.origin = origin
        self.events: deque = deque(maxlen=256)
        self.armed = False
        self.mode = Mode.LOITER
        self.landed = True
        self.odometry: np.ndarray | None = None
        self.euler = (0.0, 0.0, 0.0)
        self.home: np.ndarray | None = None
        self.home_version = 0
        self.shaper = SetpointShaper()
        self.target = np.zeros(3)
        self.target_yaw = math.nan
        self.phase = ""            # auto-mode sub-phase: climb, go, descend, done
        self.go_z = 0.0
        self.land_xy = np.zeros(2)
        self.touchdown_since: float | None = None
        self.last_t: float | None = None
        self.offboard: OffboardSetpoint | None = None
        self.gcs_seen_s: float | None = None
        self.gcs_lost = False
        self.leg: Leg | None = None
        self.leg_seq = -1
        self.leg_reached_s: float | None = None
        self.mission_version = -1
        self.mission_finished = False
        self.mission_speed = math.nan

    # --- the commander interface of autopilot.sitl -------------------------------------------

    def setpoint(self, t_s: float, odometry: np.ndarray) -> tuple[np.ndarray, bool]:
        """(18-value reference, position control on) for this control tick (plant time ``t_s``)."""
        self.odometry = odometry
        self.euler = quat_to_euler(odometry[6:10])
        dt = 0.0 if self.last_t is None else min(max(t_s - self.last_t, 0.0), 0.05)
        self.last_t = t_s
        if self.home is None:
            self._set_home()
        if not self.armed:
            self.shaper.reset(odometry[:3], self.euler[2])
        else:
            self._fly(t_s, dt)
            if self.landed and self.home[2] - odometry[2] > LIFTOFF_M:
                self.landed = False
        ref = np.zeros(N_REF)
        ref[R_POS:R_POS + 3] = self.shaper.p
        ref[R_VEL:R_VEL + 3] = self.shaper.v
        ref[R_EUL + 2] = self.shaper.yaw
        return ref, True

    def handle(self, msg, now_s: float) -> None:
        """The plant's other messages (HIL_SENSOR, HIL_GPS): the truth in ODOMETRY is enough."""

    # --- what the ground stations see ---------------------------------------------------------

    @property
    def landed_state(self) -> int:
        """MAV_LANDED_STATE: ON_GROUND, TAKEOFF, IN_AIR or LANDING."""
        if not self.armed:
            return mavlink.MAV_LANDED_STATE_ON_GROUND
        if self.mode == Mode.TAKEOFF or self.phase == "climb" or (
                self.mode == Mode.MISSION and self.leg is not None and self.leg.kind == "takeoff"):
            return mavlink.MAV_LANDED_STATE_TAKEOFF
        if self.landed:
            return mavlink.MAV_LANDED_STATE_ON_GROUND
        if self.phase == "descend":
            return mavlink.MAV_LANDED_STATE_LANDING
        return mavlink.MAV_LANDED_STATE_IN_AIR

    @property
    def home_geodetic(self) -> tuple[float, float, float]:
        """Home as (latitude deg, longitude deg, altitude m AMSL)."""
        home = self.home if self.home is not None else np.zeros(3)
        return ned_to_geodetic(*map(float, home), self.origin)

    def arming_problem(self) -> str:
        """Why arming would be refused now ('' when the checks pass)."""
        if self.odometry is None:
            return "no position data yet"
        roll, pitch, _ = self.euler
        if math.degrees(math.acos(min(1.0, math.cos(roll) * math.cos(pitch)))) > self.params.value("COM_ARM_MAX_TILT"):
            return "vehicle not level"
        if math.hypot(*self.odometry[3:6]) > ARM_MAX_SPEED:
            return "vehicle moving"
        return ""

    # --- verbs ---------------------------------------------------------------------------------

    def arm(self, force: bool = False) -> Verdict:
        """Arm after the checks (no position data refuses even when forced); home is set here."""
        if self.armed:
            return Verdict(ACCEPTED)
        problem = self.arming_problem()
        if problem and (not force or self.odometry is None):
            return self._refuse(DENIED, f"Arming denied: {problem}")
        self.armed = True
        self.landed = True
        self.shaper.reset(self.odometry[:3], self.euler[2])
        self._set_home()
        self.target = self.shaper.p.copy()
        self.phase, self.touchdown_since = "", None
        if self.mode == Mode.MISSION:
            self.leg_seq = -1
        elif self.mode not in HOLD_MODES + (Mode.OFFBOARD,):
            self.mode = Mode.LOITER
        self._say(mavlink.MAV_SEVERITY_INFO, "Armed by external command")
        return Verdict(ACCEPTED)

    def disarm(self, force: bool = False) -> Verdict:
        """Disarm when landed (or forced: the motors stop wherever the vehicle is)."""
        if not self.armed:
            return Verdict(ACCEPTED)
        if not self.landed and not force:
            return self._refuse(DENIED, "Disarming denied: not landed")
        self._disarm("Disarmed by external command")
        return Verdict(ACCEPTED)

    def takeoff(self, height_m: float | None = None, xy: tuple[float, float] | None = None) -> Verdict:
        """Climb to ``height_m`` (default MIS_TAKEOFF_ALT) above home over ``xy`` (default here)."""
        if not self.armed:
            return self._refuse(DENIED, "Takeoff denied: disarmed")
        height = self.params.value("MIS_TAKEOFF_ALT") if height_m is None or not math.isfinite(height_m) else height_m
        if height <= 0:
            return self._refuse(DENIED, "Takeoff denied: altitude below home")
        x, y = xy if xy is not None else self.shaper.p[:2]
        self.target = np.array([x, y, self.home[2] - height])
        self.mode, self.phase = Mode.TAKEOFF, ""
        self._say(mavlink.MAV_SEVERITY_INFO, f"Takeoff to {height:.1f} m")
        return Verdict(ACCEPTED)

    def land(self, xy: tuple[float, float] | None = None) -> Verdict:
        """Land here (or fly to ``xy`` at this altitude first)."""
        if not self.armed:
            return self._refuse(DENIED, "Land denied: disarmed")
        self._start_landing(xy)
        self.mode = Mode.LAND
        return Verdict(ACCEPTED)

    def return_to_launch(self) -> Verdict:
        """Fly to home at the current altitude, then land there."""
        if not self.armed:
            return self._refuse(DENIED, "Return denied: disarmed")
        self._start_landing(tuple(self.home[:2]))
        self.mode = Mode.RTL
        return Verdict(ACCEPTED)

    def hold(self, mode: Mode = Mode.LOITER, target: np.ndarray | None = None,
             yaw: float = math.nan) -> Verdict:
        """Hold ``target`` (NED m, NaN components: where braking ends) in a hold mode."""
        stop = self.shaper.stopping_point(self.params.value("MPC_ACC_MAX"))
        self.target = stop if target is None else np.where(np.isfinite(target), target, stop)
        if not self.armed or self.landed:
            self.target = self.shaper.p.copy()
        self.target_yaw = yaw
        self.mode, self.phase = mode, ""
        return Verdict(ACCEPTED)

    def start_offboard(self, now_s: float) -> Verdict:
        """OFFBOARD, only while setpoints are streaming (the last one younger than COM_OF_LOSS_T)."""
        if self.offboard is None or now_s - self.offboard.received_s > self.params.value("COM_OF_LOSS_T"):
            return self._refuse(TEMPORARILY_REJECTED, "Offboard denied: no setpoints")
        self.mode, self.phase = Mode.OFFBOARD, ""
        return Verdict(ACCEPTED)

    def start_mission(self, first: int | None = None) -> Verdict:
        """AUTO.MISSION from item ``first`` (default the current one; from 0 after a finish)."""
        if not len(self.mission):
            return self._refuse(DENIED, "Mission denied: no mission")
        if first is not None and 0 <= first < len(self.mission):
            self.mission.current = first
        elif self.mission_finished:
            self.mission.current = 0
        self.mission_finished = False
        self.mode, self.phase, self.leg_seq, self.leg = Mode.MISSION, "", -1, None
        self.mission_speed = math.nan
        self.events.append(MissionEvent("current", self.mission.current))
        return Verdict(ACCEPTED)

    def set_mode(self, mode: Mode, now_s: float) -> Verdict:
        """DO_SET_MODE: enter ``mode`` (the auto modes with their verbs' checks)."""
        if mode == self.mode and mode != Mode.MISSION:
            return Verdict(ACCEPTED)
        if mode == Mode.TAKEOFF:
            return self.takeoff()
        if mode == Mode.LAND:
            return self.land()
        if mode == Mode.RTL:
            return self.return_to_launch()
        if mode == Mode.OFFBOARD:
            return self.start_offboard(now_s)
        if mode == Mode.MISSION:
            return self.start_mission()
        return self.hold(mode)

    def set_offboard_setpoint(self, setpoint: OffboardSetpoint) -> None:
        """Keep the latest offboard setpoint (flown in OFFBOARD)."""
        self.offboard = setpoint

    def mission_current_set(self, seq: int) -> None:
        """MISSION_SET_CURRENT moved the current item: fly it next (restarting a finished mission)."""
        self.mission_finished = False
        self.leg_seq = -1

    def set_home(self, position: np.ndarray) -> None:
        """Move home to ``position`` (NED m)."""
        self.home = np.array(position, dtype=float)
        self.home_version += 1

    def gcs_heartbeat(self, now_s: float) -> None:
        """A ground station's HEARTBEAT arrived (wall clock, s)."""
        self.gcs_seen_s = now_s

    def supervise(self, now_s: float) -> None:
        """Link failsafes on the wall clock: offboard setpoint loss, ground-station loss."""
        if (self.mode == Mode.OFFBOARD and (self.offboard is None or now_s - self.offboard.received_s
                                            > self.params.value("COM_OF_LOSS_T"))):
            self.hold()
            self._say(mavlink.MAV_SEVERITY_WARNING, "Offboard setpoints lost: holding")
        if self.gcs_seen_s is None:
            return
        lost = now_s - self.gcs_seen_s > self.params.value("COM_DL_LOSS_T")
        if lost and not self.gcs_lost:
            self.gcs_lost = True
            self._say(mavlink.MAV_SEVERITY_CRITICAL, "Connection to ground station lost")
            self._gcs_loss_action()
        elif not lost and self.gcs_lost:
            self.gcs_lost = False
            self._say(mavlink.MAV_SEVERITY_INFO, "Ground station connection regained")

    def sensors_lost(self, text: str) -> None:
        """The sensor stream fell silent (called by the autopilot loop): COM_SNS_LOSS_ACT."""
        action = int(self.params.value("COM_SNS_LOSS_ACT"))
        if not self.armed or self.landed or action == 0:
            return
        if action == 1:
            self.hold()
            self._say(mavlink.MAV_SEVERITY_WARNING, "Failsafe: sensors lost, holding")
        else:
            self.land()
            self._say(mavlink.MAV_SEVERITY_WARNING, "Failsafe: sensors lost, landing")

    # --- inside ----------------------------------------------------------------------------------

    def _gcs_loss_action(self) -> None:
        action = int(self.params.value("NAV_GCS_ACT"))
        if not self.armed or self.landed or action == 0:
            return
        if action == 1:
            self.hold()
            self._say(mavlink.MAV_SEVERITY_WARNING, "Failsafe: holding")
        elif action == 2:
            self.land()
            self._say(mavlink.MAV_SEVERITY_WARNING, "Failsafe: landing")
        else:
            self.return_to_launch()
            self._say(mavlink.MAV_SEVERITY_WARNING, "Failsafe: returning")

    def _say(self, severity: int, text: str) -> None:
        self.events.append(StatusText(severity, text[:50]))

    def _refuse(self, result: int, reason: str) -> Verdict:
        self._say(mavlink.MAV_SEVERITY_CRITICAL if result == DENIED else mavlink.MAV_SEVERITY_WARNING,
                  reason)
        return Verdict(result, reason)

    def _set_home(self) -> None:
        if self.odometry is not None:
            self.set_home(self.odometry[:3])

    def _disarm(self, text: str) -> None:
        self.armed = False
        self.landed = True
        self.phase = ""
        if self.mode not in HOLD_MODES + (Mode.MISSION, Mode.OFFBOARD):
            self.mode = Mode.LOITER
        self._say(mavlink.MAV_SEVERITY_INFO, text)

    def _start_landing(self, xy) -> None:
        self.land_xy = np.array(xy if xy is not None else self.shaper.p[:2], dtype=float)
        self.go_z = float(self.shaper.p[2])
        far = planar_norm(self.land_xy - self.shaper.p[:2]) > self._radius()
        self.phase = "go" if far and not self.landed else "descend"
        self.touchdown_since = None

    def _radius(self, leg: Leg | None = None) -> float:
        if leg is not None and math.isfinite(leg.radius_m):
            return leg.radius_m
        return self.params.value("NAV_ACC_RAD")

    def _step(self, dt: float, target=None, velocity=None, yaw=math.nan, xy_max=None,
              down_max=None) -> None:
        v = self.params.value
        self.shaper.step(target, velocity, yaw, dt, xy_max or v("MPC_XY_VEL_MAX"),
                         v("MPC_Z_VEL_MAX_UP"), down_max or v("MPC_Z_VEL_MAX_DN"), v("MPC_ACC_MAX"))
        self.shaper.leash(self.odometry[:3], LEASH_XY_M, LEASH_Z_M)

    def _fly(self, t_s: float, dt: float) -> None:
        if self.mode in HOLD_MODES:
            self._step(dt, self.target, yaw=self.target_yaw)
        elif self.mode == Mode.TAKEOFF:
            self._step(dt, self.target)
            if abs(self.odometry[2] - self.target[2]) < 0.1 and abs(self.odometry[5]) < 0.3:
                self._say(mavlink.MAV_SEVERITY_INFO, "Takeoff complete")
                self.mode, self.target_yaw = Mode.LOITER, math.nan
        elif self.mode in (Mode.LAND, Mode.RTL):
            self._land_step(t_s, dt)
        elif self.mode == Mode.OFFBOARD:
            sp = self.offboard
            if sp.position is not None:
                self._step(dt, np.array(sp.position), yaw=sp.yaw)
            else:
                self._step(dt, velocity=np.array(sp.velocity), yaw=sp.yaw)
        elif self.mode == Mode.MISSION:
            self._mission_step(t_s, dt)

    def _land_step(self, t_s: float, dt: float, xy_max=None) -> bool:
        """Approach ``land_xy`` at ``go_z``, then descend; True once touched down (disarmed)."""
        if self.phase == "go":
            target = np.array([*self.land_xy, self.go_z])
            self._step(dt, target, xy_max=xy_max)
            if planar_norm(self.land_xy - self.odometry[:2]) < self._radius():
                self.phase = "descend"
            return False
        target = np.array([*self.land_xy, self.odometry[2] + LAND_LEAD_M])
        self._step(dt, target, down_max=self.params.value("MPC_LAND_SPEED"))
        ahead = self.shaper.p[2] - self.odometry[2] > LIFTOFF_M
        if ahead and self.odometry[5] < 0.1:
            if self.touchdown_since is None:
                self.touchdown_since = t_s
            elif t_s - self.touchdown_since >= TOUCHDOWN_S:
                self._say(mavlink.MAV_SEVERITY_INFO, "Landing detected")
                self._disarm("Disarmed after landing")
                return True
        else:
            self.touchdown_since = None
        return False

    def _mission_step(self, t_s: float, dt: float) -> None:
        store = self.mission
        if store.version != self.mission_version:
            self.mission_version, self.leg_seq, self.mission_finished = store.version, -1, False
        if self.mission_finished or store.current >= len(store):
            self._step(dt, self.target, yaw=self.target_yaw)
            return
        if self.leg_seq != store.current:
            self._start_leg()
        leg = self.leg
        if leg.kind == "speed":
            if math.isfinite(leg.speed_m_s) and leg.speed_m_s > 0:
                self.mission_speed = leg.speed_m_s
            self._advance()
        elif leg.kind == "skip":
            self._advance()
        elif leg.kind in ("land", "rtl"):
            speed = self.mission_speed if math.isfinite(self.mission_speed) else None
            if self._land_step(t_s, dt, xy_max=speed):
                self.events.append(MissionEvent("reached", store.current))
                self._finish_mission()
        else:
            self._goto_step(t_s, dt, leg)

    def _start_leg(self) -> None:
        store = self.mission
        self.leg_seq = store.current
        self.leg = leg = leg_of(store.items[store.current], self.origin, self.home)
        self.leg_reached_s = None
        here = self.shaper.p
        if leg.kind in ("goto", "takeoff"):
            target = np.array(leg.target, dtype=float)
            if leg.kind == "takeoff" and not math.isfinite(target[2]):
                target[2] = self.home[2] - self.params.value("MIS_TAKEOFF_ALT")
            self.target = np.where(np.isfinite(target), target, here)
            self.target_yaw = leg.yaw
            self.phase = "climb" if self.landed else ""
        elif leg.kind == "land":
            xy = None if not math.isfinite(leg.target[0]) else leg.target[:2]
            self._start_landing(xy)
        elif leg.kind == "rtl":
            self._start_landing(tuple(self.home[:2]))

    def _goto_step(self, t_s: float, dt: float, leg: Leg) -> None:
        speed = self.mission_speed if math.isfinite(self.mission_speed) else None
        pos = self.odometry[:3]
        if self.phase == "climb":
            self._step(dt, np.array([*self.shaper.p[:2], self.target[2]]), yaw=self.target_yaw)
            if abs(pos[2] - self.target[2]) < self._radius(leg):
                self.phase = ""
            return
        self._step(dt, self.target, yaw=self.target_yaw, xy_max=speed)
        if self.leg_reached_s is None:
            if math.dist(self.target, pos) < self._radius(leg):
                self.leg_reached_s = t_s
                self.events.append(MissionEvent("reached", self.mission.current))
        elif t_s - self.leg_reached_s >= leg.hold_s:
            self._advance()

    def _advance(self) -> None:
        store = self.mission
        if store.current + 1 >= len(store):
            self._finish_mission()
            return
        store.current += 1
        self.events.append(MissionEvent("current", store.current))

    def _finish_mission(self) -> None:
        self.mission_finished = True
        self.leg = None
        if self.armed:
            self.target = self.shaper.stopping_point(self.params.value("MPC_ACC_MAX"))
        self._say(mavlink.MAV_SEVERITY_INFO, "Mission finished")
