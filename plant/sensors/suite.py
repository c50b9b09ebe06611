"""The plant's sensor suite: what each sensor reads, when it reads, and when its reading arrives.

Every control tick k the suite *takes* the readings of the sensors that sample at k (the IMU
every tick; the barometer, magnetometer and GPS at their own rates) from the true state and the
profile's errors (``plant.sensors.errors``), and *delivers* what arrives at k: each sensor's
reading taken its delay earlier. What it delivers is one wire row (``link.hil_sensors``): the
HIL_SENSOR readings with ``fields_updated`` naming the sensors whose reading is new (a sensor
without one repeats its last reading, bits clear), and a HIL_GPS when a fix arrives. The row is
rounded as the wire rounds it, so the in-process flight, which hands the row straight to the
autopilot's kernels, flies exactly what a lockstep pair flies.

Readings (frames FRD body, NED earth; R the body-to-NED rotation of the state's quaternion):

* gyro ``omega + e_g``; accelerometer ``R^T (dv/dt - g e3) + e_a`` with dv/dt from the rigid
  body's derivative at the sample (rotor speeds and wind of that instant); on the ground (NED
  z at or below ``ground_z``, not lifting off) the ground holds the vehicle: dv/dt is the
  velocity change over the tick, 0 for a parked vehicle (which reads -g along its body z, what
  its tilt alignment needs) and the impact's average for one that touched down during the tick
  (without it the filter would never learn that a landing vehicle stopped);
* magnetometer ``R^T B_ned + e_m``, B_ned the World Magnetic Model at home (``e_m``
  holds the profile's hard iron);
* barometer: ISA pressure of the altitude AMSL, p = 101325 (1 - 2.25577e-5 h)^5.25588 Pa, plus
  ``e_p``; HIL_SENSOR carries it in hPa, with the pressure altitude of the noisy pressure (the ISA
  inverse) and the ISA temperature of the true altitude;
* GPS: position ``p + e_pos`` and velocity ``v + e_vel`` as latitude, longitude, altitude and
  cm/s (``link.hil_sensors.gps_to_wire``), with the profile's eph/epv, satellites and fix type;
* each reading saturates at its sensor's full scale (the profile's ``range``, then HIL_SENSOR's).

Sample times: a sensor of rate f samples at tick k when floor(k T f) changes (T the tick), so
an 8 Hz GPS at 500 Hz samples every 62 or 63 ticks, on average exactly 8 times a second. A
reading taken at k arrives at k + round(delay / T).

The sensors were running before the flight: the suite first runs ``preroll_ticks`` ticks on the
initial state in calm air, so at tick 0 every delay line is full and the first row already
carries the newest reading of every sensor (a scenario flight starts hovering in free air and
its autopilot must fly from its first tick).
"""

from __future__ import annotations

import math

import numpy as np

from link.geo import Home
from link.hil_sensors import (BARO_FIELDS, IMU_FIELDS, MAG_FIELDS, W_COUNT, W_FIELDS,
                              W_GPS_FIX, W_GPS_NEW, W_SENSOR, gps_to_wire, wire_reading)
from link.jit import inlined_kernel, kernel
from plant.airframe import P_G, Airframe, pack
from plant.rigid_body import body_derivative
from plant.sensors.earth_field import earth_field_ned_gauss
from plant.sensors.errors import E_ACCEL, E_BARO, E_GPS_POS, E_GPS_VEL, E_GYRO, E_MAG, SensorErrors
from plant.sensors.profile import SensorProfile

# the packed suite (S_*): sensors in the order imu, baro, mag, gps, each with its samples per
# tick (rate times tick) and its delay in ticks
(S_FIELD, S_HOME_LAT, S_HOME_LON, S_HOME_ALT, S_GROUND_Z, S_GYRO_RANGE, S_ACCEL_RANGE,
 S_MAG_RANGE, S_EPH, S_EPV, S_FIX, S_SATS, S_TICK, S_PER_TICK, S_DELAY, S_COUNT) = (
    0, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 19, 23)
