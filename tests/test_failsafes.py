"""Failsafes with real processes: sensor stream lost, and the vehicle's own telemetry log.

(Actuator stream lost is in test_sitl.py; ground-station heartbeat lost in test_gcs_pymavlink.py.)
"""

import subprocess
import sys
import time

from gcs_helpers import Vehicle, command_long, connect, fly_until, heartbeat, mavlink, recv

AUTO_LAND = (6 << 24) | (4 << 16)
SENSOR_BITS = 0x27  # gyro, accel, mag, GPS


def test_sensor_loss_is_announced_and_lands_and_the_vehicle_logs_it(tmp_path):
    tlog = tmp_path / "vehicle.tlog"
    with Vehicle(pace=2.0, autopilot_args=("--tlog", str(tlog))) as vehicle:
        conn = connect(vehicle.gcs_port, vehicle)
        keep = lambda: heartbeat(conn)  # noqa: E731
        healthy = recv(conn, "SYS_STATUS", 10.0,
                       lambda m: m.onboard_control_sensors_health & SENSOR_BITS == SENSOR_BITS, keep)
        assert healthy is not None  # odometry is flowing: the arming checks can pass
        ack = command_long(conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED
        ack = command_long(conn, mavlink.MAV_CMD_NAV_TAKEOFF, *[float("nan")] * 6, 2.0)
        assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED
        assert fly_until(conn, lambda m: m.z < -1.5, 20.0, keep) is not None

        vehicle.procs["plant"].kill()  # the sensor stream stops
        killed = time.monotonic()
        said = recv(conn, "STATUSTEXT", 3.0, lambda m: "sensor stream lost" in m.text, keep)
        assert said is not None and time.monotonic() - killed < 1.5
        action = recv(conn, "STATUSTEXT", 3.0, lambda m: "sensors lost, landing" in m.text, keep)
        assert action is not None
        sick = recv(conn, "SYS_STATUS", 3.0,
                    lambda m: m.onboard_control_sensors_health & SENSOR_BITS != SENSOR_BITS, keep)
        assert sick is not None
        landing = recv(conn, "HEARTBEAT", 3.0,
                       lambda m: m.get_srcComponent() == 1 and m.custom_mode == AUTO_LAND, keep)
        assert landing is not None
        conn.close()
    # the autopilot stopped cleanly and its tlog is complete and readable by pymavlink's tools
    dump = subprocess.run([sys.executable, "-m", "pymavlink.tools.mavlogdump", str(tlog)],
                          capture_output=True, text=True, check=True).stdout
    assert "HEARTBEAT" in dump and "COMMAND_ACK" in dump and "COMMAND_LONG" in dump
    assert "Failsafe: sensors lost, landing" in dump
