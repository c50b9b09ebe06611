"""The autopilot as a PX4-flavoured vehicle, flown from a pymavlink ground station.

Real processes over real UDP: a plant (paced lockstep, 2x real time) and an autopilot in
ground-station mode on free ports. The tests of one module share one flight and run in order:
identity and requests on the ground, parameters, takeoff, offboard and its loss, a mission,
ground-station heartbeat loss, landing.
"""

import math
import struct
import time

import pytest

from gcs_helpers import (LinkClock, Vehicle, command_long, connect, download_mission, drain,
                         fly_until, heartbeat, hold, mavlink, position, recv, upload_mission)
from link.geo import Home, ned_to_geodetic

PACE = 3.0
LOITER = 4 << 16 | 3 << 24
OFFBOARD = 6 << 16
LAND = 4 << 16 | 6 << 24
MISSION = 4 << 16 | 4 << 24
CUSTOM = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
NAN = math.nan
pytestmark = pytest.mark.timeout(120)


@pytest.fixture(scope="module")
def flight():
    """(vehicle processes, pymavlink connection to the GCS link) for the whole module."""
    with Vehicle(pace=PACE) as vehicle:
        conn = connect(vehicle.gcs_port, vehicle)
        try:
            assert position(conn, 10.0) is not None, vehicle.output()
            yield vehicle, conn
        finally:
            conn.close()


def heartbeat_of_vehicle(conn, condition=lambda m: True, timeout_s=3.0, keepalive=None,
                         vehicle_clock=False):
    """The vehicle's next HEARTBEAT (component 1, quadrotor) that satisfies ``condition``."""
    return recv(conn, "HEARTBEAT", timeout_s,
                lambda m: m.get_srcComponent() == 1 and m.type == mavlink.MAV_TYPE_QUADROTOR
                and condition(m), keepalive, vehicle_clock)


def set_param(conn, name: str, value: float, integer: bool = False, timeout_s: float = 2.0):
    """PARAM_SET (INT32 bytewise when ``integer``) and the PARAM_VALUE that echoes it."""
    raw = struct.unpack("<f", struct.pack("<i", int(value)))[0] if integer else value
    ptype = mavlink.MAV_PARAM_TYPE_INT32 if integer else mavlink.MAV_PARAM_TYPE_REAL32
    conn.mav.param_set_send(conn.target_system, conn.target_component, name.encode(), raw, ptype)
    return recv(conn, "PARAM_VALUE", timeout_s, lambda m: m.param_id == name)


def set_mode(conn, main: int, sub: int = 0, base: int = CUSTOM):
    return command_long(conn, mavlink.MAV_CMD_DO_SET_MODE, base, main, sub)


