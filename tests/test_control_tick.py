"""The autopilot's control tick as one compiled call (``autopilot.tick``) against the pieces it
replaced: the flight controller's update, the motor failures and the codec's answer."""

from __future__ import annotations

import numpy as np
import pytest

from autopilot.control.flight_controller import FlightController
from autopilot.control.gains import load_gains
from autopilot.control.layout import R_ACC, R_POS, R_VEL
from autopilot.failures import OFF, SLOT_MOTOR1, apply_motor_failures, new_failure_state, set_failure
from autopilot.model import load_model
from autopilot.tick import ACTUATORS_CRC, ACTUATORS_ID, control_and_answer, extrapolate
from link.hotpath import HotPath
from link.mavlink import mavlink


def test_extrapolate_is_the_constant_acceleration_closed_form():
    ref = np.arange(18, dtype=float) * 0.1
    out = np.empty(18)
    extrapolate(ref, 0.004, out)
    p, v, a = ref[R_POS:R_POS + 3], ref[R_VEL:R_VEL + 3], ref[R_ACC:R_ACC + 3]
    np.testing.assert_allclose(out[R_POS:R_POS + 3], p + v * 0.004 + a * 0.004**2 / 2, rtol=1e-15)
    np.testing.assert_allclose(out[R_VEL:R_VEL + 3], v + a * 0.004, rtol=1e-15)
    np.testing.assert_array_equal(out[R_ACC:], ref[R_ACC:])  # acceleration and attitude held


@pytest.mark.parametrize("armed", [True, False])
@pytest.mark.parametrize("preset", ["pd-esc-pso", "smc-esc-pso", "bsc-esc-pso"])
def test_one_call_gives_the_controllers_command_and_the_codecs_answer(preset, armed):
    gains, model = load_gains(preset), load_model()
    rng = np.random.default_rng(7)
    separate, fused = (FlightController(gains, model, 1000.0) for _ in range(2))
    failures = new_failure_state()
    set_failure(failures, SLOT_MOTOR1 + 2, OFF)  # motor 3 off: the command carries it
    hot_a, hot_b = (HotPath(mavlink.MAVLink(None, srcSystem=1, srcComponent=1)) for _ in range(2))
    table = np.zeros((0, 4), dtype=np.int64)
    flown = np.zeros((1, 18))
    for tick in range(12):  # across two outer-loop periods
        odom = np.zeros((1, 13))
        odom[0, :3] = rng.normal(0, 0.2, 3)
        odom[0, 6] = 1.0
        ref = np.zeros(18)
        ref[R_POS:R_POS + 3] = (0.1, -0.2, -1.0)
        command = separate.update(tick, odom, ref, True)[0].copy()
        apply_motor_failures(failures, command)
        expected = hot_a.actuator_packet(tick * 2000, command, armed, lockstep=True)
        hot_b.head[0], hot_b.head[1] = tick * 2000, 1
        end = control_and_answer(tick, odom, ref, 0.0, True, fused.kind, fused.gain_matrix,
                                 fused.model, fused.outer_every, fused.last_outer,
                                 fused.outer_state, fused.u, fused.command, table, failures,
                                 True, armed, flown, hot_b.buf, hot_b.head, hot_b.controls,
                                 hot_b.mode, hot_b.next_seq(), 1, 1, ACTUATORS_ID, ACTUATORS_CRC)
        assert hot_b.buf[:end].tobytes() == expected
        np.testing.assert_array_equal(fused.command[0], command)
        np.testing.assert_array_equal(fused.outer_state, separate.outer_state)
    assert fused.command[0, 2] == 0.0  # the failed motor
