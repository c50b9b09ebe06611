"""The geofence (``autopilot.commander.geofence``): distances to its zones against closed forms,
the breach rules, the item checks, and fence uploads and downloads through the mission
protocol (no sockets: messages packed and parsed as on the wire)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as M

from autopilot.commander.geofence import (CIRCLE_IN, CIRCLE_OUT, POLYGON_IN, POLYGON_OUT,
                                          RETURN_POINT, GeofenceMonitor, Zone, breach,
                                          fence_check, item_check, stopping_point, zones_of)
from autopilot.commander.failsafes import FailsafeAction
from autopilot.commander.mission import MissionItem, MissionStore
from autopilot.gcs.mission_protocol import MissionTransfer
from link.geo import Home, ned_to_geodetic

GLOBAL = M.MAV_FRAME_GLOBAL_INT
ORIGIN = Home()
SQUARE = Zone(True, vertices_ne=((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)))
# a U: the notch (3..7 east, 4..10 north) is outside
U_SHAPE = Zone(True, vertices_ne=((0.0, 0.0), (10.0, 0.0), (10.0, 3.0), (4.0, 3.0),
                                  (4.0, 7.0), (10.0, 7.0), (10.0, 10.0), (0.0, 10.0)))


@pytest.mark.parametrize("zone, point, distance", [
    (SQUARE, (5.0, 5.0), -5.0),            # the centre: 5 m from every edge
    (SQUARE, (1.0, 5.0), -1.0),
    (SQUARE, (12.0, 5.0), 2.0),            # beyond an edge
    (SQUARE, (13.0, 14.0), 5.0),           # beyond a corner: 3-4-5
    (U_SHAPE, (7.0, 5.0), 2.0),            # in the notch: outside, 2 m from its sides
    (U_SHAPE, (2.0, 5.0), -2.0),           # the U's base
    (U_SHAPE, (8.0, 1.5), -1.5),
    (Zone(False, center_ne=(3.0, 4.0), radius_m=2.0), (0.0, 0.0), 3.0),
    (Zone(True, center_ne=(3.0, 4.0), radius_m=7.0), (0.0, 0.0), -2.0),
])
def test_the_signed_distance_is_the_closed_forms(zone, point, distance):
    assert zone.signed_distance_m(np.array(point)) == pytest.approx(distance, abs=1e-12)


def test_the_polygon_distance_matches_a_dense_sampling_of_its_edges():
    rng = np.random.default_rng(3)
    v = np.array(U_SHAPE.vertices_ne + U_SHAPE.vertices_ne[:1])
    edge = np.concatenate([a + np.linspace(0, 1, 2001)[:, None] * (b - a)
                           for a, b in zip(v[:-1], v[1:])])
    for point in rng.uniform(-3, 13, (200, 2)):
        nearest = np.min(np.hypot(*(edge - point).T))
        assert abs(U_SHAPE.signed_distance_m(point)) == pytest.approx(nearest, abs=3e-3)


@pytest.mark.parametrize("zones, point, height, limits, why", [
    ((SQUARE,), (5.0, 5.0), 3.0, (0.0, 0.0), ""),
    ((SQUARE,), (11.0, 5.0), 3.0, (0.0, 0.0), "outside the inclusion fence"),
    ((SQUARE, Zone(True, center_ne=(20.0, 5.0), radius_m=5.0)), (18.0, 5.0), 3.0, (0.0, 0.0),
     ""),                                           # inside one of two inclusion zones: kept
    ((Zone(False, center_ne=(5.0, 5.0), radius_m=1.0),), (5.5, 5.0), 3.0, (0.0, 0.0),
     "inside an exclusion fence"),
    ((), (30.0, 40.0), 3.0, (49.0, 0.0), "beyond GF_MAX_HOR_DIST"),
    ((), (30.0, 40.0), 3.0, (51.0, 0.0), ""),
    ((), (0.0, 0.0), 12.0, (0.0, 10.0), "above GF_MAX_VER_DIST"),
])
def test_a_breach_is_outside_the_inclusions_inside_an_exclusion_or_beyond_a_limit(
        zones, point, height, limits, why):
    assert breach(zones, np.array(point), height, np.zeros(2), *limits) == why


def test_the_stopping_point_is_the_braking_distance_ahead():
    stop = stopping_point(np.array([1.0, 2.0]), np.array([3.0, 4.0]), 2.5)
    assert stop == pytest.approx([1.0 + 3.0 * 5.0 / 5.0, 2.0 + 4.0 * 5.0 / 5.0])  # v^2/(2a) = 5


def fence_item(command, lat, lon, param1, seq=0, frame=GLOBAL):
    return MissionItem(seq, frame, command, param1, 0.0, 0.0, math.nan, lat, lon, 0.0)


@pytest.mark.parametrize("item, result", [
    (fence_item(POLYGON_IN, 47.0, 8.0, 4), M.MAV_MISSION_ACCEPTED),
    (fence_item(POLYGON_OUT, 47.0, 8.0, 2), M.MAV_MISSION_INVALID_PARAM1),
    (fence_item(POLYGON_OUT, 47.0, 8.0, 3.5), M.MAV_MISSION_INVALID_PARAM1),
    (fence_item(CIRCLE_IN, 47.0, 8.0, 0.0), M.MAV_MISSION_INVALID_PARAM1),
    (fence_item(CIRCLE_OUT, 47.0, 8.0, math.nan), M.MAV_MISSION_INVALID_PARAM1),
    (fence_item(CIRCLE_OUT, 91.0, 8.0, 5.0), M.MAV_MISSION_INVALID_PARAM5_X),
    (fence_item(CIRCLE_OUT, 47.0, math.nan, 5.0), M.MAV_MISSION_INVALID_PARAM6_Y),
    (fence_item(RETURN_POINT, 47.0, 8.0, 0.0), M.MAV_MISSION_ACCEPTED),
    (fence_item(M.MAV_CMD_NAV_WAYPOINT, 47.0, 8.0, 0.0), M.MAV_MISSION_UNSUPPORTED),
    (fence_item(CIRCLE_IN, 47.0, 8.0, 5.0, frame=M.MAV_FRAME_LOCAL_NED),
     M.MAV_MISSION_UNSUPPORTED_FRAME),
])
def test_fence_items_are_checked(item, result):
    assert item_check(item) == result


def geodetic(north_m, east_m):
    lat, lon, _ = ned_to_geodetic(north_m, east_m, 0.0, ORIGIN)
    return lat, lon


def polygon_items(command, corners_ne):
    return [fence_item(command, *geodetic(*c), len(corners_ne)) for c in corners_ne]


def test_polygons_must_be_whole_and_the_zones_come_back_in_local_metres():
    corners = [(15.0, 15.0), (25.0, 15.0), (25.0, 25.0), (15.0, 25.0)]
    items = tuple(polygon_items(POLYGON_OUT, corners)
                  + [fence_item(CIRCLE_IN, *geodetic(5.0, -5.0), 40.0)])
    assert fence_check(items) == M.MAV_MISSION_ACCEPTED
    assert fence_check(items[1:]) == M.MAV_MISSION_INVALID_PARAM1  # a vertex missing
    mixed = (items[0], items[1], fence_item(POLYGON_IN, 47.0, 8.0, 4), items[3])
    assert fence_check(mixed) == M.MAV_MISSION_INVALID_PARAM1
    polygon, circle = zones_of(items, ORIGIN)
    assert not polygon.inclusion and circle.inclusion and circle.radius_m == 40.0
    assert np.array(polygon.vertices_ne) == pytest.approx(np.array(corners), abs=1e-6)
    assert circle.center_ne == pytest.approx((5.0, -5.0), abs=1e-6)


class _Settings:
    def __init__(self, **values):
        self.values = {"GF_ACTION": 2, "GF_MAX_HOR_DIST": 0.0, "GF_MAX_VER_DIST": 0.0,
                       "GF_PREDICT": 1, "MPC_ACC_HOR": 1.0, **values}

    def value(self, name):
        return self.values[name]


def odometry(north, east, v_north=0.0, v_east=0.0, down=-3.0):
    x = np.zeros(13)
    x[:6] = (north, east, down, v_north, v_east, 0.0)
    x[6] = 1.0
    return x


def test_the_monitor_acts_on_the_predicted_stop_and_says_when_the_vehicle_is_back():
    monitor = GeofenceMonitor(_Settings())
    monitor.set_zones((SQUARE,))
    home = np.zeros(3)
    # 8 m north at 2 m/s: stops 2 m on, at 10 m: on the edge, not beyond it
    assert monitor.check(odometry(7.9, 5.0, 2.0), home, True) is None
    decision = monitor.check(odometry(8.1, 5.0, 2.0), home, True)  # would stop at 10.1 m
    assert decision.action is FailsafeAction.HOLD and monitor.breached
    assert [t.text for t in decision.texts] == ["Geofence breached: outside the inclusion fence",
                                                "Failsafe: geofence, holding"]
    assert monitor.check(odometry(9.0, 5.0, 2.0), home, True) is None  # said once
    back = monitor.check(odometry(9.0, 5.0), home, True)
    assert back.action is FailsafeAction.NONE and not monitor.breached
    unpredicted = GeofenceMonitor(_Settings(GF_PREDICT=0, GF_ACTION=5))
    unpredicted.set_zones((SQUARE,))
    assert unpredicted.check(odometry(9.9, 5.0, 2.0), home, True) is None
    assert unpredicted.check(odometry(10.1, 5.0, 2.0), home, True).action is FailsafeAction.LAND
    on_ground = GeofenceMonitor(_Settings(GF_ACTION=3))
    on_ground.set_zones((SQUARE,))
    assert on_ground.check(odometry(11.0, 5.0), home, False).action is FailsafeAction.NONE


# --- the protocol ----------------------------------------------------------------------------

GCS = (255, 190)


def received(msg):
    mav = M.MAVLink(None, srcSystem=GCS[0], srcComponent=GCS[1])
    return M.MAVLink(None).parse_buffer(msg.pack(mav))[0]


def wire_item(item: MissionItem, seq: int):
    return M.MAVLink_mission_item_int_message(
        1, 1, seq, item.frame, item.command, 0, 1, item.param1, 0, 0, 0,
        int(round(item.x * 1e7)), int(round(item.y * 1e7)), 0.0, M.MAV_MISSION_TYPE_FENCE)


def test_a_fence_uploads_beside_the_mission_and_reads_back_the_same():
    mission, fence = MissionStore(), MissionStore()
    transfer = MissionTransfer(mission, fence=fence)
    items = polygon_items(POLYGON_OUT, [(15.0, 15.0), (25.0, 15.0), (25.0, 25.0), (15.0, 25.0)])
    items.append(fence_item(CIRCLE_IN, *geodetic(0.0, 0.0), 60.0))
    answers = transfer.handle(received(M.MAVLink_mission_count_message(
        1, 1, len(items), M.MAV_MISSION_TYPE_FENCE)), 0.0)
    for seq, it in enumerate(items):
        assert [(a.get_type(), a.seq, a.mission_type) for a in answers] == \
            [("MISSION_REQUEST_INT", seq, M.MAV_MISSION_TYPE_FENCE)]
        answers = transfer.handle(received(wire_item(it, seq)), 0.1 * seq)
    [ack] = answers
    assert (ack.type, ack.mission_type) == (M.MAV_MISSION_ACCEPTED, M.MAV_MISSION_TYPE_FENCE)
    assert len(fence) == 5 and len(mission) == 0
    [count] = transfer.handle(received(M.MAVLink_mission_request_list_message(
        1, 1, M.MAV_MISSION_TYPE_FENCE)), 1.0)
    assert count.count == 5
    for seq, it in enumerate(items):
        [back] = transfer.handle(received(M.MAVLink_mission_request_int_message(
            1, 1, seq, M.MAV_MISSION_TYPE_FENCE)), 1.0)
        assert (back.command, back.param1, back.mission_type) == (it.command, it.param1,
                                                                   M.MAV_MISSION_TYPE_FENCE)
        assert (back.x, back.y) == (int(round(it.x * 1e7)), int(round(it.y * 1e7)))
    [count] = transfer.handle(received(M.MAVLink_mission_request_list_message(1, 1, 0)), 1.0)
    assert count.count == 0  # the mission is apart
    [ack] = transfer.handle(received(M.MAVLink_mission_clear_all_message(
        1, 1, M.MAV_MISSION_TYPE_FENCE)), 2.0)
    assert ack.type == M.MAV_MISSION_ACCEPTED and len(fence) == 0


def test_a_broken_polygon_is_refused_and_the_fence_kept():
    fence = MissionStore()
    fence.replace([fence_item(CIRCLE_IN, *geodetic(0.0, 0.0), 60.0)])
    transfer = MissionTransfer(MissionStore(), fence=fence)
    items = polygon_items(POLYGON_IN, [(0.0, 0.0), (9.0, 0.0), (9.0, 9.0), (0.0, 9.0)])[:3]
    transfer.handle(received(M.MAVLink_mission_count_message(1, 1, 3, M.MAV_MISSION_TYPE_FENCE)),
                    0.0)
    for seq, it in enumerate(items):
        answers = transfer.handle(received(wire_item(it, seq)), 0.1)
    assert answers[0].type == M.MAV_MISSION_INVALID_PARAM1  # a 4-vertex polygon of 3
    assert len(fence) == 1
    rally = transfer.handle(received(M.MAVLink_mission_count_message(
        1, 1, 1, M.MAV_MISSION_TYPE_RALLY)), 1.0)
    assert rally[0].type == M.MAV_MISSION_UNSUPPORTED


def test_the_commander_acts_at_the_first_tick_past_the_fence():
    """Flying east at 2 m/s at 100 Hz through an exclusion polygon's edge at 14 m, without
    prediction: the hold starts at the first commander tick beyond it (one control period);
    with prediction a braking distance earlier."""
    from autopilot.commander.commander import VehicleCommander
    from autopilot.commander.modes import Mode
    from autopilot.control.gains import load_gains
    from autopilot.gcs.parameters import Parameters

    for predict, edge_m in ((0, 14.0), (1, 14.0 - 2.0 ** 2 / (2 * 1.0))):
        params = Parameters(load_gains("pd-esc-pso"), actuator="esc")
        params.set("GF_PREDICT", predict)
        fence = MissionStore()
        fence.replace(polygon_items(POLYGON_OUT, [(14.0, 14.0), (26.0, 14.0), (26.0, 26.0),
                                                  (14.0, 26.0)]))
        commander = VehicleCommander(params, MissionStore(), fence=fence)
        commander.setpoint(0.0, odometry(20.0, 0.0, down=0.0))
        assert commander.arm().accepted
        tick = 1.0 / commander.rate_hz
        for k in range(1, 40):  # climb to 3 m, hover
            commander.setpoint(k * tick, odometry(20.0, 0.0, down=-3.0 * min(1.0, k / 20)))
        assert not commander.landed
        commander.hold(Mode.POSCTL)
        commander.drain_events()
        east, t = 10.0, 40 * tick
        while commander.mode is not Mode.LOITER:
            east += 2.0 * tick
            t += tick
            commander.setpoint(t, odometry(20.0, east, v_east=2.0))
            assert east < 20.0, "the fence never fired"
        assert edge_m <= east < edge_m + 2.0 * tick + 1e-9
        assert "Geofence breached: inside an exclusion fence" in [
            e.text for e in commander.drain_events() if hasattr(e, "text")]
