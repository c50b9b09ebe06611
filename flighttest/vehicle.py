"""The flight-test API: a vehicle whose simulated clock the test holds, and waits counted in it.

A test's vehicle stands still in simulated time while the test runs Python: it moves only
inside the API's waits, ``STEP_S`` of simulated time at a step. At each step the test's ground
station asks the vehicle for a fresh report (``Snapshot``), checks the invariants of every
``never`` block, then the wait's condition. Commands, parameters, missions and injected
failures are sent while the clock is held and answered before it moves on, so they take effect
at a simulated moment the test chose, and the vehicle counts its link timeouts in simulated
time (``AP_LINK_SIMTIME``): the same seed flies the same flight, bit for bit, failsafes
included, at any speed (``--sitl-speed``). Clients of the test's own (MAVSDK, MAVProxy on ``mavsdk_address``,
``mavproxy_address``) keep their own timing: use them inside ``free_running()``.

Units: heights above home in m (positive up), positions local NED in m, angles in the names
(``tilt_deg``), times in simulated seconds (``timeout_s``, ``hold_s``, ``at``) unless named
wall.
"""

from __future__ import annotations

import contextlib
import math
import re
import time
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from flighttest.clock import HeldClockClient
from flighttest.gcs import UNUSED_INT, GroundStation
from flighttest.launch import VehicleConfig, VehicleProcesses, Zygote
from flighttest.state import (LANDED_STATES, PX4_MODES, Estimate, Snapshot, Truth, armed,
                              mode_name)
from link.geo import Home, ned_to_geodetic
from link.mavlink import mavlink

M = mavlink
STEP_S = 0.1  # simulated seconds between the checks of a wait
DEFAULT_TIMEOUT_S = 60.0
WALL_START_S, WALL_PER_SIM_S = 30.0, 4.0  # the wall-clock guard of a wait at speed 1
TRAIL_S = 5.0  # the track an expired wait shows
# asked for at every step; HEARTBEAT last, as the vehicle can always build it (the position
# and attitude need a first control tick)
REPORT = (M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, M.MAVLINK_MSG_ID_ATTITUDE,
          M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, M.MAVLINK_MSG_ID_SYS_STATUS,
          M.MAVLINK_MSG_ID_HEARTBEAT)
FAILURE_UNITS = {"gyro": (M.FAILURE_UNIT_SENSOR_GYRO, 0), "accel": (M.FAILURE_UNIT_SENSOR_ACCEL, 0),
                 "mag": (M.FAILURE_UNIT_SENSOR_MAG, 0), "baro": (M.FAILURE_UNIT_SENSOR_BARO, 0),
                 "gps": (M.FAILURE_UNIT_SENSOR_GPS, 0),
                 **{f"motor{i}": (M.FAILURE_UNIT_SYSTEM_MOTOR, i) for i in range(1, 5)}}
FAILURE_TYPES = {"ok": M.FAILURE_TYPE_OK, "off": M.FAILURE_TYPE_OFF,
                 "stuck": M.FAILURE_TYPE_STUCK, "glitch": M.FAILURE_TYPE_WRONG}


class WaitTimeout(AssertionError):
    """A wait ran out of simulated (or, for a wedged vehicle, wall) time; the message says
    what it waited for, the last value, both clocks and the last seconds of the track."""


class InvariantBroken(AssertionError):
    """A ``never`` block's condition became true."""


class Fleet:
    """The vehicles of one test: they share one simulated clock, stepped together."""

    def __init__(self) -> None:
        self.vehicles: list[SitlVehicle] = []

    def step(self, dt_s: float = STEP_S) -> None:
        for vehicle in self.vehicles:
            vehicle._grant(vehicle.t_s + dt_s)
        for vehicle in self.vehicles:
            vehicle._observe()
        for vehicle in self.vehicles:
            vehicle._check_invariants()