IMU, BARO, MAG, GPS = range(4)
ERROR_BLOCK = 1024  # error rows a plant process draws at a time (the rows do not depend on it)
SEA_LEVEL_PA = 101325.0
# a taken reading, per tick of the history: the wire row of what was read, then which sensors
# sampled (1.0) in the order IMU, BARO, MAG, GPS, and the true NED velocity at the reading (for
# a ground impact). The history is two rings of such rows: the first ``fast_ticks`` rows for
# the IMU, barometer and magnetometer (their longest delay and the tick before), then
# ``gps_ticks`` rows for the GPS (its delay), where a row holds only the GPS fields and its
# sampled flag (one ring for all would hold every reading of the GPS's 110 ms: 15 KB a vehicle,
# where the IMU, baro and magnetometer of sitl and realistic need two rows). The kernels index
# rows and never slice them: a view costs two reference counts, paid per vehicle and tick.
H_SAMPLED = W_COUNT
H_VELOCITY = W_COUNT + 4
H_WIDTH = W_COUNT + 7
# a tick's plan (``tick_plan``): rows of the tick before, of this tick, of its GPS reading; then
# the rows the arriving readings were taken into, and the sampled flags (IMU, BARO, MAG, GPS)
PLAN_PREVIOUS, PLAN_ROW, PLAN_GPS_ROW, PLAN_FROM, PLAN_SAMPLED = 0, 1, 2, 3, 7
WORK_SIZE = 19  # ``take``'s scratch: the state derivative (13), the GPS's position and velocity


@kernel
def isa_pressure_pa(altitude_m: float) -> float:
    """Static pressure of the ISA troposphere at ``altitude_m`` AMSL, Pa."""
    return SEA_LEVEL_PA * (1.0 - 2.25577e-5 * altitude_m) ** 5.25588


@kernel
def sampled(k: int, per_tick: float) -> bool:
    """Whether a sensor reading ``per_tick`` times per control tick samples at tick ``k``."""
    if per_tick >= 1.0:
        return True
    return math.floor(k * per_tick + 1e-9) != math.floor((k - 1) * per_tick + 1e-9)


@kernel
def _clip(value: float, full_scale: float) -> float:
    return value if full_scale <= 0.0 else min(full_scale, max(-full_scale, value))


@inlined_kernel
def take(plan: tuple, x: np.ndarray, wind: np.ndarray, p: np.ndarray, s: np.ndarray,
         err: np.ndarray, history: np.ndarray, work: np.ndarray) -> None:
    """The readings the sensors take at the tick of ``plan`` (``tick_plan``) from state ``x``,
    into one vehicle's ``history``: the IMU's, barometer's and magnetometer's into the plan's
    row (wire fields, the sampled flags and the true velocity; the fields of a sensor not
    sampled keep old values, which ``deliver`` never reads), the GPS's into its GPS row (its
    fields and sampled flag); ``err`` is the tick's error row (``plant.sensors.errors``),
    ``work`` a scratch of ``WORK_SIZE`` values."""
    previous, row, gps_row = plan[PLAN_PREVIOUS], plan[PLAN_ROW], plan[PLAN_GPS_ROW]
    body_derivative(x, x[13:17], wind, p, work)  # dx/dt into work[0:13]
    if x[2] >= s[S_GROUND_Z] and work[5] >= 0.0:
        # on the ground, which holds the vehicle: at rest it feels no acceleration; if it hit
        # the ground during the tick, it feels the average of the impact that stopped it
        for i in range(3):
            work[3 + i] = (x[3 + i] - history[previous, H_VELOCITY + i]) / s[S_TICK]
    for i in range(3):
        history[row, H_VELOCITY + i] = x[3 + i]
    w, qx, qy, qz = x[6], x[7], x[8], x[9]
    cols = ((1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy + w * qz), 2 * (qx * qz - w * qy)),
            (2 * (qx * qy - w * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz + w * qx)),
            (2 * (qx * qz + w * qy), 2 * (qy * qz - w * qx), 1 - 2 * (qx * qx + qy * qy)))
    for j in range(4):
        history[row, H_SAMPLED + j] = plan[PLAN_SAMPLED + j]
    a0, a1, a2 = work[3], work[4], work[5] - p[P_G]
    mag = history[row, H_SAMPLED + MAG] != 0.0
    for i in range(3):  # R^T v = (col_i . v); saturated at the profile's range, then the wire's
        c = cols[i]
        history[row, W_SENSOR + i] = wire_reading(i, _clip(
            c[0] * a0 + c[1] * a1 + c[2] * a2 + err[E_ACCEL + i], s[S_ACCEL_RANGE]))
        history[row, W_SENSOR + 3 + i] = wire_reading(3 + i, _clip(x[10 + i] + err[E_GYRO + i],
                                                                    s[S_GYRO_RANGE]))
        if mag:
            field = c[0] * s[S_FIELD] + c[1] * s[S_FIELD + 1] + c[2] * s[S_FIELD + 2]
            history[row, W_SENSOR + 6 + i] = wire_reading(6 + i, _clip(field + err[E_MAG + i],
                                                                        s[S_MAG_RANGE]))
    if history[row, H_SAMPLED + BARO] != 0.0:
        altitude = s[S_HOME_ALT] - x[2]
        pressure = isa_pressure_pa(min(max(altitude, -2000.0), 32000.0)) + err[E_BARO]
        history[row, W_SENSOR + 9] = wire_reading(9, pressure / 100.0)
        history[row, W_SENSOR + 10] = wire_reading(10, 0.0)
        history[row, W_SENSOR + 11] = wire_reading(11, (
            1.0 - (max(pressure, 1.0) / SEA_LEVEL_PA) ** (1.0 / 5.25588)) / 2.25577e-5)
        history[row, W_SENSOR + 12] = wire_reading(12, 15.0 - 6.5e-3 * altitude)
    history[gps_row, H_SAMPLED + GPS] = history[row, H_SAMPLED + GPS]
    if history[gps_row, H_SAMPLED + GPS] != 0.0:
        pos, vel = work[13:16], work[16:19]
        for i in range(3):
            pos[i] = x[i] + err[E_GPS_POS + i]
            vel[i] = x[3 + i] + err[E_GPS_VEL + i]
        gps_to_wire(pos, vel, s[S_HOME_LAT], s[S_HOME_LON], s[S_HOME_ALT], s[S_EPH], s[S_EPV],
                    int(s[S_FIX]), int(s[S_SATS]), history[gps_row])
        history[gps_row, W_GPS_NEW] = 0.0  # set on delivery


