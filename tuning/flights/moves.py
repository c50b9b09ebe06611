"""Position moves of the ground-station vehicle, flown in this process: the plant, the commander
(navigator, jerk-limited commanded point) and the flight controller of ``python -m autopilot``
wired tick by tick without MAVLink in between, on the plant's clock.

A move takes off to ``height_m``, holds, then goes ``distance_m`` horizontally in a straight
line by one of the three ways a ground station asks for one: ``goto`` (DO_REPOSITION: a hold
at the target), ``offboard`` (a position setpoint streamed at 20 Hz) or ``mission`` (one local
waypoint). ``MoveFigures`` says how it arrived, with a test script's "arrived and holding" in
mind: the overshoot past the target along the line, when it first came within ``ARRIVED_M``
of the target, whether it stayed within that from then on, and how closely it held the target
once settled (from ``SETTLE_S`` after arriving to the end).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from autopilot.commander.commander import VehicleCommander
from autopilot.commander.events import OffboardSetpoint
from autopilot.commander.mission import MissionItem, MissionStore
from autopilot.commander.modes import Mode
from autopilot.control.flight_controller import FlightController
from autopilot.control.gains import Gains, with_acceleration_feedforward
from autopilot.gcs.parameters import Parameters, RunningController
from autopilot.model import VehicleModel
from plant.airframe import Airframe
from plant.state import initial_state
from plant.vehicle import Plant
from plant.wind import Wind, WindParams

KINDS = ("goto", "offboard", "mission")
ARRIVED_M = 0.10
SETTLE_S = 1.0
SETPOINT_PERIOD_S = 0.05  # MAVSDK streams offboard setpoints at 20 Hz


@dataclass(frozen=True)
class MoveFigures:
    """How a move arrived: ``overshoot_m`` past the target along the line (negative: it never
    got there); ``arrival_s`` from the move's start to the first time within ``ARRIVED_M`` of
    the target (NaN: never); ``stayed`` whether it never left that distance again;
    ``hold_m`` the largest 3-D distance from the target from ``SETTLE_S`` after arriving to the
    end (NaN: never arrived); ``height_error_m`` the largest altitude error on the way."""

    kind: str
    distance_m: float
    overshoot_m: float
    arrival_s: float
    stayed: bool
    hold_m: float
    height_error_m: float


class VehicleInProcess:
    """The ground-station vehicle's commander and controller flying the plant, in process."""

    def __init__(self, gains: Gains, model: VehicleModel, airframe: Airframe, actuator: str = "esc",
                 wind: WindParams | None = None, seed: int = 0, physics_rate_hz: float = 1000.0) -> None:
        self.controller = FlightController(gains, model, physics_rate_hz)
        self.params = Parameters(gains, actuator=actuator)
        self.params.apply = RunningController(self, model, physics_rate_hz)
        self.commander = VehicleCommander(self.params, MissionStore())
        wind_model = None if wind is None or wind.calm else Wind(wind, 1.0 / physics_rate_hz, seed)
        self.plant = Plant(airframe, physics_rate_hz, actuator=actuator, wind=wind_model,
                           state=initial_state(), ground_z_m=0.0)
        self.tick_s = 1.0 / gains.options.inner_rate_hz
        self.substeps = int(round(physics_rate_hz * self.tick_s))
        self.tick = 0

    @property
    def t_s(self) -> float:
        return self.tick * self.tick_s

    @property
    def position(self) -> np.ndarray:
        return self.plant.state[0, :3].copy()

    def fly(self, seconds: float, every_s: float | None = None, on_every=None,
            until=None) -> np.ndarray:
        """Fly ``seconds`` of plant time (or until ``until()``), calling ``on_every()`` every
        ``every_s``; returns the positions (NED m) of every tick, one row each."""
        positions = []
        every = None if every_s is None else max(1, round(every_s / self.tick_s))
        for _ in range(round(seconds / self.tick_s)):
            if every is not None and self.tick % every == 0:
                on_every()
            odometry = self.plant.state[0, :13].copy()
            reference, position_control = self.commander.setpoint(self.t_s, odometry)
            command = self.controller.update(self.tick, odometry[None], reference,
                                             position_control)[0]
            self.plant.step(command if self.commander.armed else np.zeros(4), self.substeps)
            self.commander.gcs_heartbeat(self.t_s)  # a ground station that never goes away
            self.commander.supervise(self.t_s)
            self.tick += 1
            positions.append(self.position)
            if until is not None and until():
                break
        return np.array(positions)

    def take_off(self, height_m: float, settle_s: float = 3.0) -> None:
        """Arm, climb to ``height_m`` above home (AUTO.TAKEOFF), hold ``settle_s``."""
        self.fly(0.1)
        verdict = self.commander.arm()
        if not verdict.accepted:
            raise RuntimeError(f"arming refused: {verdict.reason}")
        self.commander.takeoff(height_m)
        self.fly(60.0, until=lambda: self.commander.mode is Mode.LOITER)
        self.fly(settle_s)


