"""The in-process flight: one compiled loop wiring scenario reference, flight controller and plant.

Everything is batched: ``simulate`` flies N vehicles (the same scenario and wind, per-vehicle
gains) and records, at every inner-loop tick, what the autopilot saw and commanded. It calls
the same kernels as the two processes (``autopilot.control.controllers.control_batch``,
``plant.integrator.step_batch``), without MAVLink in between.
"""

from __future__ import annotations

import time

import numpy as np

from autopilot.control.controllers import control_batch
from autopilot.control.flight_controller import FlightController
from autopilot.control.layout import R_EUL
from link.jit import kernel
from plant.airframe import pack
from plant.integrator import step_batch
from tuning.flights.log import FlightLog
from tuning.flights.setup import FlightSetup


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


def simulate(setup: FlightSetup, n_vehicles: int = 1,
             gain_matrix: np.ndarray | None = None) -> FlightLog:
    """Fly ``setup`` with ``n_vehicles`` copies of the vehicle in this process; the log.

    The plant starts as the plant process would (``setup.plant_config()``: the same initial
    state and seeded wind); the autopilot believes ``setup.model``. ``gain_matrix``
    (n_vehicles, 16) gives each vehicle its own packed gains (same controller kind and options
    as ``setup.gains``).
    """
    scenario = setup.scenario
    controller = FlightController(setup.gains, setup.model, scenario.physics_rate_hz, n_vehicles,
                                  gain_matrix)
    plant = setup.plant_config()
    sub = controller.substeps
    t_s, reference = setup.reference_table()
    n = t_s.size
    wind = plant.wind_model()
    wind = np.zeros((n * sub, 6)) if wind is None else wind.next(n * sub)
    x = plant.initial_state(n_vehicles)

    odometry = np.empty((n, n_vehicles, 13))
    attitude_ref = np.empty((n, n_vehicles, 3))
    u = np.empty((n, n_vehicles, 4))
    command = np.empty((n, n_vehicles, 4))
    rotor_speed = np.empty((n, n_vehicles, 4))
    began = time.perf_counter()
    _fly(controller.kind, x, reference, controller.gain_matrix, controller.model,
         pack(setup.airframe), wind, 1.0 / scenario.physics_rate_hz, sub, controller.outer_every,
         scenario.reference.position_control, scenario.actuator == "ideal", odometry,
         attitude_ref, u, command, rotor_speed)
    wall_s = time.perf_counter() - began
    return FlightLog(scenario, setup.gains.controller, setup.gains_name, t_s, odometry,
                     reference, attitude_ref, u, command, rotor_speed, wall_s,
                     setup.airframe.hover_thrust_n)