@inlined_kernel
def deliver(plan: tuple, history: np.ndarray, fresh: bool, out: np.ndarray) -> None:
    """The wire row that arrives at the tick of ``plan`` (``tick_plan``) from one vehicle's
    history of taken readings.

    ``out`` persists between ticks: a sensor with no new reading keeps its last one. With
    ``fresh`` the row's "new" marks (``fields_updated`` bits, ``W_GPS_NEW``) start clear; without
    (the pre-roll) they accumulate, so the first row marks everything that arrived before it.
    """
    fields = int(out[W_FIELDS]) if not fresh else 0
    if fresh:
        out[W_GPS_NEW] = 0.0
    for sensor, first, count, bits in ((IMU, 0, 6, IMU_FIELDS), (MAG, 6, 3, MAG_FIELDS),
                                       (BARO, 9, 4, BARO_FIELDS)):
        r = plan[PLAN_FROM + sensor]
        if history[r, H_SAMPLED + sensor] != 0.0:
            for j in range(W_SENSOR + first, W_SENSOR + first + count):
                out[j] = history[r, j]
            fields |= bits
    out[W_FIELDS] = fields
    r = plan[PLAN_FROM + GPS]
    if history[r, H_SAMPLED + GPS] != 0.0:
        for j in range(W_GPS_FIX, W_COUNT):
            out[j] = history[r, j]
        out[W_GPS_NEW] = 1.0


@kernel
def tick_plan(k: int, s: np.ndarray) -> tuple:
    """What tick ``k`` does in a history, the same for every vehicle (``PLAN_*``): the rows of
    the tick before and of this tick's readings (fast ring, GPS ring), the row each sensor's
    arriving reading was taken into (in the order IMU, BARO, MAG, GPS) and whether each
    samples (1) or not (0). A batch computes it once a tick for all its vehicles (the ring
    indices are integer divisions)."""
    n, n_gps = fast_ticks(s), gps_ticks(s)
    return ((k - 1) % n, k % n, n + k % n_gps,
            (k - int(s[S_DELAY + IMU])) % n, (k - int(s[S_DELAY + BARO])) % n,
            (k - int(s[S_DELAY + MAG])) % n, n + (k - int(s[S_DELAY + GPS])) % n_gps,
            int(sampled(k, s[S_PER_TICK + IMU])), int(sampled(k, s[S_PER_TICK + BARO])),
            int(sampled(k, s[S_PER_TICK + MAG])), int(sampled(k, s[S_PER_TICK + GPS])))


@inlined_kernel
def sense(plan: tuple, x: np.ndarray, wind: np.ndarray, p: np.ndarray, s: np.ndarray,
          err: np.ndarray, history: np.ndarray, fresh: bool, out: np.ndarray,
          work: np.ndarray) -> None:
    """One tick of one vehicle's suite: take the readings of the tick of ``plan``, deliver what
    arrives into ``out`` (``work``: ``WORK_SIZE`` values of scratch)."""
    take(plan, x, wind, p, s, err, history, work)
    deliver(plan, history, fresh, out)


