"""The in-process flight: one compiled loop wiring scenario reference, flight controller and plant.

Everything is batched: ``simulate`` flies N vehicles (the same scenario, wind and link, per-vehicle
gains) and records, at every inner-loop tick, what the autopilot saw and commanded. It calls
the same kernels as the two processes (``autopilot.control.controllers.control_batch``,
``plant.integrator.step_batch``), without MAVLink in between.

The setup's link impairments are flown as the lockstep plant applies them, from a schedule
computed before the flight (``tuning.flights.link_schedule``): at a tick without a sample the
autopilot computes nothing (its inputs and attitude setpoint are held); a delayed sample is
controlled with the reference of the tick it arrives at, and the outer loop runs at the first
computed tick of each outer period (``flight_controller.outer_runs``); an answer takes
effect at the physics step its delay ends in, and a lost one leaves the motors on their last
command. ``wire_float32`` adds the wire's precision (ODOMETRY and HIL_ACTUATOR_CONTROLS carry
float32), so that the flight equals the lockstep pair's.
"""

from __future__ import annotations

import time

import numpy as np

from autopilot.control.controllers import control_batch
from autopilot.control.flight_controller import FlightController, outer_runs
from autopilot.control.layout import O_COUNT, O_PITCH_SP, O_ROLL_SP, R_EUL
from autopilot.estimation.ekf import new_memory
from autopilot.estimation.layout import I_COUNT
from autopilot.failures import F_COUNT, N_SLOTS, apply_motor_failures, schedule_failures
from autopilot.sensing import sense_and_estimate
from link.hil import VALID, sendable_state
from link.hil_sensors import W_COUNT
from link.jit import kernel
from plant.airframe import pack
from plant.integrator import step_batch
from plant.sensors.errors import SensorErrors
from plant.sensors.suite import (H_WIDTH, WORK_SIZE, history_ticks, pack_suite, preroll_ticks,
                                 sense, sense_tick, tick_plan)
from plant.sitl import DIVERGED
from tuning.flights.link_schedule import LinkSchedule, link_schedule
from tuning.flights.log import FlightLog
from tuning.flights.setup import FlightSetup

DIVERGENCE_CHECK_TICKS = 50  # how often plant.sitl.PlantProcess.run checks for divergence


@kernel
def _diverged(x: np.ndarray) -> bool:
    """The plant process's end of a flight: a non-finite state, or position or velocity beyond
    ``plant.sitl.DIVERGED``."""
    for j in range(x.shape[0]):
        if not np.isfinite(x[j]) or (j < 6 and not abs(x[j]) < DIVERGED):
            return True
    return False


