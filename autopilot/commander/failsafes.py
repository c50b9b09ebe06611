"""Failsafes: what to do when offboard setpoints, the ground station or the sensors fall silent.

* Offboard setpoints older than ``COM_OF_LOSS_T`` (s) in OFFBOARD: hold.
* No ground-station HEARTBEAT for ``COM_DL_LOSS_T`` (s), once one was heard: announce it and,
  in the air, ``NAV_GCS_ACT`` (0 nothing, 1 hold, 2 land, 3 return); announce when it is back.
* No MANUAL_CONTROL for ``COM_RC_LOSS_T`` (s), once sticks were heard, in POSCTL or ALTCTL:
  ``NAV_RCL_ACT`` (0 nothing, 1 hold, 2 return, 3 land); announced, and again when back.
* The sensor stream silent (the autopilot loop says so): in the air, ``COM_SNS_LOSS_ACT``
  (0 nothing, 1 hold, 2 land).
* The estimate's horizontal position invalid (the filter has had no horizontal aiding for
  EKF2_NOAID_TOUT: a GPS that is off or rejected): in the air, descend and land on the height
  alone, as PX4's position-loss failsafe does without a pilot (its Descend); announced once per
  loss, and again when the position is back.

``Failsafes`` only decides (a ``Decision``: an action and the texts to announce); the commander
applies it.

Link timeouts count an ``Instant`` pair of clocks: the wall clock (the ground-station poll's)
and the simulated time (the plant's). A peer counts as silent for the lesser of the two times
since it was last heard, so a timeout means the same at any simulation speed: at ``--speed 5``
a client that sends on the wall clock (MAVSDK's 20 Hz setpoints, a GCS's 1 Hz heartbeat) is
never lost early because simulated time runs five times faster, and a simulation slowed or
stopped (a loaded host, a paused plant in lockstep) does not fail safe on wall time the
vehicle never flew. At real time the two agree. A client that speaks on the simulated clock
itself (the flight-test plugin, whose ground station talks while the clock is held) sets
``AP_LINK_SIMTIME`` 1: the timeouts then count simulated time alone, and a failsafe trips at
the same simulated moment at any speed. The autopilot loop checks them at its commander's
ticks (``supervise``), which fall at fixed simulated times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from types import MappingProxyType

from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.events import StatusText
from autopilot.commander.settings import Settings

INFO = mavlink.MAV_SEVERITY_INFO
WARNING = mavlink.MAV_SEVERITY_WARNING
CRITICAL = mavlink.MAV_SEVERITY_CRITICAL


@dataclass(frozen=True)
class Instant:
    """A moment on both clocks: wall clock and simulated (plant) time, s."""

    wall_s: float
    sim_s: float

    def since(self, earlier: Instant | None) -> float:
        """How long ago ``earlier`` was, s: the lesser of the two clocks' times (inf if None)."""
        if earlier is None:
            return math.inf
        return min(self.wall_s - earlier.wall_s, self.sim_s - earlier.sim_s)


class FailsafeAction(Enum):
    """What a failsafe makes the vehicle do (the values of NAV_GCS_ACT; DESCEND: land without
    a position; TERMINATE: the motors off in the air)."""

    NONE = 0
    HOLD = 1
    LAND = 2
    RETURN = 3
    DESCEND = 4
    TERMINATE = 5  # the motors stop where the vehicle is (PX4's flight termination)


@dataclass(frozen=True)
class Decision:
    """A failsafe's verdict: the action to take, then the texts to tell the ground stations."""

    action: FailsafeAction
    texts: tuple[StatusText, ...] = ()


GCS_ACTION_TEXT = MappingProxyType({FailsafeAction.HOLD: "Failsafe: holding",
                                    FailsafeAction.LAND: "Failsafe: landing",
                                    FailsafeAction.RETURN: "Failsafe: returning"})
SENSOR_ACTION_TEXT = MappingProxyType({FailsafeAction.HOLD: "Failsafe: sensors lost, holding",
                                       FailsafeAction.LAND: "Failsafe: sensors lost, landing"})