@kernel
def sense_tick(k: int, x: np.ndarray, wind: np.ndarray, p: np.ndarray, s: np.ndarray,
               err: np.ndarray, history: np.ndarray, fresh: bool, out: np.ndarray,
               work: np.ndarray) -> None:
    """``sense`` at tick ``k``."""
    sense(tick_plan(k, s), x, wind, p, s, err, history, fresh, out, work)


def pack_suite(profile: SensorProfile, home: Home, tick_s: float,
               ground_z_m: float | None) -> np.ndarray:
    """The profile, the earth field at ``home`` and the schedule as the kernels' ``S_*`` array."""
    s = np.zeros(S_COUNT)
    s[S_FIELD:S_FIELD + 3] = earth_field_ned_gauss(home.lat_deg, home.lon_deg, home.alt_m,
                                                   profile.magnetic_model_year)
    s[S_HOME_LAT], s[S_HOME_LON], s[S_HOME_ALT] = home.lat_deg, home.lon_deg, home.alt_m
    s[S_GROUND_Z] = math.inf if ground_z_m is None else ground_z_m
    s[S_TICK] = tick_s
    s[S_GYRO_RANGE], s[S_ACCEL_RANGE] = profile.imu.gyro.range, profile.imu.accel.range
    s[S_MAG_RANGE] = profile.mag.field.range
    g = profile.gps
    s[S_EPH], s[S_EPV], s[S_FIX], s[S_SATS] = g.eph_m, g.epv_m, g.fix_type, g.satellites
    for i, sensor in enumerate((profile.imu, profile.baro, profile.mag, profile.gps)):
        s[S_PER_TICK + i] = sensor.rate_hz * tick_s
        s[S_DELAY + i] = round(sensor.delay_s / tick_s)
    return s


def preroll_ticks(s: np.ndarray) -> int:
    """Ticks the suite runs before tick 0 so that every sensor's first reading has arrived."""
    return int(max(s[S_DELAY + i] + math.ceil(1.0 / min(1.0, s[S_PER_TICK + i]))
                   for i in range(4))) + 1


@kernel
def fast_ticks(s: np.ndarray) -> int:
    """Rows of the IMU, barometer and magnetometer ring: their longest delay, the tick before
    and this one."""
    return int(max(s[S_DELAY + IMU], s[S_DELAY + BARO], s[S_DELAY + MAG])) + 2


@kernel
def gps_ticks(s: np.ndarray) -> int:
    """Rows of the GPS ring: its delay and this tick."""
    return int(s[S_DELAY + GPS]) + 1


def history_ticks(s: np.ndarray) -> int:
    """Rows of a vehicle's history: the two rings (see ``H_SAMPLED``)."""
    return fast_ticks(s) + gps_ticks(s)


class SensorSuite:
    """One vehicle's sensors in a plant process: ``row(k, x, wind)`` once per control tick, in
    order from 0; the readings and the errors are those of the in-process flight's kernel."""

    def __init__(self, profile: SensorProfile, airframe: Airframe, home: Home, tick_s: float,
                 seed: int, x0: np.ndarray, ground_z_m: float | None = None) -> None:
        self.packed = pack_suite(profile, home, tick_s, ground_z_m)
        self.params = pack(airframe)
        self.errors = SensorErrors(profile, tick_s, seed)
        self.history = np.zeros((history_ticks(self.packed), H_WIDTH))
        self.out = np.zeros(W_COUNT)
        self.work = np.zeros(WORK_SIZE)
        self.preroll = preroll_ticks(self.packed)
        calm = np.zeros(6)
        for k, err in zip(range(-self.preroll, 0), self.errors.next(self.preroll)):
            sense_tick(k, x0, calm, self.params, self.packed, err, self.history, False, self.out,
                       self.work)
        self.tick = 0
        self._block_first = -1

    def row(self, k: int, x: np.ndarray, wind: np.ndarray) -> np.ndarray:
        """The wire row arriving at tick ``k`` (a copy), the readings of tick ``k`` taken."""
        if k != self.tick:
            raise ValueError(f"the sensor suite runs tick by tick: expected tick {self.tick}, "
                             f"got {k}")
        sense_tick(k, x, wind, self.params, self.packed, self.errors_at(k)[k % ERROR_BLOCK],
                   self.history, k > 0, self.out, self.work)
        self.tick += 1
        return self.out.copy()

    def errors_at(self, k: int) -> np.ndarray:
        """The block of ``ERROR_BLOCK`` error rows that holds tick ``k`` (drawn once, when
        ``k`` is the first tick of a block: a draw costs microseconds to call)."""
        if k % ERROR_BLOCK == 0 and self._block_first != k:
            self._errors = self.errors.next(ERROR_BLOCK)
            self._block_first = k
        return self._errors
