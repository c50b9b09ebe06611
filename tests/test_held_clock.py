"""The plant's held clock and the processes' readiness messages, on real processes: a plant and
an autopilot forked by the flight-test zygote, their clock driven over the pipes as
``flighttest`` drives it (``plant.held_clock``, ``link.readiness``)."""

from __future__ import annotations

import json
import os
import time

import numpy as np
import pytest

from flighttest.clock import HeldClockClient
from flighttest.launch import VehicleConfig, VehicleProcesses
from link.readiness import NotReady, announce, wait_ready

TICK_US = 2000


@pytest.fixture
def vehicle(zygote, tmp_path):
    processes = VehicleProcesses(VehicleConfig(speed=None), tmp_path, zygote)
    yield processes, HeldClockClient(processes.clock_in, processes.clock_out)
    processes.close()


def test_the_plant_holds_at_tick_zero_then_at_each_grant_with_its_true_state(vehicle):
    processes, clock = vehicle
    first = clock.wait_hold(10.0, processes.check_alive)
    assert (first.t_us, first.tick) == (0, 0)
    np.testing.assert_array_equal(first.state[:3], 0.0)  # on the ground at the origin
    assert first.state[6] == 1.0 and first.state.shape == (21,)
    clock.grant(100_000)
    hold = clock.wait_hold(10.0, processes.check_alive)
    assert (hold.t_us, hold.tick) == (100_000, 100_000 // TICK_US)
    # a grant at or before the clock is answered where the plant is: nothing moves
    for until in (100_000, 40_000):
        clock.grant(until)
        again = clock.wait_hold(10.0, processes.check_alive)
        assert again.t_us == 100_000
        np.testing.assert_array_equal(again.state, hold.state)
    clock.grant(100_001)  # the first tick at or after the grant: 102 ms
    assert clock.wait_hold(10.0, processes.check_alive).t_us == 102_000


def test_bad_grants_are_refused_with_a_message_and_change_nothing(vehicle):
    processes, clock = vehicle
    clock.wait_hold(10.0, processes.check_alive)
    bad = [b"nonsense", b'{"until_us": -5}', b'{"until_us": 1.5}', b'{"until_us": true}',
           b'{"until": 100}', b"[1, 2]", b'{"until_us": 4503599627370496}']
    os.write(processes.clock_in, b"\n".join(bad) + b"\n")
    clock.grant(20_000)  # the next valid one is obeyed
    assert clock.wait_hold(10.0, processes.check_alive).t_us == 20_000
    log = processes.processes[0].log.read_text()
    assert log.count("clock grant refused") == len(bad)


def test_a_long_hold_is_a_pause_not_a_lost_plant(vehicle):
    """Held for 1.5 s of wall time (three times the autopilot's 0.5 s silence report), the
    plant probes the autopilot with HEARTBEATs: the autopilot counts it paused and flies on."""
    processes, clock = vehicle
    clock.wait_hold(10.0, processes.check_alive)
    clock.grant(50_000)
    clock.wait_hold(10.0, processes.check_alive)
    deadline = time.monotonic() + 1.5
    while time.monotonic() < deadline:  # the hold itself is what is tested
        processes.check_alive()
        time.sleep(0.1)
    clock.grant(150_000)
    assert clock.wait_hold(10.0, processes.check_alive).t_us == 150_000
    processes.close()
    log = processes.processes[1].log.read_text()
    assert "no sensor data" not in log and "sensor stream lost" not in log, log


def test_the_plant_stops_when_its_clock_parent_closes_the_pipe(vehicle):
    processes, clock = vehicle
    clock.wait_hold(10.0, processes.check_alive)
    os.close(processes.clock_in)
    processes.clock_in = -1
    plant = processes.processes[0]
    deadline = time.monotonic() + 10.0
    while plant.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert plant.poll() == 0
    assert "the clock's parent is gone" in plant.log.read_text()


def test_a_readiness_message_is_read_whole_and_the_pipe_closed():
    r, w = os.pipe()
    announce(w, plant="127.0.0.1:4560", system_id=3)
    assert wait_ready(r, 5.0) == {"plant": "127.0.0.1:4560", "system_id": 3}
    with pytest.raises(OSError):
        os.close(w)  # announce closed it


@pytest.mark.parametrize(("data", "said"), [
    (b"", "exited before it was ready"),
    (b"not json\n", "not JSON"),
    (json.dumps([1, 2]).encode() + b"\n", "not a JSON object"),
])
def test_a_process_that_ends_without_a_valid_readiness_message_is_not_ready(data, said):
    r, w = os.pipe()
    os.write(w, data)
    os.close(w)
    with pytest.raises(NotReady, match=said):
        wait_ready(r, 5.0)


def test_waiting_for_readiness_ends_when_the_process_is_gone():
    r, w = os.pipe()
    began = time.monotonic()
    with pytest.raises(NotReady, match="exited before it was ready"):
        wait_ready(r, 30.0, alive=lambda: False)  # alive() is asked every 0.1 s
    assert time.monotonic() - began < 2.0
    os.close(w)
