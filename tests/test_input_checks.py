"""Every ground-station input is checked for meaning before the vehicle acts on it.

Tables of the rules (command parameters, mission items), the mission-upload state machine on an
injected clock (counts, duplicate / out-of-order / missing items, the retries and the timeout,
a partial upload never replacing the mission), and the same refusals over real UDP against a
real autopilot: DENIED commands, MISSION_ACK codes, parameter ids.
"""

import math
import time

import pytest

from gcs_helpers import Vehicle, command_long, connect, download_mission, drain, mavlink, recv, upload_mission
from autopilot.commander.events import offboard_setpoint
from autopilot.commander.mission import MissionItem, MissionStore
from autopilot.gcs.command_checks import invalid_parameter
from autopilot.gcs.commands import Command
from autopilot.gcs.mission_protocol import MAX_ITEMS, RETRY_S, TIMEOUT_S, MissionTransfer

NAN, INF = math.nan, math.inf
M = mavlink
GCS, OTHER = (255, 190), (254, 190)
LAT, LON = 47.397742, 8.545594
pytestmark = pytest.mark.timeout(120)


# --- command parameters ----------------------------------------------------------------------

@pytest.mark.parametrize(("command", "params", "problem"), [
    (M.MAV_CMD_COMPONENT_ARM_DISARM, (1,), ""),
    (M.MAV_CMD_COMPONENT_ARM_DISARM, (NAN,), "param1 (flag) is required"),
    (M.MAV_CMD_COMPONENT_ARM_DISARM, (0.5,), "param1 (flag) 0.5 is not a whole number"),
    (M.MAV_CMD_COMPONENT_ARM_DISARM, (1, INF), ""),  # param2 is read only for the magic number
    (M.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, NAN, NAN, NAN, 2.0), ""),
    (M.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, NAN, NAN, NAN, INF), "param7 (altitude m) inf out of range"),
    (M.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, NAN, 91.0, 8.0, 500), "param5 (latitude deg) 91 out of range"),
    (M.MAV_CMD_NAV_LAND, (0, 0, 0, 1e9), "param4 (yaw deg)"),
    (M.MAV_CMD_DO_REPOSITION, (-1, 0, 0, NAN, LAT, 181.0, 500), "param6 (longitude deg) 181"),
    (M.MAV_CMD_DO_REPOSITION, (1e30, 0, 0, NAN, LAT, LON, 500), "param1 (speed m/s) 1e+30"),
    (M.MAV_CMD_DO_SET_MODE, (NAN, 4, 3), "param1 (mode) is required"),
    (M.MAV_CMD_DO_SET_MODE, (1, -INF, 0), "param2 (main mode) -inf out of range"),
    (M.MAV_CMD_DO_SET_HOME, (2,), "param1 (flag) 2 out of range 0..1"),
    (M.MAV_CMD_DO_SET_MISSION_CURRENT, (NAN,), "param1 (item) is required"),
    (M.MAV_CMD_MISSION_START, (0, 70000), "param2 (item) 70000 out of range"),
    (M.MAV_CMD_REQUEST_MESSAGE, (2.0 ** 24,), "param1 (message id) 1.67772e+07 out of range"),
    (M.MAV_CMD_SET_MESSAGE_INTERVAL, (-1, 1e5), "param1 (message id) -1 out of range"),
    (31010, (INF,) * 7, ""),  # an unsupported command: UNSUPPORTED later, whatever it carries
])
def test_command_parameters_outside_their_range_are_named(command, params, problem):
    p = tuple(params) + (0.0,) * (7 - len(params))
    found = invalid_parameter(Command(command, p))
    assert found.startswith(problem) if problem else found == ""


def test_command_int_int32_max_means_unused():
    msg = M.MAVLink_command_int_message(1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                        M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 0, 0, NAN,
                                        2**31 - 1, 2**31 - 1, 5.0)
    cmd = Command.from_message(msg)
    assert math.isnan(cmd.p(5)) and math.isnan(cmd.p(6)) and invalid_parameter(cmd) == ""


@pytest.mark.parametrize(("position", "velocity", "taken"), [
    ((1.0, 2.0, -3.0), None, True),
    ((1e4, 0.0, 0.0), None, True),
    ((1.0001e4, 0.0, 0.0), None, False),
    ((NAN, 0.0, 0.0), None, False),
    (None, (0.0, 100.0, 0.0), True),
    (None, (0.0, 0.0, -101.0), False),
    (None, (INF, 0.0, 0.0), False),
])
def test_offboard_setpoints_out_of_range_are_dropped(position, velocity, taken):
    mask = (0x7 if position is None else 0) | (0x38 if velocity is None else 0) | 0x1C0 | 0x400
    p, v = position or (0.0,) * 3, velocity or (0.0,) * 3
    msg = M.MAVLink_set_position_target_local_ned_message(0, 1, 1, M.MAV_FRAME_LOCAL_NED, mask,
                                                          *p, *v, 0, 0, 0, 0, 0)
    assert (offboard_setpoint(msg, 0.0) is not None) == taken