def test_arming_is_denied_without_odometry():
    with Vehicle(start_plant=False) as vehicle:
        conn = connect(vehicle.gcs_port, vehicle)
        try:
            status = recv(conn, "SYS_STATUS", 3.0)
            assert status.onboard_control_sensors_present & 0x27 == 0x27
            assert status.onboard_control_sensors_health & 0x27 == 0  # no state stream: unhealthy
            ack = command_long(conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            assert ack.result == mavlink.MAV_RESULT_DENIED
            assert (ack.target_system, ack.target_component) == (255, mavlink.MAV_COMP_ID_MISSIONPLANNER)
            assert recv(conn, "STATUSTEXT", 1.0, lambda m: "Arming denied" in m.text) or \
                any("Arming denied" in t for t in conn.texts)
        finally:
            conn.close()


def test_heartbeat_and_identity(flight):
    _, conn = flight
    hb = heartbeat_of_vehicle(conn)
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_PX4
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert hb.custom_mode == LOITER and hb.base_mode & CUSTOM and not hb.base_mode & ARMED
    assert hb.system_status == mavlink.MAV_STATE_STANDBY
    status = recv(conn, "SYS_STATUS", 2.0)
    for field in ("present", "enabled", "health"):
        assert getattr(status, f"onboard_control_sensors_{field}") & 0x27 == 0x27
    assert recv(conn, "EXTENDED_SYS_STATE", 2.0).landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND

    ack = command_long(conn, mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    version = recv(conn, "AUTOPILOT_VERSION", 1.0)
    for cap in ("MISSION_INT", "COMMAND_INT", "PARAM_FLOAT", "SET_POSITION_TARGET_LOCAL_NED", "MAVLINK2"):
        assert version.capabilities & getattr(mavlink, f"MAV_PROTOCOL_CAPABILITY_{cap}"), cap
    ack = command_long(conn, mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_HOME_POSITION)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    home = recv(conn, "HOME_POSITION", 1.0)
    assert abs(home.latitude - Home().lat_deg * 1e7) < 10 and abs(home.altitude - 488000) < 100

    conn.mav.timesync_send(0, 123456789)
    sync = recv(conn, "TIMESYNC", 1.0, lambda m: m.ts1 == 123456789)
    assert sync is not None and sync.tc1 > 0

    gpi = recv(conn, "GLOBAL_POSITION_INT", 1.0)
    assert abs(gpi.relative_alt) < 50 and abs(gpi.lat - Home().lat_deg * 1e7) < 10


def test_message_intervals(flight):
    _, conn = flight
    interval = mavlink.MAV_CMD_SET_MESSAGE_INTERVAL
    hud = mavlink.MAVLINK_MSG_ID_VFR_HUD
    assert command_long(conn, interval, hud, -1).result == mavlink.MAV_RESULT_ACCEPTED  # stop it
    drain(conn)
    assert recv(conn, "VFR_HUD", 0.6) is None
    assert command_long(conn, interval, hud, 50000).result == mavlink.MAV_RESULT_ACCEPTED  # 20 Hz
    drain(conn)
    t0 = time.monotonic()
    count = sum(1 for _ in range(400) if recv(conn, "VFR_HUD", max(0.0, t0 + 1.0 - time.monotonic())))
    assert 14 <= count <= 22, count
    assert command_long(conn, interval, hud, 0).result == mavlink.MAV_RESULT_ACCEPTED  # default
    assert command_long(conn, interval, 9999, 1e5).result == mavlink.MAV_RESULT_UNSUPPORTED


@pytest.mark.parametrize(("message", "interval_us", "result"), [
    ("VFR_HUD", -2.0, mavlink.MAV_RESULT_DENIED),       # only -1 means "stop"
    ("VFR_HUD", -0.5, mavlink.MAV_RESULT_DENIED),
    ("VFR_HUD", NAN, mavlink.MAV_RESULT_DENIED),
    ("VFR_HUD", math.inf, mavlink.MAV_RESULT_DENIED),
    ("HEARTBEAT", -1.0, mavlink.MAV_RESULT_DENIED),     # nobody may silence the heartbeat
    ("HEARTBEAT", -7.0, mavlink.MAV_RESULT_DENIED),
    ("HEARTBEAT", 5e6, mavlink.MAV_RESULT_DENIED),      # nor slow it down
    ("HEARTBEAT", 0.0, mavlink.MAV_RESULT_ACCEPTED),    # its default, 1 Hz
])
def test_message_intervals_outside_the_spec_are_denied_and_the_heartbeat_stays(
        flight, message, interval_us, result):
    _, conn = flight
    msg_id = getattr(mavlink, f"MAVLINK_MSG_ID_{message}")
    ack = command_long(conn, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, interval_us)
    assert ack.result == result
    drain(conn)
    assert recv(conn, message, 2.0) is not None  # still streaming (HEARTBEAT at 1 Hz)


def test_commands_get_honest_acks(flight):
    _, conn = flight
    assert command_long(conn, 31010).result == mavlink.MAV_RESULT_UNSUPPORTED  # MAV_CMD_USER_1
    ack = command_long(conn, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, 2.0)
    assert ack.result == mavlink.MAV_RESULT_DENIED  # disarmed
    assert set_mode(conn, 6).result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED  # no setpoints
    assert set_mode(conn, 1).result == mavlink.MAV_RESULT_DENIED  # MANUAL: no pilot


def test_parameter_protocol(flight):
    _, conn = flight
    conn.mav.param_request_list_send(conn.target_system, conn.target_component)
    values = {}
    deadline = time.monotonic() + 5.0
    count = None
    while time.monotonic() < deadline and (count is None or len(values) < count):
        msg = recv(conn, "PARAM_VALUE", 1.0)
        if msg is None:
            break
        count = msg.param_count
        values[msg.param_index] = msg
    assert count is not None and len(values) == count and sorted(values) == list(range(count))
    names = {m.param_id for m in values.values()}
    assert len(names) == count
    for name in ("PD_ROLL_KP", "PD_ALT_KD", "SMC_ALT_K1", "SMC_ROLL_BND", "BSC_YAW_C2", "POS_X_KP",
                 "POS_Y_KD", "AP_CONTROLLER", "AP_INNER_HZ", "AP_OUTER_HZ", "AP_TILT_MAX_DEG",
                 "MIS_TAKEOFF_ALT", "MPC_XY_VEL_MAX", "MPC_Z_VEL_MAX_UP", "COM_OF_LOSS_T", "NAV_GCS_ACT"):
        assert name in names, name
    by_name = {m.param_id: m for m in values.values()}
    assert by_name["PD_ROLL_KP"].param_value == pytest.approx(100.0)   # pd-ga, Table 10
    assert by_name["SMC_ROLL_K1"].param_value == pytest.approx(13.98, rel=1e-6)  # smc-ga preset
    assert by_name["AP_INNER_HZ"].param_value == pytest.approx(500.0)
    ctrl = by_name["AP_CONTROLLER"]
    assert ctrl.param_type == mavlink.MAV_PARAM_TYPE_INT32
    assert struct.unpack("<i", struct.pack("<f", ctrl.param_value))[0] == 0  # PD, bytewise

    echo = set_param(conn, "PD_ROLL_KP", 80.5)
    assert (echo.param_id, echo.param_type, echo.param_value) == ("PD_ROLL_KP", mavlink.MAV_PARAM_TYPE_REAL32, 80.5)
    conn.mav.param_request_read_send(conn.target_system, conn.target_component, b"PD_ROLL_KP", -1)
    assert recv(conn, "PARAM_VALUE", 1.0, lambda m: m.param_id == "PD_ROLL_KP").param_value == 80.5
    assert set_param(conn, "PD_ROLL_KP", 100.0).param_value == 100.0
    conn.mav.param_request_read_send(conn.target_system, conn.target_component, b"NO_SUCH_PARAM", -1)
    assert recv(conn, "PARAM_VALUE", 0.5, lambda m: m.param_id == "NO_SUCH_PARAM") is None
    assert set_param(conn, "NO_SUCH_PARAM", 1.0, timeout_s=0.5) is None  # unknown: no answer
    assert set_param(conn, "AP_INNER_HZ", 250.0).param_value == 500.0  # read-only: unchanged


def test_arm_and_a_gain_change_takes_effect_at_once(flight):
    _, conn = flight
    ack = command_long(conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert heartbeat_of_vehicle(conn, lambda m: m.base_mode & ARMED) is not None
    assert recv(conn, "HOME_POSITION", 2.0) is not None
    # altitude loop without gains or feed-forward: U1 = m g exactly, so a takeoff cannot climb
    assert set_param(conn, "AP_ACC_FF", 0.0).param_value == 0.0
    assert set_param(conn, "PD_ALT_KP", 0.0).param_value == 0.0
    assert set_param(conn, "PD_ALT_KD", 0.0).param_value == 0.0
    assert command_long(conn, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, 2.0).result == 0
    hold(conn, 1.0)
    assert position(conn).z > -0.1
    assert set_param(conn, "PD_ALT_KP", 100.0).param_value == 100.0
    assert set_param(conn, "PD_ALT_KD", 20.84).param_value == pytest.approx(20.84)


def test_takeoff_reaches_two_metres_in_air(flight):
    _, conn = flight
    assert fly_until(conn, lambda m: m.z < -1.95, 10.0) is not None
    hold(conn, 1.0)
    zs = [position(conn).z for _ in range(5)]
    assert all(abs(z + 2.0) < 0.2 for z in zs), zs
    assert recv(conn, "EXTENDED_SYS_STATE", 2.0).landed_state == mavlink.MAV_LANDED_STATE_IN_AIR
    assert heartbeat_of_vehicle(conn).custom_mode == LOITER  # takeoff done: hold
    gpi = recv(conn, "GLOBAL_POSITION_INT", 1.0)
    assert abs(gpi.relative_alt - 2000) < 200


def test_controller_swap_in_flight_keeps_the_hover(flight):
    _, conn = flight
    echo = set_param(conn, "AP_CONTROLLER", 1, integer=True)
    assert struct.unpack("<i", struct.pack("<f", echo.param_value))[0] == 1
    pos_kp = recv(conn, "PARAM_VALUE", 1.0, lambda m: m.param_id == "POS_X_KP")
    assert pos_kp.param_value == pytest.approx(7.43)  # the smc-ga preset's position loop
    hold(conn, 1.0)
    zs = [position(conn).z for _ in range(5)]
    assert all(abs(z + 2.0) < 0.2 for z in zs), zs
    set_param(conn, "AP_CONTROLLER", 0, integer=True)


def test_offboard_flies_to_a_local_point_and_falls_back_to_hold(flight):
    _, conn = flight
    target = (3.0, -2.0, -2.5)

    def stream():
        conn.mav.set_position_target_local_ned_send(0, conn.target_system, conn.target_component,
                                                    mavlink.MAV_FRAME_LOCAL_NED, 0x9F8, *target,
                                                    0, 0, 0, 0, 0, 0, 0.0, 0)
    for _ in range(5):
        stream()
        time.sleep(0.05)
    assert set_mode(conn, 6, 0, CUSTOM | ARMED).result == mavlink.MAV_RESULT_ACCEPTED
    assert heartbeat_of_vehicle(conn, lambda m: m.custom_mode == OFFBOARD, keepalive=stream) is not None
    arrived = fly_until(conn, lambda m: math.dist((m.x, m.y, m.z), target) < 0.15, 15.0, stream)
    assert arrived is not None
    lost = LinkClock(conn)  # COM_OF_LOSS_T 0.5 s
    hb = heartbeat_of_vehicle(conn, lambda m: m.custom_mode == LOITER, 3.0, vehicle_clock=True)
    assert hb is not None and lost.elapsed_s() < 2.0
    assert any("Offboard setpoints lost" in t for t in conn.texts)
    hold(conn, 1.0)
    m = position(conn)
    assert math.dist((m.x, m.y, m.z), target) < 0.3  # holding where it was


def test_reposition_by_command_int_flies_to_a_geodetic_point(flight):
    _, conn = flight
    lat, lon, _ = ned_to_geodetic(-1.0, 1.0, 0.0, Home())
    conn.mav.command_int_send(conn.target_system, conn.target_component,
                              mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_CMD_DO_REPOSITION,
                              0, 0, -1, 0, 0, NAN, int(round(lat * 1e7)), int(round(lon * 1e7)), 3.0)
    ack = recv(conn, "COMMAND_ACK", 1.0, lambda m: m.command == mavlink.MAV_CMD_DO_REPOSITION)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    there = fly_until(conn, lambda m: math.dist((m.x, m.y, m.z), (-1.0, 1.0, -3.0)) < 0.15, 15.0)
    assert there is not None
    assert heartbeat_of_vehicle(conn).custom_mode == LOITER


def test_gcs_heartbeat_loss_holds(flight):
    _, conn = flight
    assert set_param(conn, "NAV_GCS_ACT", 1, integer=True) is not None
    assert set_param(conn, "COM_DL_LOSS_T", 1.0).param_value == 1.0
    assert set_mode(conn, 3).result == mavlink.MAV_RESULT_ACCEPTED  # POSCTL
    assert heartbeat_of_vehicle(conn, lambda m: m.custom_mode == 3 << 16, keepalive=lambda: heartbeat(conn))
    heartbeat(conn)
    silent = LinkClock(conn)
    hb = heartbeat_of_vehicle(conn, lambda m: m.custom_mode == LOITER, 4.0, vehicle_clock=True)
    assert hb is not None and 0.9 < silent.elapsed_s() < 2.5
    assert any("ground station lost" in t for t in conn.texts)
    assert any("Failsafe: holding" in t for t in conn.texts)
    heartbeat(conn)
    assert recv(conn, "STATUSTEXT", 2.0, lambda m: "regained" in m.text) or \
        any("regained" in t for t in conn.texts)
    assert set_param(conn, "NAV_GCS_ACT", 0, integer=True) is not None  # silence from now on is fine


def test_land_ends_on_the_ground_disarmed(flight):
    _, conn = flight
    ack = command_long(conn, mavlink.MAV_CMD_NAV_LAND, 0, 0, 0, NAN, NAN, NAN, NAN)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert heartbeat_of_vehicle(conn, lambda m: m.custom_mode == LAND) is not None
    assert recv(conn, "EXTENDED_SYS_STATE", 2.0).landed_state == mavlink.MAV_LANDED_STATE_LANDING
    hb = heartbeat_of_vehicle(conn, lambda m: not m.base_mode & ARMED, 15.0, vehicle_clock=True)
    assert hb is not None and hb.system_status == mavlink.MAV_STATE_STANDBY
    assert abs(position(conn).z) < 0.1
    assert recv(conn, "EXTENDED_SYS_STATE", 2.0).landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND
    assert any("Landing detected" in t for t in conn.texts)



def mission_item(conn, seq, command, n=0.0, e=0.0, height=0.0, param2=0.0, here=False):
    """A MISSION_ITEM_INT at north ``n``, east ``e`` (m from home), ``height`` above home."""
    lat, lon, _ = ned_to_geodetic(n, e, 0.0, Home())
    x, y = (0, 0) if here else (int(round(lat * 1e7)), int(round(lon * 1e7)))
    return mavlink.MAVLink_mission_item_int_message(
        conn.target_system, conn.target_component, seq, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        command, 0, 1, 0.0, param2, 0.0, NAN, x, y, height, 0)


def test_mission_from_the_ground_takes_off_flies_and_returns(flight):
    _, conn = flight
    items = [mission_item(conn, 0, mavlink.MAV_CMD_NAV_TAKEOFF, height=2.0, here=True),
             mission_item(conn, 1, mavlink.MAV_CMD_NAV_WAYPOINT, 2.0, 2.0, 2.5, param2=0.3),
             mission_item(conn, 2, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)]
    assert upload_mission(conn, items) == mavlink.MAV_MISSION_ACCEPTED
    down = download_mission(conn)
    assert [(m.command, m.x, m.y, m.z) for m in down] == [(i.command, i.x, i.y, i.z) for i in items]
    conn.mav.mission_request_send(conn.target_system, conn.target_component, 1, 0)  # MAVProxy's way
    item = recv(conn, "MISSION_ITEM", 1.0, lambda m: m.seq == 1)
    assert item.x == pytest.approx(items[1].x / 1e7, abs=1e-5) and item.z == 2.5  # float32 degrees

    assert command_long(conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
    here = position(conn)
    command_long(conn, mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_HOME_POSITION)
    home = recv(conn, "HOME_POSITION", 2.0)
    assert math.dist((home.x, home.y), (here.x, here.y)) < 0.05  # home: where it armed (landed)
    assert command_long(conn, mavlink.MAV_CMD_MISSION_START, 0, 2).result == mavlink.MAV_RESULT_ACCEPTED
    assert heartbeat_of_vehicle(conn, lambda m: m.custom_mode == MISSION) is not None
    assert recv(conn, "MISSION_ITEM_REACHED", 15.0, lambda m: m.seq == 0,
                vehicle_clock=True) or 0 in conn.reached
    assert abs(position(conn).z + 2.0) < 0.55  # within the acceptance radius (NAV_ACC_RAD 0.5 m)
    assert recv(conn, "MISSION_ITEM_REACHED", 15.0, lambda m: m.seq == 1,
                vehicle_clock=True) or 1 in conn.reached
    m = position(conn)
    assert math.dist((m.x, m.y, m.z), (2.0, 2.0, -2.5)) < 0.5, m
    assert recv(conn, "MISSION_CURRENT", 2.0, lambda m: m.seq == 2) is not None
    assert recv(conn, "MISSION_ITEM_REACHED", 20.0, lambda m: m.seq == 2,
                vehicle_clock=True) or 2 in conn.reached
    hb = heartbeat_of_vehicle(conn, lambda m: not m.base_mode & ARMED, 5.0, vehicle_clock=True)
    assert hb is not None
    m = position(conn)
    assert math.dist((m.x, m.y), (home.x, home.y)) < 0.5 and abs(m.z) < 0.1  # home, on the ground
    assert any("Mission finished" in t for t in conn.texts)
