"""The in-process flight: one loop wiring scenario reference, flight controller and plant.

Everything is batched: ``simulate`` flies N vehicles (the same scenario and wind, per-vehicle
gains) and records, at every inner-loop tick, what the autopilot saw and commanded.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from link.jit import kernel

from autopilot.control import control_batch
from autopilot.flight_controller import FlightController
from autopilot.gains import Gains
from autopilot.model import R_EUL
from plant.airframe import Airframe, pack
from plant.integrator import step_batch
from plant.motors import trim_integral
from plant.state import initial_state
from plant.wind import Wind
from tuning.scenarios import Scenario


@dataclass(frozen=True)
class FlightLog:
    """What was flown, sampled at each inner-loop tick k (time ``t_s[k]``), before control.

    Shapes: ``odometry`` (n, N, 13) [pos NED, vel NED, quat wxyz, body rates], ``reference``
    (n, 18) as commanded by the scenario, ``attitude_ref`` (n, N, 3) the roll, pitch, yaw
    references the inner loop tracked, ``u`` (n, N, 4) virtual inputs after saturation,
    ``command`` (n, N, 4) normalized motor commands, ``rotor_speed`` (n, N, 4) rad/s.
    """

    scenario: Scenario
    controller: str
    gains_name: str
    t_s: np.ndarray
    odometry: np.ndarray
    reference: np.ndarray
    attitude_ref: np.ndarray
    u: np.ndarray
    command: np.ndarray
    rotor_speed: np.ndarray
    wall_s: float
    hover_thrust_n: float

    def score(self, vehicle: int = 0):
        """Metrics and objective of one vehicle (``tuning.scoring.score``)."""
        from tuning.scoring import score
        return score(self, vehicle)

    def plot(self, path, vehicle: int = 0):
        """Draw one vehicle's flight to ``path`` (``tuning.plots.plot_flight``)."""
        from tuning.plots import plot_flight
        return plot_flight(self, path, vehicle)


@kernel
def _fly(kind: int, x: np.ndarray, reference: np.ndarray, gains: np.ndarray, model: np.ndarray,
         params: np.ndarray, wind: np.ndarray, dt: float, substeps: int, outer_every: int,
         position_control: bool, ideal: bool, odometry: np.ndarray, attitude_ref: np.ndarray,
         u_log: np.ndarray, command_log: np.ndarray, rotor_log: np.ndarray) -> None:
    """The tick loop, compiled: the same control and physics kernels as the processes use."""
    n_vehicles = x.shape[0]
    attitude_sp = np.zeros((n_vehicles, 2))
    u = np.zeros((n_vehicles, 4))
    command = np.zeros((n_vehicles, 4))
    odom = np.empty((n_vehicles, 13))
    ref = np.empty((n_vehicles, reference.shape[1]))
    for k in range(reference.shape[0]):
        odom[:] = x[:, :13]
        for v in range(n_vehicles):
            ref[v] = reference[k]
        control_batch(kind, odom, ref, gains, model, k % outer_every == 0, position_control,
                      attitude_sp, u, command)
        odometry[k] = odom
        rotor_log[k] = x[:, 13:17]
        u_log[k] = u
        command_log[k] = command
        step_batch(x, command, wind[k * substeps:(k + 1) * substeps], params, dt, ideal)
        for v in range(n_vehicles):
            if position_control:
                attitude_ref[k, v, 0] = attitude_sp[v, 0]
                attitude_ref[k, v, 1] = attitude_sp[v, 1]
            else:
                attitude_ref[k, v, 0] = reference[k, R_EUL]
                attitude_ref[k, v, 1] = reference[k, R_EUL + 1]
            attitude_ref[k, v, 2] = reference[k, R_EUL + 2]


def simulate(scenario: Scenario, gains: Gains, airframe: Airframe, *, gains_name: str = "",
             n_vehicles: int = 1, gain_matrix: np.ndarray | None = None) -> FlightLog:
    """Fly ``scenario`` with ``n_vehicles`` copies of the airframe and return the log.

    ``gain_matrix`` (n_vehicles, 16) gives each vehicle its own packed gains (same controller
    kind and options as ``gains``).
    """
    controller = FlightController(gains, airframe, scenario.physics_rate_hz, n_vehicles,
                                  gain_matrix)
    physics_dt = 1.0 / scenario.physics_rate_hz
    sub = controller.substeps
    n = int(round(scenario.duration_s * scenario.physics_rate_hz / sub))
    t_s = np.arange(n) * (sub * physics_dt)
    if scenario.wind.calm:
        wind = np.zeros((n * sub, 6))
    else:
        wind = Wind(scenario.wind, physics_dt, scenario.seed).next(n * sub)
    hover = airframe.hover_speed_rad_s
    x = initial_state(scenario.start_position(), hover, n_vehicles, trim_integral(hover, airframe))
    reference = np.ascontiguousarray(scenario.reference(t_s))

    odometry = np.empty((n, n_vehicles, 13))
    attitude_ref = np.empty((n, n_vehicles, 3))
    u = np.empty((n, n_vehicles, 4))
    command = np.empty((n, n_vehicles, 4))
    rotor_speed = np.empty((n, n_vehicles, 4))
    began = time.perf_counter()
    _fly(controller.kind, x, reference, controller.gain_matrix, controller.model, pack(airframe),
         wind, physics_dt, sub, controller.outer_every, scenario.reference.position_control,
         scenario.actuator == "ideal", odometry, attitude_ref, u, command, rotor_speed)
    wall_s = time.perf_counter() - began
    return FlightLog(scenario, gains.controller, gains_name, t_s, odometry, reference,
                     attitude_ref, u, command, rotor_speed, wall_s, airframe.hover_thrust_n)
