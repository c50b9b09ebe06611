"""The autopilot process's control tick as one compiled call: reference, nested loops, motor
failures and the HIL_ACTUATOR_CONTROLS answer, encoded.

``autopilot.sitl`` called five compiled kernels and a dozen small numpy operations for this,
each entered from Python (about a microsecond apiece, and as much again for each array
argument): at the ground-station vehicle's 500 Hz that was most of its tick. The kernels are
the same, called in the same order, so the flights are bit for bit the same.
"""

from __future__ import annotations

import numpy as np

from autopilot.control.controllers import control_batch
from autopilot.control.flight_controller import outer_runs
from autopilot.control.layout import R_ACC, R_POS, R_VEL
from autopilot.failures import apply_motor_failures, schedule_failures
from link.fastcodec import encode_into
from link.hil import bound_motor_commands
from link.jit import kernel
from link.mavlink import mavlink

SAFETY_ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
ACTUATORS_ID = mavlink.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS
ACTUATORS_CRC = mavlink.MAVLink_hil_actuator_controls_message.crc_extra


@kernel
def extrapolate(ref: np.ndarray, dt_s: float, out: np.ndarray) -> None:
    """``out`` = the 18-value reference ``ref`` carried ``dt_s`` ahead at its constant
    acceleration: position p + v dt + a dt^2 / 2, velocity v + a dt, acceleration and attitude
    held (NED m, m/s, m/s^2). A jerk-limited point drifts from it by at most j dt^3 / 6:
    0.2 um for a 10 m/s^3 jerk over 5 ms."""
    out[:] = ref
    for i in range(3):
        v, a = ref[R_VEL + i], ref[R_ACC + i]
        out[R_POS + i] = ref[R_POS + i] + (v * dt_s + 0.5 * a * (dt_s * dt_s))
        out[R_VEL + i] = v + a * dt_s


@kernel
def control_and_answer(tick: int, odometry: np.ndarray, reference: np.ndarray,
                       ahead_s: float, position_control: bool, kind: int, gains: np.ndarray,
                       model: np.ndarray, outer_every: int, last_outer: np.ndarray,
                       outer_state: np.ndarray, u: np.ndarray, command: np.ndarray,
                       failure_table: np.ndarray, failures: np.ndarray, failures_possible: bool,
                       armed: bool, flown: np.ndarray, packet: np.ndarray, head: np.ndarray,
                       controls: np.ndarray, mode: np.ndarray, seq: int, system_id: int,
                       component_id: int, msg_id: int, crc_extra: int) -> int:
    """One control tick of one vehicle; the length of its answer in ``packet``.

    ``odometry`` (1, 13) is what it flies, ``reference`` (18,) the commander's, carried
    ``ahead_s`` ahead (``extrapolate``; 0: as given) into ``flown`` (1, 18). The outer loop
    runs at the first tick of each ``outer_every`` (``last_outer[0]``: the tick it last ran);
    ``control_batch`` writes ``u`` and ``command`` (1, 4); the scheduled and injected motor
    failures edit the command. The answer: HIL_ACTUATOR_CONTROLS stamped ``head[0]`` with the
    motor commands (0 when not ``armed``; ``link.hil.bound_motor_commands``) and the armed
    flag, as ``link.fastcodec.HotPath.actuator_packet`` encodes it.
    """
    if failures_possible:
        schedule_failures(tick, failure_table, failures)  # idempotent
    if ahead_s != 0.0:
        extrapolate(reference, ahead_s, flown[0])
    else:
        flown[0, :] = reference
    outer = outer_runs(tick, last_outer[0], outer_every)
    if outer:
        last_outer[0] = tick
    control_batch(kind, odometry, flown, gains, model, outer, position_control, outer_state, u,
                  command)
    if failures_possible:
        apply_motor_failures(failures, command[0])
    for i in range(4):
        controls[i] = command[0, i] if armed else 0.0
    bound_motor_commands(controls[:4])
    mode[0] = SAFETY_ARMED if armed else 0
    return encode_into(packet, 0, seq, system_id, component_id, msg_id, crc_extra, head,
                       controls, mode)


def warm_control_tick(controller, failure_table: np.ndarray, failures: np.ndarray) -> None:
    """Load (or compile) ``control_and_answer`` with the argument types the autopilot process
    gives it: ``controller`` a one-vehicle ``FlightController`` (used as scratch),
    ``failures`` one vehicle's failure state (``autopilot.failures.new_failure_state()``)."""
    odometry = np.zeros((1, 13))
    odometry[0, 6] = 1.0
    packet, head = np.zeros(512, np.uint8), np.zeros(2, np.uint64)
    for position_control in (True, False):
        control_and_answer(1, odometry, np.zeros(18), 0.001, position_control, controller.kind,
                           controller.gain_matrix, controller.model, controller.outer_every,
                           controller.last_outer, controller.outer_state, controller.u,
                           controller.command, failure_table, failures, True, True,
                           np.zeros((1, 18)), packet, head, np.zeros(16), np.zeros(1, np.uint8),
                           0, 1, 1, ACTUATORS_ID, ACTUATORS_CRC)
