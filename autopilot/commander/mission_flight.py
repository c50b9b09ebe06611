"""AUTO.MISSION: the navigator flying the mission store's items as legs, in order (PX4's
navigator mission).

A goto or takeoff leg flies to its target (climbing straight up first when it starts on the
ground, ``Phase.CLIMB``), is reached within its acceptance radius (``NAV_ACC_RAD`` unless the
item gives one) and held for its hold time; a land or return leg lands (the navigator's
landing) and is reached at touchdown; a speed item sets the horizontal speed of the legs after
it; other items are skipped. After the last item the mission is finished and the vehicle holds.
Every item made current and every item reached is announced (MISSION_CURRENT,
MISSION_ITEM_REACHED).
"""

from __future__ import annotations

import math
from collections import deque
from typing import TYPE_CHECKING

import numpy as np

from autopilot.commander.events import ACCEPTED, DENIED, MissionEvent, Verdict
from autopilot.commander.mission import Leg, MissionStore, leg_of
from autopilot.commander.modes import Phase
from link.geo import Home

if TYPE_CHECKING:
    from autopilot.commander.navigator import Navigator


class MissionFlight:
    """Where the mission is: the current leg, whether it was reached, the mission's speed."""

    def __init__(self, store: MissionStore, outbox: deque, origin: Home) -> None:
        self.store = store
        self.outbox = outbox
        self.origin = origin
        self.leg: Leg | None = None
        self.leg_seq = -1            # the item ``leg`` belongs to (-1: start the current one)
        self.leg_reached_s: float | None = None
        self.store_version = -1
        self.finished = False
        self.speed_m_s = math.nan    # NaN: MPC_XY_VEL_MAX

    @property
    def taking_off(self) -> bool:
        """True while the current leg is a takeoff."""
        return self.leg is not None and self.leg.kind == "takeoff"

    def start(self, first: int | None = None) -> Verdict:
        """Begin at item ``first`` (default the current one; from 0 after a finish)."""
        if not len(self.store):
            return Verdict(DENIED, "Mission denied: no mission")
        if first is not None and 0 <= first < len(self.store):
            self.store.current = first
        elif self.finished:
            self.store.current = 0
        self.finished = False
        self.leg_seq, self.leg = -1, None
        self.speed_m_s = math.nan
        self.outbox.append(MissionEvent("current", self.store.current))
        return Verdict(ACCEPTED)

    def set_current(self, seq: int) -> bool:
        """Fly item ``seq`` next (restarting a finished mission); False if there is no such item."""
        if not self.store.set_current(seq):
            return False
        self.finished = False
        self.leg_seq = -1
        return True

    def restart_leg(self) -> None:
        """Start the current item again on the next step (the vehicle armed)."""
        self.leg_seq = -1

    def step(self, nav: Navigator, t_s: float, dt_s: float) -> bool:
        """One control tick of the mission, moving ``nav``'s point; True on touchdown."""
        store = self.store
        if store.version != self.store_version:
            self.store_version, self.leg_seq, self.finished = store.version, -1, False
        if self.finished or store.current >= len(store):
            nav.move_point(dt_s, nav.target, yaw=nav.target_yaw)
            return False
        if self.leg_seq != store.current:
            self._start_leg(nav)
        leg = self.leg
        if leg.kind == "speed":
            if math.isfinite(leg.speed_m_s) and leg.speed_m_s > 0:
                self.speed_m_s = leg.speed_m_s
            self._advance(nav)
        elif leg.kind == "skip":
            self._advance(nav)
        elif leg.kind in ("land", "rtl"):
            return nav.land_step(t_s, dt_s, xy_max=self._speed())
        else:
            self._goto_step(nav, t_s, dt_s, leg)
        return False

    def landing_done(self, nav: Navigator) -> None:
        """After a touchdown: a land or return leg is reached, and the mission is finished."""
        if self.leg is not None and self.leg.kind in ("land", "rtl"):
            self.outbox.append(MissionEvent("reached", self.store.current))
            self._finish(nav)

    def _speed(self) -> float | None:
        return self.speed_m_s if math.isfinite(self.speed_m_s) else None

    def _start_leg(self, nav: Navigator) -> None:
        store = self.store
        home = nav.home.position_ned
        self.leg_seq = store.current
        self.leg = leg = leg_of(store.items[store.current], self.origin, home)
        self.leg_reached_s = None
        if leg.kind in ("goto", "takeoff"):
            target = np.array(leg.target, dtype=float)
            if leg.kind == "takeoff" and not math.isfinite(target[2]):
                target[2] = home[2] - nav.settings.value("MIS_TAKEOFF_ALT")
            nav.target = np.where(np.isfinite(target), target, nav.shaper.p)
            nav.target_yaw = leg.yaw
            nav.phase = Phase.CLIMB if nav.detector.landed else Phase.NONE
        elif leg.kind == "land":
            xy = None if not math.isfinite(leg.target[0]) else leg.target[:2]
            nav.start_landing(xy)
        elif leg.kind == "rtl":
            nav.start_landing(tuple(home[:2]))

    def _goto_step(self, nav: Navigator, t_s: float, dt_s: float, leg: Leg) -> None:
        position = nav.odometry[:3]
        radius_m = nav.acceptance_radius_m(leg.radius_m)
        if nav.phase is Phase.CLIMB:
            nav.move_point(dt_s, np.array([*nav.shaper.p[:2], nav.target[2]]), yaw=nav.target_yaw)
            if abs(position[2] - nav.target[2]) < radius_m:
                nav.phase = Phase.NONE
            return
        nav.move_point(dt_s, nav.target, yaw=nav.target_yaw, xy_max=self._speed())
        if self.leg_reached_s is None:
            if math.dist(nav.target, position) < radius_m:
                self.leg_reached_s = t_s
                self.outbox.append(MissionEvent("reached", self.store.current))
        elif t_s - self.leg_reached_s >= leg.hold_s:
            self._advance(nav)

    def _advance(self, nav: Navigator) -> None:
        store = self.store
        if store.current + 1 >= len(store):
            self._finish(nav)
            return
        store.current += 1
        self.outbox.append(MissionEvent("current", store.current))

    def _finish(self, nav: Navigator) -> None:
        """End the mission: the vehicle holds the last target (the last waypoint reached, as
        PX4 loiters there; on the ground after a touchdown nothing moves)."""
        self.finished = True
        self.leg = None
        nav.say("Mission finished")
