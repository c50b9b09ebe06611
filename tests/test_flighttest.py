"""The flight-test API (``flighttest.vehicle``) on real vehicles: determinism across speeds,
waits that say why they expired, invariants, parameter contexts, faults at a chosen time, and
a vehicle that dies."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from flighttest.gcs import CommandRefused
from flighttest.launch import VehicleConfig, VehicleDied
from flighttest.vehicle import InvariantBroken, SitlVehicle, WaitTimeout


@pytest.fixture
def make(zygote, tmp_path):
    made = []

    def vehicle(**settings) -> SitlVehicle:
        v = SitlVehicle(VehicleConfig(**{"speed": None, **settings}),
                        tmp_path / f"vehicle-{len(made)}", zygote)
        made.append(v)
        return v
    yield vehicle
    for v in made:
        v.close()


def fly_a_short_hop(vehicle: SitlVehicle) -> np.ndarray:
    """Take off to 1 m, hop 1 m north, then half a metre east in Offboard until the setpoints
    stop and the failsafe holds (COM_OF_LOSS_T, a link timeout): every step's time and true
    state."""
    vehicle.wait_armable()
    vehicle.arm()
    vehicle.takeoff(1.0)
    vehicle.wait_altitude(0.9, 1.1)
    vehicle.goto(1.0, 0.0, -1.0)
    vehicle.wait_position(1.0, 0.0, -1.0, radius_m=0.3)
    vehicle.offboard(1.0, 0.5, -1.0)
    vehicle.wait_mode("OFFBOARD")
    vehicle.run_for(0.5)
    vehicle.offboard_stop()
    lost = vehicle.t_s
    held = vehicle.wait_mode("LOITER", timeout_s=3.0)
    assert 0.5 <= held.t_s - lost <= 0.7  # COM_OF_LOSS_T of simulated time, at any speed
    return np.array([[s.t_s, *s.truth.position_ned, *s.truth.velocity_ned, *s.truth.quaternion,
                      *s.truth.rates_frd, *s.truth.rotor_speeds] for s in vehicle.records])


def test_the_same_seed_flies_the_same_truth_bit_for_bit_at_speeds_1_10_and_max(make):
    flights = {speed: fly_a_short_hop(make(speed=speed, seed=3)) for speed in (None, 10.0, 1.0)}
    reference = flights[None]
    assert reference.shape[0] > 30 and np.ptp(reference[:, 1]) > 0.7  # it did fly the hop
    for speed, flight in flights.items():
        assert flight.shape == reference.shape, speed
        assert np.array_equal(flight, reference), f"speed {speed} differs"
    other = fly_a_short_hop(make(speed=None, seed=4))  # another seed: other sensor noise
    assert not np.array_equal(other[:min(len(other), len(reference)), 1:],
                              reference[:min(len(other), len(reference)), 1:])


def test_an_expired_wait_says_what_it_waited_for_both_clocks_and_the_track(make):
    vehicle = make()
    vehicle.wait_armable()
    vehicle.arm()
    vehicle.takeoff(2.0)
    with pytest.raises(WaitTimeout) as expired:
        vehicle.wait_altitude(5.0, 6.0, timeout_s=6.0)
    text = str(expired.value)
    assert "height 5..6 m above home" in text and "not within 6 s of simulated time" in text
    assert "last value 2.0" in text or "last value 1.9" in text  # it stopped at 2 m
    assert "s simulated" in text and "s wall" in text
    assert text.count("TAKEOFF") + text.count("LOITER") >= 5  # the track, a line a second
    assert vehicle.t_s == pytest.approx(vehicle.records[0].t_s + 6.0, abs=0.2)


def test_a_broken_invariant_fails_at_the_step_it_breaks(make):
    vehicle = make()
    vehicle.wait_armable()
    vehicle.arm()
    vehicle.takeoff(3.0)
    with pytest.raises(InvariantBroken, match="never above 1 m: it happened at t ="):
        with vehicle.never(lambda s: s.true_height_m > 1.0, "above 1 m"):
            vehicle.wait_altitude(2.9, 3.1)
    assert 1.0 < vehicle.snapshot.true_height_m < 1.2  # caught at once: 0.1 s of climb later


def test_parameters_come_back_after_their_block_even_when_it_fails(make):
    vehicle = make()
    before = vehicle.gcs.get_param("MPC_XY_VEL_MAX")
    with pytest.raises(RuntimeError):
        with vehicle.params(MPC_XY_VEL_MAX=1.0, NAV_GCS_ACT=2) as old:
            assert vehicle.gcs.get_param("MPC_XY_VEL_MAX") == 1.0
            assert vehicle.gcs.get_param("NAV_GCS_ACT") == 2  # an integer, bytewise
            raise RuntimeError("the block failed")
    assert old == {"MPC_XY_VEL_MAX": before, "NAV_GCS_ACT": 0}
    assert vehicle.gcs.get_param("MPC_XY_VEL_MAX") == before
    assert vehicle.gcs.get_param("NAV_GCS_ACT") == 0
    with pytest.raises(CommandRefused, match="refused"):
        vehicle.gcs.set_param("MPC_XY_VEL_MAX", 1e6)  # out of its range


def test_a_failure_injected_at_a_time_takes_effect_then(make):
    vehicle = make()
    vehicle.wait_armable()
    vehicle.inject("gps", "off", at=2.0)
    assert vehicle.t_s == pytest.approx(2.0)
    text = vehicle.wait_statustext("Failure injected: gps off", timeout_s=0.5)
    assert text == "Failure injected: gps off"
    assert vehicle.gcs.texts[-1].t_s == pytest.approx(2.0)  # answered while held at 2 s
    with pytest.raises(ValueError, match="unit one of gyro"):
        vehicle.inject("rudder", "off")


def test_a_refused_command_raises_with_the_vehicles_reason(make):
    vehicle = make()
    with pytest.raises(CommandRefused, match="COMPONENT_ARM_DISARM refused .*Arming denied"):
        vehicle.arm()  # held at t = 0: no position yet


def test_a_vehicle_that_dies_fails_the_wait_within_two_seconds_with_its_last_lines(make):
    vehicle = make(speed=1.0)
    vehicle.wait_armable()
    autopilot = vehicle.processes.processes[1]
    os.kill(autopilot.pid, signal.SIGKILL)
    began = time.monotonic()
    with pytest.raises(VehicleDied) as died:
        vehicle.run_for(30.0)
    assert time.monotonic() - began < 2.0
    text = str(died.value)
    assert "autopilot exited with code -9" in text and "its last lines" in text
    assert "gcs link on udp:" in text  # what it printed


@pytest.mark.parametrize("speed", [4.0, None])
def test_free_running_lets_a_clients_own_ground_station_fly_the_clock(make, speed):
    """Inside ``free_running`` the vehicle runs on its own (paced, or as fast as it goes): a
    pymavlink ground station of the test's (``mavproxy_address``, a udpout client) sees its
    clock pass 2 s; after the block the API holds it again where it got to."""
    from pymavlink.dialects.v20 import common as mavlink

    from link.mavlink import PEER_ONLY, UdpEndpoint, parse_address

    vehicle = make(speed=speed)
    client = UdpEndpoint(("127.0.0.1", 0), parse_address(vehicle.mavproxy_address), 254, 190,
                         accept=PEER_ONLY)
    seen_ms = 0
    try:
        with vehicle.free_running():
            deadline = time.monotonic() + 30.0
            while seen_ms < 2000 and time.monotonic() < deadline:
                client.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, 8, 0, 0, 0, 3))
                for msg in client.receive(0.1):
                    seen_ms = max(seen_ms, getattr(msg, "time_boot_ms", 0))
    finally:
        client.close()
    assert seen_ms >= 2000
    assert vehicle.t_s >= 2.0 and vehicle.snapshot.t_s == vehicle.t_s
    held = vehicle.t_s
    vehicle.run_for(0.5)
    assert vehicle.t_s == pytest.approx(held + 0.5)