@kernel
def _fly(kind: int, x: np.ndarray, reference: np.ndarray, gains: np.ndarray, model: np.ndarray,
         params: np.ndarray, wind: np.ndarray, dt: float, substeps: int, outer_every: int,
         position_control: bool, ideal: bool, sample_tick: np.ndarray, applied_tick: np.ndarray,
         answers: np.ndarray, wire_float32: bool, check_every: int, ended_at: np.ndarray,
         odometry: np.ndarray, attitude_ref: np.ndarray, u_log: np.ndarray,
         command_log: np.ndarray, rotor_log: np.ndarray, sensing: bool, tick_us: int,
         suite: np.ndarray, errors: np.ndarray, history: np.ndarray, wire: np.ndarray,
         wire_ring: np.ndarray, origin: np.ndarray, ekf_params: np.ndarray,
         ekf_memory: np.ndarray, estimate_log: np.ndarray,
         failures: np.ndarray, failure_state: np.ndarray) -> None:
    """The tick loop, compiled: the same control and physics kernels as the processes use.

    ``answers`` (L, N, 4) is a ring of the latest computed commands, indexed by stamp % L (L
    above the longest wait of an answer, so none is overwritten before it takes effect).
    With ``check_every`` > 0, ``ended_at[v]`` (initially -1) is set to the first tick at which
    the plant process would end vehicle v's flight: a state its ODOMETRY cannot carry (checked
    every tick), or diverged (checked every ``check_every``-th).

    With ``sensing`` the autopilot flies its filter, as the ``ekf`` autopilot process does: each
    tick the plant's sensor suite (``plant.sensors.suite.sense``, errors row ``errors[k]``)
    writes the wire row that arrives, kept in ``wire_ring`` (indexed by tick % its length) for
    samples the link delays; a computed tick turns its sample's row into the filter's inputs
    (the autopilot's clock ``k * tick_us``, its ``origin``), applies the injected sensor failures
    and runs ``ekf_tick``; the controller flies the estimate (logged in ``estimate_log``).
    This loop reads no filter status, so the filter writes none (None for it). Per tick,
    what is the same for every vehicle is done once (the sensors' ``tick_plan``, the error row).
    """
    n_vehicles = x.shape[0]
    n_ring = answers.shape[0]
    outer_state = np.zeros((n_vehicles, O_COUNT))
    u = np.zeros((n_vehicles, 4))
    command = np.zeros((n_vehicles, 4))  # what the motors hold; zero until an answer arrives
    odom = np.empty((n_vehicles, 13))
    ref = np.empty((n_vehicles, reference.shape[1]))
    held = np.zeros(3)  # the reference's attitude at the latest computation (roll, pitch, yaw)
    last_outer = -1
    n_wire = wire_ring.shape[0]
    inputs = np.zeros((n_vehicles, I_COUNT))
    estimate = np.zeros((n_vehicles, 13))
    calm = np.zeros(6)
    work = np.zeros(WORK_SIZE)
    for k in range(reference.shape[0]):
        if check_every > 0:
            for v in range(n_vehicles):
                if ended_at[v] < 0 and (sendable_state(x[v]) != VALID
                                        or (k % check_every == 0 and _diverged(x[v]))):
                    ended_at[v] = k
        odometry[k] = x[:, :13]  # the truth at the tick, as the plant logs it
        rotor_log[k] = x[:, 13:17]
        if sensing:  # the sensors read every tick, whatever the link does with the datagram
            last_wind = calm if k == 0 else wind[k * substeps - 1]
            err, plan, w = errors[k], tick_plan(k, suite), k % n_wire
            for v in range(n_vehicles):
                sense(plan, x[v], last_wind, params, suite, err, history[v], k > 0, wire[v], work)
                for j in range(W_COUNT):
                    wire_ring[w, v, j] = wire[v, j]
        s = sample_tick[k]
        if s >= 0:
            if sensing:
                sense_and_estimate(k, (k * tick_us) / 1e6, wire_ring[s % n_wire], origin,
                                   failures, failure_state, inputs, ekf_params, ekf_memory,
                                   estimate, None)
                odom[:] = estimate
            else:
                for v in range(n_vehicles):
                    schedule_failures(k, failures, failure_state[v])
                    for j in range(13):  # ODOMETRY's fields are float32 on the wire
                        odom[v, j] = (np.float32(odometry[s, v, j]) if wire_float32
                                      else odometry[s, v, j])
            for v in range(n_vehicles):
                ref[v] = reference[k]  # the reference and outer tick of the stamp, not the sample
            slot = answers[k % n_ring]  # computed straight into the ring: no copy per tick
            outer = outer_runs(k, last_outer, outer_every)
            if outer:
                last_outer = k
            control_batch(kind, odom, ref, gains, model, outer, position_control,
                          outer_state, u, slot)
            for v in range(n_vehicles):
                apply_motor_failures(failure_state[v], slot[v])
            if wire_float32:  # so are HIL_ACTUATOR_CONTROLS' controls
                for v in range(n_vehicles):
                    for j in range(4):
                        slot[v, j] = np.float32(slot[v, j])
            for j in range(3):
                held[j] = reference[k, R_EUL + j]
        # the physics steps of the tick, cut where an answer takes effect
        first = k * substeps
        start = first
        for step in range(first, first + substeps):
            a = applied_tick[step]
            if a >= 0:
                if step > start:
                    step_batch(x, command, wind[start:step], params, dt, ideal)
                command[:] = answers[a % n_ring]
                start = step
        step_batch(x, command, wind[start:first + substeps], params, dt, ideal)
        u_log[k] = u
        command_log[k] = command
        if sensing:
            estimate_log[k] = odom
        for v in range(n_vehicles):
            if position_control:
                attitude_ref[k, v, 0] = outer_state[v, O_ROLL_SP]
                attitude_ref[k, v, 1] = outer_state[v, O_PITCH_SP]
            else:
                attitude_ref[k, v, 0] = held[0]
                attitude_ref[k, v, 1] = held[1]
            attitude_ref[k, v, 2] = held[2]


