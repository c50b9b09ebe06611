"""The autopilot process: the nested loops at a fixed rate behind a MAVLink socket.

Each ODOMETRY from the plant (the true state, full-state feedback) is one control tick: the
autopilot runs the flight controller on it and answers with exactly one HIL_ACTUATOR_CONTROLS
echoing its ``time_usec``. A repeated stamp (the plant resent a tick whose answer was lost) is
answered from the cache without running the controller again. In lockstep the plant's stamps are
the autopilot's only clock; in real time they are still the control ticks, and the autopilot
measures the period and jitter of its own loop on the wall clock.

What to fly comes from a commander, any object with

* ``armed`` (bool) and ``setpoint(t_s, odometry) -> (reference (18,), position_control)``,
  asked with the plant's time and the 13-value odometry once per control tick, or at its
  ``rate_hz`` when it has one (on the ticks that are multiples of the period; in between
  the reference is carried on at its velocity and acceleration, ``tick.extrapolate``);
* ``handle(msg, now_s)``, given the plant's other messages: every one when its
  ``wants_sensor_messages`` is true (default), else only those that do not travel with an
  ODOMETRY (HIL_GPS), so the tick's datagram is read by the compiled path alone;
* optionally ``sensors_lost(text)``, called once when the sensor stream is lost, so it can
  switch to its failsafe.

A silent plant is not yet a lost one: in lockstep a paused plant (SIGSTOP, a debugger, an
overloaded host) passes no simulated time, so nothing happens to the vehicle meanwhile. While
silent the autopilot probes the plant's port with a HEARTBEAT every 0.1 s. After
``dead_after_s`` (0.5 s) of silence it says so on stderr; the stream is *lost* (the failsafe
hooks run) when the plant's port is closed (its process is gone: ICMP port unreachable, see
``link.mavlink``), or after ``partner_timeout_s`` (10 s) of silence, when the loop also ends
(``stats["plant_lost"]``; the process exits 1 with its logs written). ``exit_after_s`` ends
the loop earlier without counting it as a failure (a scenario flight ends when its plant does).

``ReferenceCommander`` flies a reference trajectory from t = 0, armed (the scenario flights).
Ground stations are objects with ``poll(now_s, odometry)``, called with the wall-clock time
and the latest odometry (None before the first) whenever one of their ``sockets`` has a
datagram (a datagram on one wakes the loop: a plant on a held clock is still served at once)
and otherwise every ``GCS_PERIOD_S`` (their streams and failsafes), and optionally
``notify(text)`` on failsafe events; they own their sockets and talk to the commander
themselves. They read the sensors and the filter through ``sensing_view``:
with ground stations the readings are decoded on the truth too (for GPS_RAW_INT and the
others), never flown.

Input checks: an ODOMETRY, HIL_SENSOR or HIL_GPS whose values are outside ``link.hil``'s ranges
(non-finite or out-of-range values, a quaternion not of unit norm, wrong frames, undefined
bits, a stamp beyond 2^52 us) is treated as a lost packet: not flown, not given to the
commander, counted in ``stats`` (``invalid_odometry``, ``invalid_sensor``, ``invalid_gps``) and
named once on stderr. Only valid plant data counts as hearing the plant (the sensor-loss
report). The answers stay within the range the plant accepts
(``link.fastcodec.HotPath.actuator_packet`` bounds them).
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque
from pathlib import Path
from typing import Sequence

import numpy as np

from autopilot.control.flight_controller import FlightController
from autopilot.estimation.ekf import new_memory
from autopilot.estimation.layout import I_COUNT, ST_COUNT
from autopilot.failures import (F_TYPE, OFF, SLOT_GPS, apply_motor_failures, new_failure_state,
                                schedule_failures, set_failure)
from autopilot.control.gains import Gains
from autopilot.control.layout import O_PITCH_SP, O_ROLL_SP
from autopilot.model import VehicleModel
from autopilot.references import Reference
from autopilot import lockstep
from autopilot.sensing import sense_and_estimate, warm_sensing
from autopilot.tick import ACTUATORS_CRC, ACTUATORS_ID, control_and_answer, warm_control_tick
from link.geo import Home
from link.hil import PROBLEMS, VALID, odometry_array, problem
from link.hil_sensors import W_COUNT, W_GPS_NEW, wire_from_hil_gps
from link.mavlink import UdpEndpoint, is_heartbeat, mavlink


ESTIMATORS = ("truth", "ekf")
GPS_STALE_S = 1.0  # a GPS silent this long (simulated) has no fix
STATS_TICKS = 100_000  # per-tick statistics kept: 200 s at 500 Hz, every scenario flight whole
GCS_PERIOD_S = 0.005  # the ground stations are served at least this often (wall clock)
CHECK_PERIOD_S = 0.05  # with no ground stations, a compiled run returns at least this often


class ReferenceCommander:
    """Flies one reference trajectory from t = 0, armed from the first tick.

    The reference is evaluated ``chunk`` ticks at a time (vectorized) and looked up per tick.
    """

    wants_sensor_messages = False  # the odometry is all it flies by

    def __init__(self, reference: Reference, tick_s: float, chunk: int = 1000) -> None:
        self.reference = reference
        self.armed = True
        self.tick_s = tick_s
        self.chunk = chunk
        self.first = -1
        self.table = np.empty((0, 18))

    def setpoint(self, t_s: float, odometry: np.ndarray) -> tuple[np.ndarray, bool]:
        """(18-value reference, position control on) for time ``t_s``."""
        tick = int(round(t_s / self.tick_s))
        if not 0 <= tick - self.first < self.table.shape[0]:
            self.first = tick
            self.table = self.reference((tick + np.arange(self.chunk)) * self.tick_s)
        return self.table[tick - self.first], self.reference.position_control

    def handle(self, msg, now_s: float) -> None:
        """Messages from ground stations: a reference flight ignores them."""


class AutopilotProcess:
    """The autopilot's loop; ``run`` returns when stopped or the plant falls silent for good."""

    def __init__(self, gains: Gains, model: VehicleModel, plant: UdpEndpoint, commander,
                 physics_rate_hz: float = 1000.0, dead_after_s: float = 0.5,
                 exit_after_s: float | None = None, log_path: Path | None = None,
                 ground_stations: Sequence = (), spin_s: float = 0.0005,
                 partner_timeout_s: float = 10.0, estimator: str = "truth",
                 ekf_params: np.ndarray | None = None, origin: Home = Home(),
                 failure_table: np.ndarray | None = None) -> None:
        if estimator not in ESTIMATORS:
            raise ValueError(f"estimator must be one of {', '.join(ESTIMATORS)}, got {estimator!r}")
        if estimator == "ekf" and ekf_params is None:
            raise ValueError("the ekf estimator needs its packed parameters (ekf_params)")
        self.controller = FlightController(gains, model, physics_rate_hz)
        self.estimator = estimator
        self.ekf_params = ekf_params
        self.origin = np.array([origin.lat_deg, origin.lon_deg, origin.alt_m])
        self.ekf_memory = new_memory(1)
        self.ekf_inputs = np.zeros((1, I_COUNT))
        self.estimate = np.zeros((1, 13))
        self.estimator_status = np.zeros((1, ST_COUNT))
        self.wire = np.zeros((1, W_COUNT))  # the latest sensor readings (HIL_SENSOR, HIL_GPS)
        self.decoded = np.zeros(W_COUNT)  # a datagram's HIL_SENSOR, before it is found valid
        self.sensor_stamp_us = self.gps_stamp_us = -1  # of the latest of each (-1: none yet)
        self.failures = new_failure_state()[None]  # one vehicle's, with the batch axis
        self.failure_table = (np.zeros((0, 4), dtype=np.int64) if failure_table is None
                              else failure_table)
        # no schedule and nothing injected: the truth's tick skips the failure kernels
        self.failures_possible = self.failure_table.shape[0] > 0
        self.vehicle_model, self.physics_rate_hz = model, physics_rate_hz
        self.tick_us = int(round(1e6 / gains.options.inner_rate_hz))
        self.plant = plant
        self.commander = commander
        self.dead_after_s = dead_after_s
        self.exit_after_s = exit_after_s
        self.partner_timeout_s = partner_timeout_s
        self.log_path = log_path
        self.ground_stations = list(ground_stations)
        self.wake_on = [sock for station in self.ground_stations
                        for sock in getattr(station, "sockets", ())]
        # a commander that reads HIL_SENSOR gets every message decoded; the others need only
        # the odometry, which the compiled path reads straight from the datagram
        self.commander_wants_sensors = (getattr(commander, "wants_sensor_messages", True)
                                        and estimator == "truth")
        self.spin_s = spin_s
        # the link failsafes (offboard setpoints, ground-station heartbeats), at commander ticks
        self.supervise = getattr(commander, "supervise", None)
        self.odometry: np.ndarray | None = None
        # a commander with its own rate (the ground-station vehicle's: 100 Hz, as PX4's
        # position control) is asked every so many ticks; a reference flight every tick
        rate_hz = getattr(commander, "rate_hz", gains.options.inner_rate_hz)
        self.commander_every = max(1, round(gains.options.inner_rate_hz / rate_hz))
        self.commanded: tuple[int, np.ndarray, bool] | None = None  # (stamp, reference, pc)
        self.flown = np.zeros((1, 18))  # the reference flown this tick
        self.gcs_polled = -math.inf  # when the ground stations were last served (wall clock)
        self.stopping = False
        # the latest answer, for a resent tick: its stamp and length (-1: none yet) and bytes
        self.answered = np.array([-1, 0], np.int64)
        self.cache = np.zeros(512, np.uint8)
        # per tick, of the latest STATS_TICKS (a ground-station session runs for hours): the
        # wall period, and the compute from the datagram's arrival to the answer's send (s)
        self.stats = {"ticks": 0, "repeats": 0, "periods_s": deque(maxlen=STATS_TICKS),
                      "compute_s": deque(maxlen=STATS_TICKS),
                      "plant_lost": False, "invalid_odometry": 0, "invalid_sensor": 0,
                      "invalid_gps": 0, "invalid_battery": 0}
        self.invalid_reported = False
        self.warmed = False
        # per tick, in runs of rows
        self.log: dict[str, list[np.ndarray]] = {"t_us": [], "odometry": [], "reference": [],
                                                 "attitude_ref": [], "u": [], "command": []}

    def stop(self, *_args) -> None:
        self.stopping = True

    def ask_commander(self, stamp: int, odom: np.ndarray, now: float) -> None:
        """The commander's setpoint for the tick of ``stamp`` (us) flown on ``odom``, and its
        link failsafes (wall time ``now``): at a simulated moment, not a ground station's poll."""
        ref, position_control = self.commander.setpoint(stamp / 1e6, odom)
        self.commanded = (stamp, ref, position_control)
        if self.supervise is not None:
            self.supervise(now)

    def _control(self, stamp: int, odom: np.ndarray, now: float) -> None:
        if stamp == self.answered[0]:
            self.plant.send_bytes(self.cache[:self.answered[1]].tobytes())
            self.stats["repeats"] += 1
            return
        tick = stamp // self.tick_us
        self.odometry = odom
        if self.commanded is None or tick % self.commander_every == 0:
            self.ask_commander(stamp, odom, now)
        at, ref, position_control = self.commanded
        c, hot = self.controller, self.plant.hot
        hot.head[0], hot.head[1] = stamp, 1
        end = control_and_answer(
            tick, odom[None, :], ref, (stamp - at) / 1e6, position_control, c.kind,
            c.gain_matrix, c.model, c.outer_every, c.last_outer, c.outer_state, c.u, c.command,
            self.failure_table, self.failures[0], self.failures_possible, self.commander.armed,
            self.flown, hot.buf, hot.head, hot.controls, hot.mode, hot.next_seq(),
            self.plant.mav.srcSystem, self.plant.mav.srcComponent, ACTUATORS_ID, ACTUATORS_CRC)
        packet = hot.buf[:end].tobytes()
        command, ref = c.command[0], self.flown[0]
        self.plant.send_bytes(packet)
        self.stats["compute_s"].append(time.monotonic() - now)
        if self.stats["ticks"]:
            self.stats["periods_s"].append(now - self.last_tick_wall)
        self.last_tick_wall = now
        self.cache[:end] = hot.buf[:end]
        self.answered[:] = stamp, end
        self.stats["ticks"] += 1
        if self.log_path is not None:
            attitude = ref[9:12].copy()
            if position_control:
                attitude[:2] = self.controller.outer_state[0, [O_ROLL_SP, O_PITCH_SP]]
            for key, value in (("t_us", np.array([stamp])), ("odometry", odom[None].copy()),
                               ("reference", ref[None].copy()), ("attitude_ref", attitude[None]),
                               ("u", self.controller.u[:1].copy()),
                               ("command", command[None].copy())):
                self.log[key].append(value)

    def simulator_parameter(self, name: str, value: float) -> None:
        """Forward a parameter of the plant's (``SIM_BAT_DRAIN``...) to it as PARAM_SET."""
        self.plant.send(self.plant.mav.param_set_encode(0, 0, name.encode(), value,
                                                        mavlink.MAV_PARAM_TYPE_REAL32))

    def _plant_messages(self, data: bytes, now: float) -> bool:
        """Give the valid messages of a datagram that is not a sample (the pack's
        BATTERY_STATUS) to the commander; True when there was one."""
        heard = False
        for msg in self.plant.parse(data):
            code = problem(msg)
            if code != VALID:
                self._refuse(msg.get_type(), code)
            elif msg.get_type() not in ("HIL_SENSOR", "HIL_GPS", "ODOMETRY", "HEARTBEAT"):
                self.commander.handle(msg, now)
                heard = True
        return heard

    def inject_failure(self, slot: int, failure_type: int) -> None:
        """Make a sensor or motor fail from the next tick on (``autopilot.failures``; OK ends
        it): what MAV_CMD_INJECT_FAILURE asks for."""
        set_failure(self.failures[0], slot, failure_type)
        self.failures_possible = True

    def _estimate(self, stamp: int, now: float) -> None:
        """One tick on the estimate: the filter takes the tick's readings (``self.wire``, with
        the injected failures), then the controller flies its estimate. A repeated stamp is
        answered from the cache without running the filter again."""
        if stamp == self.answered[0]:
            self._control(stamp, self.estimate[0], now)
            return
        sense_and_estimate(stamp // self.tick_us, stamp / 1e6, self.wire, self.origin,
                           self.failure_table, self.failures, self.ekf_inputs, self.ekf_params,
                           self.ekf_memory, self.estimate, self.estimator_status)
        self._control(stamp, self.estimate[0].copy(), now)

    def _sensors(self, data: bytes) -> int | None:
        """The stamp of a datagram's valid HIL_SENSOR, its readings (and those of a valid
        HIL_GPS in it) written to ``self.wire``; None when it has none (invalid ones counted)."""
        wire = self.wire[0]
        # decoded aside: an invalid message's values never reach the readings
        fast = self.plant.hot.sensor_row(data, self.decoded)
        if fast is None:
            for msg in self.plant.parse(data):
                if msg.get_type() == "HIL_SENSOR":
                    self._refuse("HIL_SENSOR", problem(msg))
            return None
        wire[:W_GPS_NEW] = self.decoded[:W_GPS_NEW]
        stamp, start, end = fast
        self.sensor_stamp_us = stamp
        wire[W_GPS_NEW] = 0.0
        if start >= 0:
            for msg in self.plant.parse(data[start:end]):
                if msg.get_type() != "HIL_GPS":  # a frame with HIL_GPS's id that is not one
                    continue
                code = problem(msg)
                if code == VALID:
                    wire_from_hil_gps(msg, wire)
                    self.gps_stamp_us = stamp
                else:
                    self._refuse("HIL_GPS", code)
        return stamp

    def sensing_view(self, plant_time_s: float) -> dict:
        """What the ground stations tell of the sensors and the filter at plant time
        ``plant_time_s`` (``autopilot.gcs.telemetry.VehicleView``'s fields, copies): the latest
        readings (None before the first), whether the GPS has a fresh fix (not failed off, heard
        within ``GPS_STALE_S``), the filter's status row (None on the truth), the failures."""
        gps_off = self.failures[0, SLOT_GPS, F_TYPE] == OFF
        return {"readings": self.wire[0].copy() if self.sensor_stamp_us >= 0 else None,
                "gps_fresh": (self.gps_stamp_us >= 0 and not gps_off
                              and plant_time_s - self.gps_stamp_us * 1e-6 < GPS_STALE_S),
                "estimator": self.estimator_status[0].copy() if self.estimator == "ekf" else None,
                "failures": self.failures[0].copy()}

    def _sensors_lost(self, text: str, why: str) -> None:
        """Say the sensor stream is lost (stderr, the commander's failsafe, the ground stations)."""
        print(f"autopilot: {text} ({why})", file=sys.stderr, flush=True)
        for hook in [getattr(self.commander, "sensors_lost", None)] + [
                getattr(s, "notify", None) for s in self.ground_stations]:
            if hook is not None:
                hook(text)

    def _refuse(self, kind: str, code: int) -> None:
        """Count a plant message with invalid values (a lost packet); say so the first time."""
        key = {"ODOMETRY": "invalid_odometry", "HIL_SENSOR": "invalid_sensor",
               "BATTERY_STATUS": "invalid_battery"}.get(kind, "invalid_gps")
        self.stats[key] += 1
        if not self.invalid_reported:
            print(f"autopilot: dropping {kind} with invalid values ({PROBLEMS[code]}); they are "
                  f"counted, never used", file=sys.stderr, flush=True)
            self.invalid_reported = True

    def warm_up(self) -> None:
        """Load the compiled kernels (numba cache) before the first tick, on a scratch copy
        (once: ``run`` skips it when it was done)."""
        if self.warmed:
            return
        self.warmed = True
        scratch = FlightController(self.controller.gains, self.vehicle_model, self.physics_rate_hz)
        odom = np.zeros((1, 13))
        odom[0, 6] = 1.0
        scratch.update(0, odom, np.zeros(18), True)
        # the failure kernels, the filter and its input stage too
        failures, command = new_failure_state(), np.zeros(4)
        schedule_failures(0, self.failure_table, failures)
        apply_motor_failures(failures, command)
        warm_sensing(self.failure_table, self.ekf_params)
        self.plant.hot.warm_up()
        warm_control_tick(scratch, self.failure_table, failures)
        lockstep.CompiledLoop(self).run(scratch, 0, 0, odom)  # no ticks: loads the kernel

    def _compiled_ready(self) -> bool:
        """Whether the next ticks can be served by ``autopilot.lockstep``: a plain plant link,
        a commander that needs only the odometry, one that has been asked once."""
        return (self.fast is not None and self.commanded is not None
                and not self.commander_wants_sensors)

    def run(self) -> dict:
        """Serve the plant until stopped; returns the loop statistics."""
        self.warm_up()
        plant = self.plant
        if plant.tap is None and plant.signing is None and plant.peer is not None:
            self.fast = lockstep.CompiledLoop(self)
        heartbeat = self.plant.mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR,
                                                    mavlink.MAV_AUTOPILOT_PX4, 0, 0, 0)
        last_heard = time.monotonic()
        last_heartbeat = -math.inf
        reported = foreign_reported = lost = False
        while not self.stopping:
            silent_s = time.monotonic() - last_heard
            if time.monotonic() - last_heartbeat > (0.1 if self.stats["ticks"] else 0.2) and (
                    not self.stats["ticks"] or silent_s > 0.1):
                # before the first tick: lets the plant learn where we are; in a silence: a
                # probe, so that a closed plant port (its process gone) answers ICMP
                self.plant.send(heartbeat)
                last_heartbeat = time.monotonic()
            # short waits: a stop signal is seen within 5 ms (select resumes after a handler)
            # a ground station's datagram wakes the loop too: served at once on a held clock
            heard, messages, woken = False, None, False
            if self._compiled_ready():
                now = time.monotonic()
                served, handed_back = self.fast.serve(
                    max(now, self.gcs_polled + GCS_PERIOD_S) if self.ground_stations
                    else now + CHECK_PERIOD_S)
                heard = served > 0
                if handed_back is not None:
                    messages = [handed_back]
                elif self.fast.reason in (lockstep.DUE, lockstep.WOKEN):
                    woken = self.fast.reason == lockstep.WOKEN
                    messages = self.plant.receive_datagrams(0.0)
            if messages is None:
                # the compiled loop has spun already; this spin would not hear a ground station
                spin_s = 0.0 if self._compiled_ready() or self.ground_stations else self.spin_s
                messages = self.plant.receive_datagrams(0.005, spin_s, wake_on=self.wake_on)
            now = time.monotonic()
            # served when a ground station spoke, else at GCS_PERIOD_S (streams, failsafes)
            if self.ground_stations and (woken or self.plant.woken or messages == [] or
                                         now - self.gcs_polled >= GCS_PERIOD_S):
                self.gcs_polled = now
                for station in self.ground_stations:
                    station.poll(now, self.odometry)
            for data in messages:  # heard: valid plant data among them
                if self.estimator == "ekf":  # the sensors only: ODOMETRY is never read
                    stamp = self._sensors(data)
                    if stamp is not None:
                        self._estimate(stamp, now)
                        heard = True
                    elif is_heartbeat(data):  # a plant on a held clock: paused, not lost
                        heard = True
                    else:
                        heard |= self._plant_messages(data, now)
                    continue
                fast = self.plant.hot.odometry(data)  # None too if its values are invalid
                if self.ground_stations:  # the readings, for the ground stations alone
                    self._sensors(data)
                if fast is not None and not self.commander_wants_sensors:
                    self._control(*fast, now)
                    heard = True
                    continue
                for msg in self.plant.parse(data):
                    code = problem(msg)
                    if code != VALID:
                        self._refuse(msg.get_type(), code)
                    elif msg.get_type() == "ODOMETRY":
                        self._control(msg.time_usec, odometry_array(msg), now)
                        heard = True
                    else:
                        self.commander.handle(msg, now)
                        heard = True
            if self.plant.first_foreign is not None and not foreign_reported:
                host, port = self.plant.first_foreign
                print(f"autopilot: ignoring datagrams from udp:{host}:{port} on the plant link",
                      file=sys.stderr, flush=True)
                foreign_reported = True
            if heard:
                last_heard = now
                if reported:
                    print("autopilot: sensor stream back", file=sys.stderr, flush=True)
                    reported = lost = False
            elif self.stats["ticks"]:
                silent_s = now - last_heard
                # a scenario flight ends with its plant: at once when the plant's port is
                # closed (its probe answered ICMP), else after exit_after_s of silence (a
                # plant stalled on a loaded host is waited for that long)
                if self.exit_after_s is not None and (
                        silent_s > self.exit_after_s or (self.plant.peer_gone and silent_s > 0.1)):
                    break
                if silent_s >= self.dead_after_s and not reported:
                    reported = True
                    if not self.plant.peer_gone:
                        print(f"autopilot: no sensor data for {silent_s:.1f} s: the plant is "
                              f"paused or busy (no simulated time passes); given up after "
                              f"{self.partner_timeout_s:g} s", file=sys.stderr, flush=True)
                gone = self.plant.peer_gone and silent_s >= self.dead_after_s
                if not lost and (gone or silent_s >= self.partner_timeout_s):
                    why = "the plant's port is closed" if gone else "giving up"
                    self._sensors_lost(f"sensor stream lost for {silent_s:.1f} s", why)
                    lost = True
                if silent_s >= self.partner_timeout_s:
                    self.stats["plant_lost"] = True
                    break
        invalid = {k: self.stats[f"invalid_{k}"] for k in ("odometry", "sensor", "gps")}
        if any(invalid.values()) or self.plant.foreign:
            print(f"autopilot: dropped {invalid['odometry']} ODOMETRY, {invalid['sensor']} "
                  f"HIL_SENSOR and {invalid['gps']} HIL_GPS messages with invalid values and "
                  f"{self.plant.foreign} datagrams from other senders on the plant link", flush=True)
        if self.log_path is not None:
            np.savez(self.log_path, **{k: np.concatenate(v) if v else np.zeros(0)
                                       for k, v in self.log.items()},
                     **{f"stats_{k}": np.array(v) for k, v in self.stats.items()})
        return self.stats
