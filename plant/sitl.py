"""The plant process: the ST-450 simulated behind a MAVLink socket (PX4-style HIL contract).

Every control tick the plant sends one datagram stamped with its clock (``time_usec``):
HIL_SENSOR (what its sensors read: ``plant.sensors.suite``, with the profile's noise, biases,
rates and delays; ``fields_updated`` names the sensors with a new reading), ODOMETRY (the true
state, for an autopilot that flies the truth) and, when a fix arrives, HIL_GPS (stamped with the
time the fix was taken); the autopilot answers with one HIL_ACTUATOR_CONTROLS echoing the
datagram's stamp.

* Lockstep: the plant's ``time_usec`` is the only clock. The plant steps when the answer to the
  current tick arrives; if none arrives within ``resend_s`` it sends the tick again (the
  autopilot answers a repeated tick from its cache, so a datagram lost either way costs one
  timeout, never a stall). An autopilot silent for ``dead_after_s`` is reported on stderr.
* Real time: ticks follow the wall clock at the control rate; each uses the latest actuator
  message, held (zero-order) when none came. If none came for ``motor_timeout_s``, the plant
  spins the motors down (actuator stream lost).
* Paced lockstep (``pace``): lockstep, but never faster than ``pace`` times the wall clock, for
  ground stations and people watching.
* Held clock (``plant.held_clock``): lockstep whose time passes only as far as the process's
  parent grants it (a flight test holds it while it talks to the vehicle); the time held
  counts toward the pace of the step granted next, up to that step's time at pace.

Link impairments (``sensor_link``, ``actuator_link``: delay, jitter, loss per direction, seeded
by ``link_seed``) act at the plant's edge: in lockstep in simulated time, so a seed gives the
same flight; in real time on the wall clock. In lockstep a delayed or lost sample means no
message that tick (the motors hold their last command); a sample that arrives late is sent
stamped with the current tick, so the autopilot's clock stays the plant's while its data is
old. Delayed actuator answers take effect at the physics step their delay ends in. Each
applied command's loop latency (simulated time from its sensor sample to its effect) is kept.

The process starts when the autopilot first speaks (any message), from the configured state.
``battery``: ``pack`` flies the airframe's pack (``plant.battery_link``), ``ideal`` the paper's.

Input checks: an actuator message whose values are outside ``link.hil``'s ranges (non-finite
or out-of-range controls, undefined flags, a stamp beyond 2^52 us) is treated as a lost packet:
never flown, counted in ``stats["invalid_actuator_messages"]`` and named once on stderr. A
valid one for another tick than the current one is stale (counted, not flown). The plant never
sends what the autopilot would drop: a state whose ODOMETRY falls outside those ranges (not
finite in float32, or ten times past the divergence bound) ends the flight as diverged at
once, so a lockstep pair cannot wait forever for an answer the autopilot will not give.
"""

from __future__ import annotations

import sys
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from link.geo import Home
from link.hil import PROBLEMS, VALID, actuator_command, problem, sendable_state
from link.hil_sensors import W_FIELDS, W_GPS_NEW, W_SENSOR, hil_gps
from link.mavlink import UdpEndpoint, mavlink
from link.shaping import DelayLine, Impairment
from plant.airframe import Airframe
from plant.battery_link import onboard_battery
from plant.held_clock import HeldClock
from plant import lockstep
from plant.motors import trim_integral
from plant.sensors.errors import warm_up_errors
from plant.sensors.profile import SensorProfile, load_sensors
from plant.sensors.suite import GPS, S_DELAY, SensorSuite
from plant.state import initial_state
from plant.vehicle import Plant
from plant.wind import Wind, WindParams, warm_up_gusts

DIVERGED = 1e5  # m, m/s: a state this far out is a crashed simulation, not a flight
STATS_TICKS = 100_000  # per-tick statistics kept: 200 s at 500 Hz