# --- mission items ---------------------------------------------------------------------------

WAYPOINT, TAKEOFF, LAND = M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_NAV_LAND
REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT


@pytest.mark.parametrize(("command", "x", "y", "z", "params", "result"), [
    (WAYPOINT, LAT, LON, 5.0, (0, 0, 0, NAN), M.MAV_MISSION_ACCEPTED),
    (WAYPOINT, NAN, LON, 5.0, (0, 0, 0, NAN), M.MAV_MISSION_INVALID_PARAM5_X),
    (WAYPOINT, LAT, NAN, 5.0, (0, 0, 0, NAN), M.MAV_MISSION_INVALID_PARAM6_Y),
    (WAYPOINT, NAN, NAN, 5.0, (0, 0, 0, NAN), M.MAV_MISSION_INVALID_PARAM5_X),  # only takeoff/land
    (WAYPOINT, LAT, LON, NAN, (0, 0, 0, NAN), M.MAV_MISSION_INVALID_PARAM7),
    (WAYPOINT, 90.5, LON, 5.0, (0, 0, 0, NAN), M.MAV_MISSION_INVALID_PARAM5_X),
    (WAYPOINT, LAT, -180.5, 5.0, (0, 0, 0, NAN), M.MAV_MISSION_INVALID_PARAM6_Y),
    (WAYPOINT, LAT, LON, 5.0, (INF, 0, 0, NAN), M.MAV_MISSION_INVALID_PARAM1),
    (WAYPOINT, LAT, LON, 5.0, (0, 0, 0, -INF), M.MAV_MISSION_INVALID_PARAM4),
    (TAKEOFF, NAN, NAN, 5.0, (0, 0, 0, NAN), M.MAV_MISSION_ACCEPTED),  # "here"
    (LAND, NAN, NAN, 0.0, (0, 0, 0, NAN), M.MAV_MISSION_ACCEPTED),
    (M.MAV_CMD_NAV_RETURN_TO_LAUNCH, NAN, NAN, NAN, (0, 0, 0, 0), M.MAV_MISSION_ACCEPTED),
    (M.MAV_CMD_DO_CHANGE_SPEED, 0, 0, 0, (1, 3.0, -1, 0), M.MAV_MISSION_ACCEPTED),
    (M.MAV_CMD_DO_CHANGE_SPEED, 0, 0, 0, (1, NAN, -1, 0), M.MAV_MISSION_INVALID_PARAM2),
    (M.MAV_CMD_DO_CHANGE_SPEED, 0, 0, 0, (1, 500.0, -1, 0), M.MAV_MISSION_INVALID_PARAM2),
])
def test_mission_items_that_cannot_be_flown_get_their_result_code(command, x, y, z, params, result):
    assert MissionItem(0, REL, command, *params, x, y, z).check() == result


# --- the upload state machine, on an injected clock ------------------------------------------

def received(msg, sender=GCS):
    """``msg`` as the vehicle receives it from ``sender`` (packed and parsed, header and all)."""
    mav = M.MAVLink(None, srcSystem=sender[0], srcComponent=sender[1])
    return M.MAVLink(None).parse_buffer(msg.pack(mav))[0]


def item(seq, lat=LAT, command=WAYPOINT, frame=REL):
    return M.MAVLink_mission_item_message(1, 1, seq, frame, command, 0, 1, 0, 0, 0, NAN,
                                          lat, LON, 5.0, 0)


def count(n, mission_type=0):
    return M.MAVLink_mission_count_message(1, 1, n, mission_type)


class Transfer:
    """A MissionTransfer with a store that already holds a one-item mission."""

    def __init__(self):
        self.store = MissionStore()
        self.store.replace([MissionItem(0, REL, WAYPOINT, x=LAT, y=LON, z=9.0)])
        self.old = self.store.items
        self.transfer = MissionTransfer(self.store)

    def send(self, msg, t_s, sender=GCS):
        return [(r.get_type(), getattr(r, "type", getattr(r, "seq", None)))
                for r in self.transfer.handle(received(msg, sender), t_s)]

    def poll(self, t_s):
        return [(r.get_type(), getattr(r, "type", getattr(r, "seq", None)))
                for r in self.transfer.poll(t_s)]


ACK = "MISSION_ACK"
REQ = "MISSION_REQUEST_INT"