def simulate(setup: FlightSetup, n_vehicles: int = 1, gain_matrix: np.ndarray | None = None,
             wire_float32: bool = False, end_diverged: bool = False) -> FlightLog:
    """Fly ``setup`` with ``n_vehicles`` copies of the vehicle in this process; the log.

    The plant starts as the plant process would (``setup.plant_config()``: the same initial
    state, seeded wind and seeded link impairments); the autopilot believes ``setup.model``.
    ``gain_matrix`` (n_vehicles, 18) gives each vehicle its own packed gains (same controller
    kind and options as ``setup.gains``); every vehicle flies the same impairment schedule,
    the one its own lockstep pair would. ``wire_float32`` rounds the odometry the autopilot
    sees and the commands the plant applies to float32, as MAVLink does. As in
    ``pairs.fly_over_link``, ``u`` and ``attitude_ref`` are those of the autopilot's latest
    computation at or before each tick (its first before it has computed anything).
    ``end_diverged`` ends a vehicle's log where the plant process would end its flight (the
    first check, every ``DIVERGENCE_CHECK_TICKS``, that finds it diverged): NaN from there on,
    as ``fly_over_link`` pads it. Without it a diverged vehicle flies on.
    """
    scenario = setup.scenario
    controller = FlightController(setup.gains, setup.model, scenario.physics_rate_hz, n_vehicles,
                                  gain_matrix)
    plant = setup.plant_config()
    sub = controller.substeps
    t_s, reference = setup.reference_table()
    n = t_s.size
    schedule: LinkSchedule = link_schedule(plant, n)
    wind = plant.wind_model()
    wind = np.zeros((n * sub, 6)) if wind is None else wind.next(n * sub)
    x = plant.initial_state(n_vehicles)

    odometry = np.empty((n, n_vehicles, 13))
    attitude_ref = np.empty((n, n_vehicles, 3))
    u = np.empty((n, n_vehicles, 4))
    command = np.empty((n, n_vehicles, 4))
    rotor_speed = np.empty((n, n_vehicles, 4))
    answers = np.zeros((schedule.answer_lag_ticks + 1, n_vehicles, 4))
    ended_at = np.full(n_vehicles, -1, dtype=np.int64)
    sensing = setup.estimator == "ekf"
    tick_us = plant.tick_us
    if sensing:
        suite = pack_suite(setup.sensors, plant.home, tick_us / 1e6, None)
        preroll = preroll_ticks(suite)
        errors = SensorErrors(setup.sensors, tick_us / 1e6, setup.sensor_seed).next(preroll + n)
        history = np.zeros((n_vehicles, history_ticks(suite), H_WIDTH))
        wire = np.zeros((n_vehicles, W_COUNT))
        calm = np.zeros(6)
        params = pack(setup.airframe)
        work = np.zeros(WORK_SIZE)
        for k in range(-preroll, 0):  # the sensors ran before the flight, on the start state
            for v in range(n_vehicles):
                sense_tick(k, x[v], calm, params, suite, errors[preroll + k], history[v], False,
                           wire[v], work)
        errors = errors[preroll:]
    else:
        suite, errors = np.zeros(0), np.zeros((1, 16))
        history, wire = np.zeros((n_vehicles, 1, H_WIDTH)), np.zeros((n_vehicles, W_COUNT))
    o = setup.origin
    wire_ring = np.zeros((schedule.sample_lag_ticks + 1, n_vehicles, W_COUNT))
    estimate_log = np.full((n if sensing else 1, n_vehicles, 13), np.nan)
    failure_state = np.zeros((n_vehicles, N_SLOTS, F_COUNT))
    began = time.perf_counter()
    _fly(controller.kind, x, reference, controller.gain_matrix, controller.model,
         pack(setup.airframe), wind, 1.0 / scenario.physics_rate_hz, sub, controller.outer_every,
         scenario.reference.position_control, scenario.actuator == "ideal",
         schedule.sample_tick, schedule.applied_tick, answers, wire_float32,
         DIVERGENCE_CHECK_TICKS if end_diverged else 0, ended_at, odometry,
         attitude_ref, u, command, rotor_speed, sensing, tick_us, suite, errors, history, wire,
         wire_ring, np.array([o.lat_deg, o.lon_deg, o.alt_m]), setup.ekf_parameters(),
         new_memory(n_vehicles), estimate_log,
         setup.failure_table(), failure_state)
    wall_s = time.perf_counter() - began
    first = schedule.first_answer_tick
    if first > 0:  # before its first computation the joined log shows the first (searchsorted)
        u[:first] = u[first]
        attitude_ref[:first] = attitude_ref[first]
    for v in np.flatnonzero(ended_at >= 0):
        for logged in (odometry, attitude_ref, u, command, rotor_speed) + (
                (estimate_log,) if sensing else ()):
            logged[ended_at[v]:, v] = np.nan
    return FlightLog(scenario, setup.gains.controller, setup.gains_name, t_s, odometry,
                     reference, attitude_ref, u, command, rotor_speed, wall_s,
                     setup.airframe.hover_thrust_n, estimate_log if sensing else None)