@dataclass(frozen=True)
class PlantConfig:
    """How the plant process runs. Rates in Hz, times in s, positions NED in m."""

    airframe: Airframe
    control_rate_hz: float = 500.0
    physics_rate_hz: float = 1000.0
    actuator: str = "esc"
    wind: WindParams = WindParams()
    seed: int = 0
    start_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start_hovering: bool = False
    ground: bool = True
    duration_s: float | None = None
    realtime: bool = False
    pace: float | None = None
    home: Home = Home()
    sensors: SensorProfile = field(default_factory=load_sensors)
    sensor_seed: int = 0
    resend_s: float = 0.02
    dead_after_s: float = 1.0
    partner_timeout_s: float = 10.0
    motor_timeout_s: float = 0.5
    spin_s: float = 0.0005
    sensor_link: Impairment = Impairment()
    actuator_link: Impairment = Impairment()
    link_seed: int = 0
    log_path: Path | None = None
    battery: str = "ideal"
    battery_start_pct: float = 100.0

    @property
    def substeps(self) -> int:
        n = round(self.physics_rate_hz / self.control_rate_hz)
        if n < 1 or abs(n * self.control_rate_hz - self.physics_rate_hz) > 1e-9 * self.physics_rate_hz:
            raise ValueError(f"control rate {self.control_rate_hz:g} Hz must be an integer divisor "
                             f"of the physics rate {self.physics_rate_hz:g} Hz")
        return n

    @property
    def tick_us(self) -> int:
        us = 1e6 / self.control_rate_hz
        if abs(us - round(us)) > 1e-9:
            raise ValueError(f"control rate {self.control_rate_hz:g} Hz has no whole-microsecond period")
        return int(round(us))

    def initial_state(self, n_vehicles: int | None = None) -> np.ndarray:
        """The state the flight starts from: at ``start_ned_m``, level, at rest or trimmed in hover."""
        af = self.airframe
        hover = af.hover_speed_rad_s if self.start_hovering else 0.0
        return initial_state(self.start_ned_m, hover, n_vehicles, trim_integral(hover, af))

    def sensor_suite(self, x0: np.ndarray) -> SensorSuite:
        """The vehicle's seeded sensors, run up to tick 0 on the state ``x0``."""
        return SensorSuite(self.sensors, self.airframe, self.home, self.tick_us / 1e6,
                           self.sensor_seed, x0, 0.0 if self.ground else None)

    def wind_model(self) -> Wind | None:
        """The seeded wind stream at the physics step (None when calm)."""
        return None if self.wind.calm else Wind(self.wind, 1.0 / self.physics_rate_hz, self.seed)


