"""The estimator's input row of a tick from what the plant's messages carried.

The autopilot reads its sensors only from HIL_SENSOR and HIL_GPS, as the wire row of
``link.hil_sensors`` (the processes decode the messages into it; the in-process flight takes it
from the plant's kernel): ``inputs_from_wire`` turns it into the filter's ``I_*`` row in the
autopilot's own terms: its clock, its local frame (around its own origin, not the plant's home),
its ISA conversion of the pressure. Which readings are new comes from ``fields_updated`` (all
three magnetometer bits, the absolute-pressure bit) and from the fix's presence; a fix without
3-D lock is not used.
"""

from __future__ import annotations

import numpy as np

from autopilot.estimation.geo import pressure_altitude_m
from autopilot.estimation.layout import (I_ACCEL, I_BARO_ALT_M, I_BARO_NEW, I_COUNT, I_GPS_EPH_M,
                                         I_GPS_EPV_M, I_GPS_NEW, I_GPS_POS, I_GPS_SACC_M_S,
                                         I_GPS_VEL, I_GYRO, I_MAG, I_MAG_NEW, I_TIME_S)
from link.hil_sensors import (MAG_FIELDS, W_FIELDS, W_GPS_EPH_CM, W_GPS_EPV_CM,
                              W_GPS_FIX, W_GPS_NEW, W_SENSOR, gps_from_wire)
from link.jit import inlined_kernel

ABS_PRESSURE = 1 << 9  # HIL_SENSOR_UPDATED_ABS_PRESSURE
FIX_3D = 3


@inlined_kernel
def inputs_from_wire(time_s: float, row: np.ndarray, origin: np.ndarray, out: np.ndarray) -> None:
    """Write the ``I_*`` row of a tick at autopilot time ``time_s`` (s) from wire row ``row``;
    ``origin`` is the autopilot's local frame origin (latitude deg, longitude deg, m AMSL)."""
    for j in range(I_COUNT):
        out[j] = 0.0
    out[I_TIME_S] = time_s
    for j in range(3):
        out[I_ACCEL + j] = row[W_SENSOR + j]
        out[I_GYRO + j] = row[W_SENSOR + 3 + j]
        out[I_MAG + j] = row[W_SENSOR + 6 + j]
    fields = int(row[W_FIELDS])
    out[I_MAG_NEW] = 1.0 if fields & MAG_FIELDS == MAG_FIELDS else 0.0
    if fields & ABS_PRESSURE:
        out[I_BARO_NEW] = 1.0
        out[I_BARO_ALT_M] = pressure_altitude_m(row[W_SENSOR + 9] * 100.0)
    if row[W_GPS_NEW] != 0.0 and row[W_GPS_FIX] >= FIX_3D:
        out[I_GPS_NEW] = 1.0
        gps_from_wire(row, origin[0], origin[1], origin[2], out[I_GPS_POS:I_GPS_POS + 3],
                      out[I_GPS_VEL:I_GPS_VEL + 3])
        out[I_GPS_EPH_M] = row[W_GPS_EPH_CM] * 1e-2
        out[I_GPS_EPV_M] = row[W_GPS_EPV_CM] * 1e-2
        out[I_GPS_SACC_M_S] = 0.0  # HIL_GPS has no speed accuracy: the filter's own noise rules