class SitlVehicle:
    """One vehicle (a plant and an autopilot process) and the test's ground station to it."""

    def __init__(self, config: VehicleConfig, workdir: Path, zygote: Zygote,
                 fleet: Fleet | None = None) -> None:
        self.config = config
        self.workdir = Path(workdir)
        self.tlog_path = self.workdir / "flight.tlog"
        self.processes = VehicleProcesses(config, self.workdir, zygote, self.tlog_path)
        self.fleet = fleet or Fleet()
        self.fleet.vehicles.append(self)
        self.clock = HeldClockClient(self.processes.clock_in, self.processes.clock_out)
        self.hold = self.clock.wait_hold(30.0, self.processes.check_alive)
        self.gcs = GroundStation(self.processes.links["gcs"], self.processes.check_alive,
                                 lambda: self.t_s, config.system_id)
        self.origin = Home(*config.home) if config.home is not None else Home()
        self.records: list[Snapshot] = []
        self.invariants: list[tuple[Callable[[Snapshot], bool], str]] = []
        self.closed = False
        self._text_mark = 0
        self.gcs.send()  # a HEARTBEAT: the vehicle learns where its ground station is
        # this ground station speaks on the held clock: its silences are simulated time
        self.gcs.set_param("AP_LINK_SIMTIME", 1)
        self._observe(grant=False)

    # --- connection strings for a test's own clients ------------------------------------------

    @property
    def mavsdk_address(self) -> str:
        """Where MAVSDK connects: ``Mavsdk().connect("udpout://...")`` (its own link)."""
        host, port = self.processes.links["api"]
        return f"udpout://{host}:{port}"

    @property
    def mavproxy_address(self) -> str:
        """``mavproxy.py --master=...`` (the API link too: a vehicle serves one client each)."""
        host, port = self.processes.links["api"]
        return f"udpout:{host}:{port}"

    # --- the clock -----------------------------------------------------------------------------

    @property
    def t_s(self) -> float:
        """Simulated time, s."""
        return self.hold.t_us / 1e6

    def _grant(self, until_s: float) -> None:
        self.clock.grant(int(round(until_s * 1e6)))

    def _observe(self, grant: bool = True) -> None:
        if grant:
            speed = self.config.speed or 1.0
            self.hold = self.clock.wait_hold(10.0 + 20.0 * STEP_S / min(speed, 1.0),
                                             self.processes.check_alive)
        self.gcs.refresh(REPORT)
        latest = self.gcs.latest
        heartbeat, status = latest["HEARTBEAT"], latest["SYS_STATUS"]
        position, attitude = latest.get("LOCAL_POSITION_NED"), latest.get("ATTITUDE")
        estimate = None if position is None or attitude is None else Estimate(
            np.array([position.x, position.y, position.z]),
            np.array([position.vx, position.vy, position.vz]),
            np.array([attitude.roll, attitude.pitch, attitude.yaw]))
        home = latest.get("HOME_POSITION")
        self.snapshot = Snapshot(
            t_s=self.t_s, truth=Truth.from_state(self.hold.state), estimate=estimate,
            armed=armed(heartbeat), mode=mode_name(heartbeat),
            landed=LANDED_STATES.get(latest["EXTENDED_SYS_STATE"].landed_state, "undefined"),
            armable=bool(status.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK),
            home_ned=None if home is None else np.array([home.x, home.y, home.z]),
            battery_pct=math.nan if status.battery_remaining < 0 else status.battery_remaining,
            battery_v=math.nan if status.voltage_battery == 65535 else status.voltage_battery / 1e3)
        self.records.append(self.snapshot)

    def _check_invariants(self) -> None:
        for broken, what in self.invariants:
            if broken(self.snapshot):
                raise InvariantBroken(f"never {what}: it happened at t = {self.t_s:.2f} s "
                                      f"(simulated)\n{self._trail()}")

    def run_for(self, seconds: float) -> Snapshot:
        """Let ``seconds`` of simulated time pass; the snapshot at the end."""
        end = self.t_s + seconds
        while self.t_s < end - 1e-9:
            self.fleet.step(min(STEP_S, end - self.t_s))
        return self.snapshot

    @contextlib.contextmanager
    def free_running(self) -> Iterator[None]:
        """Let the clock run on its own (at the vehicle's speed) inside the block, for a test's
        own clients (MAVSDK, MAVProxy), which keep their own timing; held again after it.
        Inside, the link timeouts count wall time too (``AP_LINK_SIMTIME`` 0), as those
        clients send on the wall clock."""
        self.gcs.set_param("AP_LINK_SIMTIME", 0)
        self.clock.grant(None)
        try:
            yield
        finally:
            self.clock.grant(0)  # held at the next tick
            self._observe()
            if not self.closed:
                self.gcs.set_param("AP_LINK_SIMTIME", 1)

    # --- waits ---------------------------------------------------------------------------------

    def wait_until(self, condition: Callable[[Snapshot], bool], what: str,
                   timeout_s: float = DEFAULT_TIMEOUT_S, hold_s: float = 0.0,
                   value: Callable[[Snapshot], object] | None = None) -> Snapshot:
        """Step until ``condition(snapshot)`` has held for ``hold_s`` (simulated s); the
        snapshot then. ``WaitTimeout`` after ``timeout_s`` of simulated time, or when the wall
        clock shows the vehicle wedged; ``value`` (a snapshot's value) goes in its message."""
        began_s, began_wall = self.t_s, time.monotonic()
        wall_limit = WALL_START_S + WALL_PER_SIM_S * timeout_s / min(self.config.speed or 1.0, 1.0)
        since = None
        while True:
            snapshot = self.snapshot
            if condition(snapshot):
                since = snapshot.t_s if since is None else since
                if snapshot.t_s - since >= hold_s - 1e-9:
                    return snapshot
            else:
                since = None
            waited = snapshot.t_s - began_s
            if waited >= timeout_s - 1e-9 or time.monotonic() - began_wall > wall_limit:
                wall = time.monotonic() - began_wall
                why = (f"not within {timeout_s:g} s of simulated time" if waited >= timeout_s - 1e-9
                       else f"the vehicle's clock stalled: {wall:.1f} s of wall time passed")
                last = "" if value is None else f"; last value {_show(value(snapshot))}"
                raise WaitTimeout(f"waited for {what}{'' if not hold_s else f' for {hold_s:g} s'}"
                                  f": {why}{last} (t = {snapshot.t_s:.2f} s simulated, waited "
                                  f"{waited:.2f} s simulated, {wall:.2f} s wall)\n{self._trail()}")
            self.fleet.step(min(STEP_S, max(timeout_s - waited, 1e-6)))

    def wait_armable(self, timeout_s: float = DEFAULT_TIMEOUT_S) -> Snapshot:
        """Until the pre-arm checks pass (the estimator aligned, a position)."""
        return self.wait_until(lambda s: s.armable, "the pre-arm checks to pass", timeout_s)

    def wait_altitude(self, lo_m: float, hi_m: float, hold_s: float = 0.0,
                      timeout_s: float = DEFAULT_TIMEOUT_S) -> Snapshot:
        """Until the vehicle's height above home lies in [``lo_m``, ``hi_m``] (for ``hold_s``)."""
        return self.wait_until(lambda s: lo_m <= s.height_m <= hi_m,
                               f"height {lo_m:g}..{hi_m:g} m above home", timeout_s, hold_s,
                               lambda s: f"{s.height_m:.2f} m")

    def wait_position(self, north_m: float, east_m: float, down_m: float, radius_m: float = 0.5,
                      hold_s: float = 0.0, timeout_s: float = DEFAULT_TIMEOUT_S) -> Snapshot:
        """Until the vehicle's position is within ``radius_m`` of (north, east, down) local NED."""
        target = np.array([north_m, east_m, down_m])

        def distance(s: Snapshot) -> float:
            p = s.truth.position_ned if s.estimate is None else s.estimate.position_ned
            return float(np.linalg.norm(p - target))
        return self.wait_until(lambda s: distance(s) <= radius_m,
                               f"within {radius_m:g} m of NED ({north_m:g}, {east_m:g}, "
                               f"{down_m:g}) m", timeout_s, hold_s,
                               lambda s: f"{distance(s):.2f} m away")

    def wait_mode(self, mode: str, timeout_s: float = DEFAULT_TIMEOUT_S) -> Snapshot:
        """Until the vehicle flies in PX4 mode ``mode`` (e.g. "LOITER", "RTL", "LAND")."""
        return self.wait_until(lambda s: s.mode == mode, f"mode {mode}", timeout_s,
                               value=lambda s: s.mode)

    def wait_landed(self, timeout_s: float = DEFAULT_TIMEOUT_S) -> Snapshot:
        """Until the vehicle says it is on the ground."""
        return self.wait_until(lambda s: s.landed == "on_ground", "landed", timeout_s,
                               value=lambda s: s.landed)

    def wait_disarmed(self, timeout_s: float = DEFAULT_TIMEOUT_S) -> Snapshot:
        """Until the vehicle is disarmed."""
        return self.wait_until(lambda s: not s.armed, "disarmed", timeout_s,
                               value=lambda s: "armed" if s.armed else "disarmed")

    def wait_statustext(self, pattern: str, timeout_s: float = DEFAULT_TIMEOUT_S) -> str:
        """Until a STATUSTEXT matching the regular expression ``pattern`` arrives (counting
        those since the last command this API sent); its text."""
        regex = re.compile(pattern)
        found: list[str] = []

        def seen(_s: Snapshot) -> bool:
            found[:] = [t.text for t in self.gcs.texts[self._text_mark:] if regex.search(t.text)]
            return bool(found)
        self.wait_until(seen, f"a STATUSTEXT matching {pattern!r}", timeout_s,
                        value=lambda s: [t.text for t in self.gcs.texts[self._text_mark:]][-5:])
        return found[0]

    def wait_reached(self, seq: int, timeout_s: float = DEFAULT_TIMEOUT_S) -> Snapshot:
        """Until mission item ``seq`` is reached (MISSION_ITEM_REACHED)."""
        return self.wait_until(lambda s: seq in self.gcs.reached, f"mission item {seq} reached",
                               timeout_s, value=lambda s: self.gcs.reached[-3:])

    @contextlib.contextmanager
    def never(self, condition: Callable[[Snapshot], bool], what: str) -> Iterator[None]:
        """Inside the block, fail the test (``InvariantBroken``) at the first step at which
        ``condition(snapshot)`` is true, e.g. ``never(lambda s: s.truth.tilt_deg > 35,
        "tilt above 35 deg")``."""
        entry = (condition, what)
        self.invariants.append(entry)
        try:
            self._check_invariants()
            yield
        finally:
            self.invariants.remove(entry)

    # --- commands ------------------------------------------------------------------------------

    def _command(self, command: int, *params: float, frame: int | None = None) -> None:
        self._text_mark = len(self.gcs.texts)
        self.gcs.command(command, *params, frame=frame)
        self._observe(grant=False)

    def arm(self, force: bool = False) -> None:
        """Arm (``CommandRefused`` with the vehicle's reason when it refuses)."""
        self._command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196 if force else 0)

    def disarm(self, force: bool = False) -> None:
        self._command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196 if force else 0)

    def takeoff(self, height_m: float) -> None:
        """Take off to ``height_m`` above home (PX4's Takeoff mode; arm first)."""
        self._command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, UNUSED_INT, UNUSED_INT, height_m,
                      frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)

    def goto(self, north_m: float, east_m: float, down_m: float, yaw_deg: float = math.nan) -> None:
        """Fly to local NED (north, east, down) m and hold there (MAV_CMD_DO_REPOSITION)."""
        lat, lon, alt = ned_to_geodetic(north_m, east_m, down_m, self.origin)
        self._command(M.MAV_CMD_DO_REPOSITION, -1, 0, 0, math.radians(yaw_deg) if
                      math.isfinite(yaw_deg) else math.nan, round(lat * 1e7), round(lon * 1e7),
                      alt, frame=M.MAV_FRAME_GLOBAL)

    def offboard(self, north_m: float, east_m: float, down_m: float,
                 yaw_deg: float = math.nan) -> None:
        """Fly to local NED (north, east, down) m in PX4's Offboard mode: the setpoint
        (SET_POSITION_TARGET_LOCAL_NED) goes with every step from now on, as an offboard
        computer streams it; ``offboard_stop()`` ends the stream (the vehicle then holds after
        COM_OF_LOSS_T)."""
        ignore = (M.POSITION_TARGET_TYPEMASK_VX_IGNORE | M.POSITION_TARGET_TYPEMASK_VY_IGNORE
                  | M.POSITION_TARGET_TYPEMASK_VZ_IGNORE | M.POSITION_TARGET_TYPEMASK_AX_IGNORE
                  | M.POSITION_TARGET_TYPEMASK_AY_IGNORE | M.POSITION_TARGET_TYPEMASK_AZ_IGNORE
                  | M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
                  | (0 if math.isfinite(yaw_deg) else M.POSITION_TARGET_TYPEMASK_YAW_IGNORE))
        self.gcs.stream = (M.MAVLink_set_position_target_local_ned_message(
            0, self.config.system_id, 1, M.MAV_FRAME_LOCAL_NED, ignore, north_m, east_m, down_m,
            0, 0, 0, 0, 0, 0, math.radians(yaw_deg) if math.isfinite(yaw_deg) else 0.0, 0),)
        if self.snapshot.mode != "OFFBOARD":
            self.gcs.send()  # PX4 takes Offboard only with a setpoint already streaming
            self.set_mode("OFFBOARD")

    def offboard_stop(self) -> None:
        """Stop streaming the offboard setpoint."""
        self.gcs.stream = ()

    def sticks(self, pitch: float = 0.0, roll: float = 0.0, throttle: float = 0.5,
               yaw: float = 0.0) -> None:
        """Hold the sticks (pitch forward, roll right, yaw clockwise in -1..1; throttle 0..1,
        0.5 its centre): MANUAL_CONTROL goes with every step from now on, as a remote's
        stream; ``sticks_off()`` ends it (the vehicle's RC loss after COM_RC_LOSS_T)."""
        self.gcs.stream = (M.MAVLink_manual_control_message(
            self.config.system_id, round(pitch * 1000), round(roll * 1000),
            round(throttle * 1000), round(yaw * 1000), 0),)

    def sticks_off(self) -> None:
        """Stop streaming the sticks."""
        self.gcs.stream = ()

    def land(self) -> None:
        self._command(M.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)

    def rtl(self) -> None:
        self._command(M.MAV_CMD_NAV_RETURN_TO_LAUNCH)

    def set_mode(self, mode: str) -> None:
        """Switch to PX4 mode ``mode`` (e.g. "LOITER", "POSCTL")."""
        if mode not in PX4_MODES:
            raise ValueError(f"set_mode: mode one of {', '.join(PX4_MODES)}, got {mode!r}")
        main, sub = PX4_MODES[mode]
        self._command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)

    def upload_mission(self, waypoints: list[tuple[float, float, float]],
                       speed_m_s: float | None = None) -> None:
        """Upload a mission of waypoints (north m, east m, height above home m) in local NED."""
        items = []
        for seq, (north, east, height) in enumerate(waypoints):
            lat, lon, _ = ned_to_geodetic(north, east, 0.0, self.origin)
            items.append(M.MAVLink_mission_item_int_message(
                self.config.system_id, 1, seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, math.nan, 0, math.nan, round(lat * 1e7),
                round(lon * 1e7), height, 0))
        if speed_m_s is not None:
            items.insert(0, M.MAVLink_mission_item_int_message(
                self.config.system_id, 1, 0, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED,
                0, 1, 1, speed_m_s, -1, 0, 0, 0, 0, 0))
            for seq, item in enumerate(items):
                item.seq = seq
        self._text_mark = len(self.gcs.texts)
        self.gcs.upload_mission(items)

    def upload_fence(self, polygons: list[tuple[bool, list[tuple[float, float]]]] = (),
                     circles: list[tuple[bool, tuple[float, float], float]] = ()) -> None:
        """Upload a geofence (MISSION_TYPE_FENCE): ``polygons`` as (inclusion, [(north m,
        east m), ...]), ``circles`` as (inclusion, (north m, east m), radius m), local NED."""
        rows = []
        for inclusion, corners in polygons:
            command = (M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION if inclusion
                       else M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
            rows += [(command, len(corners), north, east) for north, east in corners]
        for inclusion, (north, east), radius in circles:
            rows.append((M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION if inclusion
                         else M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, radius, north, east))
        items = []
        for seq, (command, param1, north, east) in enumerate(rows):
            lat, lon, _ = ned_to_geodetic(north, east, 0.0, self.origin)
            items.append(M.MAVLink_mission_item_int_message(
                self.config.system_id, 1, seq, M.MAV_FRAME_GLOBAL_INT, command, 0, 1, param1,
                0, 0, 0, round(lat * 1e7), round(lon * 1e7), 0.0, M.MAV_MISSION_TYPE_FENCE))
        self._text_mark = len(self.gcs.texts)
        self.gcs.upload_mission(items, M.MAV_MISSION_TYPE_FENCE)

    def start_mission(self) -> None:
        self._command(M.MAV_CMD_MISSION_START, 0, 0)

    def inject(self, unit: str, failure: str, at: float | None = None) -> None:
        """Make ``unit`` (gyro, accel, mag, baro, gps, motor1..motor4) fail as ``failure``
        (off, stuck, glitch; ok ends it) at simulated time ``at`` (s; None: now), with
        MAV_CMD_INJECT_FAILURE (SYS_FAILURE_EN is set to 1 for it, as PX4 needs)."""
        if unit not in FAILURE_UNITS or failure not in FAILURE_TYPES:
            raise ValueError(f"inject(unit, failure): unit one of {', '.join(FAILURE_UNITS)}, "
                             f"failure one of {', '.join(FAILURE_TYPES)}; got {unit!r}, "
                             f"{failure!r}")
        if at is not None:
            if at < self.t_s - 1e-9:
                raise ValueError(f"inject(at={at:g}): simulated time is already {self.t_s:.2f} s")
            self.run_for(at - self.t_s)
        if self.gcs.get_param("SYS_FAILURE_EN") != 1:
            self.gcs.set_param("SYS_FAILURE_EN", 1)
        kind, instance = FAILURE_UNITS[unit]
        self._command(M.MAV_CMD_INJECT_FAILURE, kind, FAILURE_TYPES[failure], instance)

    def set_battery(self, charge_pct: float | None = None, drain_s: float | None = None,
                    min_pct: float | None = None) -> None:
        """The plant's pack now: its charge (0..100 %, at the held tick), its drain
        (SIM_BAT_DRAIN: s to empty it while armed, 0 the physical drain) and the charge it
        never falls below (SIM_BAT_MIN_PCT); None leaves one as it is."""
        if self.config.battery != "pack":
            raise ValueError("set_battery: the vehicle flies an ideal supply (battery='pack')")
        if charge_pct is not None:
            if not 0.0 <= charge_pct <= 100.0:
                raise ValueError(f"set_battery(charge_pct={charge_pct!r}): takes 0..100")
            self.clock.fault(battery_pct=float(charge_pct))
        for name, value in (("SIM_BAT_DRAIN", drain_s), ("SIM_BAT_MIN_PCT", min_pct)):
            if value is not None:
                self.gcs.set_param(name, value)

    @contextlib.contextmanager
    def params(self, **values: float) -> Iterator[dict[str, float]]:
        """Set parameters for the block and restore their values after it; yields the old ones."""
        old: dict[str, float] = {}
        try:
            for name, value in values.items():
                old[name] = self.gcs.get_param(name)
                self.gcs.set_param(name, value)
            yield dict(old)
        finally:
            if not self.closed:
                for name, value in old.items():
                    self.gcs.set_param(name, value)

    @contextlib.contextmanager
    def silent(self) -> Iterator[None]:
        """No ground-station HEARTBEAT inside the block: the vehicle loses its ground station."""
        self.gcs.heartbeats = False
        try:
            yield
        finally:
            self.gcs.heartbeats = True

    # --- what the test reads -------------------------------------------------------------------

    def truth(self) -> Truth:
        """The plant's true state now."""
        return self.snapshot.truth

    def estimate(self) -> Estimate | None:
        """What the vehicle reports of its own state now (None before it has an estimate)."""
        return self.snapshot.estimate

    @property
    def texts(self) -> list[str]:
        """Every STATUSTEXT received, in order."""
        return [t.text for t in self.gcs.texts]

    def _trail(self) -> str:
        """The last ``TRAIL_S`` of the track, a line a second."""
        lines = ["  t [s]   north   east    down  height [m]  mode"]
        last = None
        for s in self.records:
            if s.t_s < self.t_s - TRAIL_S - 1e-9 or (last is not None and s.t_s - last < 1.0 - 1e-9
                                                     and s is not self.records[-1]):
                continue
            last = s.t_s
            n, e, d = s.truth.position_ned
            lines.append(f"  {s.t_s:6.2f} {n:7.2f} {e:6.2f} {d:7.2f} {s.height_m:8.2f}     "
                         f"{s.mode}{' armed' if s.armed else ''}")
        return "\n".join(lines)

    def close(self) -> dict[str, int]:
        """Stop the processes; their exit codes."""
        if self.closed:
            return {}
        self.closed = True
        self.gcs.close()
        return self.processes.close()


def _show(value) -> str:
    return value if isinstance(value, str) else repr(value)