class PlantProcess:
    """The plant's loop around a ``Plant``; ``run`` returns when stopped or the duration is flown."""

    def __init__(self, config: PlantConfig, endpoint: UdpEndpoint,
                 clock: HeldClock | None = None) -> None:
        if clock is not None and config.realtime:
            raise ValueError("a held clock needs lockstep: the wall clock cannot be held")
        self.config = config
        self.clock = clock
        self.link = endpoint
        self.plant = Plant(config.airframe, config.physics_rate_hz, actuator=config.actuator,
                           wind=config.wind_model(), state=config.initial_state(),
                           ground_z_m=0.0 if config.ground else None)
        self.battery = onboard_battery(config.airframe, config.battery,
                                       config.battery_start_pct / 100, self.plant.params,
                                       config.tick_us / 1e6)
        self.substeps = config.substeps
        self.tick_us = config.tick_us
        self.sensors = config.sensor_suite(self.plant.state[0])
        self.gps_delay_us = int(self.sensors.packed[S_DELAY + GPS]) * self.tick_us
        self.impaired = not (config.sensor_link.perfect and config.actuator_link.perfect)
        self.sensor_line = DelayLine(config.sensor_link, config.link_seed)
        self.actuator_line = DelayLine(config.actuator_link, config.link_seed + 1)
        self.command = np.zeros(4)
        self.tick = 0
        self.stopping = self.motors_off_reported = False
        self.sample_of_stamp: dict[int, float] = {}
        self.stats = {"ticks": 0, "resends": 0, "sensor_messages": 0, "actuator_messages": 0,
                      "stale_actuator_messages": 0, "invalid_actuator_messages": 0,
                      "sensor_lost": 0, "actuator_lost": 0, "diverged": False,
                      "autopilot_lost": False}
        self.invalid_reported = self.warmed = False
        # of the latest STATS_TICKS (a ground-station session runs for hours; every scenario
        # flight is whole): each applied command's loop latency, each tick's wall time (s)
        self.latencies: deque = deque(maxlen=STATS_TICKS)
        # per tick (in runs of rows): the stamp, the state before the tick, the command flown
        self.log: dict[str, list[np.ndarray]] = {"t_us": [], "state": [], "command": []}

    @property
    def time_s(self) -> float:
        return self.tick * self.tick_us / 1e6

    def stop(self, *_args) -> None:
        self.stopping = True

    def warm_up(self) -> None:
        """Load the compiled kernels (numba cache) on a scratch copy, so tick 0 is not late
        (once: ``run`` skips it when it was done)."""
        if self.warmed:
            return
        self.warmed = True
        scratch = Plant(self.config.airframe, self.config.physics_rate_hz,
                        actuator=self.config.actuator, state=self.plant.state.copy())
        scratch.step(np.zeros(4), 1)
        warm_up_gusts()
        warm_up_errors()
        self.link.hot.warm_up()
        lockstep.CompiledLoop(self).run(0, 0)  # no ticks: loads the kernel

    def _report_senders(self) -> None:
        """Say once that other senders are ignored, and when a new autopilot took over."""
        link = self.link
        if link.first_foreign is not None and not self.foreign_reported:
            host, port = link.first_foreign
            print(f"plant: ignoring datagrams from udp:{host}:{port} (serving the autopilot at "
                  f"udp:{link.peer[0]}:{link.peer[1]})", file=sys.stderr, flush=True)
            self.foreign_reported = True
        if link.peer != self.served:
            self.served = link.peer
            print(f"plant: autopilot now at udp:{link.peer[0]}:{link.peer[1]}", file=sys.stderr,
                  flush=True)

    # -- messages -------------------------------------------------------------------------

    def _read_sensors(self, x: np.ndarray) -> np.ndarray:
        """The wire row the sensors deliver at this tick (they read every tick, whatever the
        link does with the datagram)."""
        return self.sensors.row(self.tick, x, self.plant.last_wind)

    def _send_sample(self, stamp_us: int, x: np.ndarray, row: np.ndarray, sample_s: float) -> None:
        """Send the sensor datagram of a sample (state ``x`` and the wire row ``row`` its
        sensors delivered at ``sample_s``) stamped ``stamp_us``: HIL_SENSOR, ODOMETRY and, with
        a new fix, HIL_GPS stamped when the fix was taken (MAVLink allows packets back to back)."""
        datagram = self.link.hot.sensor_datagram(stamp_us, row[W_SENSOR:W_SENSOR + 13], x[:13],
                                                 int(row[W_FIELDS]))
        if row[W_GPS_NEW]:
            taken_us = max(0, round(sample_s * 1e6) - self.gps_delay_us)
            datagram += hil_gps(self.link.mav, taken_us, row).pack(self.link.mav)
        self.link.send_bytes(datagram)
        self.sample_of_stamp[stamp_us] = sample_s
        self.stats["sensor_messages"] += 1

    def _answers(self, datagrams: list[bytes]) -> list[tuple[int, np.ndarray]]:
        """(stamp, motor commands) of the valid actuator messages among ``datagrams``; the
        invalid ones are counted and dropped (``link.hil.problem``)."""
        out = []
        for data in datagrams:
            fast = self.link.hot.actuators(data)  # the common case: one valid answer
            if fast is not None:
                out.append(fast[:2])
                continue
            for m in self.link.parse(data):
                if m.get_type() != "HIL_ACTUATOR_CONTROLS":
                    if self.battery is not None:
                        self.battery.handle(m)
                    continue
                code = problem(m)
                if code == VALID:
                    out.append((m.time_usec, actuator_command(m)[0]))
                else:
                    self._refuse(code)
        self.stats["actuator_messages"] += len(out)
        return out

    def _refuse(self, code: int) -> None:
        """Count an actuator message with invalid values; say so the first time."""
        self.stats["invalid_actuator_messages"] += 1
        if not self.invalid_reported:
            print(f"plant: dropping HIL_ACTUATOR_CONTROLS with invalid values ({PROBLEMS[code]}); "
                  f"they are counted, never flown", file=sys.stderr, flush=True)
            self.invalid_reported = True

    def _apply(self, stamp_us: int, command: np.ndarray, now_s: float) -> None:
        self.command = command
        sample_s = self.sample_of_stamp.pop(stamp_us, None)
        if sample_s is not None:
            self.latencies.append(now_s - sample_s)

    # -- lockstep ---------------------------------------------------------------------------

    def _exchange(self, stamp_us: int, x: np.ndarray, row: np.ndarray, sample_s: float,
                  sent: bool = False, received: list[bytes] | None = None) -> np.ndarray | None:
        """Send a sample (unless ``sent``: the compiled loop did) and wait for its answer
        (resending on timeout; ``received``: datagrams already read); None if stopped."""
        if not sent:
            self._send_sample(stamp_us, x, row, sample_s)
        began = last_send = time.monotonic()
        reported = False
        # a stop lets the tick in flight finish (an answering autopilot takes a millisecond),
        # so the log ends with whole ticks however the signal falls
        while not self.stopping or time.monotonic() - began < self.config.resend_s:
            if received:
                datagrams, received = received, None
            else:
                datagrams = self.link.receive_datagrams(self.config.resend_s, self.config.spin_s)
            for stamp, command in self._answers(datagrams):
                if stamp == stamp_us:
                    if reported:
                        print("plant: autopilot answering again", file=sys.stderr, flush=True)
                    return command
                self.stats["stale_actuator_messages"] += 1
            now = time.monotonic()
            if now - last_send >= self.config.resend_s:
                self.stats["resends"] += 1
                self._send_sample(stamp_us, x, row, sample_s)
                last_send = now
            if not reported and now - began >= self.config.dead_after_s:
                gone = "; its port is closed" if self.link.peer_gone else ""
                print(f"plant: no answer from the autopilot for {now - began:.1f} s "
                      f"(tick {self.tick}, t = {self.time_s:.3f} s{gone})", file=sys.stderr, flush=True)
                reported = True
            if now - began >= self.config.partner_timeout_s:
                self._give_up(now - began)
                return None
        return None

    def _give_up(self, silent_s: float) -> None:
        """End the flight: no autopilot answered for ``partner_timeout_s``."""
        print(f"plant: no autopilot for {silent_s:.1f} s: flight ended", file=sys.stderr, flush=True)
        self.stats["autopilot_lost"] = True
        self.stopping = True

    def _lockstep_tick(self) -> bool:
        """One control tick in lockstep (or the rest of the one the compiled loop handed
        back, ``self.handed_back``); False if stopped."""
        stamp = self.tick * self.tick_us
        x = self.plant.state[0]
        if self.handed_back is not None:
            reason, datagram = self.handed_back
            self.handed_back = None
            row = self.sensors.out.copy()  # read by the compiled loop
            if reason != lockstep.GPS_FIX:  # the sample is sent
                self.stats["sensor_messages"] += 1
                command = self._exchange(stamp, x, row, self.time_s, sent=True,
                                         received=None if datagram is None else [datagram])
                if command is None:
                    return False
                self._apply(stamp, command, self.time_s)
                self.plant.step(self.command, self.substeps)
                return True
        else:
            row = self._read_sensors(x)
        if not self.impaired:
            command = self._exchange(stamp, x, row, self.time_s)
            if command is None:
                return False
            self._apply(stamp, command, self.time_s)
            self.plant.step(self.command, self.substeps)
            return True
        self.sensor_line.push(self.time_s, (self.time_s, x.copy(), row))
        arrived = self.sensor_line.pop(self.time_s)
        if arrived:
            sample_s, sample, sample_row = arrived[-1]
            command = self._exchange(stamp, sample, sample_row, sample_s)
            if command is None:
                return False
            self.actuator_line.push(self.time_s, (stamp, command))
        dt = self.plant.dt_s
        for i in range(self.substeps):  # an answer takes effect at the step its delay ends in
            for answer_stamp, command in self.actuator_line.pop(self.time_s + i * dt):
                self._apply(answer_stamp, command, self.time_s + i * dt)
            self.plant.step(self.command, 1)
        return True

    # -- real time --------------------------------------------------------------------------

    def _realtime_tick(self, start: float) -> bool:
        """One control tick on the wall clock: sample, integrate the held command, wait."""
        stamp = self.tick * self.tick_us
        now = time.monotonic()
        for answer_stamp, command in self.actuator_line.pop(now):
            self._apply(answer_stamp, command, self.time_s)
        if now - self.last_actuator_wall > self.config.motor_timeout_s:
            self.command = np.zeros(4)  # actuator stream lost: spin the motors down
            if not self.motors_off_reported:
                print(f"plant: actuator stream lost for {now - self.last_actuator_wall:.1f} s: "
                      f"motors off", file=sys.stderr, flush=True)
                self.motors_off_reported = True
        else:
            self.motors_off_reported = False
        if now - self.last_actuator_wall >= self.config.partner_timeout_s:
            self._give_up(now - self.last_actuator_wall)
            return False
        x = self.plant.state[0]
        self.sensor_line.push(now, (stamp, x.copy(), self._read_sensors(x), self.time_s))
        self.plant.step(self.command, self.substeps)
        deadline = start + (self.tick + 1) * self.tick_us / 1e6
        while not self.stopping:
            now = time.monotonic()
            for sample_stamp, x, row, sample_s in self.sensor_line.pop(now):
                self._send_sample(sample_stamp, x, row, sample_s)
            if now >= deadline:
                return True
            wake = deadline if self.sensor_line.next_delivery() is None else min(
                deadline, self.sensor_line.next_delivery())
            for answer in self._answers(self.link.receive_datagrams(max(0.0, wake - now))):
                self.last_actuator_wall = time.monotonic()
                self.actuator_line.push(self.last_actuator_wall, answer)
        return False

    # -- the held clock ---------------------------------------------------------------------

    def _hold(self) -> float:
        """Hold at this tick until the parent grants more time (``plant.held_clock``); the wall
        time held, s. The autopilot is probed with a HEARTBEAT every 0.2 s meanwhile, so it
        counts the plant as paused, not lost."""
        began = time.monotonic()
        t_us = self.tick * self.tick_us
        self.clock.report(t_us, self.tick, self.plant.state[0])
        answered = self.clock.grants
        heartbeat = self.link.mav.heartbeat_encode(mavlink.MAV_TYPE_GENERIC,
                                                   mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        last_probe = -1.0
        while self.clock.holds_at(t_us) and not self.stopping and not self.clock.closed:
            if time.monotonic() - last_probe >= 0.2:
                self.link.send(heartbeat)
                last_probe = time.monotonic()
                self._answers(self.link.receive_datagrams(0.0))  # its parameters only
            self.clock.wait(0.2)
            for fault in self.clock.take_faults():  # a test's, at this tick
                if self.battery is not None:
                    self.battery.set_charge(fault["battery_pct"] / 100)
            if self.clock.grants != answered and self.clock.holds_at(t_us):
                self.clock.report(t_us, self.tick, self.plant.state[0])  # a grant held here
                answered = self.clock.grants
        if self.clock.closed:
            print("plant: the clock's parent is gone: stopping", file=sys.stderr, flush=True)
            self.stopping = True
        return time.monotonic() - began

    def _pace_credit(self, held_s: float) -> float:
        """How far a hold of ``held_s`` (wall s) moves the pace's schedule on (s): the parent's
        time to think counts toward the granted step's time at pace, so a test that thinks
        for less than the granted step takes at pace still flies at ``pace``; what it
        thinks beyond that is not made up for by a sprint."""
        until_us = self.clock.until_us
        if not self.config.pace or until_us is None:
            return held_s
        granted_s = max(0.0, (until_us - self.tick * self.tick_us) * 1e-6)
        return held_s - min(held_s, granted_s / self.config.pace)

    # -- the loop ---------------------------------------------------------------------------

    def run(self) -> dict:
        """Fly until stopped or ``duration_s`` of simulated time; returns the link statistics."""
        self.warm_up()
        while not self.stopping and not self.link.receive_datagrams(0.1):
            pass  # the autopilot speaks first, so the plant learns where it is
        self.served, self.foreign_reported = self.link.peer, False
        if self.link.peer is not None:
            print(f"plant: autopilot at udp:{self.link.peer[0]}:{self.link.peer[1]}, flying",
                  flush=True)
        self.last_actuator_wall = time.monotonic()
        start = time.monotonic()
        end_tick = (None if self.config.duration_s is None
                    else int(round(self.config.duration_s * 1e6 / self.tick_us)))
        self.round_trips: deque = deque(maxlen=STATS_TICKS)
        link = self.link
        self.fast = None if (self.config.realtime or self.impaired or link.tap is not None
                             or link.signing is not None) else lockstep.CompiledLoop(self)
        self.handed_back: tuple[int, bytes | None] | None = None
        while not self.stopping and (end_tick is None or self.tick < end_tick):
            x = self.plant.state[0]
            unsendable = sendable_state(x)  # every tick: the autopilot drops such a state
            if unsendable or (self.tick % lockstep.RUN_TICKS == 0
                              and not (np.isfinite(x).all() and np.abs(x[:6]).max() < DIVERGED)):
                why = f" (its ODOMETRY would carry {PROBLEMS[unsendable]})" if unsendable else ""
                print(f"plant: the vehicle diverged at t = {self.time_s:.3f} s{why}; flight ended",
                      file=sys.stderr, flush=True)
                self.stats["diverged"] = True
                break
            checked = self.tick % lockstep.RUN_TICKS == 0  # where a compiled run ends
            if checked and self.battery is not None:
                self.battery.at_tick(self.tick, x[13:17], self.command, self.link)
            if self.clock is not None and self.clock.until_us is None and checked:
                self.clock.wait(0.0)  # running free: a new grant holds it again
            if self.clock is not None and self.clock.holds_at(self.tick * self.tick_us):
                start += self._pace_credit(self._hold())
                if self.stopping:
                    break
            if self.fast is not None and self.handed_back is None:
                flown = self.fast.fly(end_tick, start)
            else:
                flown = 0
            if not flown:
                if self.config.log_path is not None:
                    self.log["t_us"].append(np.array([self.tick * self.tick_us]))
                    self.log["state"].append(self.plant.state[:1].copy())
                began = time.monotonic()
                ok = self._realtime_tick(start) if self.config.realtime else self._lockstep_tick()
                self.round_trips.append(time.monotonic() - began)
                if not ok:
                    break
                if self.config.log_path is not None:
                    self.log["command"].append(self.command[None].copy())
                self.tick += 1
                self.stats["ticks"] += 1
            self._report_senders()
            if self.config.pace and not self.config.realtime:
                ahead = start + self.time_s / self.config.pace - time.monotonic()
                if ahead > 0:
                    time.sleep(ahead)
            if len(self.sample_of_stamp) > 1000:  # answers that never came
                for stamp in sorted(self.sample_of_stamp)[:500]:
                    del self.sample_of_stamp[stamp]
        self.stats.update(foreign_datagrams=self.link.foreign)
        self.stats.update(wall_s=time.monotonic() - start, round_trip_s=list(self.round_trips),
                          loop_latency_s=list(self.latencies), sensor_lost=self.sensor_line.lost,
                          actuator_lost=self.actuator_line.lost)
        if self.config.log_path is not None:
            rows = {k: np.concatenate(v) if v else np.zeros((0,)) for k, v in self.log.items()}
            n = rows["command"].shape[0]  # whole ticks: a stopped one has no command
            np.savez(self.config.log_path, **{k: v[:n] for k, v in rows.items()},
                     **{f"stats_{k}": np.array(v) for k, v in self.stats.items()})
        return self.stats