def fly_move(gains: Gains, model: VehicleModel, airframe: Airframe, kind: str, distance_m: float,
             heading_deg: float = 45.0, height_m: float = 2.0, hold_s: float = 10.0,
             wind: WindParams | None = None, seed: int = 0,
             feedforward: float = 1.0) -> MoveFigures:
    """Take off, then move ``distance_m`` toward ``heading_deg`` (from north, clockwise) by
    ``kind``; fly until ``hold_s`` after the commanded point can have arrived. ``gains`` fly
    with the acceleration feed-forward weight ``feedforward`` (the vehicle's AP_ACC_FF, 1)."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    vehicle = VehicleInProcess(with_acceleration_feedforward(gains, feedforward), model,
                               airframe, wind=wind, seed=seed)
    vehicle.take_off(height_m)
    start = vehicle.position
    heading = math.radians(heading_deg)
    direction = np.array([math.cos(heading), math.sin(heading), 0.0])
    target = start + distance_m * direction
    target[2] = -height_m
    commander = vehicle.commander
    every_s = on_every = None
    if kind == "goto":
        commander.hold(Mode.LOITER, target)
    elif kind == "offboard":
        def on_every() -> None:
            commander.set_offboard_setpoint(OffboardSetpoint(tuple(target), None, 0.0, vehicle.t_s))
        every_s = SETPOINT_PERIOD_S
        on_every()
        commander.start_offboard(vehicle.t_s)
    else:
        commander.mission_store.replace([MissionItem(
            0, mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_CMD_NAV_WAYPOINT, param2=ARRIVED_M / 2,
            x=float(target[0]), y=float(target[1]), z=float(target[2]))])
        commander.start_mission(0)
    speed = vehicle.params.value("MPC_XY_VEL_MAX")
    path = vehicle.fly(distance_m / speed + 5.0 + hold_s, every_s, on_every)
    return figures(kind, distance_m, path, start, target, vehicle.tick_s)


def figures(kind: str, distance_m: float, path: np.ndarray, start: np.ndarray,
            target: np.ndarray, tick_s: float) -> MoveFigures:
    """The ``MoveFigures`` of a flown ``path`` (NED m per tick) from ``start`` to ``target``."""
    direction = (target - start) / np.linalg.norm(target - start)
    along = (path - start) @ direction
    error = np.linalg.norm(path - target, axis=1)
    inside = np.nonzero(error <= ARRIVED_M)[0]
    arrival = int(inside[0]) if inside.size else None
    settled = None if arrival is None else arrival + round(SETTLE_S / tick_s)
    return MoveFigures(
        kind=kind, distance_m=distance_m, overshoot_m=float(along.max() - distance_m),
        arrival_s=math.nan if arrival is None else float((arrival + 1) * tick_s),
        stayed=arrival is not None and bool(error[arrival:].max() <= ARRIVED_M),
        hold_m=(math.nan if settled is None or settled >= len(error)
                else float(error[settled:].max())),
        height_error_m=float(np.abs(path[:, 2] - target[2]).max()))
