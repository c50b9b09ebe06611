"""The land detector alone: touchdown after a stalled descent of exactly TOUCHDOWN_S, liftoff
above LIFTOFF_M, on the plant's clock (no sockets, no processes)."""

import numpy as np
import pytest

from autopilot.commander.land_detector import LIFTOFF_M, STALLED_VZ_M_S, TOUCHDOWN_S, LandDetector

TICK_S = 0.004  # the inner loop's 250 Hz


def stalled_descent(detector: LandDetector, start_s: float, duration_s: float,
                    point_below_m: float = 0.8, down_speed_m_s: float = 0.0) -> list[float]:
    """Feed ``duration_s`` of descent ticks from ``start_s``; the times touchdown was declared."""
    declared = []
    for k in range(round(duration_s / TICK_S) + 1):
        t_s = start_s + k * TICK_S
        if detector.check_touchdown(t_s, point_below_m, down_speed_m_s):
            declared.append(t_s)
    return declared


def test_the_settings_are_px4s():
    assert (LIFTOFF_M, TOUCHDOWN_S, STALLED_VZ_M_S) == (0.3, 1.0, 0.1)


def test_touchdown_is_declared_after_one_second_of_stall_and_not_at_0_9():
    detector = LandDetector()
    detector.check_liftoff(2.0)
    assert not detector.landed
    assert not detector.check_touchdown(10.0, 0.8, 0.0)   # the stall starts
    assert not detector.check_touchdown(10.9, 0.8, 0.0)   # 0.9 s: not yet
    assert not detector.landed
    assert detector.check_touchdown(11.0, 0.8, 0.0)       # 1.0 s: on the ground
    assert detector.landed


def test_touchdown_on_the_ticks_of_the_plant_clock():
    detector = LandDetector()
    detector.check_liftoff(1.0)
    declared = stalled_descent(detector, 20.0, 1.2)
    assert declared and declared[0] == pytest.approx(20.0 + TOUCHDOWN_S, abs=TICK_S)
    assert declared[0] - 20.0 >= TOUCHDOWN_S - 1e-9


@pytest.mark.parametrize(("point_below_m", "down_speed_m_s", "stalled"), [
    (0.8, 0.0, True),      # point ran ahead, vehicle stopped
    (0.8, 0.09, True),     # still creeping down, but slower than 0.1 m/s
    (0.8, -0.2, True),     # bouncing up counts as not descending
    (0.8, 0.1, False),     # descending at 0.1 m/s: still flying down
    (0.8, 0.7, False),     # descending at the landing speed
    (0.3, 0.0, False),     # the point is not more than LIFTOFF_M ahead
    (0.2, 0.0, False),
])
def test_what_counts_as_a_stalled_descent(point_below_m, down_speed_m_s, stalled):
    detector = LandDetector()
    detector.check_liftoff(1.0)
    declared = stalled_descent(detector, 0.0, 1.5, point_below_m, down_speed_m_s)
    assert bool(declared) is stalled


def test_a_break_in_the_stall_restarts_the_clock():
    detector = LandDetector()
    detector.check_liftoff(1.0)
    assert not detector.check_touchdown(0.0, 0.8, 0.0)
    assert not detector.check_touchdown(0.6, 0.8, 0.0)
    assert not detector.check_touchdown(0.7, 0.8, 0.5)    # moving down again: the stall ends
    assert not detector.check_touchdown(0.8, 0.8, 0.0)    # a new stall from 0.8 s
    assert not detector.check_touchdown(1.7, 0.8, 0.0)
    assert detector.check_touchdown(1.8, 0.8, 0.0)


def test_a_new_descent_restarts_the_clock():
    detector = LandDetector()
    detector.check_liftoff(1.0)
    assert not detector.check_touchdown(0.0, 0.8, 0.0)
    detector.start_descent()
    assert not detector.check_touchdown(1.0, 0.8, 0.0)    # the clock starts again here
    assert not detector.check_touchdown(1.9, 0.8, 0.0)
    assert detector.check_touchdown(2.0, 0.8, 0.0)


@pytest.mark.parametrize(("height_m", "airborne"), [
    (0.0, False), (0.29, False), (0.3, False), (0.31, True), (2.5, True),
])
def test_liftoff_needs_more_than_0_3_m_above_home(height_m, airborne):
    detector = LandDetector()
    assert detector.landed
    assert detector.check_liftoff(height_m) is airborne
    assert detector.landed is not airborne


def test_in_the_air_stays_in_the_air_until_touchdown_or_the_ground_is_told():
    detector = LandDetector()
    detector.check_liftoff(1.0)
    assert detector.check_liftoff(0.0)          # back low, but no touchdown yet: still flying
    detector.on_ground()
    assert detector.landed and detector.stalled_since_s is None
    heights = np.linspace(0.0, 0.3, 4)
    assert not any(detector.check_liftoff(h) for h in heights)
