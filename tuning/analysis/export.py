"""Flight logs as CSV time series (SI units and radians; column names carry the units)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from link.frames import euler_from_quats
from tuning.flights.log import FlightLog

COLUMNS = ("t_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,roll_rad,pitch_rad,yaw_rad,p_rad_s,q_rad_s,"
           "r_rad_s,x_ref_m,y_ref_m,z_ref_m,roll_ref_rad,pitch_ref_rad,yaw_ref_rad,"
           "u1_n,u2_nm,u3_nm,u4_nm,cmd1,cmd2,cmd3,cmd4,w1_rad_s,w2_rad_s,w3_rad_s,w4_rad_s")


def write_flight_csv(log: FlightLog, path: str | Path, vehicle: int = 0) -> Path:
    """Write one vehicle's flight, one row per inner-loop tick, NED and FRD frames."""
    odom = log.odometry[:, vehicle]
    table = np.column_stack([
        log.t_s, odom[:, 0:6], euler_from_quats(odom[:, 6:10]), odom[:, 10:13],
        log.reference[:, 0:3], log.attitude_ref[:, vehicle], log.u[:, vehicle],
        log.command[:, vehicle], log.rotor_speed[:, vehicle]])
    path = Path(path)
    np.savetxt(path, table, delimiter=",", header=COLUMNS, comments="", fmt="%.9g")
    return path
