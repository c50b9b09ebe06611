"""The navigator: what the commanded point does in each flight mode (PX4's navigator and the
flight tasks behind it).

Hold modes (POSCTL, ALTCTL, AUTO.LOITER) hold a target (where braking ends when the mode began);
AUTO.TAKEOFF climbs to the takeoff height above home, then holds (AUTO.LOITER) once within
``TAKEOFF_DONE_M`` and slower than ``TAKEOFF_DONE_VZ_M_S`` vertically; AUTO.LAND and AUTO.RTL
fly to the landing point at the current altitude (``Phase.GO``), then descend at
``MPC_LAND_SPEED``, the last ``MPC_LAND_ALT3`` at ``MPC_LAND_CRWL`` (``Phase.DESCEND``), until
the land detector declares touchdown; without a valid horizontal position AUTO.LAND descends
level at the same speed on the height alone (``Phase.BLIND_DESCEND``, PX4's Descend: no
position control); OFFBOARD follows the last offboard setpoint (position or velocity);
POSCTL and ALTCTL fly the sticks while they are fresh (``set_sticks``: POSCTL a velocity
through the shaper, a brake and hold when they are centred; ALTCTL the tilt, no horizontal
position control) and hold without them;
AUTO.MISSION flies the legs of the mission items in order (``mission_flight``).

The commanded point is a jerk-limited ``SetpointShaper`` within ``MPC_XY_VEL_MAX``,
``MPC_Z_VEL_MAX_UP``/``_DN``, ``MPC_ACC_HOR``, ``MPC_ACC_UP_MAX``/``_DOWN_MAX`` and
``MPC_JERK_AUTO`` (``MPC_JERK_MAX`` for velocity commands), leashed to the vehicle; the
reference carries its velocity and acceleration for the position loop to feed forward. The navigator
runs only while armed (``fly`` once per control tick, plant time); its verbs assume the
commander has checked that the vehicle is armed where that matters. Announcements
(STATUSTEXT, mission events) go to the ``outbox`` it is given. ``move_point``,
``start_landing``, ``land_step`` are what the mission flies its legs with.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.arming import HomePosition
from autopilot.commander.events import ACCEPTED, DENIED, OffboardSetpoint, StatusText, Verdict
from autopilot.commander.land_detector import LandDetector
from autopilot.commander.mission import MissionStore
from autopilot.commander.mission_flight import MissionFlight
from autopilot.commander.modes import HOLD_MODES, Mode, Phase
from autopilot.commander.setpoint_shaper import MotionLimits, SetpointShaper, planar_norm
from autopilot.commander.sticks import ManualSetpoint
from autopilot.commander.settings import Settings
from autopilot.control.layout import N_REF, R_ACC, R_EUL, R_POS, R_VEL
from link.frames import wrap_pi
from link.geo import Home

LAND_LEAD_M = 1.0      # how far below the vehicle the descent target sits
LEASH_XY_M, LEASH_Z_M = 2.0, 1.2  # the commanded point never runs further ahead of the vehicle
TAKEOFF_DONE_M = 0.1
TAKEOFF_DONE_VZ_M_S = 0.3
INFO = mavlink.MAV_SEVERITY_INFO
DEFAULT_ORIGIN = Home()


class Navigator:
    """The flight mode, its target and the commanded point; ``mission`` flies AUTO.MISSION."""

    def __init__(self, settings: Settings, mission: MissionStore, home: HomePosition,
                 detector: LandDetector, outbox: deque, origin: Home = DEFAULT_ORIGIN) -> None:
        self.settings = settings
        self.home = home
        self.detector = detector
        self.outbox = outbox
        self.mode = Mode.LOITER
        self.phase = Phase.NONE
        self.shaper = SetpointShaper()
        self.odometry: np.ndarray | None = None
        self.target = np.zeros(3)
        self.target_yaw = math.nan
        self.go_z = 0.0
        self.land_xy = np.zeros(2)
        self.offboard: OffboardSetpoint | None = None
        self.sticks: ManualSetpoint | None = None
        self.stick_hold = True  # POSCTL: holding its target (the sticks centred or absent)
        self.mission = MissionFlight(mission, outbox, origin)

    # --- the commanded point ------------------------------------------------------------------

    def reference(self) -> np.ndarray:
        """The controller's 18-value reference: the commanded point, its velocity and
        acceleration, the heading."""
        ref = np.zeros(N_REF)
        ref[R_POS:R_POS + 3] = self.shaper.p
        ref[R_VEL:R_VEL + 3] = self.shaper.v
        ref[R_ACC:R_ACC + 3] = self.shaper.a
        ref[R_EUL + 2] = self.shaper.yaw
        if self.flying_tilt:
            ref[R_EUL], ref[R_EUL + 1] = self.sticks.tilt
        return ref

    @property
    def flying_tilt(self) -> bool:
        """ALTCTL on the sticks: the reference's roll and pitch are theirs."""
        return self.mode == Mode.ALTCTL and self.sticks is not None

    def follow(self, position_ned: np.ndarray, yaw: float) -> None:
        """Disarmed: the commanded point sits on the vehicle, at rest."""
        self.shaper.reset(position_ned, yaw)

    def on_armed(self, position_ned: np.ndarray, yaw: float) -> None:
        """The vehicle armed here: hold it (a mission restarts its current item)."""
        self.shaper.reset(position_ned, yaw)
        self.target = self.shaper.p.copy()
        self.phase = Phase.NONE
        if self.mode == Mode.MISSION:
            self.mission.restart_leg()
        elif self.mode not in HOLD_MODES + (Mode.OFFBOARD,):
            self.mode = Mode.LOITER

    def on_disarmed(self) -> None:
        """The vehicle disarmed: an auto mode other than a mission ends in LOITER."""
        self.phase = Phase.NONE
        if self.mode not in HOLD_MODES + (Mode.MISSION, Mode.OFFBOARD):
            self.mode = Mode.LOITER

    @property
    def taking_off(self) -> bool:
        """True while a takeoff (mode, mission item or a climb from the ground) is under way."""
        return (self.mode == Mode.TAKEOFF or self.phase is Phase.CLIMB
                or (self.mode == Mode.MISSION and self.mission.taking_off))

    @property
    def mission_finished(self) -> bool:
        """True once the mission's last item is done (until it is restarted or replaced)."""
        return self.mission.finished

    @property
    def descending(self) -> bool:
        """True during a landing's descent."""
        return self.phase in (Phase.DESCEND, Phase.BLIND_DESCEND)

    @property
    def position_control(self) -> bool:
        """False while descending without a position: the controller then holds the attitude
        level and flies the height alone."""
        return self.phase is not Phase.BLIND_DESCEND and not self.flying_tilt

    # --- verbs --------------------------------------------------------------------------------

    def takeoff(self, height_m: float | None = None,
                xy: tuple[float, float] | None = None) -> Verdict:
        """Climb to ``height_m`` (default MIS_TAKEOFF_ALT) above home over ``xy`` (default here)."""
        given = height_m is not None and math.isfinite(height_m)
        height = height_m if given else self.settings.value("MIS_TAKEOFF_ALT")
        if height <= 0:
            return Verdict(DENIED, "Takeoff denied: altitude below home")
        x, y = xy if xy is not None else self.shaper.p[:2]
        self.target = np.array([x, y, self.home.position_ned[2] - height])
        self.mode, self.phase = Mode.TAKEOFF, Phase.NONE
        self.say(f"Takeoff to {height:.1f} m")
        return Verdict(ACCEPTED)

    def land(self, xy: tuple[float, float] | None = None) -> Verdict:
        """AUTO.LAND here (or at ``xy``, flown to at this altitude first)."""
        self.start_landing(xy)
        self.mode = Mode.LAND
        return Verdict(ACCEPTED)

    def descend_without_position(self) -> None:
        """AUTO.LAND, descending level where the vehicle is (no horizontal position to hold)."""
        self.land_xy = self.shaper.p[:2].copy()
        self.mode, self.phase = Mode.LAND, Phase.BLIND_DESCEND
        self.detector.start_descent()

    def return_to_launch(self) -> Verdict:
        """AUTO.RTL: fly to home at the current altitude, then land there."""
        self.start_landing(tuple(self.home.position_ned[:2]))
        self.mode = Mode.RTL
        return Verdict(ACCEPTED)

    def hold(self, mode: Mode = Mode.LOITER, target: np.ndarray | None = None,
             yaw: float = math.nan) -> Verdict:
        """Hold ``target`` (NED m, NaN components: where braking ends) in a hold mode.

        On the ground the target is the commanded point itself.
        """
        stop = self.stopping_point()
        self.target = stop if target is None else np.where(np.isfinite(target), target, stop)
        if self.detector.landed:
            self.target = self.shaper.p.copy()
        self.target_yaw = yaw
        self.mode, self.phase = mode, Phase.NONE
        return Verdict(ACCEPTED)

    def start_offboard(self) -> Verdict:
        """OFFBOARD (the commander has checked that setpoints are streaming)."""
        self.mode, self.phase = Mode.OFFBOARD, Phase.NONE
        return Verdict(ACCEPTED)

    def set_offboard_setpoint(self, setpoint: OffboardSetpoint) -> None:
        """Keep the latest offboard setpoint (flown in OFFBOARD)."""
        self.offboard = setpoint

    def start_mission(self, first: int | None = None) -> Verdict:
        """AUTO.MISSION from item ``first`` (default the current one; from 0 after a finish)."""
        verdict = self.mission.start(first)
        if verdict.accepted:
            self.mode, self.phase = Mode.MISSION, Phase.NONE
        return verdict

    def set_mission_current(self, seq: int) -> bool:
        """Make item ``seq`` the current one and fly it next (restarting a finished mission).

        False (and nothing changes) when there is no such item.
        """
        return self.mission.set_current(seq)

    # --- one control tick ---------------------------------------------------------------------

    def fly(self, t_s: float, dt_s: float, odometry: np.ndarray) -> bool:
        """Move the commanded point for one tick at plant time ``t_s``; True on touchdown.

        After a touchdown the commander disarms, then calls ``landing_done``.
        """
        self.odometry = odometry
        if self.mode in (Mode.POSCTL, Mode.ALTCTL) and self.sticks is not None:
            self._fly_sticks(dt_s)
        elif self.mode in HOLD_MODES:
            self.move_point(dt_s, self.target, yaw=self.target_yaw)
        elif self.mode == Mode.TAKEOFF:
            self.move_point(dt_s, self.target)
            if (abs(odometry[2] - self.target[2]) < TAKEOFF_DONE_M
                    and abs(odometry[5]) < TAKEOFF_DONE_VZ_M_S):
                self.say("Takeoff complete")
                self.mode, self.target_yaw = Mode.LOITER, math.nan
        elif self.mode in (Mode.LAND, Mode.RTL):
            return self.land_step(t_s, dt_s)
        elif self.mode == Mode.OFFBOARD:
            sp = self.offboard
            if sp.position is not None:
                self.move_point(dt_s, np.array(sp.position), yaw=sp.yaw)
            else:
                self.move_point(dt_s, velocity=np.array(sp.velocity), yaw=sp.yaw)
        elif self.mode == Mode.MISSION:
            return self.mission.step(self, t_s, dt_s)
        return False

    def set_sticks(self, setpoint: ManualSetpoint | None) -> None:
        """The sticks' setpoint (None: no fresh sticks; the mode holds)."""
        if setpoint is None and self.sticks is not None and self.mode in (Mode.POSCTL,
                                                                          Mode.ALTCTL):
            self.hold(self.mode)  # brake and hold where the sticks left the vehicle
        self.sticks = setpoint

    def _fly_sticks(self, dt_s: float) -> None:
        """One tick on the sticks: POSCTL's velocity (a hold once centred), ALTCTL's climb."""
        sp = self.sticks
        yaw = wrap_pi(self.shaper.yaw + sp.yaw_rate * dt_s) if sp.yaw_rate else math.nan
        if self.mode == Mode.POSCTL and sp.centred:
            if not self.stick_hold:
                self.hold(Mode.POSCTL)
                self.stick_hold = True
            self.move_point(dt_s, self.target, yaw=self.target_yaw)
            return
        self.stick_hold = False
        velocity = np.array(sp.velocity_ned)
        if self.mode == Mode.ALTCTL:  # horizontally the tilt is flown: the point stays put
            velocity[:2] = 0.0
        self.move_point(dt_s, velocity=velocity, yaw=yaw)

    def landing_done(self) -> None:
        """After a touchdown (and the disarm): a mission's land or return item is reached, and
        the mission ends."""
        if self.mode == Mode.MISSION:
            self.mission.landing_done(self)

    # --- what the modes fly with ------------------------------------------------------------

    def say(self, text: str) -> None:
        """Announce ``text`` (STATUSTEXT, INFO)."""
        self.outbox.append(StatusText.of(INFO, text))

    def acceptance_radius_m(self, radius_m: float = math.nan) -> float:
        """``radius_m`` when given (finite), else NAV_ACC_RAD."""
        return radius_m if math.isfinite(radius_m) else self.settings.value("NAV_ACC_RAD")

    def limits(self, xy_max: float | None = None, down_max: float | None = None,
               jerk: str = "MPC_JERK_AUTO") -> MotionLimits:
        """The MPC_ limits of the commanded point (``xy_max``, ``down_max`` m/s: tighter
        speeds; ``jerk``: the jerk parameter, MPC_JERK_MAX for velocity commands).

        The speeds stay within the position controller's own setpoint limits (AP_XY_VEL_MAX,
        AP_Z_VEL_UP, AP_Z_VEL_DN; 0 is none), so that the controller flies the jerk-limited
        point as it is instead of reshaping it."""
        v = self.settings.value

        def speed(name: str, controller_name: str, tighter: float | None = None) -> float:
            own = v(controller_name)
            return min(v(name), tighter or math.inf, own if own > 0 else math.inf)

        return MotionLimits(
            xy_speed_m_s=speed("MPC_XY_VEL_MAX", "AP_XY_VEL_MAX", xy_max),
            up_speed_m_s=speed("MPC_Z_VEL_MAX_UP", "AP_Z_VEL_UP"),
            down_speed_m_s=speed("MPC_Z_VEL_MAX_DN", "AP_Z_VEL_DN", down_max),
            xy_accel_m_s2=v("MPC_ACC_HOR"), up_accel_m_s2=v("MPC_ACC_UP_MAX"),
            down_accel_m_s2=v("MPC_ACC_DOWN_MAX"), jerk_m_s3=v(jerk))

    def stopping_point(self) -> np.ndarray:
        """Where the commanded point comes to rest braking within the MPC_ limits."""
        return self.shaper.stopping_point(self.limits())

    def move_point(self, dt_s: float, target=None, velocity=None, yaw=math.nan, xy_max=None,
                   down_max=None) -> None:
        """Move the commanded point ``dt_s`` toward ``target`` (or at ``velocity``) within the
        MPC_ limits (``xy_max``, ``down_max`` m/s: tighter ones), leashed to the vehicle."""
        limits = self.limits(xy_max, down_max, "MPC_JERK_AUTO" if velocity is None else "MPC_JERK_MAX")
        self.shaper.step(target, velocity, yaw, dt_s, limits)
        self.shaper.leash(self.odometry[:3], LEASH_XY_M, LEASH_Z_M)

    def start_landing(self, xy) -> None:
        """Land at ``xy`` (None: here): go there at this altitude first when far and flying."""
        self.land_xy = np.array(xy if xy is not None else self.shaper.p[:2], dtype=float)
        self.go_z = float(self.shaper.p[2])
        far = planar_norm(self.land_xy - self.shaper.p[:2]) > self.acceptance_radius_m()
        self.phase = Phase.GO if far and not self.detector.landed else Phase.DESCEND
        self.detector.start_descent()

    def landing_speed(self, down_m: float) -> float:
        """The descent speed of a landing at ``down_m`` (NED): MPC_LAND_SPEED, and at most
        MPC_LAND_CRWL below MPC_LAND_ALT3 above home (PX4's crawl before touchdown, here on
        the height above home), so the touchdown is slow enough for the accelerometer to feel
        the whole stop within its range, and the filter to learn it."""
        speed = self.settings.value("MPC_LAND_SPEED")
        if self.home.position_ned[2] - down_m < self.settings.value("MPC_LAND_ALT3"):
            speed = min(speed, self.settings.value("MPC_LAND_CRWL"))
        return speed

    def land_step(self, t_s: float, dt_s: float, xy_max=None) -> bool:
        """Approach ``land_xy`` at ``go_z``, then descend; True once touched down."""
        odometry = self.odometry
        if self.phase is Phase.GO:
            self.move_point(dt_s, np.array([*self.land_xy, self.go_z]), xy_max=xy_max)
            if planar_norm(self.land_xy - odometry[:2]) < self.acceptance_radius_m():
                self.phase = Phase.DESCEND
            return False
        target = np.array([*self.land_xy, odometry[2] + LAND_LEAD_M])
        self.move_point(dt_s, target, down_max=self.landing_speed(odometry[2]))
        return self.detector.check_touchdown(t_s, self.shaper.p[2] - odometry[2], odometry[5])
