"""The plant process: the ST-450 simulated behind a MAVLink socket (PX4-style HIL contract).

Every control tick the plant sends HIL_SENSOR and ODOMETRY stamped with its clock
(``time_usec``), and HIL_GPS at a lower rate; the autopilot answers with one
HIL_ACTUATOR_CONTROLS echoing that stamp.

* Lockstep: the plant's ``time_usec`` is the only clock. The plant steps when the answer to the
  current tick arrives; if none arrives within ``resend_s`` it sends the tick again (the
  autopilot answers a repeated tick from its cache, so a datagram lost either way costs one
  timeout, never a stall). An autopilot silent for ``dead_after_s`` is reported on stderr.
* Real time: ticks follow the wall clock at the control rate; each uses the latest actuator
  message, held (zero-order) when none came. If none came for ``motor_timeout_s``, the plant
  spins the motors down (actuator stream lost).
* Paced lockstep (``pace``): lockstep, but never faster than ``pace`` times the wall clock, for
  ground stations and people watching.

The process starts when the autopilot first speaks (any message), from the configured state.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from link.geo import Home
from link.hil import actuator_command, gps_message, odometry_packet, sensor_packet
from link.mavlink import UdpEndpoint
from plant.airframe import Airframe, pack
from plant.motors import trim_integral
from plant.sensors import EARTH_FIELD_NED_GAUSS, barometer, imu
from plant.state import initial_state
from plant.vehicle import Plant
from plant.wind import Wind, WindParams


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
    gps_rate_hz: float = 10.0
    home: Home = Home()
    resend_s: float = 0.02
    dead_after_s: float = 1.0
    motor_timeout_s: float = 0.5
    log_path: Path | None = None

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


class PlantProcess:
    """The plant's loop around a ``Plant``; ``run`` returns when stopped or the duration is flown."""

    def __init__(self, config: PlantConfig, endpoint: UdpEndpoint) -> None:
        self.config = config
        self.link = endpoint
        af = config.airframe
        hover = af.hover_speed_rad_s if config.start_hovering else 0.0
        state = initial_state(config.start_ned_m, hover, esc_integral=trim_integral(hover, af))
        physics_dt = 1.0 / config.physics_rate_hz
        wind = None if config.wind.calm else Wind(config.wind, physics_dt, config.seed)
        self.plant = Plant(af, config.physics_rate_hz, actuator=config.actuator, wind=wind,
                           state=state, ground_z_m=0.0 if config.ground else None)
        self.params = pack(af)
        self.substeps = config.substeps
        self.tick_us = config.tick_us
        self.gps_every = max(1, round(config.control_rate_hz / config.gps_rate_hz))
        self.command = np.zeros(4)
        self.imu = np.zeros(6)
        self.tick = 0
        self.stopping = False
        self.stats = {"ticks": 0, "resends": 0, "sensor_messages": 0, "actuator_messages": 0,
                      "stale_actuator_messages": 0}
        self.log: dict[str, list] = {"t_us": [], "state": [], "command": []}

    def stop(self, *_args) -> None:
        self.stopping = True

    def warm_up(self) -> None:
        """Load the compiled kernels (numba cache) on a scratch copy, so tick 0 is not late."""
        scratch = Plant(self.config.airframe, self.config.physics_rate_hz,
                        actuator=self.config.actuator, state=self.plant.state.copy())
        scratch.step(np.zeros(4), 1)
        imu(self.plant.state[0], np.zeros(6), self.params, EARTH_FIELD_NED_GAUSS, self.imu)

    def _send_tick(self) -> None:
        x = self.plant.state[0]
        time_usec = self.tick * self.tick_us
        wind = self.plant.last_wind
        altitude = self.config.home.alt_m - x[2]
        pressure, temperature = barometer(altitude)
        codec = self.link.codec
        imu(x, wind, self.params, EARTH_FIELD_NED_GAUSS, self.imu)
        # one datagram per tick: HIL_SENSOR then ODOMETRY (MAVLink allows packets back to back)
        self.link.send_bytes(sensor_packet(codec, time_usec, self.imu[0:3], x[10:13],
                                           self.imu[3:6], pressure, altitude, temperature)
                             + odometry_packet(codec, time_usec, x[:13]))
        if self.tick % self.gps_every == 0:
            self.link.send(gps_message(self.link.mav, time_usec, x[:13], self.config.home))
        self.stats["sensor_messages"] += 1

    def _take_actuators(self, messages: list, tick_us: int | None) -> bool:
        """Apply actuator messages; True when one answers ``tick_us`` (any, if None)."""
        answered = False
        for msg in messages:
            if msg.get_type() != "HIL_ACTUATOR_CONTROLS":
                continue
            self.stats["actuator_messages"] += 1
            if tick_us is not None and msg.time_usec != tick_us:
                self.stats["stale_actuator_messages"] += 1
                continue
            self.command, _armed = actuator_command(msg)
            self.last_actuator_wall = time.monotonic()
            answered = True
        return answered

    def _wait_for_partner(self) -> None:
        while not self.stopping and not self.link.receive(0.1):
            pass

    def _lockstep_tick(self) -> bool:
        """Send this tick and wait for its answer; False if stopped first."""
        self._send_tick()
        began = last_send = time.monotonic()
        reported = False
        while not self.stopping:
            if self._take_actuators(self.link.receive(self.config.resend_s), self.tick * self.tick_us):
                if reported:
                    print("plant: autopilot answering again", file=sys.stderr, flush=True)
                return True
            now = time.monotonic()
            if now - last_send >= self.config.resend_s:
                self.stats["resends"] += 1
                self._send_tick()
                last_send = now
            if not reported and now - began >= self.config.dead_after_s:
                print(f"plant: no answer from the autopilot for {now - began:.1f} s "
                      f"(tick {self.tick}, t = {self.tick * self.tick_us / 1e6:.3f} s)",
                      file=sys.stderr, flush=True)
                reported = True
        return False

    def _realtime_tick(self, start: float) -> bool:
        self._send_tick()
        deadline = start + (self.tick + 1) * self.tick_us / 1e6
        while not self.stopping:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            self._take_actuators(self.link.receive(remaining), None)
        if time.monotonic() - self.last_actuator_wall > self.config.motor_timeout_s:
            self.command = np.zeros(4)  # actuator stream lost: spin the motors down
        return not self.stopping

    def run(self) -> dict:
        """Fly until stopped or ``duration_s`` of simulated time; returns the link statistics."""
        self.warm_up()
        self._wait_for_partner()
        self.last_actuator_wall = time.monotonic()
        start = time.monotonic()
        end_tick = (None if self.config.duration_s is None
                    else int(round(self.config.duration_s * 1e6 / self.tick_us)))
        round_trips = []
        while not self.stopping and (end_tick is None or self.tick < end_tick):
            began = time.monotonic()
            ok = self._realtime_tick(start) if self.config.realtime else self._lockstep_tick()
            round_trips.append(time.monotonic() - began)
            if not ok:
                break
            if self.config.log_path is not None:
                self.log["t_us"].append(self.tick * self.tick_us)
                self.log["state"].append(self.plant.state[0].copy())
                self.log["command"].append(self.command.copy())
            self.plant.step(self.command, self.substeps)
            self.tick += 1
            self.stats["ticks"] += 1
            if self.config.pace and not self.config.realtime:
                ahead = start + self.tick * self.tick_us / 1e6 / self.config.pace - time.monotonic()
                if ahead > 0:
                    time.sleep(ahead)
        self.stats["wall_s"] = time.monotonic() - start
        self.stats["round_trip_s"] = round_trips
        if self.config.log_path is not None:
            np.savez(self.config.log_path, **{k: np.array(v) for k, v in self.log.items()},
                     **{f"stats_{k}": np.array(v) for k, v in self.stats.items()})
        return self.stats