def test_a_full_upload_replaces_the_mission_and_a_repeated_last_item_is_acknowledged_again():
    t = Transfer()
    assert t.send(count(2), 0.0) == [(REQ, 0)]
    assert t.send(item(0), 0.1) == [(REQ, 1)]
    assert t.store.items == t.old  # not yet
    assert t.send(item(1), 0.2) == [(ACK, M.MAV_MISSION_ACCEPTED)]
    assert len(t.store) == 2 and t.store.items[1].x == pytest.approx(LAT)
    assert t.send(item(1), 0.3) == [(ACK, M.MAV_MISSION_ACCEPTED)]  # our ACK was lost
    assert t.send(item(0), 0.4) == [(ACK, M.MAV_MISSION_ERROR)]    # no upload under way


@pytest.mark.parametrize("n", [MAX_ITEMS + 1, 65535])
def test_a_count_over_the_maximum_is_no_space_and_keeps_the_mission(n):
    t = Transfer()
    assert t.send(count(n), 0.0) == [(ACK, M.MAV_MISSION_NO_SPACE)]
    assert t.store.items == t.old and t.poll(1.0) == []


def test_a_count_of_zero_clears_and_other_mission_types_are_unsupported():
    t = Transfer()
    assert t.send(count(3, M.MAV_MISSION_TYPE_FENCE), 0.0) == [(ACK, M.MAV_MISSION_UNSUPPORTED)]
    assert t.store.items == t.old
    assert t.send(count(0), 0.0) == [(ACK, M.MAV_MISSION_ACCEPTED)]
    assert len(t.store) == 0


def test_duplicate_and_out_of_order_items_are_ignored_and_the_expected_one_asked_again():
    t = Transfer()
    t.send(count(3), 0.0)
    assert t.send(item(0), 0.05) == [(REQ, 1)]
    assert t.send(item(0), 0.10) == []   # duplicate
    assert t.send(item(2), 0.15) == []   # skips item 1
    assert t.send(item(7), 0.16) == []   # beyond the count
    assert t.poll(0.05 + RETRY_S - 0.01) == []
    assert t.poll(0.05 + RETRY_S) == [(REQ, 1)]
    assert t.send(item(1), 0.4) == [(REQ, 2)]
    assert t.send(item(2), 0.5) == [(ACK, M.MAV_MISSION_ACCEPTED)]
    assert [i.seq for i in t.store.items] == [0, 1, 2]


def test_a_missing_item_is_asked_for_until_the_timeout_then_cancelled_and_the_mission_kept():
    t = Transfer()
    t.send(count(3), 0.0)
    t.send(item(0), 0.0)
    t.send(item(1), 0.0)
    requests = [r for k in range(1, 400) for r in t.poll(k * 0.0125) if k * 0.0125 < TIMEOUT_S]
    assert set(requests) == {(REQ, 2)}
    assert len(requests) == pytest.approx(TIMEOUT_S / RETRY_S - 1, abs=1)
    assert t.poll(TIMEOUT_S) == [(ACK, M.MAV_MISSION_OPERATION_CANCELLED)]
    assert t.store.items == t.old and t.poll(TIMEOUT_S + 1.0) == []
    assert t.send(item(2), TIMEOUT_S + 1.0) == [(ACK, M.MAV_MISSION_ERROR)]  # too late


def test_a_bad_item_ends_the_upload_with_its_code_and_keeps_the_mission():
    t = Transfer()
    t.send(count(2), 0.0)
    assert t.send(item(0, lat=NAN), 0.1) == [(ACK, M.MAV_MISSION_INVALID_PARAM5_X)]
    assert t.store.items == t.old and t.poll(10.0) == []


def test_a_second_ground_station_is_denied_while_an_upload_is_under_way():
    t = Transfer()
    t.send(count(2), 0.0)
    assert t.send(count(1), 0.1, OTHER) == [(ACK, M.MAV_MISSION_DENIED)]
    assert t.send(item(0), 0.1, OTHER) == [(ACK, M.MAV_MISSION_ERROR)]
    assert t.send(item(0), 0.2) == [(REQ, 1)]
    assert t.send(item(1), 0.3) == [(ACK, M.MAV_MISSION_ACCEPTED)]


def test_the_ground_station_may_cancel_its_upload_and_start_again():
    t = Transfer()
    t.send(count(2), 0.0)
    t.send(item(0), 0.1)
    assert t.send(M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_OPERATION_CANCELLED, 0), 0.2) == []
    assert t.poll(1.0) == [] and t.store.items == t.old
    assert t.send(count(1), 1.0) == [(REQ, 0)]
    assert t.send(item(0), 1.1) == [(ACK, M.MAV_MISSION_ACCEPTED)]


# --- over UDP, against a real autopilot ------------------------------------------------------

@pytest.fixture(scope="module")
def vehicle():
    with Vehicle(pace=2.0) as v:
        conn = connect(v.gcs_port, v)
        try:
            yield v, conn
        finally:
            conn.close()