class Failsafes:
    """The failsafe monitors; ``gcs_lost`` tells whether the ground station is lost now."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.gcs_seen: Instant | None = None
        self.gcs_lost = False
        self.rc_lost = False
        self.position_lost = False
        self.position_seen = False  # no loss before the first valid position (the start)

    def _since(self, now: Instant, earlier: Instant | None) -> float:
        """How long ago ``earlier`` was (s): ``Instant.since``, or with ``AP_LINK_SIMTIME`` 1
        the simulated time alone (inf if None)."""
        if earlier is None or not self.settings.value("AP_LINK_SIMTIME"):
            return now.since(earlier)
        return now.sim_s - earlier.sim_s

    def offboard_fresh(self, received: Instant | None, now: Instant) -> bool:
        """True when the last offboard setpoint (``received`` then) is younger than
        ``COM_OF_LOSS_T``."""
        return self._since(now, received) <= self.settings.value("COM_OF_LOSS_T")

    def check_offboard(self, in_offboard: bool, received: Instant | None,
                       now: Instant) -> Decision | None:
        """Hold when OFFBOARD's setpoints have stopped (None: nothing to do)."""
        if not in_offboard or self.offboard_fresh(received, now):
            return None
        return Decision(FailsafeAction.HOLD,
                        (StatusText.of(WARNING, "Offboard setpoints lost: holding"),))

    def gcs_heartbeat(self, now: Instant) -> None:
        """A ground station's HEARTBEAT arrived."""
        self.gcs_seen = now

    def check_gcs(self, now: Instant, flying: bool) -> Decision | None:
        """The ground-station link at ``now``: a Decision when it is lost or back."""
        if self.gcs_seen is None:
            return None
        lost = self._since(now, self.gcs_seen) > self.settings.value("COM_DL_LOSS_T")
        if lost and not self.gcs_lost:
            self.gcs_lost = True
            said = StatusText.of(CRITICAL, "Connection to ground station lost")
            setting = min(int(self.settings.value("NAV_GCS_ACT")), FailsafeAction.RETURN.value)
            action = FailsafeAction(setting) if flying else FailsafeAction.NONE
            if action is FailsafeAction.NONE:
                return Decision(action, (said,))
            return Decision(action, (said, StatusText.of(WARNING, GCS_ACTION_TEXT[action])))
        if not lost and self.gcs_lost:
            self.gcs_lost = False
            return Decision(FailsafeAction.NONE,
                            (StatusText.of(INFO, "Ground station connection regained"),))
        return None

    def sticks_fresh(self, received: Instant | None, now: Instant) -> bool:
        """True when the last MANUAL_CONTROL (``received`` then) is younger than COM_RC_LOSS_T."""
        return self._since(now, received) <= self.settings.value("COM_RC_LOSS_T")

    def check_rc(self, manual_mode: bool, received: Instant | None, now: Instant,
                 flying: bool) -> Decision | None:
        """The sticks at ``now``: a Decision when they are lost in a manual mode (once sticks
        were heard) or back (None: nothing new)."""
        if received is None:
            return None
        fresh = self.sticks_fresh(received, now)
        if not fresh and manual_mode and not self.rc_lost:
            self.rc_lost = True
            setting = min(int(self.settings.value("NAV_RCL_ACT")), FailsafeAction.RETURN.value)
            action = FailsafeAction((0, 1, 3, 2)[setting]) if flying else FailsafeAction.NONE
            said = StatusText.of(CRITICAL, "Manual control lost")
            if action is FailsafeAction.NONE:
                return Decision(action, (said,))
            return Decision(action, (said, StatusText.of(WARNING, GCS_ACTION_TEXT[action])))
        if fresh and self.rc_lost:
            self.rc_lost = False
            return Decision(FailsafeAction.NONE, (StatusText.of(INFO, "Manual control regained"),))
        return None

    def check_sensors(self, flying: bool) -> Decision | None:
        """The sensor stream fell silent: ``COM_SNS_LOSS_ACT`` when ``flying`` (None: nothing)."""
        setting = int(self.settings.value("COM_SNS_LOSS_ACT"))
        if not flying or setting == 0:
            return None
        action = FailsafeAction.HOLD if setting == 1 else FailsafeAction.LAND
        return Decision(action, (StatusText.of(WARNING, SENSOR_ACTION_TEXT[action]),))

    def check_position(self, valid: bool, flying: bool) -> Decision | None:
        """The estimate's horizontal position: DESCEND when it is lost in the air (None:
        nothing to do); the loss is announced once and its end once, from the first valid
        position on (before it the filter is still starting)."""
        self.position_seen |= valid
        if not valid and self.position_seen and not self.position_lost:
            self.position_lost = True
            said = StatusText.of(CRITICAL, "Local position estimate invalid")
            if not flying:
                return Decision(FailsafeAction.NONE, (said,))
            return Decision(FailsafeAction.DESCEND,
                            (said, StatusText.of(CRITICAL, "Failsafe: no position, descending")))
        if valid and self.position_lost:
            self.position_lost = False
            return Decision(FailsafeAction.NONE,
                            (StatusText.of(INFO, "Local position estimate valid"),))
        return None
