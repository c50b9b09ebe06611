"""Position control of the ground-station vehicle (issue 10's bound): with the default
parameters, a move of 1 to 20 m by offboard, DO_REPOSITION or a mission waypoint arrives with at
most 0.15 m overshoot past the target and then stays within 0.10 m, for each controller's
default gains on the ESC-driven ST-450, in calm air (the default wind). Flown in process
(``tuning.flights.moves``: the plant, commander and controller of ``python -m autopilot``);
the same flight over MAVSDK and UDP is in test_quadsitl_sitl.py.

Also the reason for the feed-forward: without it (AP_ACC_FF 0) the same short move overshoots
several times more.
"""

from __future__ import annotations

import math

import pytest

from autopilot.control.gains import CONTROLLERS, default_preset, load_gains
from autopilot.model import load_model
from plant.airframe import load_airframe
from tuning.flights.moves import ARRIVED_M, fly_move

OVERSHOOT_MAX_M = 0.15


@pytest.fixture(scope="module")
def vehicle():
    return load_model("st450"), load_airframe()


def fly(vehicle, controller: str, kind: str, distance_m: float, **kw):
    model, airframe = vehicle
    return fly_move(load_gains(default_preset(controller, "esc")), model, airframe, kind,
                    distance_m, hold_s=5.0, **kw)


@pytest.mark.parametrize(("controller", "distance_m"),
                         [(c, 1.0) for c in CONTROLLERS] + [("pd", 20.0), ("bsc", 20.0)])
def test_an_offboard_move_arrives_without_overshoot_and_holds(vehicle, controller, distance_m):
    figures = fly(vehicle, controller, "offboard", distance_m)
    assert figures.overshoot_m <= OVERSHOOT_MAX_M, figures
    assert figures.stayed and figures.hold_m <= ARRIVED_M, figures
    assert figures.height_error_m < 0.05, figures
    # the commanded point itself needs d / v + v / a + a / j (11.5 s for 20 m at the defaults)
    assert figures.arrival_s < distance_m / 2.0 + 2.0, figures


@pytest.mark.parametrize("kind", ["goto", "mission"])
def test_reposition_and_mission_moves_arrive_the_same_way(vehicle, kind):
    figures = fly(vehicle, "bsc", kind, 5.0, heading_deg=-120.0)
    assert figures.overshoot_m <= OVERSHOOT_MAX_M and figures.stayed, figures
    assert math.isfinite(figures.arrival_s) and figures.hold_m <= ARRIVED_M, figures


def test_without_the_acceleration_feed_forward_a_short_move_overshoots_more(vehicle):
    with_ff = fly(vehicle, "pd", "offboard", 1.0)
    without = fly(vehicle, "pd", "offboard", 1.0, feedforward=0.0)
    assert without.overshoot_m > 5 * with_ff.overshoot_m > 0, (with_ff, without)