def item_int(seq, lat=LAT, z=5.0, command=WAYPOINT):
    lat_e7 = int(lat * 1e7) if math.isfinite(lat) else 2**31 - 1
    return M.MAVLink_mission_item_int_message(1, 1, seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                              command, 0, 1, 0, 0, 0, NAN, lat_e7, int(LON * 1e7), z, 0)


def test_refused_commands_are_denied_with_the_reason(vehicle):
    _, conn = vehicle
    for command, params, reason in [
            (M.MAV_CMD_COMPONENT_ARM_DISARM, (NAN,), "param1 (flag) is required"),
            (M.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, NAN, NAN, NAN, INF), "param7 (altitude m) inf"),
            (M.MAV_CMD_DO_SET_HOME, (0, 0, 0, 0, 1e3, LON, 500), "param5 (latitude deg) 1000")]:
        ack = command_long(conn, command, *params)
        assert ack.result == M.MAV_RESULT_DENIED
        text = f"Command {command}: {reason}"
        assert recv(conn, "STATUSTEXT", 1.0, lambda m: m.text.startswith(text)) or \
            any(t.startswith(text) for t in conn.texts), (text, conn.texts)
    hb = recv(conn, "HEARTBEAT", 2.0, lambda m: m.get_srcComponent() == 1)
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED


def test_mission_uploads_get_the_protocols_answers_and_never_replace_the_mission_in_part(vehicle):
    _, conn = vehicle
    good = [item_int(0), item_int(1, lat=LAT + 1e-4)]
    assert upload_mission(conn, good) == M.MAV_MISSION_ACCEPTED
    assert upload_mission(conn, [item_int(0), item_int(1, z=NAN)]) == M.MAV_MISSION_INVALID_PARAM7
    assert upload_mission(conn, [item_int(0, lat=95.0)]) == M.MAV_MISSION_INVALID_PARAM5_X
    conn.mav.mission_count_send(1, 1, 65535, 0)
    assert recv(conn, "MISSION_ACK", 2.0).type == M.MAV_MISSION_NO_SPACE

    # a partial upload: item 2 of 3 never comes; the vehicle asks again, then gives up
    drain(conn)
    conn.mav.mission_count_send(1, 1, 3, 0)
    asked, t0 = [], time.monotonic()
    while True:
        msg = recv(conn, ["MISSION_REQUEST_INT", "MISSION_ACK"], TIMEOUT_S + 3.0)
        assert msg is not None, "no MISSION_ACK after the protocol timeout"
        if msg.get_type() == "MISSION_ACK":
            break
        asked.append(msg.seq)
        if msg.seq < 2:
            conn.mav.send(item_int(msg.seq))
    waited_s = time.monotonic() - t0
    assert msg.type == M.MAV_MISSION_OPERATION_CANCELLED
    assert asked[:2] == [0, 1] and set(asked[2:]) == {2} and len(asked) >= 10
    assert TIMEOUT_S - 0.5 < waited_s < TIMEOUT_S + 2.0
    items = download_mission(conn)
    assert [(i.seq, i.x) for i in items] == [(g.seq, g.x) for g in good]


def test_parameter_ids_are_checked(vehicle):
    _, conn = vehicle
    sixteen = "MPC_Z_VEL_MAX_UP"  # 16 characters: no NUL on the wire

    def set_param(name: bytes, value: float):
        conn.mav.param_set_send(1, 1, name, value, M.MAV_PARAM_TYPE_REAL32)

    drain(conn)
    set_param(sixteen.encode(), 2.5)
    echo = recv(conn, "PARAM_VALUE", 2.0, lambda m: m.param_id == sixteen)
    assert echo is not None and echo.param_value == pytest.approx(2.5)
    for raw, shown in [(b"", "''"), (b"\xff\xfeKP", "'\\ufffd\\ufffdKP'"), (b"NO_SUCH_PARAM", "NO_SUCH_PARAM")]:
        drain(conn)
        set_param(raw, 1.0)
        text = recv(conn, "STATUSTEXT", 2.0, lambda m: "unknown parameter" in m.text)
        assert text is not None and shown in text.text, (raw, text)
        assert recv(conn, "PARAM_VALUE", 0.3) is None  # nothing to echo
    drain(conn)
    conn.mav.param_request_read_send(1, 1, sixteen.encode(), -1)
    assert recv(conn, "PARAM_VALUE", 2.0).param_id == sixteen
    for index in (-2, 9999):  # only -1 means "by id"
        conn.mav.param_request_read_send(1, 1, sixteen.encode(), index)
        assert recv(conn, "PARAM_VALUE", 0.5) is None
    conn.mav.param_request_read_send(1, 1, b"", -1)
    assert recv(conn, "PARAM_VALUE", 0.5) is None
