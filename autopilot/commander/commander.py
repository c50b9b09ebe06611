"""The commander of a ground-station-flown vehicle: one facade composing arming, the
navigator, the land detector and the failsafes.

It implements the commander interface of ``autopilot.sitl``: ``armed``, ``setpoint(t_s,
odometry)`` once per control tick (plant time, 13-value odometry), ``handle(msg, now_s)`` for
the plant's other messages and ``sensors_lost(text)``. Ground stations call its verbs (``arm``,
``takeoff``, ``set_mode``...) from the autopilot's loop with the wall-clock time; each verb
returns a ``Verdict`` (a MAV_RESULT and, when refused, the reason, also queued as a
STATUSTEXT). They read it through ``status()`` (a frozen snapshot) and read-only properties,
and take its announcements with ``drain_events()``.

The flight modes are the navigator's (``navigator``, ``mission_flight``); a touchdown the land
detector declares disarms the vehicle here; the failsafes decide and the commander applies.
On an estimate (``watch_estimator``) arming waits for the filter's alignment and position,
and a horizontal position lost in the air lands the vehicle on its height alone; failures
asked for over MAVLink (``inject_failure``, behind SYS_FAILURE_EN as in PX4) go to the
autopilot loop's ``failure_injector``.
Home is where the vehicle armed (the first position until then). Dynamics use the plant's
clock; link timeouts (offboard, ground-station heartbeat) count both clocks
(``failsafes.Instant``): the verbs' wall-clock ``now_s`` and the plant time of the last tick.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.arming import Arming, HomePosition
from autopilot.commander.battery import BatteryMonitor
from autopilot.commander.events import (
    ACCEPTED,
    DENIED,
    TEMPORARILY_REJECTED,
    MissionEvent,
    OffboardSetpoint,
    StatusText,
    VehicleStatus,
    Verdict,
)
from autopilot.commander.failsafes import Decision, FailsafeAction, Failsafes, Instant
from autopilot.commander.geofence import GeofenceMonitor, zones_of
from autopilot.commander.land_detector import LandDetector
from autopilot.commander.mission import MissionStore
from autopilot.commander.modes import Mode
from autopilot.commander.navigator import Navigator
from autopilot.commander.settings import Settings
from autopilot.commander.sticks import Sticks, manual_setpoint
from autopilot.estimation.layout import ST_ALIGNED, ST_POS_HORIZ_VALID, ST_POS_VERT_VALID
from autopilot.failures import FAILURE_NAMES, SLOT_NAMES, injection_slots, supported
from link.frames import quat_to_euler
from link.geo import Home, ned_to_geodetic
from link.hil_battery import power_reading

DEFAULT_ORIGIN = Home()
MAX_TICK_S = 0.05  # a longer gap between ticks (a stall) is flown as this long
EVENTS_KEPT = 256


class VehicleCommander:
    """Arming, modes and failsafes; turns the mode into the controller's position reference."""

    wants_sensor_messages = False  # the truth in ODOMETRY is enough (autopilot.sitl)
    rate_hz = 100.0  # asked for a setpoint at this rate, as PX4's position control runs

    def __init__(self, params: Settings, mission: MissionStore,
                 origin: Home = DEFAULT_ORIGIN, fence: MissionStore | None = None) -> None:
        self._origin = origin
        self._settings = params
        self._mission = mission
        self.fence = fence if fence is not None else MissionStore()  # MISSION_TYPE_FENCE
        self._fence_version = -1
        self._outbox: deque = deque(maxlen=EVENTS_KEPT)
        self._home = HomePosition()
        self._detector = LandDetector()
        self._arming = Arming(params, self._home)
        self._failsafes = Failsafes(params)
        self._battery = BatteryMonitor(params)
        self._geofence = GeofenceMonitor(params)
        self._navigator = Navigator(params, mission, self._home, self._detector, self._outbox,
                                    origin)
        self._odometry: np.ndarray | None = None
        self._euler = (0.0, 0.0, 0.0)
        self._last_t_s: float | None = None
        self._offboard_at: Instant | None = None  # when the last offboard setpoint arrived
        self._sticks: Sticks | None = None  # the last MANUAL_CONTROL, and when it arrived
        self._sticks_at: Instant | None = None
        self._estimator: np.ndarray | None = None  # the filter's status row (ST_*), or none
        self.failure_injector = None  # (slot, FAILURE_TYPE) -> None: the autopilot loop's

    # --- the commander interface of autopilot.sitl -------------------------------------------

    @property
    def armed(self) -> bool:
        """True while the motors may run."""
        return self._arming.armed

    def setpoint(self, t_s: float, odometry: np.ndarray) -> tuple[np.ndarray, bool]:
        """(18-value reference, position control on) for this control tick (plant time ``t_s``)."""
        self._odometry = odometry
        self._euler = quat_to_euler(odometry[6:10])
        dt_s = 0.0 if self._last_t_s is None else min(max(t_s - self._last_t_s, 0.0), MAX_TICK_S)
        self._last_t_s = t_s
        if self._home.position_ned is None:
            self._home.set(odometry[:3])
        if self._estimator is not None:
            self._check_position()
        if not self.armed:
            self._navigator.follow(odometry[:3], self._euler[2])
        else:
            if self._navigator.fly(t_s, dt_s, odometry):
                self._touchdown()
            if self.armed:
                self._detector.check_liftoff(self._home.position_ned[2] - odometry[2])
                self._check_fence(odometry)
        return self._navigator.reference(), self._navigator.position_control

    def watch_estimator(self, status: np.ndarray) -> None:
        """Fly on an estimate: ``status`` is the filter's status row
        (``autopilot.estimation.layout`` ``ST_*``), which the autopilot loop updates in place
        before every tick. Arming then needs it aligned with a valid position, and a position
        lost in the air lands the vehicle (``failsafes.check_position``)."""
        self._estimator = status

    def handle(self, msg, now_s: float) -> None:
        """The plant's other messages: its pack's BATTERY_STATUS (the battery failsafe,
        ``battery``); HIL_GPS is not needed, the truth in ODOMETRY is enough."""
        if msg.get_type() == "BATTERY_STATUS":
            self._apply(self._battery.report(power_reading(msg), self.armed, self._flying()))

    def sensors_lost(self, text: str) -> None:
        """The sensor stream fell silent (called by the autopilot loop): COM_SNS_LOSS_ACT."""
        self._apply(self._failsafes.check_sensors(self._flying()))

    # --- what the ground stations see ---------------------------------------------------------

    @property
    def mode(self) -> Mode:
        """The flight mode."""
        return self._navigator.mode

    @property
    def landed(self) -> bool:
        """True while the vehicle is on the ground (always when disarmed)."""
        return self._detector.landed

    @property
    def landed_state(self) -> int:
        """MAV_LANDED_STATE: ON_GROUND, TAKEOFF, IN_AIR or LANDING."""
        if not self.armed:
            return mavlink.MAV_LANDED_STATE_ON_GROUND
        if self._navigator.taking_off:
            return mavlink.MAV_LANDED_STATE_TAKEOFF
        if self.landed:
            return mavlink.MAV_LANDED_STATE_ON_GROUND
        if self._navigator.descending:
            return mavlink.MAV_LANDED_STATE_LANDING
        return mavlink.MAV_LANDED_STATE_IN_AIR

    @property
    def origin(self) -> Home:
        """The geodetic origin of the local NED frame."""
        return self._origin

    @property
    def home_ned(self) -> tuple[float, float, float] | None:
        """Home in local NED (m), None before the first position."""
        home = self._home.position_ned
        return None if home is None else tuple(float(h) for h in home)

    @property
    def home_version(self) -> int:
        """Counts every change of home (so a ground-station face can announce it)."""
        return self._home.version

    @property
    def home_geodetic(self) -> tuple[float, float, float]:
        """Home as (latitude deg, longitude deg, altitude m AMSL)."""
        return ned_to_geodetic(*(self.home_ned or (0.0, 0.0, 0.0)), self._origin)

    @property
    def gcs_lost(self) -> bool:
        """True while the ground-station heartbeat is lost."""
        return self._failsafes.gcs_lost

    @property
    def mission_store(self) -> MissionStore:
        """The mission this vehicle flies (the mission protocol uploads into it)."""
        return self._mission

    def position_ned(self) -> np.ndarray | None:
        """The vehicle's last position (NED m, a copy), None before the first odometry."""
        return None if self._odometry is None else self._odometry[:3].copy()

    def arming_problem(self) -> str:
        """Why arming would be refused now ('' when the checks pass)."""
        return self._arming.problem(self._odometry, self._euler, self._health_problem())

    def _health_problem(self) -> str:
        """What the estimate or the pack lacks for flight ('' when nothing)."""
        return self._estimator_problem() or self._battery.arming_problem()

    def _estimator_problem(self) -> str:
        """What the estimate lacks for flight ('' when aligned with a valid position, or when
        the vehicle flies the truth)."""
        status = self._estimator
        if status is None:
            return ""
        if status[ST_ALIGNED] == 0.0:
            return "estimator not aligned"
        if status[ST_POS_HORIZ_VALID] == 0.0 or status[ST_POS_VERT_VALID] == 0.0:
            return "no valid position estimate"
        return ""

    def status(self) -> VehicleStatus:
        """A snapshot of what the ground stations may know, for telemetry."""
        store, nav = self._mission, self._navigator
        state = (mavlink.MISSION_STATE_NO_MISSION if not len(store) else
                 mavlink.MISSION_STATE_COMPLETE if nav.mission_finished else
                 mavlink.MISSION_STATE_ACTIVE if self.mode == Mode.MISSION and self.armed else
                 mavlink.MISSION_STATE_NOT_STARTED)
        odometry = None
        if self._odometry is not None:
            odometry = self._odometry.copy()
            odometry.flags.writeable = False
        return VehicleStatus(
            armed=self.armed, mode=self.mode, landed=self.landed, landed_state=self.landed_state,
            odometry=odometry, euler=tuple(float(a) for a in self._euler), home_ned=self.home_ned,
            home_version=self.home_version, gcs_lost=self.gcs_lost,
            arming_problem=self.arming_problem(),
            mission_seq=min(store.current, max(len(store) - 1, 0)), mission_total=len(store),
            mission_state=state, origin=self._origin, battery=self._battery.reading,
            battery_level=int(self._battery.level), geofence=self.geofence,
            plant_time_s=self._last_t_s or 0.0)

    def drain_events(self) -> list[StatusText | MissionEvent]:
        """The announcements since the last call (STATUSTEXTs and mission events), oldest first."""
        events = list(self._outbox)
        self._outbox.clear()
        return events

    # --- verbs ---------------------------------------------------------------------------------

    def arm(self, force: bool = False) -> Verdict:
        """Arm after the checks (no position data refuses even when forced); home is set here."""
        if self.armed:
            return Verdict(ACCEPTED)
        verdict = self._arming.arm(self._odometry, self._euler, force, self._health_problem())
        if not verdict.accepted:
            return self._refused(verdict)
        self._detector.on_ground()
        self._navigator.on_armed(self._odometry[:3], self._euler[2])
        self._say(mavlink.MAV_SEVERITY_INFO, "Armed by external command")
        return verdict

    def disarm(self, force: bool = False) -> Verdict:
        """Disarm when landed (or forced: the motors stop wherever the vehicle is)."""
        if not self.armed:
            return Verdict(ACCEPTED)
        verdict = self._arming.disarm(self.landed, force)
        if not verdict.accepted:
            return self._refused(verdict)
        self._disarmed("Disarmed by external command")
        return verdict

    def takeoff(self, height_m: float | None = None,
                xy: tuple[float, float] | None = None) -> Verdict:
        """Climb to ``height_m`` (default MIS_TAKEOFF_ALT) above home over ``xy`` (default here)."""
        if not self.armed:
            return self._refused(Verdict(DENIED, "Takeoff denied: disarmed"))
        return self._without_position("Takeoff") or self._answered(
            self._navigator.takeoff(height_m, xy))

    def land(self, xy: tuple[float, float] | None = None) -> Verdict:
        """Land here (or fly to ``xy`` at this altitude first)."""
        if not self.armed:
            return self._refused(Verdict(DENIED, "Land denied: disarmed"))
        if self._position_lost_in_air:
            # already descending on the height; flying to xy first needs a position
            return self._without_position("Reposition") if xy else Verdict(ACCEPTED)
        return self._navigator.land(xy)

    def return_to_launch(self) -> Verdict:
        """Fly to home at the current altitude, then land there."""
        if not self.armed:
            return self._refused(Verdict(DENIED, "Return denied: disarmed"))
        return self._without_position("Return") or self._navigator.return_to_launch()

    def hold(self, mode: Mode = Mode.LOITER, target: np.ndarray | None = None,
             yaw: float = math.nan) -> Verdict:
        """Hold ``target`` (NED m, NaN components: where braking ends) in a hold mode."""
        return self._without_position(mode.name) or self._navigator.hold(mode, target, yaw)

    def start_offboard(self, now_s: float) -> Verdict:
        """OFFBOARD, only while setpoints stream (the last one younger than COM_OF_LOSS_T)."""
        if not self._failsafes.offboard_fresh(self._offboard_at, self._now(now_s)):
            return self._refused(Verdict(TEMPORARILY_REJECTED, "Offboard denied: no setpoints"))
        return self._without_position("Offboard") or self._navigator.start_offboard()

    def start_mission(self, first: int | None = None) -> Verdict:
        """AUTO.MISSION from item ``first`` (default the current one; from 0 after a finish)."""
        return self._without_position("Mission") or self._answered(
            self._navigator.start_mission(first))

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

    def inject_failure(self, unit: int, failure_type: int, instance: int) -> Verdict:
        """MAV_CMD_INJECT_FAILURE: make ``unit`` (FAILURE_UNIT) instance ``instance`` (0: all)
        fail as ``failure_type`` (FAILURE_TYPE; OK ends it). Denied unless SYS_FAILURE_EN is
        1, as PX4 does; a unit, instance or type this vehicle cannot fail is UNSUPPORTED."""
        if int(self._settings.value("SYS_FAILURE_EN")) != 1:
            return self._refused(Verdict(DENIED, "Failure injection disabled (SYS_FAILURE_EN)"))
        slots = injection_slots(unit, instance)
        if (not slots or self.failure_injector is None or failure_type not in FAILURE_NAMES
                or not all(supported(slot, failure_type) for slot in slots)):
            return self._refused(Verdict(mavlink.MAV_RESULT_UNSUPPORTED,
                                         f"Failure unit {unit} instance {instance} type "
                                         f"{failure_type} not supported"))
        for slot in slots:
            self.failure_injector(slot, failure_type)
        names = ", ".join(SLOT_NAMES[slot] for slot in slots)
        self._say(mavlink.MAV_SEVERITY_WARNING,
                  f"Failure injected: {names} {FAILURE_NAMES[failure_type]}")
        return Verdict(ACCEPTED)

    def set_offboard_setpoint(self, setpoint: OffboardSetpoint) -> None:
        """Keep the latest offboard setpoint (flown in OFFBOARD; it arrived at wall-clock
        ``setpoint.received_s``)."""
        self._offboard_at = self._now(setpoint.received_s)
        self._navigator.set_offboard_setpoint(setpoint)

    def set_mission_current(self, seq: int) -> bool:
        """Make mission item ``seq`` current and fly it next; False when there is no such item."""
        return self._navigator.set_mission_current(seq)

    def mission_current_set(self, seq: int) -> None:
        """MISSION_SET_CURRENT moved the current item: fly it next (restarts a finished mission)."""
        self.set_mission_current(seq)

    def set_home(self, position: np.ndarray) -> None:
        """Move home to ``position`` (NED m)."""
        self._home.set(position)

    def gcs_heartbeat(self, now_s: float) -> None:
        """A ground station's HEARTBEAT arrived (wall clock, s)."""
        self._failsafes.gcs_heartbeat(self._now(now_s))

    def manual_control(self, sticks: Sticks, now_s: float) -> None:
        """A MANUAL_CONTROL's sticks, arrived at wall-clock ``now_s`` (flown in POSCTL and
        ALTCTL while younger than COM_RC_LOSS_T, ``autopilot.commander.sticks``)."""
        self._sticks, self._sticks_at = sticks, self._now(now_s)

    def supervise(self, now_s: float) -> None:
        """Link failsafes at wall-clock ``now_s``: offboard setpoint, stick and ground-station
        loss; the sticks' setpoint for the next ticks."""
        now = self._now(now_s)
        self._apply(self._failsafes.check_offboard(self.mode == Mode.OFFBOARD,
                                                   self._offboard_at, now))
        manual = self.mode in (Mode.POSCTL, Mode.ALTCTL)
        fresh = self._sticks is not None and self._failsafes.sticks_fresh(self._sticks_at, now)
        self._navigator.set_sticks(manual_setpoint(self._sticks, self._euler[2], self._settings)
                                   if fresh else None)
        self._apply(self._failsafes.check_rc(manual, self._sticks_at, now, self._flying()))
        self._apply(self._failsafes.check_gcs(now, self._flying()))

    # --- inside ----------------------------------------------------------------------------------

    def _now(self, wall_s: float) -> Instant:
        """``wall_s`` paired with the plant time of the last control tick (0 before one)."""
        return Instant(wall_s, self._last_t_s or 0.0)

    def _flying(self) -> bool:
        return self.armed and not self.landed

    def _check_fence(self, odometry: np.ndarray) -> None:
        """The geofence at this tick."""
        self._fence_zones()
        self._apply(self._geofence.check(odometry, self._home.position_ned, self._flying()))

    def _fence_zones(self) -> None:
        """The monitor on the zones of the latest fence upload."""
        if self.fence.version != self._fence_version:
            self._fence_version = self.fence.version
            self._geofence.set_zones(zones_of(self.fence.items, self._origin))

    @property
    def geofence(self) -> tuple[bool, bool]:
        """(a fence is set, it is breached now)."""
        self._fence_zones()
        return self._geofence.enabled, self._geofence.breached

    def _apply(self, decision: Decision | None) -> None:
        """Carry out a failsafe's decision: its action, then its announcements."""
        if decision is None:
            return
        if decision.action is FailsafeAction.HOLD:
            self.hold()
        elif decision.action is FailsafeAction.LAND:
            self.land()
        elif decision.action is FailsafeAction.RETURN:
            self.return_to_launch()
        elif decision.action is FailsafeAction.DESCEND:
            self._navigator.descend_without_position()
        elif decision.action is FailsafeAction.TERMINATE:
            self._arming.disarm(self.landed, force=True)
            self._disarmed("Flight termination: motors off")
        self._outbox.extend(decision.texts)

    @property
    def _position_lost_in_air(self) -> bool:
        return self._failsafes.position_lost and self._flying()

    def _without_position(self, what: str) -> Verdict | None:
        """The refusal of ``what`` (a mode or verb that flies to a position) while the estimate
        has lost its horizontal position in the air, as PX4 refuses the modes that need one;
        None when it may go ahead."""
        if self._position_lost_in_air:
            return self._refused(Verdict(TEMPORARILY_REJECTED,
                                         f"{what} denied: no valid position estimate"))
        return None

    def _check_position(self) -> None:
        """The position failsafe of this tick: descend when the estimate's horizontal
        position is lost in the air, and keep descending while it stays lost (the position
        modes are refused meanwhile, ``_without_position``)."""
        valid = self._estimator[ST_POS_HORIZ_VALID] != 0.0
        self._apply(self._failsafes.check_position(valid, self._flying()))
        if self._position_lost_in_air and self._navigator.position_control:
            self._navigator.descend_without_position()

    def _say(self, severity: int, text: str) -> None:
        self._outbox.append(StatusText.of(severity, text))

    def _refused(self, verdict: Verdict) -> Verdict:
        self._outbox.append(StatusText.refusal(verdict))
        return verdict

    def _answered(self, verdict: Verdict) -> Verdict:
        return verdict if verdict.accepted else self._refused(verdict)

    def _disarmed(self, text: str) -> None:
        self._detector.on_ground()
        self._navigator.on_disarmed()
        self._say(mavlink.MAV_SEVERITY_INFO, text)

    def _touchdown(self) -> None:
        self._say(mavlink.MAV_SEVERITY_INFO, "Landing detected")
        self._arming.disarm_after_landing()
        self._disarmed("Disarmed after landing")
        self._navigator.landing_done()
